//! Beyond the paper: a joint initial plan. Before the first step, the robots' paths are
//! planned together in space-time so that they never meet, instead of each alone on the map
//! (the paper's trajectory algorithm), which leaves the meetings to collision avoidance and
//! the motion layer.
//!
//! Three stages, all seeded and single-threaded, so a plan is the same on every machine:
//! 1. **Prioritized planning**: robots in order of decreasing shortest distance, each by
//!    safe-interval path planning (SIPP, Phillips and Likhachev, ICRA 2011: space-time A*
//!    whose states are a cell and one of its free intervals) around the (cell, time) pairs of
//!    those before it; a robot on its target stays there for ever, so the ones after it pass
//!    elsewhere and none arrives where a robot still has to pass; a robot not yet planned
//!    holds its start for the first step. A robot that finds no path moves to the front and
//!    the pass starts again, a few times.
//! 2. **Completion by LaCAM**: where robots are still left out, LaCAM's search over joint
//!    configurations ([`crate::motion::lacam`]) plans the whole crowd instead, and the next
//!    stage refines its plan (as lacam3 refines its first solution). Robots neither could plan
//!    keep their independent paths (the simulation's other layers resolve their meetings);
//!    the next stage refines only the others.
//! 3. **Large-neighbourhood refinement** (as in MAPF-LNS, Li et al., IJCAI 2021): for a
//!    number of rounds, the paths of a few robots are removed and planned again, in a random
//!    order, around all the others, none arriving after the plan's makespan; the new paths
//!    are kept when their sum of costs is no larger. The robots are chosen by one of four
//!    rules, taken by adaptive weights: the most delayed robot, those that pass its target
//!    late and those on its shortest way; the same from the last robot to arrive; the robots
//!    through one junction; robots at random.
//!
//! Another first solution may take the place of stages 1 and 2 ([`refine_joint_plan`]): the
//! run rehearsed by the online layers, for crowds too large for prioritized planning.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::map::{Cell, Grid};
use crate::mapf::planner::Planner;
use crate::mapf::refine::{Budget, Refiner};
use crate::path::Path;

/// How a joint initial plan is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JointPlanSettings {
    /// Rounds of large-neighbourhood refinement after prioritized planning (0: none).
    pub refine: u32,
    /// Robots replanned in one round.
    pub neighbourhood: usize,
    /// No path may be longer (in steps) than this: the run's length.
    pub max_duration: u32,
}

/// What a joint plan did, for the run's metrics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct JointPlanReport {
    /// Robots in the joint plan (the others keep their independent paths).
    pub planned: u32,
    /// Passes of prioritized planning (1 when the first pass planned every robot).
    pub passes: u32,
    /// The sum of costs (arrival times) of the planned robots before refinement: after
    /// prioritized planning, or of LaCAM's plan where that replaced it.
    pub initial_cost: u64,
    /// The same after refinement.
    pub final_cost: u64,
    /// Refinement rounds whose paths were kept.
    pub improved_rounds: u32,
    /// Whether prioritized planning left robots out and LaCAM's search planned the whole
    /// crowd instead (the plan refined is then LaCAM's).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub by_lacam: bool,
    /// Whether the plan refined is the online layers' rehearsal of the run
    /// ([`refine_joint_plan`]; no prioritized planning then).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub rehearsed: bool,
    /// With a rehearsal: the steps it ran (until every robot with a way home was there, or
    /// the run's steps).
    #[serde(default, skip_serializing_if = "crate::metrics::is_zero")]
    pub rehearsal_steps: u32,
    /// With `motion = "joint"`: the refinement rounds run (fewer than `refine_rounds` where
    /// the work budget stopped them; 0: not counted).
    #[serde(default, skip_serializing_if = "crate::metrics::is_zero")]
    pub rounds: u32,
}

/// A joint plan: per robot, its path from time 0 to its last arrival on its target, or
/// `None` for a robot left out (it keeps its independent path).
pub type JointPaths = Vec<Option<Vec<Cell>>>;

/// Robots replanned in one round of refinement (the simulation's [`JointPlanSettings`]).
pub const NEIGHBOURHOOD: usize = 8;

/// The bytes the kept distance fields may take.
const FIELD_BUDGET: usize = 256 << 20;

/// A planner of `starts` → `targets` on `grid` from time 0, and whether every robot's field
/// fits its distance table at once (so that LaCAM can read them all).
fn planner(
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
    settings: JointPlanSettings,
) -> (Planner, bool) {
    let n = starts.len();
    let fits = n.saturating_mul(grid.len()).saturating_mul(2) <= FIELD_BUDGET;
    let planner = Planner::new(
        grid.len(),
        starts.to_vec(),
        targets.to_vec(),
        0,
        settings.max_duration,
        FIELD_BUDGET,
    );
    (planner, fits)
}

