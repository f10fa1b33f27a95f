//! Property tests of the simulator's invariants over small random scenarios (issue 2): no
//! executed collision, every collision resolved under `none`, at most ρ kept resolutions,
//! determinism, stage-1 observation, metrics that add up, and a collision set that matches a
//! brute-force recomputation. Every property runs over the four motion layers, both kinds of
//! tasks (once and lifelong, whose arrivals the metrics check recomputes with the targets the
//! trace's tasks move), with and without the avoidance's space-time replan, with
//! independent and joint initial plans, and with robots that move on the grid or turn (in the
//! long tier).
//!
//! 64 cases per property in the long tier, 8 in the first; `PROPTEST_CASES=N` overrides.

use std::collections::{BTreeSet, VecDeque};

use proptest::prelude::*;
use rhoplan::avoidance::YieldRule;
use rhoplan::collision_search::{Collision, CollisionKind};
use rhoplan::config::{Config, InitialPlan, Settings};
use rhoplan::distribution::Assignment;
use rhoplan::environment::ChangeMode;
use rhoplan::map::Grid;
use rhoplan::motion::{Following, Motion};
use rhoplan::path::Path;
use rhoplan::planning::PlannerKind;
use rhoplan::range::{RangePolicy, RangeRule};
use rhoplan::repair::Replanning;
use rhoplan::scenario::{rng, Scenario, ScenarioError, Stream};
use rhoplan::simulation::Simulation;
use rhoplan::tasks::Tasks;
use rhoplan::trace::Trace;
use rhoplan::turning::Moves;
use rhoplan::validation::{validate, ViolationKind};
use rhoplan_testkit::{proptest_config, scaled};

// ---------------------------------------------------------------------------------------------
// Strategies
// ---------------------------------------------------------------------------------------------

/// The paper's values of ω and any value from 0 to 60.
fn change_rate() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::sample::select(vec![
            0.0, 0.04, 0.4, 1.0, 2.0, 3.0, 4.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0
        ]),
        0.0..=60.0f64,
    ]
}

/// Every form of range policy.
fn any_policy() -> impl Strategy<Value = RangePolicy> {
    prop_oneof![
        Just("none".to_string()),
        (1u32..=5).prop_map(|n| format!("fixed:{n}")),
        Just("adaptive".to_string()),
        Just("adaptive:oracle".to_string()),
        (1u32..=20).prop_map(|w| format!("window:{w}")),
        Just("window:adaptive".to_string()),
        Just("window:adaptive:oracle".to_string()),
    ]
    .prop_map(|s| s.parse().expect("a policy of the strategy parses"))
}

/// Map size, α and robot count: an ordinary map (8×8 to 30×30, α 0–35 %, 2–25 robots) or a
/// crowded one, where the robots are 30–55 % of the free cells (some of those have fewer than
/// 2n free cells in the largest component, and the scenario is refused).
fn map_and_robots() -> impl Strategy<Value = (u32, u32, f64, usize)> {
    let ordinary = (8u32..=30, 8u32..=30, 0.0..=35.0f64, 2usize..=25);
    let crowded =
        (8u32..=10, 8u32..=10, 20.0..=35.0f64, 0.30..=0.55f64).prop_map(|(w, h, alpha, share)| {
            let free = f64::from(w * h) * (1.0 - alpha / 100.0);
            let robots = ((share * free).round() as usize).clamp(2, 25);
            (w, h, alpha, robots)
        });
    prop_oneof![3 => ordinary, 1 => crowded]
}

