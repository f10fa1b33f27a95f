//! One step of the model, as six calls in the order of the paper's Fig. 3.

use std::time::Instant;

use super::replanning::{Mode, ReplanJob, Replanned};
use super::{frees_partners, replanning, Simulation};
use crate::config::MotionSettings;
use crate::environment::MapChange;
use crate::metrics::StepMetrics;
use crate::motion::executed_collisions;
use crate::path::Path;
use crate::range::Range;

/// The robots the motion check stopped at a step.
pub(super) struct Stopped {
    /// Held by the motion-control safety check, or stopped by the motion layer.
    pub held: Vec<u32>,
    /// Moved by the motion layer to another cell than their path's next.
    pub diverted: Vec<u32>,
    /// Refused by an obstacle they did not know of (a surprise).
    pub surprised: Vec<u32>,
}

impl Simulation {
    /// One simulation step t = now + 1.
    pub fn step(&mut self) -> crate::metrics::StepMetrics {
        let mut m = StepMetrics {
            t: self.now + 1,
            ..StepMetrics::default()
        };
        let change = self.change_environment(&mut m);
        self.analyse(&change, &mut m);
        self.replan_blocked(&change, &mut m);
        self.search_and_avoid(&mut m);
        let stopped = self.check_motion(&mut m);
        self.advance(&change, &stopped, m)
    }

    /// 1. The environment changes: ω % of the dynamic obstacles, never onto a robot or a
    ///    target; or the obstacles revealed from outside since the last step.
    fn change_environment(&mut self, m: &mut StepMetrics) -> MapChange {
        let changing = Instant::now();
        let forbidden = &mut self.buffers.forbidden;
        for &c in &self.positions {
            forbidden[c as usize] = true;
        }
        let mut change = self
            .environment
            .step(&mut self.grid, forbidden, &mut self.dynamics);
        // The joint layer tells obstacles that moved from walls found (they may leave).
        if let Some(joint) = &mut self.joint {
            if !change.added.is_empty() || !change.removed.is_empty() || !self.revealed.is_empty() {
                joint.obstacles_changed(&self.grid, &change, &self.revealed);
            }
        }
        // Obstacles revealed from outside since the last step (on the map already).
        if !self.revealed.is_empty() {
            change.added.append(&mut self.revealed);
            change.added.sort_unstable();
        }
        for &c in &self.positions {
            forbidden[c as usize] = false;
        }
        for &g in &self.targets {
            forbidden[g as usize] = true;
        }
        m.changed_obstacles = change.added.len() as u32;
        self.timings.environment_seconds += changing.elapsed().as_secs_f64();
        if !change.added.is_empty() || !change.removed.is_empty() {
            let changed = || change.added.iter().chain(&change.removed).copied();
            if let Some(pibt) = &mut self.pibt {
                pibt.map_changed(changed());
            }
        }
        change
    }

    /// 2. Environment analysis: ω̂ from the difference; with limited visibility each robot
    ///    observes its surroundings, its group shares, and it estimates ω̂ itself.
    fn analyse(&mut self, change: &MapChange, m: &mut StepMetrics) {
        let dynamic = self.environment.dynamic_count();
        m.omega_hat = self.analysis.observe(change, dynamic);
        if let Some(kn) = &mut self.knowledge {
            kn.observe(m.t, &self.grid, &self.positions, &change.added, dynamic);
            m.omega_hat = kn.mean_omega_hat();
        }
    }

