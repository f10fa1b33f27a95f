//! The range ρ: how many of its nearest collisions each robot resolves (the paper's
//! contribution).
//!
//! Policies are values ([`RangePolicy`]): `none` (ρ = ∞, the paper's "without algorithm"),
//! `fixed:N`, `adaptive` (ρ = table(ω̂), the paper's Table II by default), and, beyond the
//! paper, `window:W` (resolve only the collisions within the next W steps, as RHCR does), with
//! W fixed or adaptive to ω̂. The adaptive forms take ω̂ from the online estimate of
//! [`crate::analysis`] (`estimated`, the default) or from the configured ω (`oracle`).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Where an adaptive policy takes ω̂ from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum OmegaSource {
    /// The online estimate ω̂ of environment analysis (sliding window of observed changes).
    #[default]
    Estimated,
    /// The configured rate ω itself, as if the robots knew it.
    Oracle,
}

/// The size of a time window: fixed, or chosen from ω̂ by the window table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WindowSize {
    /// Resolve the collisions within the next W steps.
    Fixed(u32),
    /// W = window_table(ω̂).
    Adaptive(OmegaSource),
}

/// A range policy: which collisions a robot resolves at a step.
///
/// Written in configs and on the command line as `none`, `fixed:N`, `adaptive`,
/// `adaptive:oracle`, `window:W`, `window:adaptive` or `window:adaptive:oracle`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum RangePolicy {
    /// ρ = ∞: every collision found is resolved at once.
    None,
    /// ρ = N for every ω.
    Fixed(u32),
    /// ρ = range_table(ω̂).
    Adaptive(OmegaSource),
    /// A time window instead of a count.
    Window(WindowSize),
}

impl Default for RangePolicy {
    fn default() -> Self {
        RangePolicy::Adaptive(OmegaSource::Estimated)
    }
}

/// Which horizons a collision must lie within to be resolved: each robot k holds at most ρ
/// resolutions (its horizon h_k is the time of its ρ-th nearest collision, kept resolutions
/// counted), and a resolution involves two robots.
///
/// Written `both` (the default, the paper's "no more than ρ resolved collisions" per robot)
/// or `either` (the looser reading, for comparison).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RangeRule {
    /// A collision of robots k and j is resolved when it lies within the range of BOTH: the
    /// resolution takes a slot of each, so no robot ever holds more than ρ. Where one robot's
    /// nearest collision is out of its partner's range, it waits its turn.
    #[default]
    Both,
    /// A collision is resolved when it lies within the range of EITHER robot; the partner's
    /// slot is then overdrawn (it may be party to more than ρ resolutions). The first reading
    /// of the range, kept to measure what the rule changes.
    Either,
}

impl RangeRule {
    /// Both rules, in the order of the docs.
    pub const ALL: [RangeRule; 2] = [RangeRule::Both, RangeRule::Either];

    /// `both` or `either`.
    pub fn name(self) -> &'static str {
        match self {
            RangeRule::Both => "both",
            RangeRule::Either => "either",
        }
    }
}

impl fmt::Display for RangeRule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for RangeRule {
    type Err = RangeError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "both" => Ok(RangeRule::Both),
            "either" => Ok(RangeRule::Either),
            _ => Err(RangeError::UnknownRule(s.to_string())),
        }
    }
}

/// The range of one robot at one step, as the policy sets it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Range {
    /// Every collision is in range.
    Unlimited,
    /// The robot's ρ nearest collisions (kept resolutions count) are in range.
    Collisions(u32),
    /// Collisions up to `now + W` are in range.
    Window(u32),
}

impl Range {
    /// The range's number, as a trace's `range` field records it: ρ for a range of
    /// collisions, W for a time window, `None` for an unlimited range.
    pub fn value(self) -> Option<u32> {
        match self {
            Range::Collisions(r) => Some(r),
            Range::Window(w) => Some(w),
            Range::Unlimited => None,
        }
    }
}