/// A random small configuration with resolution on and the given policy strategy.
fn config_with(policy: impl Strategy<Value = RangePolicy>) -> impl Strategy<Value = Settings> {
    (
        map_and_robots(),
        change_rate(),
        prop::sample::select(vec![
            ChangeMode::Move,
            ChangeMode::Teleport,
            ChangeMode::Mixed,
        ]),
        policy,
        prop::sample::select(vec![PlannerKind::Bfs, PlannerKind::AStar]),
        prop::sample::select(vec![YieldRule::Cheaper, YieldRule::Priority]),
        prop::sample::select(vec![
            None,
            Some(Assignment::Random),
            Some(Assignment::Optimal),
            Some(Assignment::InOrder),
        ]),
        20u32..=80,
        any::<u64>(),
        (
            prop::sample::select(vec![Replanning::Full, Replanning::Repair]),
            prop::option::of(1u32..=12),
            prop::sample::select(vec![
                Motion::Hold,
                Motion::Pibt,
                Motion::Lacam,
                Motion::Joint,
            ]),
            prop::sample::select(vec![Tasks::Once, Tasks::Lifelong]),
            any::<bool>(),
            prop::sample::select(vec![
                InitialPlan::Independent,
                InitialPlan::Joint,
                InitialPlan::Rehearsed,
            ]),
            prop::sample::select(vec![
                Following::Any,
                Following::IndexOrder,
                Following::Never,
            ]),
            // Turning robots in a third of the cases of the long tier (in the first their
            // searches over headings are slow unoptimised: tests/integration/turning.rs).
            prop::sample::select(scaled(
                vec![Moves::Grid],
                vec![Moves::Grid, Moves::Grid, Moves::Turn],
            )),
        ),
    )
        .prop_map(
            |(
                (width, height, obstacle_share, robots),
                change_rate,
                change_mode,
                policy,
                planner,
                yield_rule,
                assignment,
                steps,
                seed,
                (
                    replanning,
                    replan_horizon,
                    motion,
                    tasks,
                    space_time_replan,
                    initial_plan,
                    following,
                    moves,
                ),
            )| Settings {
                width,
                height,
                robots,
                obstacle_share,
                change_rate,
                change_mode,
                policy,
                planner,
                yield_rule,
                assignment,
                steps,
                seed,
                replanning,
                replan_horizon,
                motion,
                // Only `pibt` and `lacam` honour a following rule.
                following: if matches!(motion, Motion::Pibt | Motion::Lacam) {
                    following
                } else {
                    Following::Any
                },
                tasks,
                space_time_replan,
                // The layer `joint` makes its own first plan.
                initial_plan: if motion == Motion::Joint {
                    InitialPlan::Independent
                } else {
                    initial_plan
                },
                refine_rounds: 20,
                moves,
                ..Settings::default()
            },
        )
}

/// `config` as the paper's stage 1 (resolution off) when `stage_one`: with the safety check's
/// motion layer, as PIBT needs resolution on.
fn staged(config: Settings, stage_one: bool) -> Settings {
    if stage_one {
        Settings {
            resolution: false,
            motion: Motion::Hold,
            following: Following::Any,
            ..config
        }
    } else {
        config
    }
}

fn any_config() -> impl Strategy<Value = Settings> {
    config_with(any_policy())
}

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// Cells of the largest 4-connected free area of `grid`, counted by a flood fill of our own.
fn largest_free_area(grid: &Grid) -> usize {
    let (w, h) = (grid.width() as usize, grid.height() as usize);
    let mut seen = vec![false; w * h];
    let mut best = 0;
    for start in 0..w * h {
        if seen[start] || grid.is_blocked(start as u32) {
            continue;
        }
        seen[start] = true;
        let mut queue = VecDeque::from([start]);
        let mut size = 0;
        while let Some(c) = queue.pop_front() {
            size += 1;
            let (x, y) = (c % w, c / w);
            let mut around = Vec::with_capacity(4);
            if x > 0 {
                around.push(c - 1);
            }
            if x + 1 < w {
                around.push(c + 1);
            }
            if y > 0 {
                around.push(c - w);
            }
            if y + 1 < h {
                around.push(c + w);
            }
            for n in around {
                if !seen[n] && !grid.is_blocked(n as u32) {
                    seen[n] = true;
                    queue.push_back(n);
                }
            }
        }
        best = best.max(size);
    }
    best
}

