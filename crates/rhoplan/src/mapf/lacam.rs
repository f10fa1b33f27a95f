//! LaCAM's search over joint configurations (Okumura, "LaCAM: search-based algorithm for quick
//! multi-agent pathfinding", AAAI 2023), with PIBT ([`crate::mapf::pibt`]) as the successor
//! generator.
//!
//! PIBT alone chooses one step greedily and can loop for ever where two robots must pass each
//! other in a 1-wide corridor (one has to step past its own target into a side pocket). LaCAM
//! searches the space of joint configurations (every robot's cell) depth first. Each
//! configuration it reaches is a high-level node; its successors are made by PIBT under
//! constraints ("robot i is at cell v next"), and the constraints are generated lazily, one
//! more robot at a time in the node's priority order and breadth first, so that every joint
//! move of the node is tried eventually. A configuration reached before is not entered again.
//! The search is complete on a static map: given the budget it needs, it finds a sequence of
//! collision-free joint steps to the targets whenever one exists, and it ends without one
//! when none exists.
//!
//! The map is taken as static for the search; a robot whose target it cannot reach counts as
//! arrived wherever it is. After the first goal configuration the search goes on for as many
//! low-level expansions again (within the budget), for the shortcuts that successors of
//! configurations seen before give. Its plan is the fewest steps over every successor it found
//! to the nearest goal configuration, then shortened by jumping to the last later
//! configuration one legal joint step away. The distances come from a distance table
//! ([`crate::mapf::distances`]), each robot's field grown only as far as PIBT reads it.
//!
//! Priorities, as LaCAM's: at the start, a robot's distance to its target divided by the number
//! of robots; at each successor, one more where the robot is not on its target, else only the
//! fraction kept. Candidate cells of equal distance, and the constraint cells, are ordered by a
//! hash of the node, the robot and the cell (deterministic).
//!
//! Under a following rule ([`Following`]) every successor obeys it, constrained moves and
//! shortcuts too: the search is then complete over the joint steps the rule allows.

use std::collections::VecDeque;
use std::hash::{Hash, Hasher};

use rustc_hash::{FxHashMap, FxHasher};

use crate::map::{Cell, Grid};
use crate::mapf::distances::DistanceTable;
use crate::mapf::pibt::{tie, Candidates, Pibt, UNDECIDED};
use crate::motion::Following;

const NONE: u32 = u32::MAX;

/// What a search over joint configurations gave.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Search {
    /// The configurations from the start (first) to one where every robot that can reach its
    /// target stands on it (last); consecutive ones differ by one collision-free joint step.
    Found(Vec<Vec<Cell>>),
    /// No goal configuration within the budget.
    Exhausted,
}

/// What one search reads: the map, the robots' targets, and whether each can reach its
/// target on the map (one that cannot counts as arrived wherever it stands).
pub(crate) struct Problem<'a> {
    pub grid: &'a Grid,
    pub targets: &'a [Cell],
    pub reachable: &'a [bool],
}

impl Problem<'_> {
    /// Whether robot `i` on `cell` counts as arrived: on its target, or unable to reach it.
    pub fn done(&self, i: usize, cell: Cell) -> bool {
        cell == self.targets[i] || !self.reachable[i]
    }
}

/// Per robot of `starts`: whether its target in `targets` lies in its connected area of
/// `grid`.
pub(crate) fn reachable(grid: &Grid, starts: &[Cell], targets: &[Cell]) -> Vec<bool> {
    let area = grid.component_labels();
    starts
        .iter()
        .zip(targets)
        .map(|(&s, &g)| area[s as usize] == area[g as usize] && area[s as usize] != u32::MAX)
        .collect()
}

/// A high-level node: a joint configuration (in the arena) and its lazy constraint tree.
#[derive(Debug, Clone)]
struct HNode {
    /// Low-level nodes still to try, breadth first.
    tree: VecDeque<u32>,
    priorities: Vec<f32>,
    /// The robots by priority, highest first: the order of the constraints and of PIBT.
    order: Vec<u32>,
}

/// A low-level node: one constraint (`who` is at `cell` next) below its parent constraint.
#[derive(Debug, Clone, Copy)]
struct LNode {
    parent: u32,
    who: u32,
    cell: Cell,
    /// How many constraints it holds (0: the empty root).
    depth: u32,
}

