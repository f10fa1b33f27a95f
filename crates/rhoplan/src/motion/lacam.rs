//! The escape of the motion layer `lacam`: a search over joint configurations (Okumura,
//! "LaCAM: search-based algorithm for quick multi-agent pathfinding", AAAI 2023), with PIBT as
//! the successor generator.
//!
//! PIBT alone chooses one step greedily and can loop for ever where two robots must pass each
//! other in a 1-wide corridor (one has to step past its own target into a side pocket). LaCAM
//! searches the space of joint configurations (every robot's cell) depth first. Each
//! configuration it reaches is a high-level node; its successors are made by PIBT under
//! constraints ("robot i is at cell v next"), and the constraints are generated lazily, one
//! more robot at a time in the node's priority order and breadth first, so that every joint
//! move of the node is tried eventually. A configuration reached before is not entered again.
//! The search is complete on a static map: given the budget it needs, it finds a sequence of
//! collision-free joint steps to the targets whenever one exists.
//!
//! Here the map is the current one, taken as static for the search; a robot whose target cannot
//! be reached on it counts as arrived wherever it is. After the first goal configuration the
//! search goes on for as many low-level expansions again (within `budget`), for the shortcuts
//! that successors of configurations seen before give; there is no refinement of costs (the
//! plan is an escape, not an optimum). Its plan is the fewest steps over every successor it
//! found to the nearest goal configuration, then shortened by jumping to the last later
//! configuration one legal joint step away.
//!
//! The stall watch (`Escape`) decides when to search (the crowd has stalled) and whom: the robots near those
//! off their targets, in the areas of [`AREAS`], the others standing still as obstacles.
//!
//! Priorities, as LaCAM's: at the start, a robot's distance to its target divided by the number
//! of robots; at each successor, one more where the robot is not on its target, else only the
//! fraction kept. Candidate cells of equal distance, and the constraint cells, are ordered by a
//! hash of the node, the robot and the cell (deterministic).

use std::collections::VecDeque;
use std::hash::{Hash, Hasher};

use rustc_hash::{FxHashMap, FxHasher};

use super::pibt::{tie, UNDECIDED};
use crate::map::{Cell, Grid};

const NONE: u32 = u32::MAX;

/// Steps with no robot newly on its target (above the most so far) and no task finished after
/// which the crowd counts as stalled and the layer `lacam` searches.
pub const STALL_STEPS: u32 = 32;

/// The areas searched, one after another: the robots within `radius` cells (on the map) of a
/// robot off its target that can reach it are searched, and they move within `radius` plus
/// `extra` percent of it; the others stand still, as obstacles. `u32::MAX`: the whole map. Of
/// the plans, the one that brings the most robots home is taken, then the shortest (one
/// search's plan is far from optimal, and which area gives the shortest varies); a plan that
/// brings every such robot home ends the tries.
pub const AREAS: [(u32, u32); 7] = [
    (8, 0),
    (8, 50),
    (16, 0),
    (16, 50),
    (32, 0),
    (32, 50),
    (u32::MAX, 0),
];

/// The work one search may do: low-level nodes × robots searched (each node's successor costs
/// a pass over the robots); at least [`MIN_NODES`] nodes.
pub const WORK: usize = 4_000_000;

/// The fewest low-level nodes a search may try.
pub const MIN_NODES: usize = 1_000;

/// An escape plan: the robots it moves and their configurations, step by step.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Plan {
    /// The robots searched, in index order; the others stand still on their cells.
    pub robots: Vec<u32>,
    /// `configs[s][i]`: robot `robots[i]`'s cell `s` steps from now (`configs[0]`: now).
    pub configs: Vec<Vec<Cell>>,
}

/// When the layer `lacam` searches: the stall watch, and the search with its counts.
#[derive(Debug, Clone)]
pub(crate) struct Escape {
    search: Lacam,
    /// The most robots on their targets at once so far, and the tasks finished so far.
    best: usize,
    tasks: u64,
    /// The step of the last progress, or the end of the last search's plan.
    since: u32,
    /// The steps without progress before the next search: doubled after a search that found
    /// no plan, back to [`STALL_STEPS`] at progress.
    wait: u32,
    /// Searches run.
    pub searches: u64,
    /// Searches that found a plan.
    pub plans: u64,
}

impl Default for Escape {
    fn default() -> Self {
        Self {
            search: Lacam::default(),
            best: 0,
            tasks: 0,
            since: 0,
            wait: STALL_STEPS,
            searches: 0,
            plans: 0,
        }
    }
}

