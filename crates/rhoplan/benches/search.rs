//! Criterion benchmark of the grid searches against the `pathfinding` crate on MovingAI maps,
//! side by side on the same grids and queries. It also checks correctness, like the
//! `pathfinding` crate's own MovingAI benchmark: before timing, every path length of ours must
//! equal the breadth-first optimum of the reference.
//!
//! `cargo bench -p rhoplan --bench search`
#![expect(
    missing_docs,
    reason = "criterion_group! generates an undocumented function"
)]

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rhoplan::map::formats::parse_movingai_map;
use rhoplan::map::{Cell, Grid, DEFAULT_MAX_CELLS};
use rhoplan::planning::{PlannerKind, TrajectoryPlanner};

const MAPS: [(&str, &str); 4] = [
    (
        "random-32-32-10",
        include_str!("../../../tests/data/maps/random-32-32-10.map"),
    ),
    (
        "room-64-64-8",
        include_str!("../../../tests/data/maps/room-64-64-8.map"),
    ),
    (
        "warehouse-10-20-10-2-1",
        include_str!("../../../tests/data/maps/warehouse-10-20-10-2-1.map"),
    ),
    (
        "Berlin_1_256",
        include_str!("../../../tests/data/maps/Berlin_1_256.map"),
    ),
];

/// 50 random start/goal pairs inside the largest component (seeded).
fn queries(grid: &Grid) -> Vec<(Cell, Cell)> {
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

fn search(c: &mut Criterion) {
    for (name, text) in MAPS {
        let grid = parse_movingai_map(text, DEFAULT_MAX_CELLS).expect("a benchmark map");
        let qs = queries(&grid);
        let mut bfs = TrajectoryPlanner::new(PlannerKind::Bfs, grid.len());
        let mut astar = TrajectoryPlanner::new(PlannerKind::AStar, grid.len());
        // Correctness first: our lengths equal the breadth-first optimum.
        for &(a, b) in &qs {
            let optimum = reference_bfs(&grid, a, b);
            assert_eq!(
                bfs.plan(&grid, a, b).map(|p| p.len()),
                optimum,
                "{name}: BFS"
            );
            assert_eq!(
                astar.plan(&grid, a, b).map(|p| p.len()),
                optimum,
                "{name}: A*"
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
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = search
}
criterion_main!(benches);
