//! Stage 1's observation ("collision research", resolution off): each robot's predicted
//! collisions with their rank on its path, counted once at their first sighting, and whether
//! they came true when their time came.

use std::collections::{BTreeMap, BTreeSet};

use super::resolution::known_pair;
use crate::belief::Knowledge;
use crate::collision_search::{Collision, CollisionKind};
use crate::map::Cell;
use crate::metrics::{ttc_bin, RunMetrics, RANKS};

/// The predictions of stage 1 and their bookkeeping.
#[derive(Debug, Clone)]
pub(super) struct Research {
    /// Predictions awaiting their time, by time.
    pending: BTreeMap<u32, Vec<Prediction>>,
    /// The predicted collisions seen so far whose time lies ahead; a prediction is one trial,
    /// counted at its first sighting only.
    sighted: BTreeSet<Collision>,
    /// Per robot: its collisions counted so far at this step (the rank of the next one).
    ranks: Vec<usize>,
    /// Per robot: its known collisions at this step (the count that holds crowding fixed).
    counts: Vec<usize>,
}

/// A prediction of one robot: a collision on its path, at a rank.
#[derive(Debug, Clone, Copy)]
struct Prediction {
    collision: Collision,
    /// 1 = the robot's nearest known collision.
    rank: usize,
    /// The robot's known collisions at the sighting, capped at [`RANKS`].
    count: usize,
    /// The bin of the time to collision at the sighting ([`ttc_bin`]).
    ttc_bin: usize,
}

impl Research {
    /// No prediction yet, for `robots` robots.
    pub fn new(robots: usize) -> Self {
        Self {
            pending: BTreeMap::new(),
            sighted: BTreeSet::new(),
            ranks: vec![0; robots],
            counts: vec![0; robots],
        }
    }

    /// Record each robot's predicted collisions (of the `known` set) with their rank on its
    /// path (1 = the nearest of its known collisions now). A prediction is counted once, at
    /// the step it is first seen, with its rank then: seen again at later steps it is the same
    /// trial. Each is also recorded with its time to collision (steps from now to its time)
    /// and the robot's count of known collisions now ([`crate::metrics::PremiseCounts`]).
    pub fn predict(
        &mut self,
        now: u32,
        known: &BTreeSet<Collision>,
        knowledge: Option<&Knowledge>,
        totals: &mut RunMetrics,
    ) {
        let (ranks, counts) = (&mut self.ranks, &mut self.counts);
        ranks.iter_mut().for_each(|r| *r = 0);
        counts.iter_mut().for_each(|r| *r = 0);
        self.sighted.retain(|c| c.time > now);
        let known = || known.iter().filter(|c| known_pair(knowledge, c));
        for c in known() {
            counts[c.robots.0 as usize] += 1;
            counts[c.robots.1 as usize] += 1;
        }
        // The known set is ordered by time, so ranks come in order.
        for c in known() {
            let first = self.sighted.insert(*c);
            let ttc = c.time.saturating_sub(now);
            for r in [c.robots.0, c.robots.1] {
                let k = r as usize;
                ranks[k] += 1;
                if first && ranks[k] <= RANKS {
                    let (rank, count) = (ranks[k], counts[k].min(RANKS));
                    totals.rank_predicted[rank - 1] += 1;
                    let premise = totals.premise.get_or_insert_with(Box::default);
                    premise.ttc_predicted[ttc_bin(ttc)] += 1;
                    premise.rank_ttc_sum[rank - 1] += u64::from(ttc);
                    premise.crowd_predicted[count - 1][rank - 1] += 1;
                    self.pending.entry(c.time).or_default().push(Prediction {
                        collision: *c,
                        rank,
                        count,
                        ttc_bin: ttc_bin(ttc),
                    });
                }
            }
        }
    }

    /// Which predictions due at time `t` happened in the moves from `positions` to `next`.
    pub fn realize(&mut self, t: u32, positions: &[Cell], next: &[Cell], totals: &mut RunMetrics) {
        let Some(due) = self.pending.remove(&t) else {
            return;
        };
        for Prediction {
            collision: c,
            rank,
            count,
            ttc_bin,
        } in due
        {
            let (i, j) = (c.robots.0 as usize, c.robots.1 as usize);
            let happened = match c.kind {
                CollisionKind::Vertex => next[i] == c.cells.0 && next[j] == c.cells.0,
                CollisionKind::Swap => {
                    positions[i] == c.cells.0
                        && next[i] == c.cells.1
                        && positions[j] == c.cells.1
                        && next[j] == c.cells.0
                }
            };
            if happened {
                totals.rank_realized[rank - 1] += 1;
                // A prediction made the counts exist.
                let premise = totals.premise.get_or_insert_with(Box::default);
                premise.ttc_realized[ttc_bin] += 1;
                premise.crowd_realized[count - 1][rank - 1] += 1;
            }
        }
    }
}