impl Escape {
    /// Whether to search at step `t`, with `on_target` robots on their targets and `tasks`
    /// tasks finished so far, of `n` robots.
    pub fn stalled(&mut self, t: u32, on_target: usize, n: usize, tasks: u64) -> bool {
        if on_target > self.best || tasks > self.tasks {
            self.best = self.best.max(on_target);
            self.tasks = tasks;
            self.since = self.since.max(t);
            self.wait = STALL_STEPS;
            return false;
        }
        on_target < n && t >= self.since.saturating_add(self.wait)
    }

    /// Search at step `t` on `grid` (the current map) from the robots' cells `positions` to
    /// their `targets`: among the robots within each of the [`AREAS`] of the robots off their
    /// targets that can reach them (the others stand still, as obstacles), until a plan brings
    /// all of those home; an area that gives the same problem as the one before is not
    /// searched again. `moving` marks the robots whose paths still move: they
    /// are always searched (standing still is not their plan).
    pub fn search(
        &mut self,
        t: u32,
        grid: &Grid,
        positions: &[Cell],
        targets: &[Cell],
        moving: &[bool],
    ) -> Option<Plan> {
        let n = positions.len();
        // The robots off their targets that can reach them on the map (robots aside): with
        // none, no plan can bring anyone home, and no search runs.
        let mut queue = Vec::new();
        let area = components(grid, &mut queue);
        let off: Vec<usize> = (0..n)
            .filter(|&k| {
                let (at, goal) = (positions[k] as usize, targets[k] as usize);
                at != goal && area[at] == area[goal] && area[at] != u32::MAX
            })
            .collect();
        if off.is_empty() {
            self.since = t;
            self.wait = self.wait.saturating_mul(2);
            return None;
        }
        self.searches += 1;
        // Every cell's distance from the nearest of those robots (`u32::MAX`: unreachable):
        // each area is a threshold of it.
        let mut reach = vec![u32::MAX; grid.len()];
        queue.clear();
        for &k in &off {
            reach[positions[k] as usize] = 0;
            queue.push(positions[k]);
        }
        let mut head = 0;
        while head < queue.len() {
            let c = queue[head];
            head += 1;
            let d = reach[c as usize] + 1;
            for v in grid.passable_neighbours(c) {
                if reach[v as usize] == u32::MAX {
                    reach[v as usize] = d;
                    queue.push(v);
                }
            }
        }
        let mut best: Option<((std::cmp::Reverse<usize>, usize), Plan)> = None;
        let mut previous: Option<(Vec<u32>, u32)> = None;
        for (radius, extra) in AREAS {
            // The robots within `radius` are searched, and they move within `margin`.
            let margin = radius.saturating_add((u64::from(radius) * u64::from(extra) / 100) as u32);
            let robots: Vec<u32> = (0..n as u32)
                .filter(|&k| moving[k as usize] || reach[positions[k as usize] as usize] <= radius)
                .collect();
            // The same robots within the same cells as the area before: the same search.
            if let Some((before, before_margin)) = &previous {
                let same_cells = !reach
                    .iter()
                    .any(|&d| d != u32::MAX && d > *before_margin && d <= margin);
                if *before == robots && same_cells {
                    continue;
                }
            }
            previous = Some((robots.clone(), margin));
            let mut local = grid.clone();
            for (c, &d) in reach.iter().enumerate() {
                if d == u32::MAX || d > margin {
                    local.set_blocked(c as Cell, true);
                }
            }
            for (k, &at) in positions.iter().enumerate() {
                let searched = robots.binary_search(&(k as u32)).is_ok();
                local.set_blocked(at, !searched);
            }
            let fields: Vec<Vec<u16>> = robots
                .iter()
                .map(|&k| {
                    let mut d = Vec::new();
                    crate::planning::distances_into(
                        &local,
                        targets[k as usize],
                        &mut d,
                        &mut queue,
                    );
                    d
                })
                .collect();
            let refs: Vec<&[u16]> = fields.iter().map(Vec::as_slice).collect();
            let start: Vec<Cell> = robots.iter().map(|&k| positions[k as usize]).collect();
            let goals: Vec<Cell> = robots.iter().map(|&k| targets[k as usize]).collect();
            let problem = Problem {
                grid: &local,
                targets: &goals,
                fields: &refs,
            };
            let budget = (WORK / robots.len().max(1)).max(MIN_NODES);
            let found = self.search.solve(&problem, &start, budget);
            if let Search::Found(configs) = found {
                let last = &configs[configs.len() - 1];
                // Reaching a target counts, not being unable to (walled in by the others).
                let arrivals = robots
                    .iter()
                    .zip(last)
                    .filter(|&(&k, &c)| {
                        let k = k as usize;
                        positions[k] != targets[k] && c == targets[k]
                    })
                    .count();
                // More robots home first, then fewer steps.
                let score = (std::cmp::Reverse(arrivals), configs.len());
                if arrivals > 0 && best.as_ref().is_none_or(|(s, _)| score < *s) {
                    best = Some((score, Plan { robots, configs }));
                }
                if arrivals == off.len() {
                    break; // everyone who can is home: no larger area is tried
                }
            }
        }
        match best {
            Some((_, plan)) => {
                self.plans += 1;
                self.since = t + plan.configs.len() as u32 - 1;
                Some(plan)
            }
            None => {
                self.since = t;
                self.wait = self.wait.saturating_mul(2);
                None
            }
        }
    }

