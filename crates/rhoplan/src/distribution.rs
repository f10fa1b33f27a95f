//! Target distribution (the paper's "module for planning group operations"): which robot goes
//! to which target point.
//!
//! - `random`: a uniformly random assignment, drawn from the assignment stream (the paper's:
//!   "robots choose their destination points at the beginning of movement randomly");
//! - `optimal`: the assignment of least sum of shortest-path distances (Hungarian algorithm,
//!   `pathfinding::kuhn_munkres_min`); an unreachable pair costs more than any reachable sum;
//! - `in-order`: robot k gets target k (a scenario file's own pairing).

use rand::seq::SliceRandom;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::map::{Cell, Grid};
use crate::planning::{PlannerKind, TrajectoryPlanner};

/// How targets are distributed among robots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Assignment {
    /// A uniformly random permutation (the paper's).
    Random,
    /// Least sum of distances (Hungarian algorithm).
    Optimal,
    /// Robot k gets target k.
    InOrder,
}

/// Distribute `targets` among robots standing at `starts` (same length); returns the target
/// of each robot in robot order.
pub fn distribute<R: Rng>(
    assignment: Assignment,
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
    rng: &mut R,
) -> Vec<Cell> {
    debug_assert_eq!(starts.len(), targets.len());
    match assignment {
        Assignment::InOrder => targets.to_vec(),
        Assignment::Random => {
            let mut t = targets.to_vec();
            t.shuffle(rng);
            t
        }
        Assignment::Optimal => optimal(grid, starts, targets),
    }
}

fn optimal(grid: &Grid, starts: &[Cell], targets: &[Cell]) -> Vec<Cell> {
    let n = starts.len();
    if n == 0 {
        return Vec::new();
    }
    let mut planner = TrajectoryPlanner::new(PlannerKind::Bfs, grid.len());
    let unreachable = (grid.len() as i64 + 1) * (n as i64 + 1);
    let mut weights = Vec::with_capacity(n * n);
    for &s in starts {
        let dist = planner.distances(grid, s);
        for &t in targets {
            let d = dist[t as usize];
            weights.push(if d == u32::MAX {
                unreachable
            } else {
                i64::from(d)
            });
        }
    }
    let matrix = pathfinding::matrix::Matrix::from_vec(n, n, weights)
        .expect("a square matrix of n × n weights");
    let (_, columns) = pathfinding::kuhn_munkres::kuhn_munkres_min(&matrix);
    columns.into_iter().map(|j| targets[j]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn random_is_a_permutation_and_repeatable() {
        let grid = Grid::new(10, 10).unwrap();
        let starts: Vec<Cell> = (0..8).collect();
        let targets: Vec<Cell> = (50..58).collect();
        let a = distribute(
            Assignment::Random,
            &grid,
            &starts,
            &targets,
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        let b = distribute(
            Assignment::Random,
            &grid,
            &starts,
            &targets,
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert_eq!(a, b);
        let mut sorted = a.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, targets);
    }

    #[test]
    fn optimal_minimises_the_sum_of_distances() {
        // Robots at the left and right ends of a corridor, targets next to them but swapped.
        let grid = Grid::new(10, 1).unwrap();
        let starts = vec![0, 9];
        let targets = vec![8, 1];
        let t = distribute(
            Assignment::Optimal,
            &grid,
            &starts,
            &targets,
            &mut ChaCha8Rng::seed_from_u64(0),
        );
        assert_eq!(t, vec![1, 8]);
        let in_order = distribute(
            Assignment::InOrder,
            &grid,
            &starts,
            &targets,
            &mut ChaCha8Rng::seed_from_u64(0),
        );
        assert_eq!(in_order, targets);
    }
}
