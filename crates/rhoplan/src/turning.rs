//! Robots that turn (beyond the paper): the action model of the League of Robot Runners,
//! MAPF_T. A robot's state is its cell and its heading (east, south, west or north); each step
//! it moves one cell forward, turns 90° clockwise or counter-clockwise in place, or waits.
//! Two robots collide when they end a step on one cell (vertex) or swap their cells (edge);
//! following a robot that leaves its cell, and rotating a cycle of robots, are allowed.
//!
//! Cells are the map's ([`crate::map::Cell`], row-major: `y × width + x`), as the competition
//! linearizes its locations.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::map::{Cell, Grid};

/// How the robots of a simulation move: the paper's grid moves, or turning robots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Moves {
    /// Each step a robot moves to any of its four neighbours or waits (the paper's).
    #[default]
    Grid,
    /// A robot faces one of four headings; each step it drives one cell forward, turns 90°
    /// either way, or waits (MAPF_T). Every robot starts facing east.
    Turn,
}

impl Moves {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Moves::Grid => "grid",
            Moves::Turn => "turn",
        }
    }

    /// Whether these are the paper's grid moves (for `skip_serializing_if`).
    pub fn is_grid(&self) -> bool {
        *self == Moves::Grid
    }
}

/// Where a robot faces. Clockwise on the map as drawn (rows down): east, south, west, north,
/// the competition's orientations 0–3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub enum Heading {
    /// +x (orientation 0, `E`).
    #[default]
    East,
    /// +y, a row down (1, `S`).
    South,
    /// −x (2, `W`).
    West,
    /// −y, a row up (3, `N`).
    North,
}

impl Heading {
    /// The four headings by the competition's orientation number.
    pub const ALL: [Heading; 4] = [Heading::East, Heading::South, Heading::West, Heading::North];

    /// The competition's orientation number, 0–3.
    pub fn index(self) -> usize {
        self as usize
    }

    /// 90° clockwise.
    pub fn clockwise(self) -> Heading {
        Heading::ALL[(self.index() + 1) % 4]
    }

    /// 90° counter-clockwise.
    pub fn counter_clockwise(self) -> Heading {
        Heading::ALL[(self.index() + 3) % 4]
    }

    /// The competition's letter: `E`, `S`, `W` or `N`.
    pub fn letter(self) -> char {
        ['E', 'S', 'W', 'N'][self.index()]
    }

    /// The heading of a letter `E`, `S`, `W` or `N`.
    pub fn from_letter(letter: &str) -> Option<Heading> {
        match letter {
            "E" => Some(Heading::East),
            "S" => Some(Heading::South),
            "W" => Some(Heading::West),
            "N" => Some(Heading::North),
            _ => None,
        }
    }

    /// The heading that drives from `from` onto its neighbour `to` (`None`: not neighbours).
    pub fn between(grid: &Grid, from: Cell, to: Cell) -> Option<Heading> {
        Heading::ALL
            .into_iter()
            .find(|h| h.ahead(grid, from) == Some(to))
    }

    /// The cell in front of `cell` on `grid` (`None`: off the map).
    pub fn ahead(self, grid: &Grid, cell: Cell) -> Option<Cell> {
        let p = grid.position(cell);
        let (x, y) = (i64::from(p.x), i64::from(p.y));
        let (x, y) = match self {
            Heading::East => (x + 1, y),
            Heading::South => (x, y + 1),
            Heading::West => (x - 1, y),
            Heading::North => (x, y - 1),
        };
        grid.contains(x, y).then(|| grid.cell(x as u32, y as u32))
    }
}

/// One step of a turning robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TurnAction {
    /// One cell forward (`F`).
    Forward,
    /// 90° clockwise in place (`R`).
    Clockwise,
    /// 90° counter-clockwise in place (`C`).
    CounterClockwise,
    /// Stay (`W`).
    Wait,
}