/// Why a policy string or a table does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RangeError {
    /// The policy string is not one of the known forms.
    #[error(
        "unknown range policy '{0}' (expected none, fixed:N, adaptive, adaptive:oracle, window:W, window:adaptive or window:adaptive:oracle)"
    )]
    UnknownPolicy(String),
    /// A number in a policy is not a whole number ≥ 1.
    #[error("range policy '{0}': the number must be a whole number from 1 to 1000")]
    BadNumber(String),
    /// A table is empty, not increasing, or holds a value below 1.
    #[error("range table: {0}")]
    BadTable(String),
    /// The range rule is not `both` or `either`.
    #[error("unknown range rule '{0}' (expected both or either)")]
    UnknownRule(String),
}

impl FromStr for RangePolicy {
    type Err = RangeError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let text = s.trim().to_ascii_lowercase();
        let number = |n: &str| -> Result<u32, RangeError> {
            match n.parse::<u32>() {
                Ok(v) if (1..=1000).contains(&v) => Ok(v),
                _ => Err(RangeError::BadNumber(s.to_string())),
            }
        };
        let parts: Vec<&str> = text.split(':').collect();
        match parts.as_slice() {
            ["none"] => Ok(RangePolicy::None),
            ["fixed", n] => Ok(RangePolicy::Fixed(number(n)?)),
            ["adaptive"] | ["adaptive", "estimated"] => {
                Ok(RangePolicy::Adaptive(OmegaSource::Estimated))
            }
            ["adaptive", "oracle"] => Ok(RangePolicy::Adaptive(OmegaSource::Oracle)),
            ["window", "adaptive"] | ["window", "adaptive", "estimated"] => Ok(
                RangePolicy::Window(WindowSize::Adaptive(OmegaSource::Estimated)),
            ),
            ["window", "adaptive", "oracle"] => Ok(RangePolicy::Window(WindowSize::Adaptive(
                OmegaSource::Oracle,
            ))),
            ["window", n] => Ok(RangePolicy::Window(WindowSize::Fixed(number(n)?))),
            _ => Err(RangeError::UnknownPolicy(s.to_string())),
        }
    }
}

impl fmt::Display for RangePolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RangePolicy::None => write!(f, "none"),
            RangePolicy::Fixed(n) => write!(f, "fixed:{n}"),
            RangePolicy::Adaptive(OmegaSource::Estimated) => write!(f, "adaptive"),
            RangePolicy::Adaptive(OmegaSource::Oracle) => write!(f, "adaptive:oracle"),
            RangePolicy::Window(WindowSize::Fixed(w)) => write!(f, "window:{w}"),
            RangePolicy::Window(WindowSize::Adaptive(OmegaSource::Estimated)) => {
                write!(f, "window:adaptive")
            }
            RangePolicy::Window(WindowSize::Adaptive(OmegaSource::Oracle)) => {
                write!(f, "window:adaptive:oracle")
            }
        }
    }
}

impl TryFrom<String> for RangePolicy {
    type Error = RangeError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<RangePolicy> for String {
    fn from(p: RangePolicy) -> Self {
        p.to_string()
    }
}

/// A table from ω̂ to a range, written as upper bounds: the first row whose `upto` is ≥ ω̂
/// gives the value; above the last bound the last value holds.
///
/// In TOML: `range_table = [[0.02, 5], [0.7, 4], [2.5, 3], [7.5, 2], [100, 1]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<(f64, u32)>", into = "Vec<(f64, u32)>")]
pub struct RangeTable {
    rows: Vec<(f64, u32)>,
}

impl RangeTable {
    /// The paper's Table II as upper bounds: ω ≤ 0.02 → 5, ≤ 0.7 → 4, ≤ 2.5 → 3, ≤ 7.5 → 2,
    /// above → 1 (ω = 0 → 5; 0.04–0.4 → 4; 1–2 → 3; 3–5 → 2; 10–60 → 1).
    pub fn paper() -> Self {
        Self {
            rows: vec![(0.02, 5), (0.7, 4), (2.5, 3), (7.5, 2), (100.0, 1)],
        }
    }

    /// The default table of the adaptive time window W(ω̂), in steps (our choice, not the
    /// paper's): ω̂ ≤ 0.02 → 20, ≤ 0.7 → 15, ≤ 2.5 → 10, ≤ 7.5 → 5, above → 3.
    pub fn default_window() -> Self {
        Self {
            rows: vec![(0.02, 20), (0.7, 15), (2.5, 10), (7.5, 5), (100.0, 3)],
        }
    }