/// The search with its scratch space (kept between searches to spare allocations).
#[derive(Debug, Clone, Default)]
pub(crate) struct Lacam {
    step: Pibt,
    /// Every node's configuration, `n` cells each, in node order.
    configs: Vec<Cell>,
    nodes: Vec<HNode>,
    lnodes: Vec<LNode>,
    /// The first node of each configuration hash; `same_hash` chains the others.
    explored: FxHashMap<u64, u32>,
    same_hash: Vec<u32>,
    /// Every successor found, new or seen before: (from, to).
    edges: Vec<(u32, u32)>,
    next: Vec<Cell>,
    cons: Vec<(u32, Cell)>,
    /// High-level nodes made by the last search.
    pub nodes_made: usize,
    /// Which occupied cells a robot may move into (robots in index order, as the caller's).
    following: Following,
}

/// A robot's candidates in a successor: its cell and passable neighbours, nearest to its
/// target first (ties by a hash of the node, the robot and the cell).
struct Choices<'a, 'p> {
    problem: &'a Problem<'p>,
    fields: &'a mut DistanceTable,
    config: &'a [Cell],
    node: u32,
}

impl Candidates for Choices<'_, '_> {
    fn first(&mut self, _robot: u32) -> Option<Cell> {
        None
    }

    fn rest(&mut self, robot: u32, _first: Option<Cell>, out: &mut Vec<Cell>) {
        let r = robot as usize;
        let grid = self.problem.grid;
        let c = self.config[r];
        let from = out.len();
        out.push(c);
        out.extend(grid.passable_neighbours(c));
        let dist = self
            .fields
            .field(grid, r, self.problem.targets[r], &out[from..]);
        let h = self.node;
        out[from..].sort_unstable_by_key(|&v| (dist[v as usize], tie(h, robot, v)));
    }

    fn swap_partner(&mut self, i: u32, cands: &[Cell], pibt: &Pibt, next: &[Cell]) -> Option<u32> {
        let (best, at) = (cands[0], self.config[i as usize]);
        // The robot on its best cell, pushed back along a corridor with no room beside it; else
        // a neighbour that would follow it into the corridor and then have to pass it.
        let j = pibt.occupant(best);
        let mut partner = (j != NONE
            && next[j as usize] == UNDECIDED
            && self.swap_required(pibt, i, j, at, best))
        .then_some(j);
        if partner.is_none() {
            for u in self.problem.grid.passable_neighbours(at) {
                let k = pibt.occupant(u);
                if k != NONE && u != best && self.swap_required(pibt, k, i, at, best) {
                    partner = Some(k);
                    break;
                }
            }
        }
        // Either way the pair changes places at a junction behind the robot.
        partner.filter(|_| self.swap_possible(pibt, best, at))
    }
}

impl Choices<'_, '_> {
    /// Robot `r`'s distance from `v` to its target.
    fn distance(&mut self, r: u32, v: Cell) -> u32 {
        let (grid, target) = (self.problem.grid, self.problem.targets[r as usize]);
        u32::from(self.fields.field(grid, r as usize, target, &[v])[v as usize])
    }

    /// The ways on from `v` for a robot that came from `from`: its neighbours but `from` and
    /// dead ends held by a robot on its own target; how many, and the last of them.
    fn ways_on(&self, pibt: &Pibt, v: Cell, from: Cell) -> (usize, Cell) {
        let grid = self.problem.grid;
        let (mut count, mut last) = (0, v);
        for u in grid.passable_neighbours(v) {
            let parked = pibt.occupant(u) != NONE
                && self.problem.targets[pibt.occupant(u) as usize] == u
                && grid.passable_neighbours(u).count() == 1;
            if u != from && !parked {
                count += 1;
                last = u;
            }
        }
        (count, last)
    }

    /// Whether `pusher` on `a`, pushing `puller` on `b` towards the pusher's target along a
    /// corridor, finds no junction for the puller to step aside before the corridor ends, and
    /// both want to pass each other.
    fn swap_required(&mut self, pibt: &Pibt, pusher: u32, puller: u32, a: Cell, b: Cell) -> bool {
        let (mut a, mut b) = (a, b);
        let (mut to_a, mut to_b) = (self.distance(pusher, a), self.distance(pusher, b));
        let mut steps = 0;
        while to_b < to_a {
            let (ways, on) = self.ways_on(pibt, b, a);
            if ways >= 2 {
                return false;
            }
            steps += 1;
            if ways == 0 || steps > self.problem.grid.len() {
                break;
            }
            (a, b) = (b, on);
            (to_a, to_b) = (to_b, self.distance(pusher, on));
        }
        self.distance(puller, a) < self.distance(puller, b) && (to_a == 0 || to_b < to_a)
    }