impl TurnAction {
    /// The competition's letter: `F`, `R`, `C` or `W`.
    pub fn letter(self) -> char {
        match self {
            TurnAction::Forward => 'F',
            TurnAction::Clockwise => 'R',
            TurnAction::CounterClockwise => 'C',
            TurnAction::Wait => 'W',
        }
    }

    /// The action of a letter `F`, `R`, `C` or `W`.
    pub fn from_letter(letter: &str) -> Option<TurnAction> {
        match letter {
            "F" => Some(TurnAction::Forward),
            "R" => Some(TurnAction::Clockwise),
            "C" => Some(TurnAction::CounterClockwise),
            "W" => Some(TurnAction::Wait),
            _ => None,
        }
    }
}

impl fmt::Display for TurnAction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.letter())
    }
}

/// A turning robot's state: its cell and heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TurnState {
    /// The cell it stands on.
    pub cell: Cell,
    /// Where it faces.
    pub heading: Heading,
}

impl TurnState {
    /// The state after `action` (`None`: a forward move off the map or into an obstacle).
    pub fn after(self, action: TurnAction, grid: &Grid) -> Option<TurnState> {
        match action {
            TurnAction::Forward => {
                let cell = self.heading.ahead(grid, self.cell)?;
                grid.is_passable(cell).then_some(TurnState { cell, ..self })
            }
            TurnAction::Clockwise => Some(TurnState {
                heading: self.heading.clockwise(),
                ..self
            }),
            TurnAction::CounterClockwise => Some(TurnState {
                heading: self.heading.counter_clockwise(),
                ..self
            }),
            TurnAction::Wait => Some(self),
        }
    }
}

/// Why a joint step of turning robots is not allowed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum TurnConflict {
    /// As many actions as robots are needed.
    #[error("{actions} actions for {robots} robots")]
    Count {
        /// Actions given.
        actions: usize,
        /// Robots.
        robots: usize,
    },
    /// A robot moves off the map or into an obstacle.
    #[error("robot {robot} moves off the map or into an obstacle")]
    Blocked {
        /// The robot.
        robot: usize,
    },
    /// Two robots end the step on one cell.
    #[error("robots {first} and {second} end the step on cell {cell}")]
    Vertex {
        /// The robot that took the cell first (in index order).
        first: usize,
        /// The other.
        second: usize,
        /// The cell.
        cell: Cell,
    },
    /// Two robots swap their cells.
    #[error("robots {first} and {second} swap their cells")]
    Edge {
        /// The robot of lower index.
        first: usize,
        /// The other.
        second: usize,
    },
}

