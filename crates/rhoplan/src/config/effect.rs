//! Which settings have an effect given the others. A setting the others make moot is not an
//! error (a script that sweeps one parameter must not die on another that the sweep makes
//! moot at some of its values) but a warning; the rules are this one list, which every front
//! end (the command, the study, the Python package) reads through [`Settings::moot`].

use super::{InitialPlan, Settings};
use crate::motion::joint::PlanWindow;
use crate::motion::Motion;
use crate::range::{RangePolicy, WindowSize};
use crate::repair::Replanning;

/// A setting without effect.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Moot {
    /// The key without effect (a [`Settings`] field's name).
    pub key: &'static str,
    /// The key whose value makes it moot.
    pub cause: &'static str,
    /// Why, as words after "has no effect": `with a change rate of 0 (no obstacle changes)`.
    pub why: String,
}

impl Settings {
    /// Every key whose value has no effect given the others, each once, in a fixed order
    /// (whether it was given or left at its default: a front end warns of those its user gave).
    /// The map's size and obstacle share with a map file are the front end's to add (a
    /// `Settings` does not know where its map comes from).
    pub fn moot(&self) -> Vec<Moot> {
        let mut out: Vec<Moot> = Vec::new();
        let mut add = |keys: &[&'static str], cause: &'static str, why: String| {
            for &key in keys {
                if !out.iter().any(|m| m.key == key) {
                    out.push(Moot {
                        key,
                        cause,
                        why: why.clone(),
                    });
                }
            }
        };
        // A rehearsed first plan resolves collisions under the run's avoidance settings even
        // where the run itself observes stage 1.
        if !self.resolution && self.initial_plan != InitialPlan::Rehearsed {
            add(
                &[
                    "policy",
                    "range_rule",
                    "range_table",
                    "window_table",
                    "free_partner_slots",
                    "yield_rule",
                    "area_radius",
                    "max_area_radius",
                    "space_time_replan",
                    "max_calls_per_robot",
                    "bounded_search",
                ],
                "resolution",
                "with collision resolution off (no collision is avoided)".into(),
            );
        }
        if self.visibility.is_global() {
            add(
                &["communication", "unseen_cells", "record_views"],
                "visibility",
                "with a global visibility (every robot knows the whole map)".into(),
            );
        }
        if self.change_rate == 0.0 {
            add(
                &["change_mode", "keep_connected", "wait_for_obstacles"],
                "change_rate",
                "with a change rate of 0 (no obstacle changes)".into(),
            );
        } else if self.dynamic_share == 0.0 {
            add(
                &["change_mode", "keep_connected", "wait_for_obstacles"],
                "dynamic_share",
                "with a dynamic share of 0 (no obstacle changes)".into(),
            );
        }
        if !self.index_horizon_applies() {
            add(
                &["index_horizon"],
                "motion",
                "without the bounded search, a motion layer (pibt, lacam or joint) and a \
                 replanning horizon (or a limited visibility)"
                    .into(),
            );
        }
        if self.motion == Motion::Joint {
            if self.refine_ms.is_some() {
                add(
                    &["refine_work"],
                    "refine_ms",
                    "with refine_ms (a time budget instead of the work budget)".into(),
                );
            }
            if !matches!(self.plan_window, PlanWindow::Adaptive(_)) {
                add(
                    &["plan_window_table"],
                    "plan_window",
                    format!(
                        "with the plan window {} (only adaptive reads the table)",
                        self.plan_window
                    ),
                );
            }
            add(
                &["replanning", "repair_slack", "replan_horizon"],
                "motion",
                "with the motion layer joint (it plans and repairs the paths itself)".into(),
            );
        } else {
            add(
                &[
                    "plan_window",
                    "plan_window_table",
                    "refine_work",
                    "refine_ms",
                    "wait_for_obstacles",
                ],
                "motion",
                "without the motion layer joint (motion = joint)".into(),
            );
            if !self.initial_plan.is_joint() {
                add(
                    &["refine_rounds"],
                    "initial_plan",
                    "without a joint first plan (initial_plan joint or rehearsed, or motion \
                     joint)"
                        .into(),
                );
            }
        }
        if self.replanning != Replanning::Repair {
            add(
                &["repair_slack"],
                "replanning",
                "without replanning by local repair (replanning = repair)".into(),
            );
        }
        if !matches!(self.policy, RangePolicy::Adaptive(_)) {
            add(
                &["range_table"],
                "policy",
                format!(
                    "with the policy {} (only adaptive reads the table)",
                    self.policy
                ),
            );
        }
        if !matches!(self.policy, RangePolicy::Window(WindowSize::Adaptive(_))) {
            add(
                &["window_table"],
                "policy",
                format!(
                    "with the policy {} (only window:adaptive reads the table)",
                    self.policy
                ),
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(c: &Settings) -> Vec<&'static str> {
        c.moot().iter().map(|m| m.key).collect()
    }

    #[test]
    fn the_paper_defaults_make_only_the_crowd_and_limited_view_keys_moot() {
        let k = keys(&Settings::default());
        for key in [
            "communication",
            "refine_work",
            "refine_rounds",
            "window_table",
        ] {
            assert!(k.contains(&key), "{key}: {k:?}");
        }
        for key in ["policy", "change_mode", "range_table", "steps", "robots"] {
            assert!(!k.contains(&key), "{key}: {k:?}");
        }
    }

    #[test]
    fn each_rule_names_its_cause_and_a_key_comes_once() {
        let c = Settings {
            change_rate: 0.0,
            resolution: false,
            ..Settings::default()
        };
        let moot = c.moot();
        let of = |key: &str| moot.iter().find(|m| m.key == key).unwrap();
        assert_eq!(of("change_mode").cause, "change_rate");
        assert!(of("change_mode").why.contains("change rate of 0"));
        assert_eq!(of("policy").cause, "resolution");
        let mut all: Vec<_> = moot.iter().map(|m| m.key).collect();
        all.sort_unstable();
        let n = all.len();
        all.dedup();
        assert_eq!(all.len(), n, "a key twice");
        // Rehearsed: the avoidance acts in the rehearsal.
        let rehearsed = Settings {
            initial_plan: InitialPlan::Rehearsed,
            ..c
        };
        assert!(!keys(&rehearsed).contains(&"policy"));
    }

    #[test]
    fn the_joint_layer_makes_the_replanning_keys_moot_and_reads_its_own() {
        let c = crate::config::Profile::Scale.apply(Settings::default());
        let k = keys(&c);
        assert!(k.contains(&"replan_horizon") && k.contains(&"replanning"));
        assert!(!k.contains(&"refine_work") && !k.contains(&"plan_window"));
        assert!(
            !k.contains(&"index_horizon"),
            "the profile's horizon applies"
        );
    }
}