    /// Whether the robot on `b`, backing away from the robot on `a` (pulling it along), reaches
    /// a junction where the two can change places before it comes back to `a`.
    fn swap_possible(&self, pibt: &Pibt, a: Cell, b: Cell) -> bool {
        let (origin, mut a, mut b) = (a, a, b);
        let mut steps = 0;
        while b != origin && steps <= self.problem.grid.len() {
            let (ways, on) = self.ways_on(pibt, b, a);
            if ways >= 2 {
                return true;
            }
            if ways == 0 {
                return false;
            }
            (a, b) = (b, on);
            steps += 1;
        }
        false
    }
}

impl Lacam {
    /// Obey `rule` in every successor from now on.
    pub fn set_following(&mut self, rule: Following) {
        self.following = rule;
    }

    /// Search from `start` to a configuration where every robot of `problem` is done, trying
    /// at most `budget` low-level nodes; robot `i`'s distances from `fields` (its field `i`).
    pub fn solve(
        &mut self,
        problem: &Problem,
        fields: &mut DistanceTable,
        start: &[Cell],
        budget: usize,
    ) -> Search {
        let n = start.len();
        let cells = problem.grid.len();
        if self.step.bytes() < cells * 8 {
            self.step = Pibt::new(cells);
        }
        self.step.set_following(self.following);
        self.configs.clear();
        self.nodes.clear();
        self.lnodes.clear();
        self.explored.clear();
        self.same_hash.clear();
        self.edges.clear();
        self.lnodes.push(LNode {
            parent: NONE,
            who: NONE,
            cell: 0,
            depth: 0,
        });
        let priorities: Vec<f32> = (0..n)
            .map(|i| {
                if problem.done(i, start[i]) {
                    0.0
                } else {
                    let d = fields.field(problem.grid, i, problem.targets[i], &start[i..=i]);
                    f32::from(d[start[i] as usize]) / n as f32
                }
            })
            .collect();
        self.add_node(start, priorities);
        // Depth first: the newest node on top.
        let mut open: Vec<u32> = vec![0];
        let mut tried: usize = 0;
        // After the first goal the search goes on for as many low-level nodes again (within
        // the budget): the successors it finds of configurations seen before are shortcuts.
        let mut goals: Vec<u32> = Vec::new();
        let mut limit = budget;
        while let Some(&h) = open.last() {
            let hu = h as usize;
            let done = {
                let q = &self.configs[hu * n..(hu + 1) * n];
                (0..n).all(|i| problem.done(i, q[i]))
            };
            if done {
                if goals.is_empty() {
                    limit = budget.min(tried.max(1).saturating_mul(2));
                }
                goals.push(h); // a node is on top as a goal once: it is popped now
                open.pop();
                continue;
            }
            if tried >= limit {
                break;
            }
            tried += 1;
            let Some(l) = self.nodes[hu].tree.pop_front() else {
                open.pop();
                continue;
            };
            let low = self.lnodes[l as usize];
            if (low.depth as usize) < n {
                let i = self.nodes[hu].order[low.depth as usize];
                let c = self.configs[hu * n + i as usize];
                let (mut cells, mut len) = ([0; 5], 0);
                for v in std::iter::once(c).chain(problem.grid.passable_neighbours(c)) {
                    cells[len] = v;
                    len += 1;
                }
                cells[..len].sort_unstable_by_key(|&v| tie(h, i, v));
                for &v in &cells[..len] {
                    self.nodes[hu].tree.push_back(self.lnodes.len() as u32);
                    self.lnodes.push(LNode {
                        parent: l,
                        who: i,
                        cell: v,
                        depth: low.depth + 1,
                    });
                }
            }
            self.cons.clear();
            let mut at = l;
            while self.lnodes[at as usize].depth > 0 {
                let ln = self.lnodes[at as usize];
                self.cons.push((ln.who, ln.cell));
                at = ln.parent;
            }
            self.cons.reverse();
            if !self.successor(problem, fields, h, n) {
                continue;
            }
            let found = std::mem::take(&mut self.next);
            if let Some(seen) = self.find(&found, n) {
                if seen != h {
                    self.edges.push((h, seen));
                }
            } else {
                let parent = &self.nodes[hu].priorities;
                let priorities: Vec<f32> = (0..n)
                    .map(|i| {
                        if problem.done(i, found[i]) {
                            parent[i].fract()
                        } else {
                            parent[i] + 1.0
                        }
                    })
                    .collect();
                let id = self.add_node(&found, priorities);
                self.edges.push((h, id));
                open.push(id);
            }
            self.next = found;
        }
        self.nodes_made = self.nodes.len();
        if goals.is_empty() {
            return Search::Exhausted;
        }
        let plan = self.plan(&goals, n);
        Search::Found(self.shortcut(problem.grid, plan))
    }