/// Refine the first solution in `planner` and give the paths with `report` completed (its
/// robots planned, costs and rounds).
fn refined(
    mut planner: Planner,
    grid: &Grid,
    settings: JointPlanSettings,
    rng: &mut ChaCha8Rng,
    report: JointPlanReport,
) -> (JointPaths, JointPlanReport) {
    let initial_cost = planner.total_cost();
    let budget = Budget {
        rounds: settings.refine,
        work: u64::MAX,
        fields: false,
        until: None,
    };
    let improved_rounds =
        Refiner::new(settings.neighbourhood).refine(&mut planner, grid, rng, budget);
    let n = planner.robots();
    let report = JointPlanReport {
        planned: (0..n).filter(|&k| planner.is_planned(k)).count() as u32,
        initial_cost,
        final_cost: planner.total_cost(),
        improved_rounds,
        ..report
    };
    let paths = (0..n)
        .map(|k| {
            planner
                .is_planned(k)
                .then(|| planner.index.path(k as u32).cells().to_vec())
        })
        .collect();
    (paths, report)
}

/// A joint plan of the robots from `starts` to `targets` on `grid`: per robot, its path from
/// time 0 (arrival last), or `None` for a robot left out (no joint path found). The planned
/// paths never meet: no two robots on one cell at one time, none swapping cells, none
/// passing through a robot that stays on its target.
pub fn joint_plan(
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
    settings: JointPlanSettings,
    rng: &mut ChaCha8Rng,
) -> (JointPaths, JointPlanReport) {
    let (mut planner, fits) = planner(grid, starts, targets, settings);
    let passes = planner.prioritized(grid);
    let by_lacam = planner.complete_by_lacam(grid, fits);
    refined(
        planner,
        grid,
        settings,
        rng,
        JointPlanReport {
            passes,
            by_lacam,
            ..JointPlanReport::default()
        },
    )
}

