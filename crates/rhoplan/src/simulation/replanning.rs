//! Step 3, replanning: the searches of the robots whose path is blocked (or who have none),
//! split over threads when there are many, each result depending only on its own inputs.

use crate::collision_search::SpaceTimeIndex;
use crate::map::{Cell, Grid};
use crate::planning::turning::TurnPlanner;
use crate::planning::{PlannerKind, TrajectoryPlanner};
use crate::repair::{LocalRepair, RepairBudget, Replanning};
use crate::turning::Heading;

/// Below this many robots to replan, a step replans on one thread.
const PARALLEL_REPLANS: usize = 32;

/// One robot to replan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(super) struct ReplanJob {
    /// The robot.
    pub robot: u32,
    /// Its cell now, where the new path starts.
    pub from: Cell,
    /// With `moves = "turn"`: its heading now (a full search is then over cell and heading,
    /// a turn a step on its cell).
    pub heading: Option<Heading>,
    /// With `replanning = "repair"`: the latest arrival a repaired path may have (`None`: no
    /// repair, a full search).
    pub repair_until: Option<u32>,
}

/// What a replanning search gave.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum Replanned {
    /// A full search to the target: the new path's cells from now on.
    Planned(Vec<Cell>),
    /// The old path with its blocked stretches bridged (its cells from now on).
    Repaired(Vec<Cell>),
    /// No path to the target on the robot's map.
    NoPath,
}

/// The replanning searches of a step, one set of buffers per worker thread.
#[derive(Debug, Clone)]
pub(super) struct Replanners {
    kind: PlannerKind,
    workers: Vec<Worker>,
}

/// One thread's searches.
type Worker = (TrajectoryPlanner, LocalRepair, TurnPlanner);

/// How blocked paths are replanned: full or repair, and the replanning horizon.
#[derive(Debug, Clone, Copy)]
pub(super) struct Mode {
    pub how: Replanning,
    pub horizon: Option<u32>,
}

impl Mode {
    /// A full search to the target, whatever the settings (the paths of t = 0).
    pub const FULL: Mode = Mode {
        how: Replanning::Full,
        horizon: None,
    };
}

impl Replanners {
    /// Searches of `kind`; their buffers are made on first use.
    pub fn new(kind: PlannerKind) -> Self {
        Self {
            kind,
            workers: Vec::new(),
        }
    }

    /// A new path for each of `jobs`, in its order, on the map `maps` gives for the robot (the
    /// true map, or its belief). Each one depends only on that map, the robot's old path (in
    /// `index`, for a repair) and its target, so splitting the work over threads changes
    /// nothing in the result.
    pub fn replan<'g>(
        &mut self,
        maps: impl Fn(u32) -> &'g Grid + Sync,
        index: Option<&SpaceTimeIndex>,
        targets: &[Cell],
        jobs: &[ReplanJob],
        now: u32,
        mode: Mode,
    ) -> Vec<Replanned> {
        // A repair mends the blocks that made the robot replan: within the horizon, if any.
        let within = mode.horizon.map_or(usize::MAX, |h| h as usize);
        let threads = if jobs.len() < PARALLEL_REPLANS {
            1
        } else {
            rayon::current_num_threads().max(1)
        };
        while self.workers.len() < threads {
            self.workers.push((
                TrajectoryPlanner::new(self.kind, maps(0).len()),
                LocalRepair::new(RepairBudget::default()),
                TurnPlanner::new(),
            ));
        }
        let one = |(planner, repair, turning): &mut Worker, job: &ReplanJob| {
            let k = job.robot;
            let grid = maps(k);
            let repaired = match (mode.how, job.repair_until, index) {
                (Replanning::Repair, Some(until), Some(index)) => repair
                    .repair_within(grid, index.path(k).remaining(now), within)
                    .filter(|cells| now + cells.len() as u32 - 1 <= until),
                _ => None,
            };
            match repaired {
                Some(cells) => Replanned::Repaired(cells),
                None => match job.heading.map_or_else(
                    || planner.plan(grid, job.from, targets[k as usize]),
                    |h| turning.plan(grid, job.from, h, targets[k as usize]),
                ) {
                    Some(cells) => Replanned::Planned(cells),
                    None => Replanned::NoPath,
                },
            }
        };
        if threads == 1 {
            let worker = &mut self.workers[0];
            return jobs.iter().map(|job| one(worker, job)).collect();
        }
        use rayon::prelude::*;
        let chunk = jobs.len().div_ceil(threads);
        let parts: Vec<Vec<_>> = self.workers[..threads]
            .par_iter_mut()
            .zip(jobs.par_chunks(chunk))
            .map(|(worker, jobs)| jobs.iter().map(|job| one(worker, job)).collect())
            .collect();
        parts.into_iter().flatten().collect()
    }
}

impl super::Simulation {
    /// The replanning searches of `jobs` in `mode`, each on its robot's map (its belief with a
    /// limited visibility, else the map), against the current index.
    pub(super) fn plan_jobs(&mut self, jobs: &[ReplanJob], mode: Mode) -> Vec<Replanned> {
        let knowledge = self.knowledge.as_ref();
        let grid = &self.grid;
        let maps = |k: u32| knowledge.map_or(grid, |kn| kn.belief(k as usize));
        self.replanners.replan(
            maps,
            Some(self.search.index()),
            &self.targets,
            jobs,
            self.now,
            mode,
        )
    }
}