/// The scenario of `config`, or `None` where it has too many robots for its map; then checks
/// that the refusal is right: 2n exceeds the largest free area of the same generated map.
fn scenario(config: &Settings) -> Result<Option<Scenario>, TestCaseError> {
    match Scenario::generate(&typed(config)) {
        Ok(s) => Ok(Some(s)),
        Err(ScenarioError::TooManyRobots {
            robots,
            needed,
            available,
        }) => {
            let grid = rhoplan::map::generate(
                u64::from(config.width),
                u64::from(config.height),
                config.obstacle_share,
                config.max_cells,
                &mut rng(config.seed, Stream::Map),
            )
            .expect("the map of a refused scenario can be generated");
            let area = largest_free_area(&grid);
            prop_assert_eq!(robots, config.robots);
            prop_assert_eq!(needed, 2 * config.robots);
            prop_assert_eq!(available, area, "the error misstates the free area");
            prop_assert!(
                needed > area,
                "refused {} robots although the largest free area has {} cells",
                robots,
                area
            );
            Ok(None)
        }
        Err(e) => Err(TestCaseError::fail(format!("scenario refused: {e}"))),
    }
}

/// `settings` by stage (valid: the strategies make valid settings).
fn typed(settings: &Settings) -> Config {
    settings.config().expect("a valid config")
}

/// A simulation of `config`, or `None` where the scenario is rightly refused.
fn simulation(config: &Settings) -> Result<Option<Simulation>, TestCaseError> {
    Ok(scenario(config)?.map(|s| Simulation::new(&typed(config), s).expect("a valid config")))
}

/// The settings that vary between cases, in one line.
fn describe(c: &Settings) -> String {
    format!(
        "{}x{} α {:.2} n {} ω {} {:?} policy {} {:?} {:?} {:?} {:?} {:?} steps {} seed {} resolution {}",
        c.width,
        c.height,
        c.obstacle_share,
        c.robots,
        c.change_rate,
        c.change_mode,
        c.policy,
        c.planner,
        c.replanning,
        c.replan_horizon,
        c.yield_rule,
        c.assignment,
        c.steps,
        c.seed,
        c.resolution
    )
}

/// The paper's Table II as upper bounds (docs/model.md), written out on the test side.
fn paper_rho(omega: f64) -> u32 {
    match omega {
        w if w <= 0.02 => 5,
        w if w <= 0.7 => 4,
        w if w <= 2.5 => 3,
        w if w <= 7.5 => 2,
        _ => 1,
    }
}

/// A collision as compared: time, pair, kind, cells.
pub(crate) type Key = (u32, (u32, u32), CollisionKind, (u32, u32));

pub(crate) fn key(c: &Collision) -> Key {
    (c.time, c.robots, c.kind, c.cells)
}

/// Brute force: every collision among `paths` after time `from`, by comparing every pair of
/// paths cell by cell up to one step past the last path's end. Vertex: same cell at the same
/// time, consecutive times of one pair on one cell merged into one at its first time. Swap:
/// the two exchange cells between τ − 1 and τ (τ − 1 ≥ `from`), cells of the lower robot.
pub(crate) fn brute_force(paths: &[Path], from: u32) -> BTreeSet<Key> {
    let horizon = paths.iter().map(Path::end).max().unwrap_or(0).max(from) + 1;
    let mut out = BTreeSet::new();
    for i in 0..paths.len() {
        for j in i + 1..paths.len() {
            let (a, b) = (&paths[i], &paths[j]);
            let pair = (i as u32, j as u32);
            for t in from + 1..=horizon {
                let c = a.at(t);
                if c == b.at(t) {
                    let continues = t > from + 1 && a.at(t - 1) == c && b.at(t - 1) == c;
                    if !continues {
                        out.insert((t, pair, CollisionKind::Vertex, (c, c)));
                    }
                }
                let (a0, b0) = (a.at(t - 1), b.at(t - 1));
                if a0 != c && a0 == b.at(t) && c == b0 {
                    out.insert((t, pair, CollisionKind::Swap, (a0, c)));
                }
            }
        }
    }
    out
}