    /// 3. Replanning of the robots whose remaining path is blocked, retries of the robots
    ///    without a path, and the first plans of new tasks. A replan voids the robot's
    ///    resolutions.
    fn replan_blocked(&mut self, change: &MapChange, m: &mut StepMetrics) {
        if self.joint.is_some() {
            return self.plan_jointly(change, m);
        }
        let planning = Instant::now();
        let now = self.now;
        let n = self.positions.len();
        let mut replanned = std::mem::take(&mut self.buffers.replanned);
        replanned.clear();
        let knowledge = self.knowledge.as_ref();
        let grid = &self.grid;
        let maps = |k: u32| knowledge.map_or(grid, |kn| kn.belief(k as usize));
        let replan = replanning(&self.config);
        if knowledge.is_some() || replan.horizon.is_some() {
            // Beliefs change by observation too, and a horizon counts old obstacles that come
            // near: each path's next steps (all of them, or the horizon's) against its map.
            let steps = replan.horizon.map_or(usize::MAX, |h| h as usize);
            let index = self.search.index();
            replanned.extend((0..n as u32).filter(|&k| {
                let map = maps(k);
                index.path(k).crosses(now, steps, |c| map.is_blocked(c))
            }));
        } else if !change.added.is_empty() {
            self.search
                .index()
                .robots_crossing(&change.added, now, &mut replanned);
        }
        m.replans = replanned.len() as u32;
        let headings = self.turning.as_ref().map(|t| t.headings.as_slice());
        let heading_of = |k: usize| headings.map(|h| h[k]);
        let robots = &mut self.robots;
        let mut jobs = std::mem::take(&mut self.buffers.jobs);
        jobs.clear();
        jobs.extend(replanned.iter().map(|&k| {
            let i = k as usize;
            let old = self.search.index().path(k).remaining(now);
            let repairable = !robots.no_path[i] && old.last() == Some(&self.targets[i]);
            let until = robots.planned_end[i].max(now) + replan.rule.slack();
            ReplanJob {
                robot: k,
                from: self.positions[i],
                heading: heading_of(i),
                repair_until: repairable.then_some(until),
            }
        }));
        for k in 0..n {
            let waiting = robots.no_path[k] || robots.new_task[k];
            robots.new_task[k] = false;
            if waiting && replanned.binary_search(&(k as u32)).is_err() {
                jobs.push(ReplanJob {
                    robot: k as u32,
                    from: self.positions[k],
                    heading: heading_of(k),
                    repair_until: None,
                });
            }
        }
        jobs.sort_unstable();
        let mode = Mode {
            how: replan.rule.how(),
            horizon: replan.horizon,
        };
        let results = self.plan_jobs(&jobs, mode);
        let robots = &mut self.robots;
        for (job, result) in jobs.iter().zip(results) {
            let k = job.robot as usize;
            let path = match result {
                Replanned::Planned(cells) => {
                    robots.no_path[k] = false;
                    robots.planned_end[k] = now + cells.len() as u32 - 1;
                    if robots.task_unmeasured[k] {
                        robots.task_unmeasured[k] = false;
                        self.task_tally.distance_sum += cells.len() as u64 - 1;
                        self.task_tally.measured += 1;
                    }
                    Path::new(now, cells)
                }
                Replanned::Repaired(cells) => {
                    robots.no_path[k] = false;
                    Path::new(now, cells)
                }
                Replanned::NoPath => {
                    robots.no_path[k] = true;
                    m.no_path += 1;
                    Path::stay(now, job.from)
                }
            };
            robots.slots.void(job.robot, frees_partners(&self.config));
            self.search.set_path(job.robot, path);
            robots.dirty[k] = true;
        }
        self.buffers.jobs = jobs;
        self.buffers.replanned = replanned;
        self.timings.planning_seconds += planning.elapsed().as_secs_f64();
    }

