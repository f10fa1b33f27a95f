//! Collision avoidance: resolving one collision with the least change to a path (after the
//! paper's reference \[11\], Motorin, Popov and Kurochkin, 2017).
//!
//! For a collision of robots i and j at time τ on cells C (the shared cell, or the two swapped
//! cells):
//! 1. *Collision area* A_r: the passable cells within Chebyshev distance r of C. For each robot,
//!    [a, b] is the stretch of its path inside A_r that holds τ (a no earlier than now; b the
//!    path's end where the target lies inside the area).
//! 2. *Free space*: the (cell, time) pairs of A_r that no other robot's path holds (vertex or
//!    swap), read from the space-time index.
//! 3. *Minimal-change detour*: for the yielding robot, its path between a and b is replaced by
//!    a space-time path inside the free space from `L[a]` to `L[b]` of (b − a) + d steps, waits
//!    allowed: least delay d first, then fewest steps spent on cells off the old stretch. Later
//!    cells shift by d. Where b is the path's end, the end cell must stay free for ever after.
//!
//! Escalation: the robot whose detour is cheaper yields (ties: the higher index; or, with
//! [`YieldRule::Priority`], the higher index first); where neither has a detour, r grows up to
//! a bound; then (unless `space_time_replan` is off) a full space-time replan of the yielding
//! robot to its target. A resolution that still fails leaves the collision to the motion
//! layer.

use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};

use crate::collision_search::{Collision, CollisionKind, SpaceTimeIndex};
use crate::map::{neighbour_slots, Cell, Grid};
use crate::path::Path;
use crate::planning::{distances_into, space_time_plan, Reservations};

/// Who yields in a collision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum YieldRule {
    /// The robot with the cheaper detour (least delay, then fewest changed steps); ties: the
    /// higher index.
    #[default]
    Cheaper,
    /// The higher index yields; the lower one only where the higher has no detour.
    Priority,
}

/// How a collision was resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Method {
    /// A detour inside the collision area of this radius.
    Detour {
        /// The radius r of the area.
        radius: u32,
    },
    /// A full space-time replan to the target.
    Replan,
}

/// A successful resolution: the yielding robot and its new path.
#[derive(Debug, Clone)]
pub(crate) struct Resolution {
    /// The robot whose path changes.
    pub robot: u32,
    /// Its new path (from now on).
    pub path: Path,
    /// How it was found.
    pub method: Method,
}

/// A collision the avoidance function could not resolve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Unresolved {
    /// For the collision's two robots (lower index, higher index): whether the full
    /// space-time replan was tried and found no path.
    pub replan_failed: [bool; 2],
}

/// Settings of the avoidance function.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AvoidanceSettings {
    /// First radius r.
    pub radius: u32,
    /// Largest radius before a full replan.
    pub max_radius: u32,
    /// Who yields.
    pub yield_rule: YieldRule,
    /// Whether the last escalation, the full space-time replan, is tried
    /// (`Config::space_time_replan`).
    pub space_time_replan: bool,
}

/// Largest delay d a detour may add.
const MAX_DELAY: u32 = 48;
/// Expansion budget of the full space-time replan.
const REPLAN_EXPANSIONS: usize = 20_000;

/// The collision avoidance function with its scratch buffers.
#[derive(Debug, Clone)]
pub(crate) struct CollisionAvoidance {
    settings: AvoidanceSettings,
    cost: Vec<u32>,
    parent: Vec<u16>,
    old: Vec<bool>,
    /// The area's cells (local index → cell) and each one's moves (itself, then its passable
    /// neighbours inside the area), as local indices.
    cells: Vec<Cell>,
    moves: Vec<([u16; 5], u8)>,
    /// Per layer: whether each area cell is free at the next time (0 unknown, 1 free, 2 held).
    free_next: Vec<u8>,
    /// The full replan's heuristic: breadth-first distances to the target, and their queue.
    to_target: Vec<u32>,
    queue: Vec<Cell>,
}

struct Detour {
    cells: Vec<Cell>,
    a: u32,
    b: u32,
    delay: u32,
    changed: u32,
}

