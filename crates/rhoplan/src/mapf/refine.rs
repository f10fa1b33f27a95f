//! Large-neighbourhood refinement of a joint plan (as in MAPF-LNS; Li, Chen, Harabor, Stuckey
//! and Koenig, "Anytime multi-agent path finding via large neighborhood search", IJCAI 2021).
//!
//! A round takes the paths of a few robots out of the plan and plans them again by SIPP, in a
//! random order, around all the others, none arriving after the plan's makespan; the new
//! paths are kept when their sum of costs is no larger, else the old ones come back. So
//! neither the sum of costs nor the makespan ever grows. The robots of a round are chosen by
//! one of four rules, taken by adaptive weights (a rule that gains is drawn more often):
//! 0. the most delayed robot (arrival minus shortest distance), the robots that pass its
//!    target after it could be there (they keep it from staying sooner; latest first, up to
//!    half the group) and those on its shortest way around the time it would be there;
//! 1. the robots through one junction (a cell of three or more ways) and around it;
//! 2. robots at random;
//! 3. as 0, from the last robot to arrive (it sets the makespan).
//!
//! The rounds run until their number, a work budget (SIPP states expanded) or a deadline on
//! the clock is reached; only the clock makes the outcome depend on the machine.

use std::time::Instant;

use rand::seq::{IndexedRandom, SliceRandom};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::map::{Cell, Grid};
use crate::mapf::planner::Planner;
use crate::path::Path;

/// What bounds one call of [`Refiner::refine`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Budget {
    /// Rounds at most.
    pub rounds: u32,
    /// SIPP states expanded at most (`u64::MAX`: no bound).
    pub work: u64,
    /// Whether `work` counts the distance table's work too ([`Planner::work`]): where the
    /// map has changed since the fields were made (an online step), not at t = 0, where
    /// each field is made once and serves the whole refinement.
    pub fields: bool,
    /// No round starts after this instant (`None`: no bound on the clock).
    pub until: Option<Instant>,
}

/// The refinement's state across calls: the rules' weights.
#[derive(Debug, Clone)]
pub(crate) struct Refiner {
    weights: [f64; 4],
    /// Robots replanned in one round.
    pub neighbourhood: usize,
    /// Rules 0 and 3 look for the worst robot among at most this many planned ones, drawn
    /// at random (`usize::MAX`: all of them), so that a round in a large crowd does not read
    /// every robot's distance field.
    pub candidates: usize,
    /// The robots of the rounds kept by the last call (their new paths stand).
    pub accepted: Vec<u32>,
    /// The rounds the last call ran.
    pub rounds_run: u32,
}

impl Refiner {
    /// Refinement of `neighbourhood` robots a round.
    pub fn new(neighbourhood: usize) -> Self {
        Self {
            weights: [1.0; 4],
            neighbourhood,
            candidates: usize::MAX,
            accepted: Vec::new(),
            rounds_run: 0,
        }
    }

    /// Refine `planner`'s plan on `grid` within `budget`: returns the rounds whose paths
    /// were kept and lowered the cost.
    pub fn refine(
        &mut self,
        planner: &mut Planner,
        grid: &Grid,
        rng: &mut ChaCha8Rng,
        budget: Budget,
    ) -> u32 {
        // Robots whose paths ended before the start are home for good: theirs stay.
        self.accepted.clear();
        self.rounds_run = 0;
        let planned: Vec<usize> = (0..planner.robots())
            .filter(|&k| planner.is_planned(k) && planner.cost(k) >= u64::from(planner.start))
            .collect();
        if planned.len() < 2 || self.neighbourhood < 2 {
            return 0;
        }
        let mut kept = 0;
        // The plan's makespan: no new path may end later, so it never grows.
        let makespan = |p: &Planner| planned.iter().map(|&k| p.cost(k)).max().unwrap_or(0);
        let mut span = makespan(planner);
        let work = |p: &Planner| {
            if budget.fields {
                p.work()
            } else {
                p.expansions
            }
        };
        let work_start = work(planner);
        for round in 0..budget.rounds {
            // A round counts at least one state a robot, even one that expands none.
            let spent = work(planner) - work_start + u64::from(round) * self.neighbourhood as u64;
            if spent >= budget.work || budget.until.is_some_and(|u| Instant::now() >= u) {
                break;
            }
            let total: f64 = self.weights.iter().sum();
            let mut x = rng.random::<f64>() * total;
            let mut rule = 2;
            for (i, w) in self.weights.iter().enumerate() {
                if x < *w {
                    rule = i;
                    break;
                }
                x -= w;
            }
            let mut group = self.neighbourhood_of(planner, grid, rule, rng, &planned);
            let old: Vec<(usize, Path)> = group
                .iter()
                .map(|&k| (k, planner.unplan(k).expect("planned")))
                .collect();
            let old_cost: u64 = old.iter().map(|(_, p)| u64::from(p.end())).sum();
            group.shuffle(rng);
            // Each robot may take what the group's old cost leaves after the others' new
            // costs and the shortest distances of those still to plan (a round that could
            // only cost more stops early), and arrive by the makespan.
            let shortest: u64 = group
                .iter()
                .map(|&k| u64::from(planner.shortest(grid, k)))
                .sum();
            let mut left: u64 = old_cost.saturating_sub(shortest);
            let mut ok = old_cost >= shortest;
            let left_work = budget.work.saturating_sub(work(planner) - work_start);
            let max_expansions = Planner::default_expansions(grid)
                .min(usize::try_from(left_work).unwrap_or(usize::MAX));
            for &k in &group {
                if !ok {
                    break;
                }
                let earliest = u64::from(planner.shortest(grid, k));
                let deadline = (earliest + left).min(span);
                if !planner.plan_one(
                    grid,
                    k,
                    deadline.min(u64::from(u32::MAX)) as u32,
                    max_expansions,
                ) {
                    ok = false;
                    break;
                }
                left = left.saturating_sub(planner.cost(k).saturating_sub(earliest));
            }
            let new_cost: u64 = group.iter().map(|&k| planner.cost(k)).sum();
            let better = ok && new_cost <= old_cost;
            if better {
                if new_cost < old_cost {
                    kept += 1;
                }
                self.accepted.extend(group.iter().map(|&k| k as u32));
                span = makespan(planner);
                self.weights[rule] = 0.9 * self.weights[rule] + 0.1 * (old_cost - new_cost) as f64;
            } else {
                self.weights[rule] *= 0.9;
                for &k in &group {
                    planner.unplan(k);
                }
                for (k, path) in old {
                    planner.index.set_path(k as u32, path);
                }
            }
            for w in &mut self.weights {
                *w = w.max(0.01);
            }
            self.rounds_run = round + 1;
        }
        kept
    }