    /// 3'. With `motion = "joint"`, instead of the replanning: the joint plan brought up to
    ///     date ([`crate::motion::joint`]: repairs by SIPP, the window's newly covered times,
    ///     refinement, LaCAM where robots stall); the paths it changed become the robots'.
    fn plan_jointly(&mut self, change: &MapChange, m: &mut StepMetrics) {
        let planning = Instant::now();
        // The layer tells only the robots it plans again; where the map changed, any robot's
        // way may have opened or closed: each is read from the map as it is.
        let moved = !change.added.is_empty() || !change.removed.is_empty();
        let joined = moved.then(|| self.ways_home());
        let Some(joint) = &mut self.joint else {
            return;
        };
        let now = self.now;
        let c = &self.config;
        let MotionSettings::Joint(layer) = &c.motion else {
            return;
        };
        let window = layer.window.steps(m.omega_hat, c.environment.change_rate);
        self.avoid_after = window.map_or(u32::MAX, |w| now.saturating_add(w));
        let settings = crate::motion::joint::JointStep {
            window,
            refine: layer.refine,
            obstacle_stay: crate::motion::joint::obstacle_stay(m.omega_hat),
        };
        let (searches, plans) = (joint.stats.searches, joint.stats.plans);
        let mut changed = std::mem::take(&mut self.buffers.replanned);
        joint.plan(
            &self.grid,
            now,
            &self.positions,
            &change.added,
            &settings,
            &mut changed,
        );
        let robots = &mut self.robots;
        let mut kept = 0;
        for j in 0..changed.len() {
            let k = changed[j];
            let i = k as usize;
            let path = joint.path_of(&self.grid, i, now, self.positions[i]);
            robots.no_path[i] = joint.cut_off(&self.grid, i);
            // A path the refinement tried and put back, or planned again as it was.
            let current = self.search.index().path(k);
            if current.at(now) == self.positions[i]
                && path.remaining(now) == current.remaining(now)
                && path.end().max(now) == current.end().max(now)
            {
                continue;
            }
            changed[kept] = k;
            kept += 1;
            if robots.task_unmeasured[i] && !robots.no_path[i] {
                robots.task_unmeasured[i] = false;
                self.task_tally.distance_sum += u64::from(joint.distance(&self.grid, i));
                self.task_tally.measured += 1;
            }
            robots.slots.void(k, frees_partners(c));
            self.search.set_path(k, path);
            robots.dirty[i] = true;
        }
        changed.truncate(kept);
        robots.new_task.fill(false);
        m.replans = changed.len() as u32;
        if let Some(joined) = joined {
            for (flag, &joined) in robots.no_path.iter_mut().zip(&joined) {
                *flag = !joined;
            }
        }
        m.no_path = robots.no_path.iter().filter(|&&b| b).count() as u32;
        self.totals.lacam_searches += joint.stats.searches - searches;
        self.totals.lacam_plans += joint.stats.plans - plans;
        self.totals.joint_repairs = joint.stats.repairs;
        self.totals.joint_rejoined = joint.stats.rejoined;
        self.buffers.replanned = changed;
        self.timings.planning_seconds += planning.elapsed().as_secs_f64();
    }

    /// 4. Collision search of the changed paths (cf), then avoidance within each robot's range
    ///    (cs); with resolution off (stage 1), the predictions are observed instead.
    fn search_and_avoid(&mut self, m: &mut StepMetrics) {
        let now = self.now;
        let n = self.positions.len();
        let c = &self.config;
        for k in 0..n {
            let omega_hat = self
                .knowledge
                .as_ref()
                .map_or(m.omega_hat, |kn| kn.omega_hat(k));
            self.robots.ranges[k] = c.avoidance.as_ref().map_or(Range::Unlimited, |a| {
                a.range.range(omega_hat, c.environment.change_rate)
            });
        }
        let searching = Instant::now();
        self.search.forget_past(now);
        if self.config.search.bounded {
            // Every range ends by a window's end: the search covers that far (and a step
            // more than now, so a run going on since now is never taken for a new one).
            let until = self.latest_horizon(now).max(now + 2);
            if let Some(h) = self.config.search.index_horizon {
                // The index always reaches past what the search covers.
                self.search.extend_index(until.max(now + h) + 1);
            }
            self.search.advance(now, until);
        }
        let mut dirty = std::mem::take(&mut self.buffers.dirty);
        dirty.clear();
        for k in 0..n {
            if self.robots.dirty[k] {
                dirty.push(k as u32);
                self.robots.dirty[k] = false;
            }
        }
        m.cf += dirty.len() as u32;
        self.search.search_all(&dirty, now);
        self.buffers.dirty = dirty;
        self.timings.search_seconds += searching.elapsed().as_secs_f64();
        let mut found = std::mem::take(&mut self.buffers.found);
        found.clear();
        found.extend(
            self.search
                .known()
                .iter()
                .filter(|c| self.knows(c))
                .copied(),
        );
        m.collisions_found = found.len() as u32;
        m.collisions_repeated = found
            .iter()
            .filter(|c| self.previous_found.binary_search(c).is_ok())
            .count() as u32;
        self.buffers.found = found;
        self.robots.slots.advance(now, &self.robots.ranges);
        if self.config.avoidance.is_some() {
            self.avoid(now, m);
        } else {
            let known = self.search.known();
            self.research
                .predict(now, known, self.knowledge.as_ref(), &mut self.totals);
        }
    }

