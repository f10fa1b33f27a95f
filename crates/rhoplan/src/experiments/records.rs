//! A finished run as a line of `runs.jsonl` ([`RunRecord`]), and its check against the study.

use serde::{Deserialize, Serialize};

use super::{same_rate, RunKey, Stage, Study, StudyError, StudyPolicy};
use crate::metrics::RunMetrics;
use crate::motion::Motion;

/// Stage 1's per-step counts of one run (for the paper's Fig. 4 and 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepSeries {
    /// Collisions found at each step t = 1… (pairs).
    pub collisions_found: Vec<u32>,
    /// Of those, the ones found at the step before too.
    pub collisions_repeated: Vec<u32>,
}

/// One finished run, as a line of `runs.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// 1 or 2.
    pub stage: u8,
    /// The policy name (`None` in stage 1).
    pub policy: Option<String>,
    /// The motion layer of a stage-2 run of a study that compares layers
    /// ([`Study::motions`]); left out otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<Motion>,
    /// ω, in % per step.
    pub omega: f64,
    /// Simulation number, from 0.
    pub sim: u32,
    /// The run's seed ([`run_seed`](super::run_seed)).
    pub seed: u64,
    /// The run's totals.
    pub metrics: RunMetrics,
    /// Stage 1 only: the per-step collision counts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<StepSeries>,
}

impl Study {
    /// The run a record belongs to, checked against the study (its ω, policy, sim and seed).
    ///
    /// # Errors
    /// [`StudyError::ForeignRecord`] when the record is not a run of this study.
    pub fn key_of(&self, record: &RunRecord) -> Result<RunKey, StudyError> {
        let key = self.locate(
            record.stage,
            record.policy.as_deref(),
            record.motion,
            record.omega,
            record.sim,
        )?;
        let expected = self.seed_of(&key);
        if record.seed != expected {
            return Err(self.foreign(
                record.stage,
                record.policy.as_deref(),
                record.omega,
                record.sim,
                format!("seed {} is not the study's seed {expected}", record.seed),
            ));
        }
        if record.metrics.steps != self.steps || record.metrics.robots as usize != self.robots {
            return Err(self.foreign(
                record.stage,
                record.policy.as_deref(),
                record.omega,
                record.sim,
                format!(
                    "{} steps and {} robots, not the study's {} and {}",
                    record.metrics.steps, record.metrics.robots, self.steps, self.robots
                ),
            ));
        }
        if (key.stage == Stage::Research)
            && record.steps.as_ref().is_none_or(|s| {
                s.collisions_found.len() != self.steps as usize
                    || s.collisions_repeated.len() != self.steps as usize
            })
        {
            return Err(self.foreign(
                record.stage,
                record.policy.as_deref(),
                record.omega,
                record.sim,
                format!("a stage-1 record needs its {} per-step counts", self.steps),
            ));
        }
        Ok(key)
    }

    /// The run named by stage, policy name, motion layer, ω and sim (as in `runs.jsonl` and
    /// `timings.jsonl`). The layer is named in the stage-2 runs of a study that compares
    /// layers, and only there.
    ///
    /// # Errors
    /// [`StudyError::ForeignRecord`] when the study has no such run.
    pub fn locate(
        &self,
        stage: u8,
        policy: Option<&str>,
        motion: Option<Motion>,
        omega: f64,
        sim: u32,
    ) -> Result<RunKey, StudyError> {
        let fail = |m: String| Err(self.foreign(stage, policy, omega, sim, m));
        let stage_value = match stage {
            1 => Stage::Research,
            2 => Stage::Algorithm,
            _ => return fail("the stage is 1 or 2".into()),
        };
        let Some(rate) = self.rates.iter().position(|&w| same_rate(w, omega)) else {
            return fail("the study has no such rate ω".into());
        };
        if sim >= self.sims {
            return fail(format!(
                "the study has {} simulations per setting",
                self.sims
            ));
        }
        let policy_index = match (stage_value, policy) {
            (Stage::Research, None) => 0,
            (Stage::Research, Some(_)) => return fail("a stage-1 run has no policy".into()),
            (Stage::Algorithm, None) => return fail("a stage-2 run needs a policy".into()),
            (Stage::Algorithm, Some(name)) => {
                let parsed: Result<StudyPolicy, _> = name.parse();
                match parsed
                    .ok()
                    .and_then(|p| self.policies.iter().position(|&q| q == p))
                {
                    Some(i) => i,
                    None => return fail("the study has no such policy".into()),
                }
            }
        };
        let motion_index = match (stage_value, motion, self.compares_motions()) {
            (Stage::Research, None, _) | (Stage::Algorithm, None, false) => 0,
            (Stage::Research, Some(_), _) => {
                return fail("a stage-1 run has no motion layer".into());
            }
            (Stage::Algorithm, None, true) => {
                return fail(
                    "the study compares motion layers: a stage-2 run names its layer".into(),
                );
            }
            (Stage::Algorithm, Some(_), false) => {
                return fail("the study has one motion layer: a run does not name it".into());
            }
            (Stage::Algorithm, Some(m), true) => match self.motions.iter().position(|&l| l == m) {
                Some(i) => i,
                None => return fail(format!("the study has no motion layer {}", m.name())),
            },
        };
        Ok(RunKey {
            stage: stage_value,
            rate,
            policy: policy_index,
            motion: motion_index,
            sim,
        })
    }

    fn foreign(
        &self,
        stage: u8,
        policy: Option<&str>,
        omega: f64,
        sim: u32,
        message: String,
    ) -> StudyError {
        StudyError::ForeignRecord {
            stage,
            policy: policy.unwrap_or("-").to_string(),
            omega,
            sim,
            message,
        }
    }
}