    /// The bytes the last search held at its end (configurations, nodes, constraints).
    pub fn bytes(&self) -> usize {
        self.configs.capacity() * 4
            + self.nodes.capacity() * std::mem::size_of::<HNode>()
            + self
                .nodes
                .iter()
                .map(|h| (h.priorities.capacity() + h.order.capacity() + h.tree.capacity()) * 4)
                .sum::<usize>()
            + self.lnodes.capacity() * std::mem::size_of::<LNode>()
    }

    /// The configurations from the start to the nearest of the `goals`: the fewest steps over
    /// every successor the search found (a configuration reached again adds a shortcut).
    fn plan(&self, goals: &[u32], n: usize) -> Vec<Vec<Cell>> {
        let m = self.nodes.len();
        let mut first = vec![0u32; m + 1];
        for &(a, _) in &self.edges {
            first[a as usize + 1] += 1;
        }
        for i in 0..m {
            first[i + 1] += first[i];
        }
        let mut fill = first.clone();
        let mut to = vec![0u32; self.edges.len()];
        for &(a, b) in &self.edges {
            to[fill[a as usize] as usize] = b;
            fill[a as usize] += 1;
        }
        let mut back = vec![NONE; m];
        back[0] = 0;
        let mut queue = VecDeque::from([0u32]);
        let mut is_goal = vec![false; m];
        for &g in goals {
            is_goal[g as usize] = true;
        }
        let mut goal = goals[0];
        while let Some(a) = queue.pop_front() {
            if is_goal[a as usize] {
                goal = a;
                break;
            }
            for &b in &to[first[a as usize] as usize..first[a as usize + 1] as usize] {
                if back[b as usize] == NONE {
                    back[b as usize] = a;
                    queue.push_back(b);
                }
            }
        }
        let mut out = Vec::new();
        let mut h = goal;
        loop {
            let hu = h as usize;
            out.push(self.configs[hu * n..(hu + 1) * n].to_vec());
            if h == 0 {
                break;
            }
            h = back[hu];
        }
        out.reverse();
        out
    }

    /// Shorten a plan: from each configuration on, jump to the last later one that is a single
    /// legal joint step away (every robot stays or moves to a neighbour, no two swap).
    fn shortcut(&mut self, grid: &Grid, mut plan: Vec<Vec<Cell>>) -> Vec<Vec<Cell>> {
        let last = plan.len() - 1;
        let mut kept = vec![0];
        let mut i = 0;
        while i < last {
            let from = &plan[i];
            self.step.place(from);
            let step = &self.step;
            let rule = self.following;
            let jump = (i + 1..=last)
                .rev()
                .find(|&j| one_step(grid, from, &plan[j], rule, |c| step.occupant(c)))
                .unwrap_or(i + 1);
            self.step.clear(from);
            kept.push(jump);
            i = jump;
        }
        kept.into_iter()
            .map(|j| std::mem::take(&mut plan[j]))
            .collect()
    }

    fn hash(q: &[Cell]) -> u64 {
        let mut s = FxHasher::default();
        q.hash(&mut s);
        s.finish()
    }

    /// The node of configuration `q`, if reached before.
    fn find(&self, q: &[Cell], n: usize) -> Option<u32> {
        let mut at = *self.explored.get(&Self::hash(q))?;
        while at != NONE {
            let a = at as usize;
            if &self.configs[a * n..(a + 1) * n] == q {
                return Some(at);
            }
            at = self.same_hash[a];
        }
        None
    }

    fn add_node(&mut self, q: &[Cell], priorities: Vec<f32>) -> u32 {
        let id = self.nodes.len() as u32;
        let mut order: Vec<u32> = (0..q.len() as u32).collect();
        order.sort_by(|&a, &b| priorities[b as usize].total_cmp(&priorities[a as usize]));
        self.configs.extend_from_slice(q);
        let head = self.explored.entry(Self::hash(q)).or_insert(NONE);
        self.same_hash.push(*head);
        *head = id;
        self.nodes.push(HNode {
            tree: VecDeque::from([0]),
            priorities,
            order,
        });
        id
    }