/// A joint plan refined from `seed` (per robot, its path from time 0 to its last arrival on
/// its target, or `None` for a robot left out): stage 3 alone, from another first solution
/// (the online layers' rehearsal of the run, see [`crate::config::InitialPlan::Rehearsed`]).
/// A seed path that is not a path from the robot's start to its target on `grid`, or that
/// meets one before it (which a seed from collision-free motion never does), is left out
/// too. The report's `passes` is 0.
pub fn refine_joint_plan(
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
    seed: JointPaths,
    settings: JointPlanSettings,
    rng: &mut ChaCha8Rng,
) -> (JointPaths, JointPlanReport) {
    let (mut planner, _) = planner(grid, starts, targets, settings);
    for (k, path) in seed.into_iter().enumerate() {
        let fits = |p: &Vec<Cell>| {
            p.first() == Some(&starts[k])
                && p.last() == Some(&targets[k])
                && p.iter().all(|&c| grid.is_passable(c))
                && p.windows(2)
                    .all(|w| w[0] == w[1] || grid.is_unit_move(w[0], w[1]))
        };
        if let Some(path) = path.filter(|p| fits(p)).map(|p| Path::new(0, p)) {
            if !planner.meets(&path) {
                planner.index.set_path(k as u32, path);
            }
        }
    }
    refined(
        planner,
        grid,
        settings,
        rng,
        JointPlanReport {
            rehearsed: true,
            ..JointPlanReport::default()
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{generate, DEFAULT_MAX_CELLS};
    use rand::seq::SliceRandom;
    use rand::SeedableRng;

    /// A random map, and `n` robots with distinct starts and distinct targets on its largest
    /// component.
    fn instance(seed: u64, side: u64, alpha: f64, n: usize) -> (Grid, Vec<Cell>, Vec<Cell>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let grid = generate(side, side, alpha, DEFAULT_MAX_CELLS, &mut rng).unwrap();
        let mut cells = grid.largest_component();
        cells.shuffle(&mut rng);
        let n = n.min(cells.len() / 2);
        let starts = cells[..n].to_vec();
        let mut targets = cells[n..2 * n].to_vec();
        // Some robots start on their target, some target another's start.
        if n > 2 {
            targets[0] = starts[0];
            targets[1] = starts[2];
        }
        (grid, starts, targets)
    }

    /// Checks a joint plan on its own, from the cells alone: each path starts on its start,
    /// ends on its target, moves one cell or waits on passable cells; no two robots on one
    /// cell at one time (a robot stays on its last cell for ever), none swap.
    fn assert_never_meet(grid: &Grid, starts: &[Cell], targets: &[Cell], paths: &[Vec<Cell>]) {
        let horizon = paths.iter().map(Vec::len).max().unwrap_or(1) + 1;
        let at = |p: &Vec<Cell>, t: usize| p[t.min(p.len() - 1)];
        for (k, p) in paths.iter().enumerate() {
            assert_eq!(
                (p[0], *p.last().unwrap()),
                (starts[k], targets[k]),
                "robot {k}"
            );
            for w in p.windows(2) {
                assert!(grid.is_passable(w[1]));
                assert!(
                    w[0] == w[1] || grid.is_unit_move(w[0], w[1]),
                    "robot {k} jumps"
                );
            }
        }
        for t in 0..horizon {
            let mut seen = std::collections::HashMap::new();
            for (k, p) in paths.iter().enumerate() {
                if let Some(j) = seen.insert(at(p, t), k) {
                    panic!("robots {j} and {k} on cell {} at time {t}", at(p, t));
                }
            }
            for (a, p) in paths.iter().enumerate() {
                for (b, q) in paths.iter().enumerate().skip(a + 1) {
                    let swap = at(p, t) == at(q, t + 1) && at(p, t + 1) == at(q, t);
                    assert!(!swap || at(p, t) == at(p, t + 1), "{a} and {b} swap at {t}");
                }
            }
        }
    }

    fn settings(refine: u32) -> JointPlanSettings {
        JointPlanSettings {
            refine,
            neighbourhood: 4,
            max_duration: 200,
        }
    }

    /// The plan of `joint_plan` checked against its report: its planned robots never meet,
    /// their cost is the report's, and refinement did not raise it.
    fn assert_sound(
        grid: &Grid,
        starts: &[Cell],
        targets: &[Cell],
        paths: &[Option<Vec<Cell>>],
        report: &JointPlanReport,
    ) {
        let planned: Vec<usize> = (0..starts.len()).filter(|&k| paths[k].is_some()).collect();
        assert_eq!(planned.len() as u32, report.planned);
        let cells: Vec<Vec<Cell>> = planned.iter().map(|&k| paths[k].clone().unwrap()).collect();
        let sub = |v: &[Cell]| planned.iter().map(|&k| v[k]).collect::<Vec<_>>();
        assert_never_meet(grid, &sub(starts), &sub(targets), &cells);
        let cost: u64 = cells.iter().map(|p| p.len() as u64 - 1).sum();
        assert_eq!(cost, report.final_cost);
        assert!(report.final_cost <= report.initial_cost, "{report:?}");
    }

    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 1 s unoptimised")]
    fn joint_plans_never_meet_and_refinement_never_costs_more() {
        let mut refined = 0;
        for seed in 0..30 {
            let (grid, starts, targets) = instance(seed, 12, 20.0, 24);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (paths, report) = joint_plan(&grid, &starts, &targets, settings(100), &mut rng);
            assert_sound(&grid, &starts, &targets, &paths, &report);
            refined += u32::from(report.final_cost < report.initial_cost);
            // Same seed, same plan.
            let again = joint_plan(
                &grid,
                &starts,
                &targets,
                settings(100),
                &mut ChaCha8Rng::seed_from_u64(seed),
            );
            assert_eq!(again.0, paths);
        }
        assert!(
            refined > 5,
            "refinement lowered the cost on {refined} of 30"
        );
    }

    #[test]
    fn where_prioritized_planning_leaves_robots_out_lacam_plans_the_whole_crowd() {
        // Dense crowds (25 robots on about 51 free cells): prioritized planning leaves robots
        // out of some, and LaCAM's plan, refined, takes every robot in; in all, every robot.
        let mut completed = 0;
        for seed in 0..3 {
            let (grid, starts, targets) = instance(seed, 8, 20.0, 25);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (paths, report) = joint_plan(&grid, &starts, &targets, settings(50), &mut rng);
            assert_eq!(
                report.planned as usize,
                starts.len(),
                "seed {seed}: {report:?}"
            );
            completed += u32::from(report.by_lacam);
            assert_sound(&grid, &starts, &targets, &paths, &report);
        }
        assert!(
            completed >= 1,
            "LaCAM completed {completed} of 3 dense crowds"
        );
    }

    /// Refinement from a given first solution (as the rehearsal gives it): the seed's left-out
    /// robot stays out, the others never meet, cost no more and end no later; no rounds keep
    /// the seed.
    #[test]
    fn a_seed_plan_is_refined_and_its_left_out_robots_stay_out() {
        let mut refined = 0;
        for seed in 0..20 {
            let (grid, starts, targets) = instance(seed, 12, 20.0, 24);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (mut first, _) = joint_plan(&grid, &starts, &targets, settings(0), &mut rng);
            first[3] = None;
            let seed_cost: u64 = first.iter().flatten().map(|p| p.len() as u64 - 1).sum();
            let (kept, report) = refine_joint_plan(
                &grid,
                &starts,
                &targets,
                first.clone(),
                settings(0),
                &mut rng,
            );
            assert_eq!(kept, first);
            assert_eq!(
                (report.initial_cost, report.final_cost),
                (seed_cost, seed_cost)
            );
            let (paths, report) = refine_joint_plan(
                &grid,
                &starts,
                &targets,
                first.clone(),
                settings(100),
                &mut rng,
            );
            assert!(paths[3].is_none());
            // Refinement never raises the makespan either.
            let span = |p: &[Option<Vec<Cell>>]| p.iter().flatten().map(Vec::len).max();
            assert!(span(&paths) <= span(&first), "seed {seed}");
            assert!(report.rehearsed && report.passes == 0 && !report.by_lacam);
            assert_eq!(report.initial_cost, seed_cost);
            assert_sound(&grid, &starts, &targets, &paths, &report);
            refined += u32::from(report.final_cost < seed_cost);
        }
        assert!(
            refined > 3,
            "refinement lowered the cost on {refined} of 20"
        );
    }

    #[test]
    fn a_seed_path_that_meets_one_before_it_is_left_out() {
        // Corridor seeds (x per time) where the second meets the first: a swap, one cell at
        // one time, staying where the first passes later. The second is left out each time;
        // a second that enters the first's start after it has left is kept.
        let grid =
            crate::map::formats::parse_text_grid("#.###\n.....\n", DEFAULT_MAX_CELLS).unwrap();
        let cells = |xs: &[u32]| -> Vec<Cell> { xs.iter().map(|&x| grid.cell(x, 1)).collect() };
        for (first, second, kept) in [
            (&[0, 1, 2, 3][..], &[3, 2, 1, 0][..], false),
            (&[0, 1, 2, 3, 4], &[4, 3, 2, 1, 0], false),
            (&[0, 1, 2, 3, 4], &[2][..], false),
            (&[1, 2, 3, 4], &[0, 0, 1], true),
        ] {
            let (a, b) = (cells(first), cells(second));
            let (starts, targets) = ([a[0], b[0]], [*a.last().unwrap(), *b.last().unwrap()]);
            let (paths, report) = refine_joint_plan(
                &grid,
                &starts,
                &targets,
                vec![Some(a.clone()), Some(b.clone())],
                settings(0),
                &mut ChaCha8Rng::seed_from_u64(1),
            );
            let expected = vec![Some(a), kept.then_some(b)];
            assert_eq!(paths, expected, "{first:?} {second:?}");
            assert_eq!(report.planned, 1 + u32::from(kept));
        }
    }

    #[test]
    fn a_corridor_swap_is_planned_through_the_side_pocket() {
        // Two robots swap ends of a corridor with a one-cell pocket: one steps aside.
        let grid =
            crate::map::formats::parse_text_grid("#.###\n.....\n", DEFAULT_MAX_CELLS).unwrap();
        let (a, b) = (grid.cell(0, 1), grid.cell(4, 1));
        let (paths, report) = joint_plan(
            &grid,
            &[a, b],
            &[b, a],
            settings(10),
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert_eq!(report.planned, 2);
        let paths: Vec<Vec<Cell>> = paths.into_iter().map(Option::unwrap).collect();
        assert_never_meet(&grid, &[a, b], &[b, a], &paths);
        assert!(
            paths.iter().flatten().any(|&c| c == grid.cell(1, 0)),
            "{paths:?}"
        );
    }

    #[test]
    fn a_robot_with_no_way_is_left_out_and_the_others_planned() {
        // Robot 1's target is walled off; robots 0 and 2 are planned.
        let grid =
            crate::map::formats::parse_text_grid("....#.\n....#.\n", DEFAULT_MAX_CELLS).unwrap();
        let starts = [grid.cell(0, 0), grid.cell(1, 0), grid.cell(2, 0)];
        let targets = [grid.cell(3, 1), grid.cell(5, 0), grid.cell(0, 1)];
        let (paths, report) = joint_plan(
            &grid,
            &starts,
            &targets,
            settings(10),
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert!(paths[1].is_none());
        assert!(paths[0].is_some() && paths[2].is_some());
        assert_eq!(report.planned, 2);
    }
}