impl CollisionAvoidance {
    /// The avoidance function with these settings.
    pub fn new(settings: AvoidanceSettings) -> Self {
        Self {
            settings,
            cost: Vec::new(),
            parent: Vec::new(),
            old: Vec::new(),
            cells: Vec::new(),
            moves: Vec::new(),
            free_next: Vec::new(),
            to_target: Vec::new(),
            queue: Vec::new(),
        }
    }

    /// One call of the collision avoidance function (one cs): try to resolve `collision` at
    /// time `now`. `targets` are the robots' targets (for the full replan); `skip_replan`
    /// says, for the collision's two robots (lower index, higher index), whether the full
    /// replan is not to be tried (the caller knows it to be hopeless). Once `stop` is set
    /// (by another thread), the call gives up as soon as it sees it: its answer is then
    /// meaningless, and the caller, who set it, drops it.
    #[expect(clippy::too_many_arguments, reason = "one call's inputs, each named")]
    pub fn resolve(
        &mut self,
        grid: &Grid,
        index: &SpaceTimeIndex,
        targets: &[Cell],
        collision: &Collision,
        now: u32,
        skip_replan: [bool; 2],
        stop: &AtomicBool,
    ) -> Result<Resolution, Unresolved> {
        let (lo, hi) = collision.robots;
        let s = self.settings;
        let gave_up = Unresolved {
            replan_failed: [false; 2],
        };
        for radius in s.radius..=s.max_radius {
            let d_hi = self.detour(grid, index, hi, collision, radius, now, stop);
            let d_lo = match (s.yield_rule, &d_hi) {
                (YieldRule::Priority, Some(_)) => None,
                _ => self.detour(grid, index, lo, collision, radius, now, stop),
            };
            if stop.load(Ordering::Relaxed) {
                return Err(gave_up);
            }
            let pick = match (d_hi, d_lo) {
                (Some(h), Some(l)) => {
                    if (l.delay, l.changed) < (h.delay, h.changed) {
                        Some((lo, l))
                    } else {
                        Some((hi, h))
                    }
                }
                (Some(h), None) => Some((hi, h)),
                (None, Some(l)) => Some((lo, l)),
                (None, None) => None,
            };
            if let Some((robot, d)) = pick {
                let mut path = index.path(robot).clone();
                path.rebase(now);
                path.splice(d.a, d.b, &d.cells);
                return Ok(Resolution {
                    robot,
                    path,
                    method: Method::Detour { radius },
                });
            }
        }
        let mut unresolved = Unresolved {
            replan_failed: [false; 2],
        };
        for (side, robot) in [(1, hi), (0, lo)] {
            if skip_replan[side] || !s.space_time_replan {
                continue;
            }
            if stop.load(Ordering::Relaxed) {
                return Err(gave_up);
            }
            let here = index.position(robot, now);
            let target = targets[robot as usize];
            let budget = 4 * grid.manhattan(here, target) + 64;
            distances_into(grid, target, &mut self.to_target, &mut self.queue);
            let to_target = &self.to_target;
            if let Some(cells) = space_time_plan(
                grid,
                &index.without(robot),
                |c| to_target[c as usize],
                here,
                target,
                now,
                budget,
                REPLAN_EXPANSIONS,
            ) {
                return Ok(Resolution {
                    robot,
                    path: Path::new(now, cells),
                    method: Method::Replan,
                });
            }
            unresolved.replan_failed[side] = true;
        }
        Err(unresolved)
    }