    /// 5. The motion check: the real map refuses a move into an obstacle the robot did not
    ///    know of (a surprise: it waits, learns the cell, and replans at the next step); then
    ///    motion control, the one-step safety check, holds robots that would still meet.
    fn check_motion(&mut self, m: &mut StepMetrics) -> Stopped {
        let (now, t) = (self.now, m.t);
        let next = &mut self.buffers.next;
        let mut surprised = Vec::new();
        for (k, cell) in next.iter_mut().enumerate() {
            *cell = self.search.index().position(k as u32, t);
            if self.grid.is_blocked(*cell) {
                if let Some(kn) = &mut self.knowledge {
                    kn.bump(k, *cell, t);
                }
                *cell = self.positions[k];
                let mut path = self.search.index().path(k as u32).clone();
                path.wait_at(now);
                self.search.set_path(k as u32, path);
                self.robots.dirty[k] = true;
                surprised.push(k as u32);
            }
        }
        m.surprises = surprised.len() as u32;
        let mut diverted = Vec::new();
        let held = if self.pibt.is_some() {
            let (stopped, moved) = self.move_by_pibt(now, t);
            diverted = moved;
            stopped
        } else if self.config.avoidance.is_some() {
            let held = self.motion.check(&self.grid, &self.positions, next);
            for &k in &held {
                let mut path = self.search.index().path(k).clone();
                path.wait_at(now);
                self.search.set_path(k, path);
                self.robots.dirty[k as usize] = true;
            }
            held
        } else {
            Vec::new()
        };
        let mut held = held;
        let stayed = self.execute_turns(m);
        if !stayed.is_empty() {
            // A robot that stayed for a turn did not go where the motion layer sent it.
            diverted.retain(|k| stayed.binary_search_by_key(k, |s| s.0).is_err());
            held.extend(stayed.iter().filter(|s| !s.1).map(|s| s.0));
            held.sort_unstable();
            held.dedup();
        }
        m.safety_waits = held.len() as u32;
        m.diversions = diverted.len() as u32;
        Stopped {
            held,
            diverted,
            surprised,
        }
    }

