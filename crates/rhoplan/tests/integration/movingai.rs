//! Both grid planners (breadth-first search and A*) against the `pathfinding` crate on the
//! MovingAI maps of `tests/data/maps`: every path is a valid 4-connected path over passable
//! cells from the start to the goal, of the breadth-first optimum's length, and `None` exactly
//! where the reference finds no path. The queries: every entry of the `.scen` file where the
//! map has one, seeded random pairs inside the largest component, seeded pairs of any two
//! passable cells, and, where the map has more than one component, pairs across components.
//!
//! The same check runs before timing in `crates/rhoplan-bench/benches/search.rs`; this one is
//! sized for `cargo test`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rhoplan::map::formats::{parse_movingai_map, parse_scen};
use rhoplan::map::{Cell, Grid, DEFAULT_MAX_CELLS};
use rhoplan::planning::{PlannerKind, TrajectoryPlanner};

/// (name, map, scenario, random queries).
const MAPS: [(&str, &str, Option<&str>, usize); 8] = [
    (
        "empty-32-32",
        include_str!("../../../../tests/data/maps/empty-32-32.map"),
        None,
        100,
    ),
    (
        "random-32-32-10",
        include_str!("../../../../tests/data/maps/random-32-32-10.map"),
        Some(include_str!(
            "../../../../tests/data/maps/random-32-32-10-random-1.scen"
        )),
        100,
    ),
    (
        "random-32-32-20",
        include_str!("../../../../tests/data/maps/random-32-32-20.map"),
        None,
        100,
    ),
    (
        "maze-32-32-2",
        include_str!("../../../../tests/data/maps/maze-32-32-2.map"),
        None,
        100,
    ),
    (
        "room-64-64-8",
        include_str!("../../../../tests/data/maps/room-64-64-8.map"),
        None,
        60,
    ),
    (
        "warehouse-10-20-10-2-1",
        include_str!("../../../../tests/data/maps/warehouse-10-20-10-2-1.map"),
        None,
        40,
    ),
    (
        "den520d",
        include_str!("../../../../tests/data/maps/den520d.map"),
        None,
        12,
    ),
    (
        "Berlin_1_256",
        include_str!("../../../../tests/data/maps/Berlin_1_256.map"),
        None,
        12,
    ),
];

fn queries(grid: &Grid, scen: Option<&str>, count: usize) -> Vec<(Cell, Cell)> {
    let mut qs = Vec::new();
    if let Some(text) = scen {
        for e in parse_scen(text).expect("a test scenario") {
            assert_eq!((e.width, e.height), (grid.width(), grid.height()));
            let cell = |p| grid.cell_at(p).expect("on the map");
            qs.push((cell(e.start), cell(e.goal)));
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let component = grid.largest_component();
    let passable: Vec<Cell> = (0..grid.len() as Cell)
        .filter(|&c| grid.is_passable(c))
        .collect();
    for k in 0..count {
        // Two in three inside the largest component, one in three anywhere.
        let pool = if k % 3 == 2 { &passable } else { &component };
        let mut pick = || pool[rng.random_range(0..pool.len())];
        qs.push((pick(), pick()));
    }
    // Where the map has another component: from a cell of it into the largest (no path).
    if let Some(&outside) = passable
        .iter()
        .find(|c| component.binary_search(c).is_err())
    {
        qs.push((outside, component[0]));
        qs.push((component[component.len() / 2], outside));
    }
    qs
}

#[test]
#[cfg_attr(debug_assertions, ignore = "long tier: about 2 s unoptimised")]
fn bfs_and_astar_give_the_breadth_first_optimum_on_movingai_maps() {
    for (name, text, scen, count) in MAPS {
        let grid = parse_movingai_map(text, DEFAULT_MAX_CELLS).expect("a test map");
        let mut planners = [
            TrajectoryPlanner::new(PlannerKind::Bfs, grid.len()),
            TrajectoryPlanner::new(PlannerKind::AStar, grid.len()),
        ];
        let mut unreachable = 0;
        for (a, b) in queries(&grid, scen, count) {
            let optimum = pathfinding::prelude::bfs(
                &a,
                |&c| grid.passable_neighbours(c).collect::<Vec<_>>(),
                |&c| c == b,
            )
            .map(|p| p.len());
            unreachable += usize::from(optimum.is_none());
            for planner in &mut planners {
                let what = format!("{name}: {:?} from {a} to {b}", planner.kind());
                let path = planner.plan(&grid, a, b);
                assert_eq!(path.as_ref().map(Vec::len), optimum, "{what}");
                let Some(p) = path else { continue };
                assert_eq!((p[0], p[p.len() - 1]), (a, b), "{what}");
                assert!(
                    p.windows(2).all(|s| grid.manhattan(s[0], s[1]) == 1),
                    "{what}: a step is not a move to a neighbour"
                );
                assert!(
                    p.iter().all(|&c| grid.is_passable(c)),
                    "{what}: an obstacle"
                );
            }
        }
        let several = grid.largest_component().len()
            < (0..grid.len() as Cell)
                .filter(|&c| grid.is_passable(c))
                .count();
        assert_eq!(unreachable > 0, several, "{name}: unreachable pairs");
    }
}
