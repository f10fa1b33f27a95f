//! The policies of the study: a range policy of the simulator, or the adaptive policy with a
//! table made of other runs, each under the study's range rule or its own.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::{MAX_DERIVED_RANGE, STUDY_WINDOW};
use crate::range::{OmegaSource, RangeError, RangePolicy, RangeRule, WindowSize};

/// What ρ a policy of the study sets: a range policy of the simulator, or the adaptive policy
/// with a table known only once other runs are done (derived from stage 1, or chosen from the
/// stage-2 sweep of fixed ranges).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyKind {
    /// A range policy of the simulator, with the paper's Table II for `adaptive`.
    Range(RangePolicy),
    /// `adaptive` (ω̂ estimated online) with the ρ table derived from stage 1.
    AdaptiveDerived,
    /// `window:adaptive` (ω̂ estimated online) with the window table derived from stage 1's
    /// shares by time to collision ([`Premise::window_table`](super::Premise::window_table)).
    WindowDerived,
    /// `adaptive` (ω̂ estimated online) with the empirical table: per ω the smallest fixed ρ
    /// whose price stays within the study's tolerance of `none` ([`empirical_table`](super::empirical_table)).
    AdaptiveEmpirical,
}

/// A policy of the study: what ρ it sets, and the range rule of its runs.
///
/// Written `none`, `fixed:N`, `adaptive`, `adaptive:oracle`, `window:W`, `window:adaptive`,
/// `window:adaptive:oracle` (as [`RangePolicy`]), `adaptive-derived`, `adaptive-empirical` or
/// `window-derived`,
/// optionally followed by `@both` or `@either` to run it under that range rule instead of the
/// study's ([`Study::range_rule`](super::Study::range_rule)): `fixed:1@either`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct StudyPolicy {
    /// What ρ the policy sets.
    pub kind: PolicyKind,
    /// The range rule of its runs; `None`: the study's.
    pub rule: Option<RangeRule>,
}

/// The name of the derived-table policy.
pub const ADAPTIVE_DERIVED: &str = "adaptive-derived";

/// The name of the derived-window policy.
pub const WINDOW_DERIVED: &str = "window-derived";

/// The name of the empirical-table policy.
pub const ADAPTIVE_EMPIRICAL: &str = "adaptive-empirical";

impl StudyPolicy {
    /// A range policy of the simulator under the study's range rule.
    pub const fn range(policy: RangePolicy) -> Self {
        Self {
            kind: PolicyKind::Range(policy),
            rule: None,
        }
    }

    /// A policy of `kind` under the study's range rule.
    pub const fn of(kind: PolicyKind) -> Self {
        Self { kind, rule: None }
    }

    /// The study's default policies, in the order of its tables and figures: none, fixed:1 …
    /// fixed:5 (the sweep the empirical table chooses from), adaptive (Table II),
    /// adaptive-derived, adaptive-empirical, adaptive:oracle, window:5 ([`STUDY_WINDOW`]) and
    /// window:adaptive.
    pub fn defaults() -> Vec<StudyPolicy> {
        use RangePolicy as P;
        let mut policies = vec![StudyPolicy::range(P::None)];
        policies.extend((1..=MAX_DERIVED_RANGE).map(|n| StudyPolicy::range(P::Fixed(n))));
        policies.extend([
            StudyPolicy::range(P::Adaptive(OmegaSource::Estimated)),
            StudyPolicy::of(PolicyKind::AdaptiveDerived),
            StudyPolicy::of(PolicyKind::AdaptiveEmpirical),
            StudyPolicy::range(P::Adaptive(OmegaSource::Oracle)),
            StudyPolicy::range(P::Window(WindowSize::Fixed(STUDY_WINDOW))),
            StudyPolicy::range(P::Window(WindowSize::Adaptive(OmegaSource::Estimated))),
        ]);
        policies
    }

    /// The range policy of the simulator this policy runs (`None` for the tables known only
    /// later).
    pub fn range_policy(self) -> Option<RangePolicy> {
        match self.kind {
            PolicyKind::Range(p) => Some(p),
            PolicyKind::AdaptiveDerived
            | PolicyKind::AdaptiveEmpirical
            | PolicyKind::WindowDerived => None,
        }
    }