    /// PIBT from node `h`'s configuration under the constraints `self.cons`, into `self.next`;
    /// false where the constraints collide or a robot in its own turn finds no cell.
    fn successor(
        &mut self,
        problem: &Problem,
        fields: &mut DistanceTable,
        h: u32,
        n: usize,
    ) -> bool {
        let hu = h as usize;
        let config = &self.configs[hu * n..(hu + 1) * n];
        self.next.clear();
        self.next.resize(n, UNDECIDED);
        self.step.place(config);
        let mut ok = true;
        for &(i, v) in &self.cons {
            let from = config[i as usize];
            let j = self.step.occupant(v);
            if self.step.is_claimed(v)
                || (j != NONE
                    && j != i
                    && (self.next[j as usize] == from || !self.following.allows(j, i)))
            {
                ok = false;
                break;
            }
            self.next[i as usize] = v;
            self.step.claim(v, i);
        }
        if ok {
            let mut choices = Choices {
                problem,
                fields,
                config,
                node: h,
            };
            for &r in &self.nodes[hu].order {
                if self.next[r as usize] == UNDECIDED
                    && !self.step.choose(&mut choices, config, &mut self.next, r)
                {
                    ok = false;
                    break;
                }
            }
        }
        self.step.clear(config);
        ok
    }
}