/// The kinds of violations that are collisions.
fn is_collision(kind: &ViolationKind) -> bool {
    matches!(
        kind,
        ViolationKind::VertexCollision { .. } | ViolationKind::SwapCollision { .. }
    )
}

fn trace_of(outcome: &rhoplan::simulation::RunOutcome) -> &Trace {
    outcome.trace.as_ref().expect("the trace was asked for")
}

// ---------------------------------------------------------------------------------------------
// Properties
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(proptest_config(64))]

    /// 1. With resolution on, the executed trace passes the independent validator and no
    /// collision is executed.
    #[test]
    fn resolved_runs_pass_the_validator(config in any_config()) {
        let Some(sim) = simulation(&config)? else { return Ok(()) };
        let outcome = sim.with_trace().run();
        let report = validate(trace_of(&outcome));
        prop_assert!(report.is_valid(), "{}\n{}", report, describe(&config));
        prop_assert_eq!(outcome.metrics.executed_collisions, 0);
        prop_assert!(outcome.per_step.iter().all(|s| s.executed_collisions == 0));
    }

    /// 2. With `none` (ρ = ∞), no collision found is left unresolved except those whose
    /// resolution failed; where none failed and the call budget was not used up, no collision
    /// is left on the paths at all (checked by brute force) and the safety check holds nobody.
    /// Not under `joint`: its avoidance acts only past the joint plan's window, inside which a
    /// robot the layer could not plan may still meet another (PIBT keeps them apart). Not under
    /// a following rule other than `any`: the paths are free of the paper's collisions only,
    /// and PIBT stops a robot whose path follows one the rule forbids.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 7 s unoptimised")]
    fn none_resolves_every_collision_found(
        config in config_with(Just(RangePolicy::None)),
    ) {
        // Robots that turn: a move the heading refuses becomes a turn, and the robot's path
        // waits, so a path avoided at this step may meet another at the next (searched then).
        if config.motion == Motion::Joint || !config.following.is_any()
            || config.moves == Moves::Turn {
            return Ok(());
        }
        let Some(mut sim) = simulation(&config)? else { return Ok(()) };
        let budget = config.max_calls_per_robot * config.robots as u32;
        for _ in 0..config.steps {
            let failed_before = sim.metrics().failed_resolutions;
            let m = sim.step();
            let failed = sim.metrics().failed_resolutions - failed_before;
            if m.cs >= budget {
                continue;
            }
            prop_assert!(
                u64::from(m.collisions_unresolved) <= failed,
                "step {}: {} unresolved but {} failed resolutions\n{}",
                m.t, m.collisions_unresolved, failed, describe(&config)
            );
            if failed == 0 {
                let now = sim.time();
                let known: Vec<&Collision> =
                    sim.known_collisions().filter(|c| c.time > now).collect();
                prop_assert!(
                    known.is_empty(),
                    "step {}: left {:?}\n{}", m.t, known, describe(&config)
                );
                prop_assert_eq!(m.safety_waits, 0, "step {}: {}", m.t, describe(&config));
                prop_assert_eq!(m.diversions, 0, "step {}: {}", m.t, describe(&config));
                let brute = brute_force(sim.paths(), now);
                prop_assert!(brute.is_empty(), "step {}: paths collide {:?}\n{}",
                    m.t, brute, describe(&config));
            }
        }
    }

    /// 2b. Under every policy, a collision in range is left unresolved only where its
    /// resolution failed (or the step's call budget ran out).
    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
    fn collisions_in_range_are_left_only_where_resolution_failed(config in any_config()) {
        let Some(mut sim) = simulation(&config)? else { return Ok(()) };
        let budget = config.max_calls_per_robot * config.robots as u32;
        for _ in 0..config.steps {
            let failed_before = sim.metrics().failed_resolutions;
            let m = sim.step();
            let failed = sim.metrics().failed_resolutions - failed_before;
            if m.cs < budget {
                prop_assert!(
                    u64::from(m.collisions_unresolved) <= failed,
                    "step {}: {} unresolved but {} failed resolutions\n{}",
                    m.t, m.collisions_unresolved, failed, describe(&config)
                );
            }
        }
    }

    /// 3. A robot never keeps more than ρ resolutions: `fixed:N`, and `adaptive:oracle` where
    /// ρ = Table II(ω), under either range rule, with or without partner slots freed on a
    /// replan; under the rule `both` no resolution ever overdraws a robot's slots (it held
    /// fewer than ρ at or before the collision's time when it was made).
    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 3 s unoptimised")]
    fn no_robot_keeps_more_than_rho_resolutions(
        config in config_with(prop_oneof![
            (1u32..=5).prop_map(RangePolicy::Fixed),
            Just("adaptive:oracle".parse().expect("a policy")),
        ]),
        rule in prop::sample::select(RangeRule::ALL.to_vec()),
        free_partner_slots in any::<bool>(),
    ) {
        let config = Settings { range_rule: rule, free_partner_slots, ..config };
        let rho = match config.policy {
            RangePolicy::Fixed(n) => n,
            _ => paper_rho(config.change_rate),
        };
        let Some(mut sim) = simulation(&config)? else { return Ok(()) };
        for _ in 0..config.steps {
            let m = sim.step();
            if rule == RangeRule::Both {
                prop_assert_eq!(m.overdrawn, 0, "step {}\n{}", m.t, describe(&config));
            }
            for k in 0..config.robots {
                let kept: Vec<u32> = sim.kept_resolutions(k).collect();
                prop_assert!(
                    kept.len() <= rho as usize,
                    "step {}: robot {} keeps {:?}, ρ = {}\n{}",
                    m.t, k, kept, rho, describe(&config)
                );
            }
        }
    }

    /// 4. Determinism: the same config twice gives the same trace bytes and metrics.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 25 s unoptimised")]
    fn same_config_same_trace_bytes(config in any_config(), stage_one in any::<bool>()) {
        let config = Settings { record_plans: true, ..staged(config, stage_one) };
        let Some(first) = simulation(&config)? else { return Ok(()) };
        let second = simulation(&config)?.expect("the same scenario twice");
        let (a, b) = (first.with_trace().run(), second.with_trace().run());
        let bytes = |o: &rhoplan::simulation::RunOutcome| {
            serde_json::to_string(trace_of(o)).expect("a trace serializes")
        };
        prop_assert_eq!(bytes(&a), bytes(&b));
        prop_assert_eq!(&a.per_step, &b.per_step);
        prop_assert_eq!(&a.metrics, &b.metrics);
    }

    /// 5. Stage 1 (resolution off) runs, and the validator flags a trace exactly when
    /// collisions were executed, and only for collisions.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 4 s unoptimised")]
    fn stage_one_is_flagged_exactly_for_executed_collisions(config in any_config()) {
        let config = staged(config, true);
        let Some(sim) = simulation(&config)? else { return Ok(()) };
        let outcome = sim.with_trace().run();
        let report = validate(trace_of(&outcome));
        let other: Vec<String> = report
            .violations
            .iter()
            .filter(|v| !is_collision(&v.kind))
            .map(ToString::to_string)
            .collect();
        prop_assert!(
            other.is_empty(),
            "non-collision violations {:?}\n{}", other, describe(&config)
        );
        let executed = outcome.metrics.executed_collisions;
        prop_assert_eq!(
            !report.is_valid(),
            executed > 0,
            "{} executed collisions, report: {}\n{}",
            executed, report, describe(&config)
        );
        prop_assert_eq!(outcome.metrics.cs, 0);
        prop_assert_eq!(outcome.metrics.safety_waits, 0);
    }

    /// 6. The metrics add up: per-step sums are the totals, and moves, arrivals, makespan and
    /// sum of costs agree with the trace's positions.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 10 s unoptimised")]
    fn metrics_add_up(config in any_config(), stage_one in any::<bool>()) {
        let config = staged(config, stage_one);
        let Some(sim) = simulation(&config)? else { return Ok(()) };
        let outcome = sim.with_trace().run();
        let (m, steps) = (&outcome.metrics, &outcome.per_step);
        let sum = |f: fn(&rhoplan::metrics::StepMetrics) -> u32| -> u64 {
            steps.iter().map(|s| u64::from(f(s))).sum()
        };
        prop_assert_eq!(steps.len(), config.steps as usize);
        prop_assert_eq!(m.steps, config.steps);
        prop_assert!(steps.iter().zip(1..).all(|(s, t)| s.t == t));
        prop_assert_eq!(m.cs, sum(|s| s.cs));
        prop_assert_eq!(m.cf, sum(|s| s.cf));
        prop_assert_eq!(m.replans, sum(|s| s.replans));
        prop_assert_eq!(m.safety_waits, sum(|s| s.safety_waits));
        prop_assert_eq!(m.executed_collisions, sum(|s| s.executed_collisions));
        prop_assert_eq!(m.collisions_found, sum(|s| s.collisions_found));
        prop_assert_eq!(m.collisions_repeated, sum(|s| s.collisions_repeated));
        prop_assert_eq!(m.collisions_unresolved, sum(|s| s.collisions_unresolved));
        prop_assert_eq!(m.no_path, sum(|s| s.no_path));
        prop_assert_eq!(m.sum_of_path_lengths, sum(|s| s.moves));
        prop_assert!(steps.iter().all(|s| s.collisions_repeated <= s.collisions_found));
        prop_assert_eq!(m.robots as usize, config.robots);

        // From the trace alone.
        let trace = trace_of(&outcome);
        let n = trace.robots.len();
        prop_assert_eq!(n, config.robots);
        let mut before: Vec<[u32; 2]> = trace.robots.iter().map(|r| r.start).collect();
        let mut moves = 0u64;
        // Per robot: the time it last came onto its target and stayed (None while off it).
        let mut since: Vec<Option<u32>> =
            trace.robots.iter().map(|r| (r.start == r.target).then_some(0)).collect();
        // Each robot's target now (lifelong tasks change it).
        let mut targets: Vec<[u32; 2]> = trace.robots.iter().map(|r| r.target).collect();
        for (step, s) in trace.steps.iter().zip(steps) {
            prop_assert_eq!(step.cs, Some(u64::from(s.cs)));
            prop_assert_eq!(step.cf, Some(u64::from(s.cf)));
            prop_assert_eq!(step.safety_waits.len(), s.safety_waits as usize);
            prop_assert_eq!(step.replans.len(), s.replans as usize);
            let step_moves = before.iter().zip(&step.positions).filter(|(a, b)| a != b).count();
            prop_assert_eq!(step_moves, s.moves as usize, "step {}", s.t);
            moves += step_moves as u64;
            let mut arrivals = 0;
            for ((on, p), target) in since.iter_mut().zip(&step.positions).zip(&targets) {
                if p == target {
                    if on.is_none() {
                        *on = Some(step.t);
                        arrivals += 1;
                    }
                } else {
                    *on = None;
                }
            }
            prop_assert_eq!(arrivals, s.arrivals, "step {}", s.t);
            // Lifelong tasks: a robot that finished one is off its (new) target from now on.
            prop_assert_eq!(step.tasks.len(), s.tasks_finished as usize, "step {}", s.t);
            for task in &step.tasks {
                let k = task.robot as usize;
                prop_assert_eq!(step.positions[k], targets[k], "step {}", s.t);
                targets[k] = task.target;
                since[k] = None;
            }
            let on_target = since.iter().filter(|a| a.is_some()).count();
            prop_assert_eq!(on_target, s.arrived as usize, "step {}", s.t);
            before.clone_from(&step.positions);
        }
        prop_assert_eq!(moves, m.sum_of_path_lengths);
        let arrived = since.iter().filter(|a| a.is_some()).count();
        prop_assert_eq!(m.arrived as usize, arrived);
        let not_arrived: Vec<u32> =
            (0..n as u32).filter(|&k| since[k as usize].is_none()).collect();
        prop_assert_eq!(&m.not_arrived, &not_arrived);
        prop_assert!((m.arrival_rate - arrived as f64 / n as f64).abs() < 1e-12);
        let makespan = (arrived == n).then(|| since.iter().flatten().copied().max().unwrap_or(0));
        prop_assert_eq!(m.makespan, makespan);
        let costs: u64 = since.iter().map(|a| u64::from(a.unwrap_or(config.steps))).sum();
        prop_assert_eq!(m.sum_of_costs, costs);
    }

    /// 7. The known collision set is the set of collisions among the current paths, as a brute
    /// force finds it, after each step in which the motion layer changed no path (held and
    /// diverted robots and a LaCAM plan's robots are searched at the next step); and the
    /// simulation says its known set is not current after such steps only.
    #[test]
    fn known_collisions_match_brute_force(config in any_config(), stage_one in any::<bool>()) {
        let mut config = staged(config, stage_one);
        if stage_one {
            // Without resolution, a robot a joint plan left out may stay parked on a cell
            // where a joint path waits several steps: one collision run that straddles a step.
            // The known set holds a run once, at its first time, and forgets it when that time
            // passes; the brute force reports its rest again at the next step's start. With
            // resolution on, no run reaches the present (the executed motion is
            // collision-free), so only stage one differs. Robots that turn make such runs
            // too: in stage one a robot drives on into one that turns in place, which then
            // waits on the cell they share.
            config.initial_plan = InitialPlan::Independent;
            config.moves = Moves::Grid;
        }
        let Some(mut sim) = simulation(&config)? else { return Ok(()) };
        for _ in 0..config.steps {
            let plans = sim.metrics().lacam_plans;
            let m = sim.step();
            if !sim.known_collisions_are_current() {
                let planned = sim.metrics().lacam_plans > plans;
                prop_assert!(
                    m.safety_waits > 0 || m.diversions > 0 || planned || m.turns > 0
                        || m.surprises > 0,
                    "step {}: not current, yet the motion changed no path\n{}",
                    m.t,
                    describe(&config)
                );
                continue;
            }
            // The search of this step looked from the step's start, t − 1.
            let from = sim.time() - 1;
            let known: BTreeSet<Key> = sim.known_collisions().map(key).collect();
            let brute = brute_force(sim.paths(), from);
            let firsts = |set: &BTreeSet<Key>| -> BTreeSet<((u32, u32), u32)> {
                let mut seen = BTreeSet::new();
                set.iter().filter(|k| seen.insert(k.1)).map(|k| (k.1, k.0)).collect()
            };
            prop_assert_eq!(firsts(&known), firsts(&brute), "step {}\n{}", m.t, describe(&config));
            prop_assert_eq!(&known, &brute, "step {}\n{}", m.t, describe(&config));
        }
    }
}