    /// Choose a round's robots by `rule` among the `planned` ones.
    fn neighbourhood_of(
        &self,
        planner: &mut Planner,
        grid: &Grid,
        rule: usize,
        rng: &mut ChaCha8Rng,
        planned: &[usize],
    ) -> Vec<usize> {
        let size = self.neighbourhood.min(planned.len());
        let mut chosen: Vec<usize> = Vec::with_capacity(size);
        // Only robots of `planned` (not one held without a path, nor one home for good).
        let mut eligible = vec![false; planner.robots()];
        for &k in planned {
            eligible[k] = true;
        }
        let add = |k: usize, chosen: &mut Vec<usize>| {
            if chosen.len() < size && eligible[k] && !chosen.contains(&k) {
                chosen.push(k);
            }
        };
        match rule {
            0 | 3 => {
                // The most delayed robot (rule 0) or the last to arrive (rule 3), ties at
                // random, those that pass its target late, and those on its shortest way.
                let pool: Vec<usize> = if planned.len() <= self.candidates {
                    planned.to_vec()
                } else {
                    planned
                        .choose_multiple(rng, self.candidates)
                        .copied()
                        .collect()
                };
                let mut key = |k: usize| {
                    if rule == 0 {
                        // A tail past the window may cross a new obstacle: its path may
                        // then be shorter than the shortest way now.
                        planner
                            .cost(k)
                            .saturating_sub(u64::from(planner.shortest_estimate(grid, k)))
                    } else {
                        planner.cost(k)
                    }
                };
                let keys: Vec<u64> = pool.iter().map(|&k| key(k)).collect();
                let worst = keys.iter().copied().max().unwrap_or(0);
                let candidates: Vec<usize> = pool
                    .iter()
                    .zip(&keys)
                    .filter(|&(_, &v)| v == worst)
                    .map(|(&k, _)| k)
                    .collect();
                let a = candidates[rng.random_range(0..candidates.len())];
                add(a, &mut chosen);
                // The robots that pass its target after it could be there, latest first (up
                // to half the group): they keep it from staying there sooner.
                let soonest = planner.shortest(grid, a);
                for &(t, r) in planner.index.visits(planner.targets[a]).iter().rev() {
                    if t < soonest || chosen.len() >= size.div_ceil(2) {
                        break;
                    }
                    add(r as usize, &mut chosen);
                }
                // Walk its shortest way by the field (ties at random), taking the robots
                // that hold its cells around the time it would be there.
                planner.field(grid, a);
                let field = planner.field_made(a);
                let mut c = planner.from[a];
                let mut t = planner.start;
                while chosen.len() < size && c != planner.targets[a] {
                    let d = field[c as usize];
                    let next: Vec<Cell> = grid
                        .neighbours(c)
                        .filter(|&n| field[n as usize] < d)
                        .collect();
                    if next.is_empty() {
                        break;
                    }
                    c = next[rng.random_range(0..next.len())];
                    t += 1;
                    for u in t.saturating_sub(1)..=t + 1 {
                        if let Some(r) = planner.index.occupants(c, u).next() {
                            add(r as usize, &mut chosen);
                        }
                    }
                }
            }
            1 => {
                // A random junction (three or more ways) and the robots through it and around.
                let cells = grid.len() as u32;
                let mut c = rng.random_range(0..cells);
                for _ in 0..64 {
                    if grid.is_passable(c) && grid.passable_neighbours(c).count() >= 3 {
                        break;
                    }
                    c = rng.random_range(0..cells);
                }
                let mut ring = vec![c];
                let mut seen = vec![c];
                let mut i = 0;
                while chosen.len() < size && i < ring.len() && i < 64 {
                    let cell = ring[i];
                    i += 1;
                    let mut here: Vec<u32> =
                        planner.index.visits(cell).iter().map(|&(_, r)| r).collect();
                    here.extend(planner.index.parked(cell).iter().map(|&(r, _)| r));
                    here.shuffle(rng);
                    for r in here {
                        add(r as usize, &mut chosen);
                    }
                    for n in grid.passable_neighbours(cell) {
                        if !seen.contains(&n) {
                            seen.push(n);
                            ring.push(n);
                        }
                    }
                }
            }
            _ => {}
        }
        // Fill up at random.
        while chosen.len() < size {
            add(planned[rng.random_range(0..planned.len())], &mut chosen);
        }
        chosen
    }
}