    /// The least-change detour of `robot` inside A_radius around `collision`, if any (`None`
    /// also once `stop` is set).
    #[expect(clippy::too_many_arguments, reason = "a private helper of `resolve`")]
    fn detour(
        &mut self,
        grid: &Grid,
        index: &SpaceTimeIndex,
        robot: u32,
        collision: &Collision,
        radius: u32,
        now: u32,
        stop: &AtomicBool,
    ) -> Option<Detour> {
        let path = index.path(robot);
        let free = index.without(robot);
        let tau = collision.time;
        // The area: the box around C (Chebyshev radius r of one cell or two adjacent cells).
        let (c0, c1) = (
            grid.position(collision.cells.0),
            grid.position(collision.cells.1),
        );
        let r = radius;
        let x0 = c0.x.min(c1.x).saturating_sub(r);
        let y0 = c0.y.min(c1.y).saturating_sub(r);
        let x1 = (c0.x.max(c1.x) + r).min(grid.width() - 1);
        let y1 = (c0.y.max(c1.y) + r).min(grid.height() - 1);
        let (bw, bh) = (x1 - x0 + 1, y1 - y0 + 1);
        let area = (bw * bh) as usize;
        let local = |c: Cell| -> Option<usize> {
            let p = grid.position(c);
            (p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1)
                .then(|| ((p.y - y0) * bw + (p.x - x0)) as usize)
        };
        let global = |l: usize| -> Cell { grid.cell(x0 + l as u32 % bw, y0 + l as u32 / bw) };
        // The stretch [a, b] inside the area that holds τ (and τ − 1 for a swap).
        let first = match collision.kind {
            CollisionKind::Vertex => tau,
            CollisionKind::Swap => tau - 1,
        };
        local(path.at(first))?;
        let mut a = first;
        while a > now && local(path.at(a - 1)).is_some() {
            a -= 1;
        }
        let end = path.end();
        let mut b = tau;
        while b < end && local(path.at(b + 1)).is_some() {
            b += 1;
        }
        let ends_here = b >= end;
        let from = path.at(a);
        let to = path.at(b);
        if !free.is_free(from, a) && a > now {
            return None;
        }
        let to_local = local(to)?;
        // Cells of the old stretch (changing them is free).
        self.old.clear();
        self.old.resize(area, false);
        for t in a..=b {
            if let Some(l) = local(path.at(t)) {
                self.old[l] = true;
            }
        }
        let max_delay = MAX_DELAY.min((tau - a) + 2 * r + 3);
        let layers = (b - a + max_delay + 1) as usize;
        const UNREACHED: u32 = u32::MAX;
        // Layers are set up as the search reaches them (most failed calls are boxed in after
        // a few): layer 0 now, layer k + 1 before layer k is expanded.
        self.cost.clear();
        self.cost.resize(area, UNREACHED);
        self.parent.clear();
        self.parent.resize(area, u16::MAX);
        let from_local = local(from)?;
        self.cost[from_local] = 0;
        self.cells.clear();
        self.cells.extend((0..area).map(global));
        area_moves(grid, &self.cells, bw, bh, &mut self.moves);
        for layer in 0..layers - 1 {
            if stop.load(Ordering::Relaxed) {
                return None;
            }
            let t = a + layer as u32;
            if self.cost.len() < (layer + 2) * area {
                self.cost.resize((layer + 2) * area, UNREACHED);
                self.parent.resize((layer + 2) * area, u16::MAX);
            }
            // Arrival at the end cell at this time?
            if t >= b {
                let c = self.cost[layer * area + to_local];
                if c != UNREACHED && (!ends_here || free.free_from(to, t)) {
                    return Some(self.reconstruct(layer, to_local, area, a, b, t - b, c));
                }
            }
            let base = layer * area;
            self.free_next.clear();
            self.free_next.resize(area, 0);
            let mut reached = false;
            for l in 0..area {
                let c = self.cost[base + l];
                if c == UNREACHED {
                    continue;
                }
                let cell = self.cells[l];
                let (moves, count) = self.moves[l];
                for &nl in &moves[..count as usize] {
                    let nl = nl as usize;
                    let ncell = self.cells[nl];
                    if self.free_next[nl] == 0 {
                        self.free_next[nl] = if free.is_free(ncell, t + 1) { 1 } else { 2 };
                    }
                    if self.free_next[nl] == 2 || (nl != l && !free.edge_free(cell, ncell, t)) {
                        continue;
                    }
                    let nc = c + u32::from(!self.old[nl]);
                    let slot = base + area + nl;
                    if nc < self.cost[slot] {
                        self.cost[slot] = nc;
                        self.parent[slot] = l as u16;
                        reached = true;
                    }
                }
            }
            if !reached {
                // Boxed in: no cell of the area is reachable at the next time.
                return None;
            }
        }
        None
    }