    /// Whether the policy needs a table derived from stage 1 (the ρ table or the window
    /// table, and so all of stage 1) to run.
    pub fn needs_derived_table(self) -> bool {
        matches!(
            self.kind,
            PolicyKind::AdaptiveDerived | PolicyKind::WindowDerived
        )
    }

    /// Whether the policy needs the empirical table (and so the stage-2 runs of `none` and the
    /// fixed ranges) to run.
    pub fn needs_empirical_table(self) -> bool {
        self.kind == PolicyKind::AdaptiveEmpirical
    }

    /// Whether the policy is the baseline `none` under the study's rule.
    pub fn is_baseline(self) -> bool {
        self == StudyPolicy::range(RangePolicy::None)
    }

    /// A human label for legends and tables, e.g. `fixed ρ = 2` or `adaptive, Table II`, with
    /// the range rule when the policy has its own (`fixed ρ = 1, rule either`).
    pub fn label(self) -> String {
        let base: String = match self.kind {
            PolicyKind::AdaptiveDerived => "adaptive, derived table".into(),
            PolicyKind::AdaptiveEmpirical => "adaptive, empirical table".into(),
            PolicyKind::WindowDerived => "adaptive window, derived table".into(),
            PolicyKind::Range(p) => match p {
                RangePolicy::None => "none (ρ = ∞)".into(),
                RangePolicy::Fixed(n) => format!("fixed ρ = {n}"),
                RangePolicy::Adaptive(OmegaSource::Estimated) => "adaptive, Table II".into(),
                RangePolicy::Adaptive(OmegaSource::Oracle) => "adaptive, Table II, oracle ω".into(),
                RangePolicy::Window(WindowSize::Fixed(w)) => format!("window W = {w}"),
                RangePolicy::Window(WindowSize::Adaptive(OmegaSource::Estimated)) => {
                    "adaptive window".into()
                }
                RangePolicy::Window(WindowSize::Adaptive(OmegaSource::Oracle)) => {
                    "adaptive window, oracle ω".into()
                }
            },
        };
        match self.rule {
            Some(rule) => format!("{base}, rule {rule}"),
            None => base,
        }
    }
}

impl FromStr for StudyPolicy {
    type Err = RangeError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (name, rule) = match s.split_once('@') {
            Some((name, rule)) => (name, Some(rule.parse::<RangeRule>()?)),
            None => (s, None),
        };
        let kind = if name.trim().eq_ignore_ascii_case(ADAPTIVE_DERIVED) {
            PolicyKind::AdaptiveDerived
        } else if name.trim().eq_ignore_ascii_case(ADAPTIVE_EMPIRICAL) {
            PolicyKind::AdaptiveEmpirical
        } else if name.trim().eq_ignore_ascii_case(WINDOW_DERIVED) {
            PolicyKind::WindowDerived
        } else {
            PolicyKind::Range(name.parse().map_err(|e| match e {
                RangeError::UnknownPolicy(s) => RangeError::UnknownPolicy(format!(
                    "{s}' (or adaptive-derived, the adaptive policy with the table derived from \
                     stage 1, adaptive-empirical, with the table chosen from the fixed ranges \
                     of stage 2, or window-derived, the adaptive window with the table derived \
                     from stage 1; any of them may end in @both or @either"
                )),
                other => other,
            })?)
        };
        Ok(StudyPolicy { kind, rule })
    }
}

impl fmt::Display for StudyPolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.kind {
            PolicyKind::Range(p) => p.fmt(f)?,
            PolicyKind::AdaptiveDerived => f.write_str(ADAPTIVE_DERIVED)?,
            PolicyKind::AdaptiveEmpirical => f.write_str(ADAPTIVE_EMPIRICAL)?,
            PolicyKind::WindowDerived => f.write_str(WINDOW_DERIVED)?,
        }
        match self.rule {
            Some(rule) => write!(f, "@{rule}"),
            None => Ok(()),
        }
    }
}

impl TryFrom<String> for StudyPolicy {
    type Error = RangeError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<StudyPolicy> for String {
    fn from(p: StudyPolicy) -> Self {
        p.to_string()
    }
}
