//! The joint plan's window W: how far ahead the joint motion layer ([`super::joint`]) keeps
//! its plan free of conflicts, as a config writes it, and its default table by ω̂.

/// The joint plan's window W ([`crate::config::Settings::plan_window`]).
///
/// Written `adaptive` (W from `plan_window_table` at ω̂), `adaptive:oracle` (at the configured
/// ω), `whole` (the whole plan) or a number of steps from 1 to [`WHOLE`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanWindow {
    /// W = plan_window_table(ω̂).
    Adaptive(crate::range::OmegaSource),
    /// W steps; [`WHOLE`] or more: the whole plan.
    Steps(u32),
}

/// A window this long (the longest run) or longer is the whole plan.
pub const WHOLE: u32 = crate::config::MAX_STEPS;

impl Default for PlanWindow {
    fn default() -> Self {
        Self::Adaptive(crate::range::OmegaSource::Estimated)
    }
}

impl PlanWindow {
    /// The window at ω̂ `estimated` (the configured ω is `oracle`) with `table`: steps, or
    /// `None` for the whole plan.
    pub fn steps(
        self,
        estimated: f64,
        oracle: f64,
        table: &crate::range::RangeTable,
    ) -> Option<u32> {
        use crate::range::OmegaSource;
        let w = match self {
            Self::Steps(w) => w,
            Self::Adaptive(OmegaSource::Estimated) => table.lookup(estimated),
            Self::Adaptive(OmegaSource::Oracle) => table.lookup(oracle),
        };
        (w < WHOLE).then_some(w)
    }

    /// Whether it is the default (`adaptive`), for `skip_serializing_if`.
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

impl std::fmt::Display for PlanWindow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use crate::range::OmegaSource;
        match self {
            Self::Adaptive(OmegaSource::Estimated) => f.write_str("adaptive"),
            Self::Adaptive(OmegaSource::Oracle) => f.write_str("adaptive:oracle"),
            Self::Steps(w) if *w >= WHOLE => f.write_str("whole"),
            Self::Steps(w) => write!(f, "{w}"),
        }
    }
}

/// A window that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "'{0}' is not a plan window (expected adaptive, adaptive:oracle, whole or a number of steps from 1 to {WHOLE})"
)]
pub struct PlanWindowError(pub String);

impl std::str::FromStr for PlanWindow {
    type Err = PlanWindowError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        use crate::range::OmegaSource;
        match s.trim().to_ascii_lowercase().as_str() {
            "adaptive" | "adaptive:estimated" => Ok(Self::Adaptive(OmegaSource::Estimated)),
            "adaptive:oracle" => Ok(Self::Adaptive(OmegaSource::Oracle)),
            "whole" => Ok(Self::Steps(WHOLE)),
            t => match t.parse::<u32>() {
                Ok(w) if (1..=WHOLE).contains(&w) => Ok(Self::Steps(w)),
                _ => Err(PlanWindowError(s.to_string())),
            },
        }
    }
}

impl serde::Serialize for PlanWindow {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Steps(w) if *w < WHOLE => s.serialize_u32(*w),
            _ => s.serialize_str(&self.to_string()),
        }
    }
}

impl<'de> serde::Deserialize<'de> for PlanWindow {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = PlanWindow;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(
                    f,
                    "a plan window: adaptive, adaptive:oracle, whole or a number of steps"
                )
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<PlanWindow, E> {
                v.to_string().parse().map_err(E::custom)
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<PlanWindow, E> {
                v.to_string().parse().map_err(E::custom)
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<PlanWindow, E> {
                v.parse().map_err(E::custom)
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// The default `plan_window_table`: ω̂ ≤ 0.02 → the whole plan ([`WHOLE`]), ≤ 0.7 → 64,
/// ≤ 2.5 → 32, ≤ 7.5 → 16, above → 8 steps (our choice; always at least the default time
/// window of the range policy `window:adaptive` at the same ω̂, so that its collision
/// avoidance finds no collision inside the joint plan's window).
pub fn default_window_table() -> crate::range::RangeTable {
    crate::range::RangeTable::new(vec![
        (0.02, WHOLE),
        (0.7, 64),
        (2.5, 32),
        (7.5, 16),
        (100.0, 8),
    ])
    .expect("a valid table")
}
