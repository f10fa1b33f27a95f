//! The run list of a study: stages, run keys, shards and the seed of every run (common random
//! numbers).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::{Study, StudyError};

/// The two stages of the paper's study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// Stage 1, collision research: resolution off, collisions only observed.
    Research,
    /// Stage 2, the algorithm: every policy, resolution on.
    Algorithm,
}

impl Stage {
    /// 1 or 2, as in the paper and in `runs.jsonl`.
    pub fn number(self) -> u8 {
        match self {
            Stage::Research => 1,
            Stage::Algorithm => 2,
        }
    }
}

/// One run of the study: its stage, its rate (index into [`Study::rates`]), its policy
/// (index into [`Study::policies`]; 0 in stage 1, which has no policy), its motion layer
/// (index into [`Study::layers`]; 0 in stage 1 and in a study of one layer) and its
/// simulation number. The derived order (stage, ω, policy, layer, sim) is the canonical order
/// of the run list and of `runs.jsonl`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RunKey {
    /// The stage.
    pub stage: Stage,
    /// Index of ω in [`Study::rates`].
    pub rate: usize,
    /// Index of the policy in [`Study::policies`] (0 in stage 1).
    pub policy: usize,
    /// Index of the motion layer in [`Study::layers`] (0 in stage 1).
    pub motion: usize,
    /// Simulation number, from 0.
    pub sim: u32,
}

/// A slice of the run list: shard `index` (1-based) of `count`.
///
/// Written `K/N`. Shard K runs the runs at the positions ≡ K − 1 (mod N) of the list of
/// shardable runs ([`Study::shard_runs`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// K, from 1 to `count`.
    pub index: u32,
    /// N ≥ 1.
    pub count: u32,
}

impl Shard {
    /// Whether the run at position `position` of the canonical list belongs to this shard.
    pub fn contains(self, position: usize) -> bool {
        position as u64 % u64::from(self.count) == u64::from(self.index - 1)
    }
}

impl FromStr for Shard {
    type Err = StudyError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || StudyError::BadShard(s.to_string());
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k: u32 = k.trim().parse().map_err(|_| bad())?;
        let n: u32 = n.trim().parse().map_err(|_| bad())?;
        if n == 0 || k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { index: k, count: n })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// splitmix64: a stateless 64-bit mix (Steele, Lea & Flood 2014), stable across platforms.
pub(super) fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of simulation `sim` of a study with master seed `master`: splitmix64 chained over
/// the master seed and `sim`. It depends neither on ω nor on the stage or the policy (common
/// random numbers): simulation s has the same map, starts, targets and obstacle-change stream
/// at every ω and under every policy, only the amount of change differs, so comparisons across
/// ω and between policies are paired.
pub fn run_seed(master: u64, sim: u32) -> u64 {
    splitmix64(splitmix64(master) ^ u64::from(sim))
}

impl Study {
    /// The canonical run list: stage 1 (for each ω, each sim), then stage 2 (for each ω,
    /// each policy, each motion layer, each sim).
    pub fn runs(&self) -> Vec<RunKey> {
        let rates = self.rates.len();
        let layers = self.layers().len();
        let mut runs =
            Vec::with_capacity(rates * self.sims as usize * (1 + self.policies.len() * layers));
        for rate in 0..rates {
            for sim in 0..self.sims {
                runs.push(RunKey {
                    stage: Stage::Research,
                    rate,
                    policy: 0,
                    motion: 0,
                    sim,
                });
            }
        }
        for rate in 0..rates {
            for policy in 0..self.policies.len() {
                for motion in 0..layers {
                    for sim in 0..self.sims {
                        runs.push(RunKey {
                            stage: Stage::Algorithm,
                            rate,
                            policy,
                            motion,
                            sim,
                        });
                    }
                }
            }
        }
        runs
    }

    /// Whether `key` is a run of the derived-table policy (needs all of stage 1).
    pub fn needs_derived_table(&self, key: &RunKey) -> bool {
        key.stage == Stage::Algorithm
            && self
                .policies
                .get(key.policy)
                .is_some_and(|p| p.needs_derived_table())
    }

    /// Whether `key` is a run of the empirical-table policy (needs the stage-2 runs of `none`
    /// and the fixed ranges).
    pub fn needs_empirical_table(&self, key: &RunKey) -> bool {
        key.stage == Stage::Algorithm
            && self
                .policies
                .get(key.policy)
                .is_some_and(|p| p.needs_empirical_table())
    }

    /// Whether `key` waits for a table made of other runs (derived or empirical): no shard can
    /// run it on its own.
    pub fn needs_table(&self, key: &RunKey) -> bool {
        self.needs_derived_table(key) || self.needs_empirical_table(key)
    }

    /// The runs of shard `shard` (all runs with `None`). The shards split the canonical list
    /// without the runs that wait for a table ([`Study::needs_table`]), which no shard can do
    /// on its own and which are left to the merge: shard K of N takes the runs at the
    /// positions ≡ K − 1 (mod N) of that list.
    pub fn shard_runs(&self, shard: Option<Shard>) -> Vec<RunKey> {
        let runs = self.runs();
        match shard {
            None => runs,
            Some(s) => runs
                .into_iter()
                .filter(|k| !self.needs_table(k))
                .enumerate()
                .filter(|&(i, _)| s.contains(i))
                .map(|(_, k)| k)
                .collect(),
        }
    }

    /// ω of a run.
    pub fn omega(&self, key: &RunKey) -> f64 {
        self.rates[key.rate]
    }

    /// The policy name of a run (`None` in stage 1).
    pub fn policy_name(&self, key: &RunKey) -> Option<String> {
        match key.stage {
            Stage::Research => None,
            Stage::Algorithm => self.policies.get(key.policy).map(|p| p.to_string()),
        }
    }

    /// The motion layer's name of a run as its record keeps it: only in stage 2 of a study
    /// that compares layers (`None` otherwise, so that a study of one layer writes the
    /// records it always wrote).
    pub fn record_motion(&self, key: &RunKey) -> Option<crate::motion::Motion> {
        (key.stage == Stage::Algorithm && self.compares_motions()).then(|| self.layer(key.motion))
    }

    /// The seed of a run ([`run_seed`] of the master seed and sim: the same at every ω, stage,
    /// policy and motion layer).
    pub fn seed_of(&self, key: &RunKey) -> u64 {
        run_seed(self.seed, key.sim)
    }
}