    #[expect(clippy::too_many_arguments, reason = "a private helper of `detour`")]
    fn reconstruct(
        &self,
        layer: usize,
        to_local: usize,
        area: usize,
        a: u32,
        b: u32,
        delay: u32,
        changed: u32,
    ) -> Detour {
        let mut cells = vec![self.cells[to_local]];
        let mut l = to_local;
        for k in (1..=layer).rev() {
            l = self.parent[k * area + l] as usize;
            cells.push(self.cells[l]);
        }
        cells.reverse();
        Detour {
            cells,
            a,
            b,
            delay,
            changed,
        }
    }
}

/// The moves of each cell of an area of `bw` × `bh` cells (`cells`: local index → cell, row
/// by row) into `moves`: itself, then its passable neighbours inside the area, as local
/// indices in the order N, E, S, W of [`Grid::passable_neighbours`]; none for a blocked cell.
fn area_moves(grid: &Grid, cells: &[Cell], bw: u32, bh: u32, moves: &mut Vec<([u16; 5], u8)>) {
    moves.clear();
    for l in 0..cells.len() as u32 {
        let mut m = ([0u16; 5], 0u8);
        if grid.is_passable(cells[l as usize]) {
            m.0[0] = l as u16;
            m.1 = 1;
            for nl in neighbour_slots(l, l % bw, l / bw, bw, bh)
                .into_iter()
                .flatten()
            {
                if grid.is_passable(cells[nl as usize]) {
                    m.0[m.1 as usize] = nl as u16;
                    m.1 += 1;
                }
            }
        }
        moves.push(m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision_search::CollisionSearch;

    #[test]
    fn area_moves_are_the_grids_passable_neighbours_inside_the_area() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let grid = crate::map::generate(12, 9, 35.0, crate::map::DEFAULT_MAX_CELLS, &mut rng)
            .expect("a map");
        let mut moves = Vec::new();
        // Boxes at the corners, the edges and inside, down to one cell and one row.
        for (x0, y0, bw, bh) in [
            (0, 0, 12, 9),
            (0, 0, 3, 4),
            (9, 6, 3, 3),
            (4, 2, 5, 1),
            (7, 3, 1, 1),
        ] {
            let cells: Vec<Cell> = (0..bw * bh)
                .map(|l| grid.cell(x0 + l % bw, y0 + l / bw))
                .collect();
            area_moves(&grid, &cells, bw, bh, &mut moves);
            assert_eq!(moves.len(), cells.len());
            for (l, &cell) in cells.iter().enumerate() {
                let (list, count) = moves[l];
                let got: Vec<Cell> = list[..count as usize]
                    .iter()
                    .map(|&k| cells[k as usize])
                    .collect();
                let expected: Vec<Cell> = if grid.is_passable(cell) {
                    std::iter::once(cell)
                        .chain(grid.passable_neighbours(cell).filter(|n| cells.contains(n)))
                        .collect()
                } else {
                    Vec::new()
                };
                assert_eq!(got, expected, "box ({x0}, {y0}) {bw}×{bh}, cell {cell}");
            }
        }
    }

    fn settings() -> AvoidanceSettings {
        AvoidanceSettings {
            radius: 1,
            max_radius: 3,
            yield_rule: YieldRule::Cheaper,
            space_time_replan: true,
        }
    }

    fn resolve_all(grid: &Grid, paths: Vec<Path>, targets: &[Cell]) -> Vec<Path> {
        let mut search = CollisionSearch::new(grid.len(), paths.clone());
        for r in 0..paths.len() as u32 {
            search.search(r, 0);
        }
        let mut avoid = CollisionAvoidance::new(settings());
        for _ in 0..20 {
            let Some(&c) = search.known().first() else {
                break;
            };
            let res = avoid
                .resolve(
                    grid,
                    search.index(),
                    targets,
                    &c,
                    0,
                    [false; 2],
                    &AtomicBool::new(false),
                )
                .expect("resolvable");
            search.set_path(res.robot, res.path);
            search.search(res.robot, 0);
        }
        assert!(search.known().is_empty(), "left: {:?}", search.known());
        search.index().paths().to_vec()
    }

    fn assert_legal(grid: &Grid, p: &Path) {
        assert!(p.cells().windows(2).all(|w| grid.is_unit_move(w[0], w[1])));
        assert!(p.cells().iter().all(|&c| grid.is_passable(c)));
    }

    #[test]
    fn crossing_robots_on_an_open_map_are_separated() {
        let grid = Grid::new(5, 5).unwrap();
        let c = |x, y| grid.cell(x, y);
        // Robot 0 goes left to right along row 2, robot 1 top to bottom along column 2.
        let p0 = Path::new(0, (0..5).map(|x| c(x, 2)).collect());
        let p1 = Path::new(0, (0..5).map(|y| c(2, y)).collect());
        let targets = [c(4, 2), c(2, 4)];
        let out = resolve_all(&grid, vec![p0.clone(), p1.clone()], &targets);
        for (p, t) in out.iter().zip(targets) {
            assert_legal(&grid, p);
            assert_eq!(p.last(), t);
        }
        // Minimal change: one robot keeps its path, the other is delayed by at most one step.
        let delays: Vec<u32> = out.iter().map(|p| p.end() - 4).collect();
        assert!(delays.iter().sum::<u32>() <= 1, "{delays:?}");
    }

    #[test]
    fn head_on_in_a_corridor_with_a_siding() {
        // Row 1 is a corridor; (1, 0) is a siding above it, nearer to robot 0.
        let mut grid = Grid::new(5, 2).unwrap();
        for x in [0, 2, 3, 4] {
            let cell = grid.cell(x, 0);
            grid.set_blocked(cell, true);
        }
        let c = |x, y| grid.cell(x, y);
        let p0 = Path::new(0, (0..5).map(|x| c(x, 1)).collect());
        let p1 = Path::new(0, (0..5).rev().map(|x| c(x, 1)).collect());
        let targets = [c(4, 1), c(0, 1)];
        let out = resolve_all(&grid, vec![p0, p1], &targets);
        for (p, t) in out.iter().zip(targets) {
            assert_legal(&grid, p);
            assert_eq!(p.last(), t);
        }
        assert!(out[0].cells().contains(&c(1, 0)));
    }

    #[test]
    fn a_parked_robot_steps_aside_and_returns() {
        let grid = Grid::new(3, 3).unwrap();
        let c = |x, y| grid.cell(x, y);
        // Robot 0 parked in the middle of row 1; robot 1 crosses row 1 and ends at (2, 1)...
        // through the middle.
        let p0 = Path::stay(0, c(1, 1));
        let p1 = Path::new(0, vec![c(0, 1), c(1, 1), c(2, 1)]);
        let targets = [c(1, 1), c(2, 1)];
        let out = resolve_all(&grid, vec![p0, p1], &targets);
        assert_eq!(out[0].last(), c(1, 1));
        assert_eq!(out[1].last(), c(2, 1));
        for p in &out {
            assert_legal(&grid, p);
        }
    }

    #[test]
    fn no_detour_in_a_dead_end_corridor_fails_cleanly() {
        // A 1-wide corridor, robots head-on with their targets behind each other: impossible.
        let grid = Grid::new(3, 1).unwrap();
        let paths = vec![Path::new(0, vec![0, 1, 2]), Path::new(0, vec![2, 1, 0])];
        let mut search = CollisionSearch::new(grid.len(), paths);
        search.search(0, 0);
        let c = *search.known().first().unwrap();
        let mut avoid = CollisionAvoidance::new(settings());
        let out = avoid.resolve(
            &grid,
            search.index(),
            &[2, 0],
            &c,
            0,
            [false; 2],
            &AtomicBool::new(false),
        );
        assert_eq!(
            out.err(),
            Some(Unresolved {
                replan_failed: [true, true]
            })
        );
        // A replan the caller rules out is not tried.
        let out = avoid.resolve(
            &grid,
            search.index(),
            &[2, 0],
            &c,
            0,
            [true, false],
            &AtomicBool::new(false),
        );
        assert_eq!(
            out.err(),
            Some(Unresolved {
                replan_failed: [false, true]
            })
        );
    }
}