    /// The bytes the last search held at its end (configurations, nodes, constraints).
    pub fn bytes(&self) -> usize {
        let s = &self.search;
        s.configs.capacity() * 4
            + s.nodes.capacity() * std::mem::size_of::<HNode>()
            + s.nodes
                .iter()
                .map(|h| (h.priorities.capacity() + h.order.capacity() + h.tree.capacity()) * 4)
                .sum::<usize>()
            + s.lnodes.capacity() * std::mem::size_of::<LNode>()
    }
}

/// What a search over joint configurations gave.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Search {
    /// The configurations from the start (first) to one where every robot that can reach its
    /// target stands on it (last); consecutive ones differ by one collision-free joint step.
    Found(Vec<Vec<Cell>>),
    /// No goal configuration within the budget.
    Exhausted,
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

/// One robot's choice in progress in the successor generator.
#[derive(Debug, Clone, Copy)]
struct Frame {
    robot: u32,
    start: u32,
    len: u32,
    idx: u32,
}

/// The search with its per-cell scratch arrays (kept between searches to spare allocations).
#[derive(Debug, Clone, Default)]
pub(crate) struct Lacam {
    occ_now: Vec<u32>,
    occ_next: Vec<u32>,
    touched: Vec<Cell>,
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
    stack: Vec<Frame>,
    cands: Vec<Cell>,
    cons: Vec<(u32, Cell)>,
    /// High-level nodes made by the last search.
    pub nodes_made: usize,
}

/// What one search reads: the map, the targets and each robot's distance field to its target
/// on the map (`u16::MAX`: unreachable).
pub(crate) struct Problem<'a> {
    pub grid: &'a Grid,
    pub targets: &'a [Cell],
    pub fields: &'a [&'a [u16]],
}

impl Problem<'_> {
    /// Whether robot `i` on `cell` counts as arrived: on its target, or unable to reach it.
    fn done(&self, i: usize, cell: Cell) -> bool {
        cell == self.targets[i] || self.fields[i][cell as usize] == u16::MAX
    }
}

