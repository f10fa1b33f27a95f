//! A scenario: the map at t = 0, its dynamic obstacles, and each robot's start and target.
//!
//! Made from one seed, with separate random streams ([`Stream`]) for the map, the dynamics and
//! the assignment, so that changing one choice does not reshuffle the others:
//! - [`Scenario::generate`]: obstacles drawn uniformly at α; the n starts and n targets are 2n
//!   distinct passable cells of the largest 4-connected passable component (map stream);
//!   targets distributed to robots by the configured assignment (assignment stream).
//! - [`Scenario::from_map`]: a given map (from a file), with starts and targets drawn as above
//!   or given as pairs (a `.scen` file); `dynamic_share` % of its obstacles are dynamic.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::config::{Config, ConfigError};
use crate::distribution::{distribute, Assignment};
use crate::map::{generate, Cell, Grid, GridError, Position};

/// The independent random streams of one seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Obstacles, dynamic share, starts and targets.
    Map = 0,
    /// The environment's changes.
    Dynamics = 1,
    /// The target distribution.
    Assignment = 2,
    /// The next targets of lifelong tasks drawn from the free cells ([`crate::tasks`]).
    Tasks = 3,
    /// The joint initial plan's refinement ([`crate::joint_plan`]).
    JointPlan = 4,
}

/// The portable generator (ChaCha8) of `stream` of `seed`: the same numbers on every machine.
pub fn rng(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream as u64);
    r
}

/// Why a scenario cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// A setting is out of range.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The map cannot be made.
    #[error(transparent)]
    Grid(#[from] GridError),
    /// Not enough room: 2n distinct cells are needed in the largest component.
    #[error(
        "{robots} robots need {needed} distinct free cells (a start and a target each) in the largest connected free area, which has {available}"
    )]
    TooManyRobots {
        /// n.
        robots: usize,
        /// 2n.
        needed: usize,
        /// Cells of the largest component.
        available: usize,
    },
    /// Fewer start/target pairs than robots.
    #[error("{robots} robots but only {pairs} start/target pairs in the scenario")]
    TooFewPairs {
        /// n.
        robots: usize,
        /// Pairs given.
        pairs: usize,
    },
    /// A start or target off the map or on an obstacle.
    #[error("robot {robot}: {which} {position} is {problem}")]
    BadCell {
        /// The robot (0-based).
        robot: usize,
        /// `start` or `target`.
        which: &'static str,
        /// The cell.
        position: Position,
        /// `off the map` or `on an obstacle`.
        problem: &'static str,
    },
    /// Two robots share a start or a target.
    #[error("robots {first} and {second} have the same {which} {position}")]
    Duplicate {
        /// The first robot.
        first: usize,
        /// The second robot.
        second: usize,
        /// `start` or `target`.
        which: &'static str,
        /// The shared cell.
        position: Position,
    },
}

/// The map at t = 0, its dynamic obstacles, starts and targets.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The map E at t = 0.
    pub grid: Grid,
    /// The obstacles that may change, in index order; the others are static walls.
    pub dynamic: Vec<Cell>,
    /// Robot k's start A_k.
    pub starts: Vec<Cell>,
    /// Robot k's target Z_k.
    pub targets: Vec<Cell>,
}

impl Scenario {
    /// A random scenario of `config` (size, α, n) from its seed.
    ///
    /// # Errors
    /// A bad setting, a map too large, or too many robots for the free area.
    pub fn generate(config: &Config) -> Result<Self, ScenarioError> {
        config.check()?;
        let mut map_rng = rng(config.scenario.seed, Stream::Map);
        let grid = generate(
            u64::from(config.scenario.width),
            u64::from(config.scenario.height),
            config.scenario.obstacle_share,
            config.scenario.max_cells,
            &mut map_rng,
        )?;
        Self::on_checked_map(grid, config, None)
    }

    /// A scenario on a given map: `pairs` gives the robots' starts and targets (the first n
    /// are used), or, with `None`, they are drawn as for a generated map.
    ///
    /// # Errors
    /// A bad setting, too few pairs, a start or target off the map or on an obstacle, two
    /// robots on one start or target, or too many robots for the free area.
    pub fn from_map(
        grid: Grid,
        config: &Config,
        pairs: Option<&[(Position, Position)]>,
    ) -> Result<Self, ScenarioError> {
        config.check()?;
        Self::on_checked_map(grid, config, pairs)
    }