    /// A table from `(upto, value)` rows.
    ///
    /// # Errors
    /// [`RangeError::BadTable`] when the rows are empty, the bounds are not strictly
    /// increasing finite numbers, or a value is below 1.
    pub fn new(rows: Vec<(f64, u32)>) -> Result<Self, RangeError> {
        if rows.is_empty() {
            return Err(RangeError::BadTable("the table has no rows".into()));
        }
        for (i, &(upto, value)) in rows.iter().enumerate() {
            if !upto.is_finite() || upto < 0.0 {
                return Err(RangeError::BadTable(format!(
                    "row {}: bound {upto} is not a number ≥ 0",
                    i + 1
                )));
            }
            if value == 0 {
                return Err(RangeError::BadTable(format!(
                    "row {}: the range must be at least 1",
                    i + 1
                )));
            }
            if i > 0 && upto <= rows[i - 1].0 {
                return Err(RangeError::BadTable(format!(
                    "row {}: bound {upto} is not above the previous bound {}",
                    i + 1,
                    rows[i - 1].0
                )));
            }
        }
        Ok(Self { rows })
    }

    /// The `(upto, value)` rows.
    pub fn rows(&self) -> &[(f64, u32)] {
        &self.rows
    }

    /// The value for rate `omega` (in %).
    pub fn lookup(&self, omega: f64) -> u32 {
        self.rows
            .iter()
            .find(|(upto, _)| omega <= *upto)
            .or(self.rows.last())
            .map_or(1, |r| r.1)
    }
}

impl TryFrom<Vec<(f64, u32)>> for RangeTable {
    type Error = RangeError;
    fn try_from(rows: Vec<(f64, u32)>) -> Result<Self, Self::Error> {
        RangeTable::new(rows)
    }
}

impl From<RangeTable> for Vec<(f64, u32)> {
    fn from(t: RangeTable) -> Self {
        t.rows
    }
}

impl RangePolicy {
    /// Whether the policy is a time window (`window:W` or `window:adaptive`): its ranges
    /// never reach past now + W.
    pub fn is_window(self) -> bool {
        matches!(self, RangePolicy::Window(_))
    }

    /// The range this policy sets, given ω̂ (`estimated`), the configured ω (`oracle`) and the
    /// tables in force.
    pub fn range(
        &self,
        estimated: f64,
        oracle: f64,
        range_table: &RangeTable,
        window_table: &RangeTable,
    ) -> Range {
        let omega = |s: OmegaSource| match s {
            OmegaSource::Estimated => estimated,
            OmegaSource::Oracle => oracle,
        };
        match *self {
            RangePolicy::None => Range::Unlimited,
            RangePolicy::Fixed(n) => Range::Collisions(n),
            RangePolicy::Adaptive(s) => Range::Collisions(range_table.lookup(omega(s))),
            RangePolicy::Window(WindowSize::Fixed(w)) => Range::Window(w),
            RangePolicy::Window(WindowSize::Adaptive(s)) => {
                Range::Window(window_table.lookup(omega(s)))
            }
        }
    }
}

/// The horizon h_k of a robot: the time of its ρ-th nearest collision, counting its kept
/// resolutions and the collisions now found on its path, both after `now`.
///
/// `kept` and `found` must each be sorted by time (a robot's known collisions are); only their
/// first ρ entries are read. Returns `u32::MAX` (everything in range) when the robot has fewer
/// than ρ of them, or for an unlimited range.
pub(crate) fn horizon(
    range: Range,
    now: u32,
    kept: impl IntoIterator<Item = u32>,
    found: impl IntoIterator<Item = u32>,
) -> u32 {
    match range {
        Range::Unlimited | Range::Window(_) => latest_horizon(range, now),
        Range::Collisions(rho) => {
            let mut kept = kept.into_iter().filter(|&t| t > now).peekable();
            let mut found = found.into_iter().filter(|&t| t > now).peekable();
            let mut nth = u32::MAX;
            for _ in 0..rho {
                nth = match (kept.peek(), found.peek()) {
                    (Some(&k), Some(&f)) if k <= f => {
                        kept.next();
                        k
                    }
                    (_, Some(&f)) => {
                        found.next();
                        f
                    }
                    (Some(&k), None) => {
                        kept.next();
                        k
                    }
                    (None, None) => return u32::MAX,
                };
            }
            nth
        }
    }
}

/// The latest time [`horizon`] can give for `range` at `now`, whatever the robot's
/// collisions: the window's end, or `u32::MAX` (a ρ-nearest range reaches as far as the
/// robot's collisions go).
pub(crate) fn latest_horizon(range: Range, now: u32) -> u32 {
    match range {
        Range::Window(w) => now.saturating_add(w),
        Range::Unlimited | Range::Collisions(_) => u32::MAX,
    }
}

/// One resolution a robot holds: the time of the resolved collision and the other robot of
/// the pair (a resolution takes a slot of each of its two robots).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) struct Held {
    /// The time τ of the resolved collision.
    pub time: u32,
    /// The other robot of the pair.
    pub partner: u32,
}