/// Regression of property 3: with ρ = 1, robot 3 once kept two resolutions after step 1
/// (times 5 and 9). The second, (2, 3) at τ = 9, lay beyond robot 3's own horizon (its kept
/// resolution at 5) but inside robot 2's, so it was resolved and kept by both.
#[test]
fn regression_a_resolution_in_the_partners_range_is_not_kept_past_rho() {
    let config = Settings {
        width: 8,
        height: 8,
        robots: 4,
        obstacle_share: 20.0,
        change_rate: 0.0,
        policy: RangePolicy::Fixed(1),
        steps: 1,
        seed: 1,
        ..Settings::default()
    };
    for rule in RangeRule::ALL {
        let config = Settings {
            range_rule: rule,
            ..config.clone()
        };
        let scenario = Scenario::generate(&typed(&config)).expect("a scenario");
        let mut sim = Simulation::new(&typed(&config), scenario).expect("a simulation");
        sim.step();
        for k in 0..config.robots {
            let kept: Vec<u32> = sim.kept_resolutions(k).collect();
            assert!(
                kept.len() <= 1,
                "{rule}: robot {k} keeps {kept:?} with ρ = 1"
            );
        }
    }
}

/// The rule `either` overdraws slots on the paper's scenario (the overdrawn count can tell the
/// rules apart), `both` never does, and `both` resolves fewer collisions: it makes fewer calls
/// of the avoidance function on the same instances.
#[test]
fn the_rule_both_never_overdraws_and_makes_fewer_calls_than_either() {
    let (mut calls, mut overdrawn) = ([0u64; 2], [0u64; 2]);
    for seed in 1..=6 {
        for (i, rule) in RangeRule::ALL.into_iter().enumerate() {
            let config = Settings {
                change_rate: 5.0,
                policy: RangePolicy::Fixed(1),
                range_rule: rule,
                seed,
                ..Settings::default()
            };
            let outcome = rhoplan::simulation::run(&typed(&config)).expect("a run");
            assert_eq!(outcome.metrics.executed_collisions, 0);
            calls[i] += outcome.metrics.cs;
            overdrawn[i] += outcome.metrics.overdrawn;
        }
    }
    assert_eq!(overdrawn[0], 0, "both");
    assert!(overdrawn[1] > 0, "either overdraws: {overdrawn:?}");
    assert!(
        calls[0] < calls[1],
        "calls both {} vs either {}",
        calls[0],
        calls[1]
    );
}