/// The robots' states after the joint step `actions` from `states`, or the first conflict
/// (robots in index order, as the competition checks them).
///
/// # Errors
/// A [`TurnConflict`] when the counts differ, a robot moves off the map or into an
/// obstacle, two robots end on one cell, or two swap cells.
pub fn joint_step(
    grid: &Grid,
    states: &[TurnState],
    actions: &[TurnAction],
) -> Result<Vec<TurnState>, TurnConflict> {
    if states.len() != actions.len() {
        return Err(TurnConflict::Count {
            actions: actions.len(),
            robots: states.len(),
        });
    }
    let mut next = Vec::with_capacity(states.len());
    let mut at: std::collections::HashMap<Cell, usize> = std::collections::HashMap::new();
    for (robot, (&s, &a)) in states.iter().zip(actions).enumerate() {
        let n = s.after(a, grid).ok_or(TurnConflict::Blocked { robot })?;
        if let Some(&first) = at.get(&n.cell) {
            return Err(TurnConflict::Vertex {
                first,
                second: robot,
                cell: n.cell,
            });
        }
        at.insert(n.cell, robot);
        next.push(n);
    }
    // A swap: robot i goes a → b while robot j goes b → a (each from its own start cell).
    let from: std::collections::HashMap<Cell, usize> = states
        .iter()
        .enumerate()
        .map(|(i, s)| (s.cell, i))
        .collect();
    for (i, (s, n)) in states.iter().zip(&next).enumerate() {
        if s.cell == n.cell {
            continue;
        }
        if let Some(&j) = from.get(&n.cell) {
            if j != i && next[j].cell == s.cell {
                return Err(TurnConflict::Edge {
                    first: i.min(j),
                    second: i.max(j),
                });
            }
        }
    }
    Ok(next)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        let mut g = Grid::new(3, 2).unwrap();
        g.set_blocked(g.cell(2, 1), true);
        g
    }

    #[test]
    fn headings_turn_and_step_as_the_competition_numbers_them() {
        let g = grid();
        let mut h = Heading::East;
        for expected in [Heading::South, Heading::West, Heading::North, Heading::East] {
            h = h.clockwise();
            assert_eq!(h, expected);
            assert_eq!(h.counter_clockwise().clockwise(), h);
        }
        // Forward is +1 east, +width south, as the competition's moves[] = {1, cols, -1, -cols}.
        assert_eq!(Heading::East.ahead(&g, 0), Some(1));
        assert_eq!(Heading::South.ahead(&g, 0), Some(3));
        assert_eq!(
            Heading::West.ahead(&g, 0),
            None,
            "off the map, not the row above"
        );
        assert_eq!(Heading::East.ahead(&g, 2), None, "no wrap to the next row");
        for h in Heading::ALL {
            assert_eq!(Heading::from_letter(&h.letter().to_string()), Some(h));
        }
        for a in [
            TurnAction::Forward,
            TurnAction::Clockwise,
            TurnAction::CounterClockwise,
            TurnAction::Wait,
        ] {
            assert_eq!(TurnAction::from_letter(&a.to_string()), Some(a));
        }
        let s = TurnState {
            cell: g.cell(1, 1),
            heading: Heading::East,
        };
        assert_eq!(s.after(TurnAction::Forward, &g), None, "into an obstacle");
        assert_eq!(
            s.after(TurnAction::CounterClockwise, &g).unwrap().heading,
            Heading::North
        );
    }

    #[test]
    fn joint_steps_refuse_vertex_and_edge_conflicts_only() {
        let g = grid();
        let st = |cell, heading| TurnState { cell, heading };
        use TurnAction::{Forward as F, Wait as W};
        // Following into a cell being left is allowed.
        let next = joint_step(&g, &[st(0, Heading::East), st(1, Heading::East)], &[F, F]).unwrap();
        assert_eq!((next[0].cell, next[1].cell), (1, 2));
        // A swap is not.
        let e = joint_step(&g, &[st(0, Heading::East), st(1, Heading::West)], &[F, F]);
        assert_eq!(
            e,
            Err(TurnConflict::Edge {
                first: 0,
                second: 1
            })
        );
        // Nor two robots on one cell.
        let e = joint_step(&g, &[st(0, Heading::East), st(2, Heading::West)], &[F, F]);
        assert_eq!(
            e,
            Err(TurnConflict::Vertex {
                first: 0,
                second: 1,
                cell: 1
            })
        );
        let e = joint_step(&g, &[st(0, Heading::East), st(1, Heading::East)], &[F, W]);
        assert!(matches!(e, Err(TurnConflict::Vertex { cell: 1, .. })));
        assert!(matches!(
            joint_step(&g, &[st(0, Heading::North)], &[F]),
            Err(TurnConflict::Blocked { robot: 0 })
        ));
        assert!(matches!(
            joint_step(&g, &[st(0, Heading::North)], &[]),
            Err(TurnConflict::Count { .. })
        ));
        // A rotating cycle of four on a 2 × 2 block is allowed.
        let g = Grid::new(2, 2).unwrap();
        let cycle = [
            st(0, Heading::East),
            st(1, Heading::South),
            st(3, Heading::West),
            st(2, Heading::North),
        ];
        let next = joint_step(&g, &cycle, &[F; 4]).unwrap();
        assert_eq!(
            next.iter().map(|s| s.cell).collect::<Vec<_>>(),
            [1, 3, 2, 0]
        );
    }
}