/// Whether `to` is one legal joint step from `from` (`occ(c)`: the robot on cell `c` in
/// `from`): every robot stays or moves to a neighbour, no two exchange cells, and every move
/// into an occupied cell obeys `rule`. `to` is a configuration (no two robots on one cell).
fn one_step(
    grid: &Grid,
    from: &[Cell],
    to: &[Cell],
    rule: Following,
    occ: impl Fn(Cell) -> u32,
) -> bool {
    from.iter()
        .zip(to)
        .all(|(&a, &b)| a == b || grid.is_unit_move(a, b))
        && from.iter().zip(to).enumerate().all(|(r, (&a, &b))| {
            let k = occ(b);
            a == b
                || k == NONE
                || k as usize == r
                || (to[k as usize] != a && rule.allows(k, r as u32))
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::executed_collisions;

    fn grid_of(rows: &[&str]) -> Grid {
        let mut g = Grid::new(rows[0].len() as u64, rows.len() as u64).unwrap();
        for (y, row) in rows.iter().enumerate() {
            for (x, ch) in row.chars().enumerate() {
                g.set_blocked(g.cell(x as u32, y as u32), ch == '#');
            }
        }
        g
    }

    /// Solve and check the plan on its own: it starts at `start`, every step is a legal,
    /// collision-free joint move, and it ends with everyone done.
    fn solve(g: &Grid, start: &[Cell], targets: &[Cell], budget: usize) -> Option<usize> {
        solve_under(Following::Any, g, start, targets, budget)
    }

    /// [`solve`] under the following rule `rule`, each move into an occupied cell checked
    /// against it.
    fn solve_under(
        rule: Following,
        g: &Grid,
        start: &[Cell],
        targets: &[Cell],
        budget: usize,
    ) -> Option<usize> {
        let can = reachable(g, start, targets);
        let problem = Problem {
            grid: g,
            targets,
            reachable: &can,
        };
        let mut lacam = Lacam::default();
        lacam.set_following(rule);
        match lacam.solve(&problem, &mut DistanceTable::default(), start, budget) {
            Search::Exhausted => None,
            Search::Found(plan) => {
                assert_eq!(plan[0], start);
                for w in plan.windows(2) {
                    assert_eq!(executed_collisions(&w[0], &w[1]), 0, "{w:?}");
                    for (i, (&a, &b)) in w[0].iter().zip(&w[1]).enumerate() {
                        assert!(g.is_passable(b) && g.is_unit_move(a, b), "{a} → {b}");
                        if let Some(j) = w[0].iter().position(|&c| c == b) {
                            assert!(
                                j == i || rule.allows(j as u32, i as u32),
                                "{rule:?}: robot {i} follows robot {j} into {b}"
                            );
                        }
                    }
                }
                let last = plan.last().unwrap();
                for (i, &c) in last.iter().enumerate() {
                    assert!(problem.done(i, c), "robot {i} at {c}");
                }
                Some(plan.len() - 1)
            }
        }
    }

    #[test]
    fn swaps_in_a_corridor_with_a_side_pocket() {
        // PIBT alone loops here (pibt.rs: alone_it_loops_in_a_corridor_with_a_dead_end).
        let g = grid_of(&[".....", "##.##"]);
        assert!(solve(&g, &[0, 4], &[4, 0], 10_000).is_some());
    }

    #[test]
    fn a_corridor_without_a_pocket_has_no_solution() {
        // Two robots head-on in a 1-wide corridor: no joint plan exists; the search ends with
        // every configuration tried, within the budget.
        let g = Grid::new(4, 1).unwrap();
        assert_eq!(solve(&g, &[0, 3], &[3, 0], 100_000), None);
    }

    #[test]
    fn the_opposite_order_in_an_aisle_with_pockets() {
        // The warehouse livelock in small: two robots in a 1-wide aisle, each beyond the
        // other's target, pockets on one side.
        let g = grid_of(&["#.#.#.#", ".......", "#######"]);
        let start = [g.cell(2, 1), g.cell(3, 1)];
        let targets = [g.cell(5, 1), g.cell(0, 1)];
        assert!(solve(&g, &start, &targets, 10_000).is_some());
    }

    #[test]
    fn unreachable_targets_count_as_done() {
        let g = grid_of(&["..#.", "..#."]);
        let start = [g.cell(0, 0), g.cell(1, 1)];
        let targets = [g.cell(3, 0), g.cell(0, 1)];
        assert_eq!(solve(&g, &start, &targets, 1_000), Some(1));
    }

    #[test]
    #[cfg_attr(debug_assertions, ignore = "long tier: about 3 s unoptimised")]
    fn dense_random_crowds_are_solved() {
        use rand::{Rng, SeedableRng};
        // 8×8 open grid with 10 % walls, 40 % of the free cells occupied. Under the rule
        // `never` (no robot moves into a cell another stands on) the same crowds are harder:
        // within the budget, 2 of the 20 stay unsolved (6 of 40 seeds; 3 of 40 with ten times
        // the budget).
        let mut never_unsolved = 0;
        for seed in 0..20 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut g = Grid::new(8, 8).unwrap();
            for c in 0..g.len() as Cell {
                if rng.random_bool(0.1) {
                    g.set_blocked(c, true);
                }
            }
            // The largest connected area only, so every target is reachable.
            let mut free: Vec<Cell> = (0..g.len() as Cell).filter(|&c| g.is_passable(c)).collect();
            let (mut d, mut q) = (Vec::<u16>::new(), Vec::new());
            crate::planning::distances_into(&g, free[0], &mut d, &mut q);
            free.retain(|&c| d[c as usize] != u16::MAX);
            let n = free.len() * 2 / 5;
            let pick = |rng: &mut rand_chacha::ChaCha8Rng| {
                let mut cells = free.clone();
                for i in 0..n {
                    let j = rng.random_range(i..cells.len());
                    cells.swap(i, j);
                }
                cells.truncate(n);
                cells
            };
            let start = pick(&mut rng);
            let targets = pick(&mut rng);
            for rule in [Following::Any, Following::IndexOrder] {
                assert!(
                    solve_under(rule, &g, &start, &targets, 200_000).is_some(),
                    "{rule:?} seed {seed}: {n} robots"
                );
            }
            never_unsolved +=
                usize::from(solve_under(Following::Never, &g, &start, &targets, 200_000).is_none());
        }
        assert!(
            never_unsolved <= 2,
            "never: {never_unsolved} of 20 unsolved"
        );
    }

    #[test]
    fn the_same_problem_gives_the_same_plan() {
        let g = grid_of(&["......", ".#..#.", "......"]);
        let start = [0, 5, 12, 17];
        let targets = [17, 12, 5, 0];
        let can = reachable(&g, &start, &targets);
        let problem = Problem {
            grid: &g,
            targets: &targets,
            reachable: &can,
        };
        let mut fields = DistanceTable::default();
        let mut a = Lacam::default();
        let first = a.solve(&problem, &mut fields, &start, 10_000);
        assert!(matches!(first, Search::Found(_)));
        let again = a.solve(&problem, &mut fields, &start, 10_000);
        assert_eq!(again, first, "scratch reused");
        let fresh = Lacam::default().solve(&problem, &mut DistanceTable::default(), &start, 10_000);
        assert_eq!(fresh, first);
    }
}