impl Lacam {
    /// Search from `start` to a configuration where every robot of `problem` is done, trying
    /// at most `budget` low-level nodes.
    pub fn solve(&mut self, problem: &Problem, start: &[Cell], budget: usize) -> Search {
        let n = start.len();
        let cells = problem.grid.len();
        self.occ_now.clear();
        self.occ_now.resize(cells, NONE);
        self.occ_next.clear();
        self.occ_next.resize(cells, NONE);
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
                    f32::from(problem.fields[i][start[i] as usize]) / n as f32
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
            if !self.successor(problem, h, n) {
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
        let mut queue = std::collections::VecDeque::from([0u32]);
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
            for (r, &c) in from.iter().enumerate() {
                self.occ_now[c as usize] = r as u32;
            }
            let step = (i + 1..=last)
                .rev()
                .find(|&j| one_step(grid, from, &plan[j], &self.occ_now))
                .unwrap_or(i + 1);
            for &c in from {
                self.occ_now[c as usize] = NONE;
            }
            kept.push(step);
            i = step;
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
    fn successor(&mut self, problem: &Problem, h: u32, n: usize) -> bool {
        let hu = h as usize;
        self.next.clear();
        self.next.resize(n, UNDECIDED);
        for i in 0..n {
            self.occ_now[self.configs[hu * n + i] as usize] = i as u32;
        }
        let mut ok = true;
        for k in 0..self.cons.len() {
            let (i, v) = self.cons[k];
            let from = self.configs[hu * n + i as usize];
            let j = self.occ_now[v as usize];
            if self.occ_next[v as usize] != NONE
                || (j != NONE && j != i && self.next[j as usize] == from)
            {
                ok = false;
                break;
            }
            self.next[i as usize] = v;
            self.claim(v, i);
        }
        if ok {
            for k in 0..n {
                let r = self.nodes[hu].order[k];
                if self.next[r as usize] == UNDECIDED && !self.pibt(problem, h, n, r) {
                    ok = false;
                    break;
                }
            }
        }
        for i in 0..n {
            self.occ_now[self.configs[hu * n + i] as usize] = NONE;
        }
        for &c in &self.touched {
            self.occ_next[c as usize] = NONE;
        }
        self.touched.clear();
        ok
    }

    fn claim(&mut self, cell: Cell, robot: u32) {
        self.occ_next[cell as usize] = robot;
        self.touched.push(cell);
    }

    /// PIBT for robot `root` in its own turn, and every robot it asks to move (an explicit
    /// stack). Whether `root` found a cell.
    fn pibt(&mut self, problem: &Problem, h: u32, n: usize, root: u32) -> bool {
        let base = h as usize * n;
        self.push_frame(problem, h, base, root);
        let mut answer: Option<bool> = None;
        while let Some(&top) = self.stack.last() {
            let mut f = top;
            if answer.take() == Some(true) {
                self.stack.pop();
                self.cands.truncate(f.start as usize);
                answer = Some(true);
                continue;
            }
            let a = f.robot as usize;
            let here = self.configs[base + a];
            let mut ask = NONE;
            let mut result = None;
            while f.idx < f.len {
                let u = self.cands[(f.start + f.idx) as usize];
                f.idx += 1;
                if self.occ_next[u as usize] != NONE {
                    continue;
                }
                let k = self.occ_now[u as usize];
                if k != NONE && k != f.robot && self.next[k as usize] == here {
                    continue; // a swap
                }
                self.claim(u, f.robot);
                self.next[a] = u;
                if k == NONE || k == f.robot || self.next[k as usize] != UNDECIDED {
                    result = Some(true);
                } else {
                    ask = k;
                }
                break;
            }
            if result.is_none() && ask == NONE {
                // No cell left: it stays (over its asker's claim), and the asker tries on.
                self.claim(here, f.robot);
                self.next[a] = here;
                result = Some(false);
            }
            if let Some(last) = self.stack.last_mut() {
                *last = f;
            }
            match result {
                Some(ok) => {
                    self.stack.pop();
                    self.cands.truncate(f.start as usize);
                    answer = Some(ok);
                }
                None => self.push_frame(problem, h, base, ask),
            }
        }
        answer == Some(true)
    }

    /// Put `robot` on the stack with its candidates: its cell and passable neighbours, nearest
    /// to its target first.
    fn push_frame(&mut self, problem: &Problem, h: u32, base: usize, robot: u32) {
        let start = self.cands.len();
        let c = self.configs[base + robot as usize];
        self.cands.push(c);
        self.cands.extend(problem.grid.passable_neighbours(c));
        let dist = problem.fields[robot as usize];
        self.cands[start..].sort_unstable_by_key(|&v| (dist[v as usize], tie(h, robot, v)));
        self.stack.push(Frame {
            robot,
            start: start as u32,
            len: (self.cands.len() - start) as u32,
            idx: 0,
        });
    }
}

/// The connected area of every passable cell of `grid` (numbered from 0; `u32::MAX`: an
/// obstacle).
fn components(grid: &Grid, queue: &mut Vec<Cell>) -> Vec<u32> {
    let mut area = vec![u32::MAX; grid.len()];
    let mut next = 0;
    for c in 0..grid.len() as Cell {
        if area[c as usize] != u32::MAX || !grid.is_passable(c) {
            continue;
        }
        area[c as usize] = next;
        queue.clear();
        queue.push(c);
        let mut head = 0;
        while head < queue.len() {
            let u = queue[head];
            head += 1;
            for v in grid.passable_neighbours(u) {
                if area[v as usize] == u32::MAX {
                    area[v as usize] = next;
                    queue.push(v);
                }
            }
        }
        next += 1;
    }
    area
}

/// Whether `to` is one legal joint step from `from` (`occ[c]`: the robot on cell `c` in
/// `from`): every robot stays or moves to a neighbour, and no two exchange cells. `to` is a
/// configuration (no two robots on one cell).
fn one_step(grid: &Grid, from: &[Cell], to: &[Cell], occ: &[u32]) -> bool {
    from.iter()
        .zip(to)
        .all(|(&a, &b)| a == b || grid.is_unit_move(a, b))
        && from.iter().zip(to).enumerate().all(|(r, (&a, &b))| {
            let k = occ[b as usize];
            a == b || k == NONE || k as usize == r || to[k as usize] != a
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

    fn fields(g: &Grid, targets: &[Cell]) -> Vec<Vec<u16>> {
        targets
            .iter()
            .map(|&t| {
                let (mut d, mut q) = (Vec::<u16>::new(), Vec::new());
                crate::planning::distances_into(g, t, &mut d, &mut q);
                d
            })
            .collect()
    }

    /// Solve and check the plan on its own: it starts at `start`, every step is a legal,
    /// collision-free joint move, and it ends with everyone done.
    fn solve(g: &Grid, start: &[Cell], targets: &[Cell], budget: usize) -> Option<usize> {
        let f = fields(g, targets);
        let refs: Vec<&[u16]> = f.iter().map(Vec::as_slice).collect();
        let problem = Problem {
            grid: g,
            targets,
            fields: &refs,
        };
        let mut lacam = Lacam::default();
        match lacam.solve(&problem, start, budget) {
            Search::Exhausted => None,
            Search::Found(plan) => {
                assert_eq!(plan[0], start);
                for w in plan.windows(2) {
                    assert_eq!(executed_collisions(&w[0], &w[1]), 0, "{w:?}");
                    for (&a, &b) in w[0].iter().zip(&w[1]) {
                        assert!(g.is_passable(b) && g.is_unit_move(a, b), "{a} → {b}");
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
    fn dense_random_crowds_are_solved() {
        use rand::{Rng, SeedableRng};
        // 8×8 open grid with 10 % walls, 40 % of the free cells occupied.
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
            assert!(
                solve(&g, &start, &targets, 200_000).is_some(),
                "seed {seed}: {n} robots"
            );
        }
    }

    #[test]
    fn no_search_where_no_robot_off_its_target_can_reach_it() {
        // Robot 0's target is walled off; robot 1 stands on its own.
        let g = grid_of(&["..#.", "..#."]);
        let mut esc = Escape::default();
        assert!(
            !esc.stalled(8, 1, 2, 0),
            "one robot newly on its target: progress"
        );
        assert!(!esc.stalled(39, 1, 2, 0));
        assert!(esc.stalled(40, 1, 2, 0), "32 steps without progress");
        let none = esc.search(40, &g, &[0, 4], &[3, 4], &[false, false]);
        assert_eq!((none, esc.searches, esc.plans), (None, 0, 0));
        // Not again before twice the wait, then a reachable target is searched and planned.
        assert!(!esc.stalled(40 + STALL_STEPS, 1, 2, 0));
        assert!(esc.stalled(40 + 2 * STALL_STEPS, 1, 2, 0));
        let plan = esc
            .search(104, &g, &[0, 4], &[1, 4], &[false, false])
            .expect("a plan");
        assert_eq!((esc.searches, esc.plans), (1, 1));
        assert_eq!(plan.robots, vec![0, 1]);
        assert_eq!(plan.configs.first(), Some(&vec![0, 4]));
        assert_eq!(plan.configs.last(), Some(&vec![1, 4]));
        // No new search while the plan runs: the watch counts from its end.
        assert_eq!(esc.since, 104 + plan.configs.len() as u32 - 1);
    }

    #[test]
    fn the_same_problem_gives_the_same_plan() {
        let g = grid_of(&["......", ".#..#.", "......"]);
        let start = [0, 5, 12, 17];
        let targets = [17, 12, 5, 0];
        let f = fields(&g, &targets);
        let refs: Vec<&[u16]> = f.iter().map(Vec::as_slice).collect();
        let problem = Problem {
            grid: &g,
            targets: &targets,
            fields: &refs,
        };
        let mut a = Lacam::default();
        let first = a.solve(&problem, &start, 10_000);
        assert!(matches!(first, Search::Found(_)));
        assert_eq!(a.solve(&problem, &start, 10_000), first, "scratch reused");
        assert_eq!(Lacam::default().solve(&problem, &start, 10_000), first);
    }
}