/// The resolutions each robot holds, its slots of the range ρ (CS_k ≤ ρ): per robot, sorted
/// by time, only those that lie ahead.
#[derive(Debug, Clone, Default)]
pub(crate) struct Slots {
    held: Vec<Vec<Held>>,
}

impl Slots {
    /// No resolution held by any of `robots` robots.
    pub fn new(robots: usize) -> Self {
        Self {
            held: vec![Vec::new(); robots],
        }
    }

    /// Robot `robot`'s held resolutions, sorted by time (some may lie at or before now until
    /// [`Slots::advance`]).
    #[cfg(test)]
    pub fn of(&self, robot: u32) -> &[Held] {
        &self.held[robot as usize]
    }

    /// The times of robot `robot`'s held resolutions, in order.
    pub fn times(&self, robot: u32) -> impl Iterator<Item = u32> + '_ {
        self.held[robot as usize].iter().map(|h| h.time)
    }

    /// Whether a collision of robot `robot` at time `at` is within its range at `now`, `before`
    /// of its collisions found now lying ahead of it (in the known set's order). Under a count
    /// ρ, the collision must take one of the robot's ρ slots: the resolutions it holds at or
    /// before `at`, plus the found collisions ahead of it, are fewer than ρ. This is the slot
    /// reading of the rule [`RangeRule::Both`] uses: with ties in time, the earlier in order
    /// takes the slot.
    pub fn has_slot(&self, robot: u32, range: Range, now: u32, at: u32, before: usize) -> bool {
        match range {
            Range::Unlimited => true,
            Range::Window(w) => at <= now.saturating_add(w),
            Range::Collisions(rho) => {
                let held = self.held[robot as usize]
                    .iter()
                    .filter(|h| h.time > now && h.time <= at)
                    .count();
                held + before < rho as usize
            }
        }
    }

    /// Record the resolution of a collision of robots `a` and `b` at time `time`, each robot
    /// under its range; then keep each robot's ρ nearest ([`trim`]). Returns how many of the
    /// two robots were overdrawn: they held ρ resolutions at or before `time` already, so the
    /// new one does not fit in their range (never under [`RangeRule::Both`]).
    pub fn record(&mut self, (a, b): (u32, u32), time: u32, now: u32, ranges: [Range; 2]) -> u32 {
        let mut overdrawn = 0;
        for ((k, partner), range) in [(a, b), (b, a)].into_iter().zip(ranges) {
            let held = &mut self.held[k as usize];
            if let Range::Collisions(rho) = range {
                let before = held
                    .iter()
                    .filter(|h| h.time > now && h.time <= time)
                    .count();
                if before >= rho as usize {
                    overdrawn += 1;
                }
            }
            let entry = Held { time, partner };
            let at = held.partition_point(|h| *h <= entry);
            held.insert(at, entry);
            trim(range, held);
        }
        overdrawn
    }

    /// Robot `robot` replanned: its resolutions are void (its slots are free). Its partners
    /// keep their slots of them until time passes them, unless `free_partners`: then the
    /// partners' slots of those resolutions are freed too.
    pub fn void(&mut self, robot: u32, free_partners: bool) {
        if !free_partners {
            self.held[robot as usize].clear();
            return;
        }
        let mut held = std::mem::take(&mut self.held[robot as usize]);
        for h in &held {
            let partner = &mut self.held[h.partner as usize];
            if let Some(i) = partner
                .iter()
                .position(|p| p.time == h.time && p.partner == robot)
            {
                partner.remove(i);
            }
        }
        held.clear();
        self.held[robot as usize] = held;
    }

    /// Time `now` has come: the resolutions at or before it are passed (their slots are
    /// free), and each robot keeps only the ρ nearest of the rest under its range now (the
    /// adaptive ρ may have fallen).
    pub fn advance(&mut self, now: u32, ranges: &[Range]) {
        for (held, &range) in self.held.iter_mut().zip(ranges) {
            held.retain(|h| h.time > now);
            trim(range, held);
        }
    }

    /// The largest number of resolutions any robot holds now.
    #[cfg(test)]
    pub fn most_held(&self) -> usize {
        self.held.iter().map(Vec::len).max().unwrap_or(0)
    }
}