    /// 5'. With `motion = "pibt"`, the motion layer instead of the safety check: every robot's
    ///     next cell by priority inheritance with backtracking ([`crate::motion::pibt`]), its
    ///     path's next cell first. A robot the layer stops waits on its path; one it moves
    ///     elsewhere gets a new path from that cell (a full search on its map). Returns the
    ///     robots stopped (the step's safety waits) and the robots moved elsewhere (its
    ///     diversions). With `motion = "lacam"`, `escape_stall` first.
    fn move_by_pibt(&mut self, now: u32, t: u32) -> (Vec<u32>, Vec<u32>) {
        self.escape_stall(now, t);
        let Some(pibt) = &mut self.pibt else {
            return (Vec::new(), Vec::new());
        };
        let next = &mut self.buffers.next;
        let preferred = &mut self.buffers.preferred;
        preferred.clear();
        preferred.extend_from_slice(next);
        pibt.choose(
            &self.grid,
            t,
            &self.positions,
            preferred,
            &self.targets,
            next,
        );
        let (mut stopped, mut diverted) = (Vec::new(), Vec::new());
        let mut jobs = std::mem::take(&mut self.buffers.jobs);
        jobs.clear();
        for k in 0..next.len() {
            if next[k] == preferred[k] {
                continue;
            }
            if next[k] == self.positions[k] {
                stopped.push(k as u32);
                let mut path = self.search.index().path(k as u32).clone();
                path.wait_at(now);
                self.search.set_path(k as u32, path);
                self.robots.dirty[k] = true;
            } else if let Some(joint) = &mut self.joint {
                // The joint layer plans it again at the next step, from its new cell.
                diverted.push(k as u32);
                let path = Path::new(now, vec![self.positions[k], next[k]]);
                self.search.set_path(k as u32, path);
                self.robots.dirty[k] = true;
                joint.touch(k);
            } else {
                diverted.push(k as u32);
                // With turns: facing the way it drove there.
                let heading = self.turning.as_ref().map(|t| {
                    crate::turning::Heading::between(&self.grid, self.positions[k], next[k])
                        .unwrap_or(t.headings[k])
                });
                jobs.push(ReplanJob {
                    robot: k as u32,
                    from: next[k],
                    heading,
                    repair_until: None,
                });
            }
            if next[k] == self.positions[k] {
                if let Some(joint) = &mut self.joint {
                    joint.touch(k);
                }
            }
        }
        if !jobs.is_empty() {
            let planning = Instant::now();
            let results = self.plan_jobs(&jobs, Mode::FULL);
            let robots = &mut self.robots;
            for (job, result) in jobs.iter().zip(results) {
                let k = job.robot as usize;
                // The new path: here now, the chosen cell at t, then the search's path from it.
                let mut cells = vec![self.positions[k]];
                match result {
                    Replanned::Planned(found) | Replanned::Repaired(found) => {
                        robots.no_path[k] = false;
                        robots.planned_end[k] = now + found.len() as u32;
                        cells.extend(found);
                    }
                    Replanned::NoPath => {
                        robots.no_path[k] = true;
                        cells.push(job.from);
                    }
                }
                robots.slots.void(job.robot, frees_partners(&self.config));
                self.search.set_path(job.robot, Path::new(now, cells));
                robots.dirty[k] = true;
            }
            self.timings.planning_seconds += planning.elapsed().as_secs_f64();
        }
        self.buffers.jobs = jobs;
        (stopped, diverted)
    }

    /// 5'a. With `motion = "lacam"`, before PIBT: where the crowd has stalled, LaCAM's search
    ///      ([`crate::motion::lacam`]); its plan becomes the paths of the robots it searched,
    ///      and so their next cells.
    fn escape_stall(&mut self, now: u32, t: u32) {
        let Some(esc) = &mut self.escape else {
            return;
        };
        let n = self.positions.len();
        let on = (0..n)
            .filter(|&k| self.positions[k] == self.targets[k])
            .count();
        if !esc.stalled(t, on, n, self.totals.tasks_finished) {
            return;
        }
        let searching = Instant::now();
        let index = self.search.index();
        let moving: Vec<bool> = (0..n)
            .map(|k| {
                let at = self.positions[k];
                index.path(k as u32).remaining(now).iter().any(|&c| c != at)
            })
            .collect();
        let plan = esc.search(t, &self.grid, &self.positions, &self.targets, &moving);
        self.totals.lacam_searches = esc.searches;
        self.totals.lacam_plans = esc.plans;
        if let Some(plan) = plan {
            let robots = &mut self.robots;
            let end = now + plan.configs.len() as u32 - 1;
            for (i, &k) in plan.robots.iter().enumerate() {
                let cells: Vec<_> = plan.configs.iter().map(|q| q[i]).collect();
                let r = k as usize;
                robots.no_path[r] = cells[cells.len() - 1] != self.targets[r];
                robots.planned_end[r] = end;
                robots.slots.void(k, frees_partners(&self.config));
                robots.dirty[r] = true;
                self.buffers.next[r] = cells[1];
                self.search.set_path(k, Path::new(now, cells));
            }
        }
        self.timings.planning_seconds += searching.elapsed().as_secs_f64();
    }

