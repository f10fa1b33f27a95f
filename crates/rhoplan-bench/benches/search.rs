//! Criterion benchmark of the grid searches against the `pathfinding` crate on MovingAI maps
//! (and the paper's generated 50×50 map), side by side on the same grids and queries. It also
//! checks correctness, like the `pathfinding` crate's own MovingAI benchmark: before timing,
//! every path of ours (BFS and A*) must be a valid path whose length equals the breadth-first
//! optimum of the reference.
//!
//! The queries: every entry of the `.scen` file where the map has one, else 50 seeded random
//! start/goal pairs inside the largest component.
//!
//! `cargo bench -p rhoplan-bench --bench search` (a filter such as `-- warehouse` picks maps).
//!
//! `RHOPLAN_BENCH_SCENS=DIR` adds every `.scen` file of DIR whose map (matched by file name,
//! as the map column may be a path from another machine) lies in DIR too, with its first
//! [`EXTRA_QUERIES`] entries (for example the 10,000-agent warehouse scenario, which is not
//! copied into the repository).
use std::time::Duration;

use criterion::{black_box, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rhoplan::map::formats::{parse_movingai_map, parse_scen};
use rhoplan::map::{generate, Cell, Grid, DEFAULT_MAX_CELLS};
use rhoplan::planning::{PlannerKind, TrajectoryPlanner};

/// (name, map, scenario).
const MAPS: [(&str, &str, Option<&str>); 8] = [
    (
        "empty-32-32",
        include_str!("../../../tests/data/maps/empty-32-32.map"),
        None,
    ),
    (
        "random-32-32-10",
        include_str!("../../../tests/data/maps/random-32-32-10.map"),
        Some(include_str!(
            "../../../tests/data/maps/random-32-32-10-random-1.scen"
        )),
    ),
    (
        "random-32-32-20",
        include_str!("../../../tests/data/maps/random-32-32-20.map"),
        None,
    ),
    (
        "maze-32-32-2",
        include_str!("../../../tests/data/maps/maze-32-32-2.map"),
        None,
    ),
    (
        "room-64-64-8",
        include_str!("../../../tests/data/maps/room-64-64-8.map"),
        None,
    ),
    (
        "warehouse-10-20-10-2-1",
        include_str!("../../../tests/data/maps/warehouse-10-20-10-2-1.map"),
        None,
    ),
    (
        "den520d",
        include_str!("../../../tests/data/maps/den520d.map"),
        None,
    ),
    (
        "Berlin_1_256",
        include_str!("../../../tests/data/maps/Berlin_1_256.map"),
        None,
    ),
];

/// A benchmark map: name, grid and queries.
type Bench = (String, Grid, Vec<(Cell, Cell)>);

/// Entries taken from each scenario of `RHOPLAN_BENCH_SCENS`.
const EXTRA_QUERIES: usize = 500;

/// The maps and scenarios of `RHOPLAN_BENCH_SCENS` (name, grid, queries).
fn extra_maps() -> Vec<Bench> {
    let Some(dir) = std::env::var_os("RHOPLAN_BENCH_SCENS") else {
        return Vec::new();
    };
    let dir = std::path::PathBuf::from(dir);
    let mut scens: Vec<_> = std::fs::read_dir(&dir)
        .expect("RHOPLAN_BENCH_SCENS: a folder")
        .map(|e| e.expect("a folder entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "scen"))
        .collect();
    scens.sort();
    let mut maps = Vec::new();
    for path in scens {
        let text = std::fs::read_to_string(&path).expect("a readable scenario");
        let entries = parse_scen(&text).expect("a scenario");
        let map_name = entries[0]
            .map
            .rsplit(['/', '\\'])
            .next()
            .unwrap_or_default();
        let Ok(map) = std::fs::read_to_string(dir.join(map_name)) else {
            continue;
        };
        let grid = parse_movingai_map(&map, DEFAULT_MAX_CELLS).expect("a benchmark map");
        let qs = scen_queries(&grid, &text);
        let name = path.file_stem().unwrap_or_default().to_string_lossy();
        maps.push((
            name.into_owned(),
            grid,
            qs[..qs.len().min(EXTRA_QUERIES)].to_vec(),
        ));
    }
    maps
}

/// 50 random start/goal pairs inside the largest component (seeded).
fn random_queries(grid: &Grid) -> Vec<(Cell, Cell)> {
    let component = grid.largest_component();
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    (0..50)
        .map(|_| {
            (
                component[rng.random_range(0..component.len())],
                component[rng.random_range(0..component.len())],
            )
        })
        .collect()
}

/// Every entry of a scenario, as cells of `grid`.
fn scen_queries(grid: &Grid, text: &str) -> Vec<(Cell, Cell)> {
    parse_scen(text)
        .expect("a benchmark scenario")
        .iter()
        .map(|e| {
            assert_eq!((e.width, e.height), (grid.width(), grid.height()));
            let cell = |p| grid.cell_at(p).expect("on the map");
            (cell(e.start), cell(e.goal))
        })
        .collect()
}

fn reference_bfs(grid: &Grid, a: Cell, b: Cell) -> Option<usize> {
    pathfinding::prelude::bfs(
        &a,
        |&c| grid.passable_neighbours(c).collect::<Vec<_>>(),
        |&c| c == b,
    )
    .map(|p| p.len())
}

fn reference_astar(grid: &Grid, a: Cell, b: Cell) -> Option<u32> {
    pathfinding::prelude::astar(
        &a,
        |&c| {
            grid.passable_neighbours(c)
                .map(|n| (n, 1))
                .collect::<Vec<_>>()
        },
        |&c| grid.manhattan(c, b),
        |&c| c == b,
    )
    .map(|(_, cost)| cost)
}

/// Our path from `a` to `b` is a valid path of the optimal length.
fn check(grid: &Grid, name: &str, what: &str, a: Cell, b: Cell, path: Option<Vec<Cell>>) {
    let optimum = reference_bfs(grid, a, b);
    assert_eq!(path.as_ref().map(Vec::len), optimum, "{name}: {what}");
    if let Some(p) = path {
        assert_eq!((p[0], p[p.len() - 1]), (a, b), "{name}: {what}");
        assert!(
            p.windows(2).all(|s| grid.manhattan(s[0], s[1]) == 1)
                && p.iter().all(|&c| grid.is_passable(c)),
            "{name}: {what}: not a path"
        );
    }
}

fn search(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let paper = generate(50, 50, 25.0, DEFAULT_MAX_CELLS, &mut rng).expect("the paper's map");
    let mut maps: Vec<Bench> = vec![{
        let qs = random_queries(&paper);
        ("paper-50x50-25".to_string(), paper, qs)
    }];
    for (name, text, scen) in MAPS {
        let grid = parse_movingai_map(text, DEFAULT_MAX_CELLS).expect("a benchmark map");
        let qs = match scen {
            Some(s) => scen_queries(&grid, s),
            None => random_queries(&grid),
        };
        maps.push((name.to_string(), grid, qs));
    }
    maps.extend(extra_maps());
    for (name, grid, qs) in maps {
        let name = name.as_str();
        let mut bfs = TrajectoryPlanner::new(PlannerKind::Bfs, grid.len());
        let mut astar = TrajectoryPlanner::new(PlannerKind::AStar, grid.len());
        // Correctness first: our paths are valid and of the breadth-first optimum's length.
        for &(a, b) in &qs {
            check(&grid, name, "BFS", a, b, bfs.plan(&grid, a, b));
            check(&grid, name, "A*", a, b, astar.plan(&grid, a, b));
            assert_eq!(
                reference_astar(&grid, a, b).map(|c| c as usize + 1),
                reference_bfs(&grid, a, b),
                "{name}: the references disagree"
            );
        }
        let mut group = c.benchmark_group(format!("search/{name}"));
        group.bench_function("rhoplan_bfs", |bch| {
            bch.iter(|| {
                for &(a, b) in &qs {
                    black_box(bfs.plan(&grid, a, b));
                }
            })
        });
        group.bench_function("pathfinding_bfs", |bch| {
            bch.iter(|| {
                for &(a, b) in &qs {
                    black_box(reference_bfs(&grid, a, b));
                }
            })
        });
        group.bench_function("rhoplan_astar", |bch| {
            bch.iter(|| {
                for &(a, b) in &qs {
                    black_box(astar.plan(&grid, a, b));
                }
            })
        });
        group.bench_function("pathfinding_astar", |bch| {
            bch.iter(|| {
                for &(a, b) in &qs {
                    black_box(reference_astar(&grid, a, b));
                }
            })
        });
        // Whole-map breadth-first distances (the motion layer's distance fields), from the
        // first 20 queries' starts.
        group.bench_function("rhoplan_distances", |bch| {
            bch.iter(|| {
                for &(a, _) in qs.iter().take(20) {
                    black_box(bfs.distances(&grid, a));
                }
            })
        });
        group.finish();
    }
}

// `criterion_group!` would generate an undocumented public function; the same by hand.
fn main() {
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    search(&mut c);
    c.final_summary();
}