    /// [`Scenario::from_map`] for a `config` already checked.
    fn on_checked_map(
        grid: Grid,
        config: &Config,
        pairs: Option<&[(Position, Position)]>,
    ) -> Result<Self, ScenarioError> {
        let n = config.scenario.robots;
        // Dynamic share, starts and targets draw from a fresh generator of the map stream, so
        // a map read from a file and the same map generated give the same layout.
        let mut map_rng = rng(config.scenario.seed, Stream::Map);
        let obstacles: Vec<Cell> = grid.obstacles().collect();
        let dynamic = if config.environment.dynamic_share >= 100.0 {
            obstacles
        } else {
            let k = ((config.environment.dynamic_share / 100.0) * obstacles.len() as f64).round()
                as usize;
            let mut picked: Vec<Cell> =
                rand::seq::index::sample(&mut map_rng, obstacles.len(), k.min(obstacles.len()))
                    .into_iter()
                    .map(|i| obstacles[i])
                    .collect();
            picked.sort_unstable();
            picked
        };
        let (starts, targets, default_assignment) = match pairs {
            Some(pairs) => {
                if pairs.len() < n {
                    return Err(ScenarioError::TooFewPairs {
                        robots: n,
                        pairs: pairs.len(),
                    });
                }
                let mut starts = Vec::with_capacity(n);
                let mut targets = Vec::with_capacity(n);
                for (k, &(s, g)) in pairs[..n].iter().enumerate() {
                    starts.push(cell_of(&grid, k, "start", s)?);
                    targets.push(cell_of(&grid, k, "target", g)?);
                }
                check_distinct(&grid, &starts, "start")?;
                check_distinct(&grid, &targets, "target")?;
                (starts, targets, Assignment::InOrder)
            }
            None => {
                let component = grid.largest_component();
                if component.len() < n.saturating_mul(2) {
                    return Err(ScenarioError::TooManyRobots {
                        robots: n,
                        needed: n.saturating_mul(2),
                        available: component.len(),
                    });
                }
                let picks = rand::seq::index::sample(&mut map_rng, component.len(), 2 * n);
                let cells: Vec<Cell> = picks.into_iter().map(|i| component[i]).collect();
                (cells[..n].to_vec(), cells[n..].to_vec(), Assignment::Random)
            }
        };
        let assignment = config.scenario.assignment.unwrap_or(default_assignment);
        let mut assign_rng = rng(config.scenario.seed, Stream::Assignment);
        let targets = distribute(assignment, &grid, &starts, &targets, &mut assign_rng);
        Ok(Self {
            grid,
            dynamic,
            starts,
            targets,
        })
    }
}

fn cell_of(
    grid: &Grid,
    robot: usize,
    which: &'static str,
    p: Position,
) -> Result<Cell, ScenarioError> {
    let bad = |problem| ScenarioError::BadCell {
        robot,
        which,
        position: p,
        problem,
    };
    let c = grid.cell_at(p).ok_or_else(|| bad("off the map"))?;
    if grid.is_blocked(c) {
        return Err(bad("on an obstacle"));
    }
    Ok(c)
}

fn check_distinct(grid: &Grid, cells: &[Cell], which: &'static str) -> Result<(), ScenarioError> {
    let mut sorted: Vec<(Cell, usize)> = cells.iter().copied().zip(0..).collect();
    sorted.sort_unstable();
    for w in sorted.windows(2) {
        if w[0].0 == w[1].0 {
            return Err(ScenarioError::Duplicate {
                first: w[0].1,
                second: w[1].1,
                which,
                position: grid.position(w[0].0),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Settings;

    #[test]
    fn generated_scenario_is_reproducible_and_well_formed() {
        let config = Config::default();
        let a = Scenario::generate(&config).unwrap();
        let b = Scenario::generate(&config).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.grid.obstacle_count(), 625);
        assert_eq!(a.dynamic.len(), 625);
        let component = a.grid.largest_component();
        let mut all: Vec<Cell> = a.starts.iter().chain(&a.targets).copied().collect();
        assert!(all.iter().all(|c| component.binary_search(c).is_ok()));
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), 40);
        let other = Scenario::generate(
            &Settings {
                seed: 2,
                ..Settings::default()
            }
            .config()
            .unwrap(),
        )
        .unwrap();
        assert_ne!(a.grid, other.grid);
    }

    #[test]
    fn a_generated_map_above_the_cell_limit_is_refused_before_allocation() {
        let config = Settings {
            width: 100_000,
            height: 100_000,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let e = Scenario::generate(&config).unwrap_err();
        assert!(matches!(e, ScenarioError::Grid(GridError::TooLarge { .. })));
        assert!(e.to_string().contains("limit"), "{e}");
    }

    #[test]
    fn too_many_robots_is_an_error() {
        let config = Settings {
            width: 4,
            height: 4,
            robots: 9,
            obstacle_share: 0.0,
            ..Settings::default()
        }
        .config()
        .unwrap();
        assert!(matches!(
            Scenario::generate(&config),
            Err(ScenarioError::TooManyRobots { needed: 18, .. })
        ));
    }

    #[test]
    fn pairs_are_checked() {
        let mut grid = Grid::new(4, 4).unwrap();
        grid.set_blocked(5, true);
        let config = Settings {
            robots: 2,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let p = Position::new;
        let ok = [(p(0, 0), p(3, 3)), (p(3, 0), p(0, 3))];
        let s = Scenario::from_map(grid.clone(), &config, Some(&ok)).unwrap();
        assert_eq!(s.targets, vec![15, 12]);
        let on_wall = [(p(0, 0), p(1, 1)), (p(3, 0), p(0, 3))];
        assert!(matches!(
            Scenario::from_map(grid.clone(), &config, Some(&on_wall)),
            Err(ScenarioError::BadCell { robot: 0, .. })
        ));
        let dup = [(p(0, 0), p(3, 3)), (p(0, 0), p(0, 3))];
        assert!(matches!(
            Scenario::from_map(grid.clone(), &config, Some(&dup)),
            Err(ScenarioError::Duplicate { .. })
        ));
        assert!(matches!(
            Scenario::from_map(grid, &config, Some(&ok[..1])),
            Err(ScenarioError::TooFewPairs { .. })
        ));
    }

    #[test]
    fn dynamic_share_keeps_walls_static() {
        let mut r = rng(1, Stream::Map);
        let grid = generate(20, 20, 30.0, 1 << 20, &mut r).unwrap();
        let config = Settings {
            robots: 3,
            dynamic_share: 50.0,
            ..Settings::default()
        }
        .config()
        .unwrap();
        let s = Scenario::from_map(grid, &config, None).unwrap();
        assert_eq!(s.dynamic.len(), 60);
    }
}