    /// 6. The moves: every robot moves one cell along its path (or waits); arrivals, with
    ///    lifelong tasks the next tasks, the step's metrics and its trace.
    fn advance(
        &mut self,
        change: &MapChange,
        stopped: &Stopped,
        mut m: StepMetrics,
    ) -> StepMetrics {
        let t = m.t;
        let next = &self.buffers.next;
        m.executed_collisions = executed_collisions(&self.positions, next) as u32;
        if self.config.avoidance.is_none() {
            self.research
                .realize(t, &self.positions, next, &mut self.totals);
        }
        let arrived_at = &mut self.robots.arrived_at;
        for (k, arrived) in arrived_at.iter_mut().enumerate() {
            if next[k] != self.positions[k] {
                m.moves += 1;
            }
            if next[k] == self.targets[k] {
                if arrived.is_none() {
                    *arrived = Some(t);
                    m.arrivals += 1;
                }
            } else {
                *arrived = None;
            }
        }
        std::mem::swap(&mut self.positions, &mut self.buffers.next);
        self.turn_headings();
        self.now = t;
        for (k, p) in self.robots.progress.iter_mut().enumerate() {
            let d = self.grid.manhattan(self.positions[k], self.targets[k]);
            if d < p.0 {
                *p = (d, t);
            }
        }
        self.next_tasks(&mut m);
        m.arrived = self
            .robots
            .arrived_at
            .iter()
            .filter(|a| a.is_some())
            .count() as u32;
        if self.trace.is_some() {
            self.record(&m, change, stopped);
        }
        std::mem::swap(&mut self.previous_found, &mut self.buffers.found);
        self.totals.add_step(&m);
        self.per_step.push(m.clone());
        m
    }

    /// With lifelong tasks, after the moves: every robot on its target has finished its task
    /// and gets the next target from the task stream (in robot order); it is planned at the
    /// next step's replanning. A robot the stream has no cell for keeps its target and asks
    /// again at the next step.
    fn next_tasks(&mut self, m: &mut StepMetrics) {
        self.buffers.finished.clear();
        if self.tasks.is_none() {
            return;
        }
        for k in 0..self.positions.len() {
            let at = self.positions[k];
            if at != self.targets[k] {
                continue;
            }
            let stream = self.tasks.as_mut();
            let next = stream.and_then(|t| t.next(&self.grid, &self.buffers.forbidden, at));
            let Some(next) = next else {
                continue;
            };
            self.take_task(k, next, m.t);
            self.buffers.finished.push((k as u32, next));
            m.tasks_finished += 1;
        }
    }

    /// Robot `k`, on its target (its task finished at time `t`), takes `next` as its target:
    /// the next step's replanning plans it there.
    pub(super) fn take_task(&mut self, k: usize, next: crate::map::Cell, t: u32) {
        let forbidden = &mut self.buffers.forbidden;
        forbidden[self.positions[k] as usize] = false;
        forbidden[next as usize] = true;
        self.targets[k] = next;
        self.robots.progress[k] = (u32::MAX, t);
        if let Some(joint) = &mut self.joint {
            joint.set_target(k, next);
        }
        self.robots.arrived_at[k] = None;
        self.robots.new_task[k] = true;
        self.robots.task_unmeasured[k] = true;
    }
}