/// Keep only the ρ nearest resolutions of a robot (`held` sorted by time): a nearer
/// resolution takes the slot of the farthest one, so a robot never holds more than ρ.
pub(crate) fn trim(range: Range, held: &mut Vec<Held>) {
    if let Range::Collisions(rho) = range {
        held.truncate(rho as usize);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policies_parse_and_print_back() {
        for s in [
            "none",
            "fixed:1",
            "fixed:3",
            "adaptive",
            "adaptive:oracle",
            "window:10",
            "window:adaptive",
            "window:adaptive:oracle",
        ] {
            let p: RangePolicy = s.parse().unwrap();
            assert_eq!(p.to_string(), s);
        }
        assert_eq!(
            "Fixed:2".parse::<RangePolicy>().unwrap(),
            RangePolicy::Fixed(2)
        );
    }

    #[test]
    fn bad_policies_are_refused() {
        for s in [
            "", "fixed", "fixed:0", "fixed:-1", "fixed:x", "lazy", "window:0",
        ] {
            assert!(s.parse::<RangePolicy>().is_err(), "{s} parsed");
        }
    }

    #[test]
    fn paper_table_matches_table_two() {
        let t = RangeTable::paper();
        let cases = [
            (0.0, 5),
            (0.04, 4),
            (0.4, 4),
            (1.0, 3),
            (2.0, 3),
            (3.0, 2),
            (4.0, 2),
            (5.0, 2),
            (10.0, 1),
            (60.0, 1),
            (100.0, 1),
            (250.0, 1),
        ];
        for (omega, rho) in cases {
            assert_eq!(t.lookup(omega), rho, "ω = {omega}");
        }
    }

    #[test]
    fn bad_tables_are_refused() {
        assert!(RangeTable::new(vec![]).is_err());
        assert!(RangeTable::new(vec![(1.0, 2), (0.5, 1)]).is_err());
        assert!(RangeTable::new(vec![(1.0, 0)]).is_err());
        assert!(RangeTable::new(vec![(f64::NAN, 1)]).is_err());
    }

    #[test]
    fn horizon_counts_kept_and_found() {
        // ρ = 2, kept resolution at 7, found collisions at 5 and 9: h = 7.
        assert_eq!(horizon(Range::Collisions(2), 3, [7], [5, 9]), 7);
        // A kept resolution in the past frees its slot.
        assert_eq!(horizon(Range::Collisions(2), 8, [7], [9, 12]), 12);
        // Fewer than ρ: everything is in range.
        assert_eq!(horizon(Range::Collisions(3), 0, [], [4]), u32::MAX);
        assert_eq!(horizon(Range::Window(5), 10, [], []), 15);
        assert_eq!(horizon(Range::Unlimited, 0, [], [1]), u32::MAX);
        // Ties between a kept resolution and a found collision count both.
        assert_eq!(horizon(Range::Collisions(2), 0, [4], [4, 9]), 4);
    }

    #[test]
    fn no_horizon_passes_the_latest() {
        let ranges = [
            Range::Unlimited,
            Range::Window(0),
            Range::Window(7),
            Range::Collisions(1),
            Range::Collisions(3),
        ];
        let lists: [&[u32]; 4] = [&[], &[4], &[2, 9], &[5, 6, 30, 31]];
        for range in ranges {
            for now in [0, 3, 10] {
                for kept in lists {
                    for found in lists {
                        let h = horizon(range, now, kept.iter().copied(), found.iter().copied());
                        assert!(h <= latest_horizon(range, now), "{range:?} {now} {kept:?}");
                    }
                }
            }
        }
        assert_eq!(latest_horizon(Range::Window(7), 10), 17);
    }

    fn held(times: &[(u32, u32)]) -> Vec<Held> {
        times
            .iter()
            .map(|&(time, partner)| Held { time, partner })
            .collect()
    }

    #[test]
    fn trimming_keeps_the_nearest() {
        let mut kept = held(&[(3, 1), (5, 2), (8, 1)]);
        trim(Range::Collisions(2), &mut kept);
        assert_eq!(kept, held(&[(3, 1), (5, 2)]));
        trim(Range::Unlimited, &mut kept);
        assert_eq!(kept.len(), 2);
    }

    #[test]
    fn a_resolution_takes_a_slot_of_both_robots() {
        let one = Range::Collisions(1);
        let mut slots = Slots::new(3);
        // Robots 0 and 1 resolve a collision at t = 5: both hold it.
        assert_eq!(slots.record((0, 1), 5, 0, [one, one]), 0);
        assert_eq!(slots.of(0), held(&[(5, 1)]).as_slice());
        assert_eq!(slots.of(1), held(&[(5, 0)]).as_slice());
        // Robot 1's slot is taken at or before 5, free before (a nearer collision would take
        // it, the farther one is trimmed), and nothing found ahead counts yet.
        assert!(!slots.has_slot(1, one, 0, 5, 0));
        assert!(!slots.has_slot(1, one, 0, 9, 0));
        assert!(slots.has_slot(1, one, 0, 4, 0));
        assert!(
            !slots.has_slot(1, one, 0, 4, 1),
            "a found collision ahead takes it"
        );
        // A second resolution of robot 1 at 9 overdraws it (the loose rule's case).
        assert_eq!(slots.record((1, 2), 9, 0, [one, one]), 1);
        assert_eq!(slots.of(1).len(), 1, "trimmed to ρ");
        // Robot 0 replans: its resolution is void; robot 1 keeps its slot until time passes
        // it, or frees it too when partners' slots are freed.
        let mut freeing = slots.clone();
        slots.void(0, false);
        assert!(slots.of(0).is_empty());
        assert_eq!(slots.of(1), held(&[(5, 0)]).as_slice());
        freeing.void(0, true);
        assert!(freeing.of(0).is_empty() && freeing.of(1).is_empty());
        slots.void(1, false);
        // Time passes a resolution: its slot is free.
        slots.record((1, 2), 3, 0, [one, one]);
        slots.advance(3, &[one; 3]);
        assert_eq!(slots.most_held(), 0);
        // Windows and unlimited ranges count no slots.
        assert!(slots.has_slot(0, Range::Window(4), 10, 14, 9));
        assert!(!slots.has_slot(0, Range::Window(4), 10, 15, 0));
        assert!(slots.has_slot(0, Range::Unlimited, 10, 1000, 1000));
    }

    #[test]
    fn rules_parse_and_print_back() {
        for rule in RangeRule::ALL {
            assert_eq!(rule.to_string().parse::<RangeRule>(), Ok(rule));
        }
        assert_eq!("EITHER".parse::<RangeRule>(), Ok(RangeRule::Either));
        assert!("any".parse::<RangeRule>().is_err());
        assert_eq!(RangeRule::default(), RangeRule::Both);
    }

    #[test]
    fn adaptive_uses_the_chosen_source() {
        let (rt, wt) = (RangeTable::paper(), RangeTable::default_window());
        let est = RangePolicy::Adaptive(OmegaSource::Estimated);
        let ora = RangePolicy::Adaptive(OmegaSource::Oracle);
        assert_eq!(est.range(0.0, 60.0, &rt, &wt), Range::Collisions(5));
        assert_eq!(ora.range(0.0, 60.0, &rt, &wt), Range::Collisions(1));
        let win = RangePolicy::Window(WindowSize::Adaptive(OmegaSource::Oracle));
        assert_eq!(win.range(0.0, 1.0, &rt, &wt), Range::Window(10));
    }
}