/// Regression of property 7: under `lacam`, the known set after step 69 held a collision of
/// robots 4 and 13 that the paths no longer had: a LaCAM plan was installed in that step, and
/// its robots' paths are searched at the next step, as held and diverted ones are. The
/// property skips the steps after which the known set is not current; here the plan is at
/// step 69, the simulation says the known set is not current then, and it matches at the
/// steps it is (this crowd is dense: there are few).
#[test]
fn regression_a_lacam_plan_is_searched_at_the_next_step() {
    let config = Settings {
        width: 10,
        height: 8,
        robots: 25,
        obstacle_share: 30.157970687226523,
        change_rate: 1.0,
        change_mode: ChangeMode::Teleport,
        steps: 70,
        seed: 17000809846638657599,
        policy: RangePolicy::None,
        planner: PlannerKind::Bfs,
        replanning: Replanning::Full,
        yield_rule: YieldRule::Cheaper,
        space_time_replan: false,
        motion: Motion::Lacam,
        ..Settings::default()
    };
    let mut sim = simulation(&config)
        .expect("a scenario")
        .expect("not refused");
    let mut planned_at = Vec::new();
    let mut compared = 0;
    for _ in 0..config.steps {
        let plans = sim.metrics().lacam_plans;
        let m = sim.step();
        let current = sim.known_collisions_are_current();
        if sim.metrics().lacam_plans > plans {
            planned_at.push(m.t);
            assert!(
                !current,
                "step {}: a plan's paths are not searched yet",
                m.t
            );
        }
        if m.safety_waits > 0 || m.diversions > 0 {
            assert!(
                !current,
                "step {}: held or diverted paths are not searched yet",
                m.t
            );
        }
        if !current {
            continue;
        }
        let known: BTreeSet<Key> = sim.known_collisions().map(key).collect();
        let brute = brute_force(sim.paths(), sim.time() - 1);
        assert_eq!(known, brute, "step {}", m.t);
        compared += 1;
    }
    assert_eq!(planned_at, [69], "the LaCAM plans");
    assert!(compared > 0, "no step compared");
}
