//! Export for other tools: Kei18's mapf-visualizer and MovingAI `.map` files.
//!
//! mapf-visualizer reads a map (MovingAI `.map`) and a plan file of one line per time step,
//! `t:(x,y),(x,y),…,` with every robot's cell in robot order, each `(x,y)` followed by a comma
//! (its parser matches `\((\d+),(\d+),?…\),` and skips lines without `:(`); x is the column and
//! y the row, origin top-left, as in the trace. It draws a static map, and it takes a robot
//! standing on an obstacle cell of that map for an error, so the map written with the plan is
//! the *static* map: the cells that are obstacles at every step of the run (no robot ever
//! stands there). The moving obstacles are not shown by mapf-visualizer.

use std::fmt::Write;

use anyhow::{bail, Context, Result};
use rhoplan::map::formats::write_movingai_map;
use rhoplan::map::Grid;
use rhoplan::trace::Trace;

use super::scene::Replay;

/// The plan file of mapf-visualizer: line t holds every robot's cell at step t, t = 0…T.
pub fn mapf_visualizer_plan(trace: &Trace) -> Result<String> {
    if trace.robots.is_empty() {
        bail!("the trace has no robots: mapf-visualizer needs at least one");
    }
    let n = trace.robots.len();
    let mut out = String::with_capacity((trace.steps.len() + 1) * (n * 9 + 6));
    let starts = trace.robots.iter().map(|r| r.start);
    let rows = std::iter::once(starts.collect::<Vec<_>>())
        .chain(trace.steps.iter().map(|s| s.positions.clone()));
    for (t, cells) in rows.enumerate() {
        // Writing to a String cannot fail.
        let _ = write!(out, "{t}:");
        for c in cells {
            let _ = write!(out, "({},{}),", c[0], c[1]);
        }
        out.push('\n');
    }
    Ok(out)
}

fn grid_of(trace: &Trace, blocked: impl Fn(usize) -> bool) -> Result<String> {
    let mut grid = Grid::new(u64::from(trace.width), u64::from(trace.height))
        .context("cannot make the map")?;
    for cell in 0..grid.len() {
        if blocked(cell) {
            grid.set_blocked(cell as u32, true);
        }
    }
    Ok(write_movingai_map(&grid))
}

/// The map at step `t` as MovingAI `.map` text.
pub fn map_at(trace: &Trace, t: usize) -> Result<String> {
    let mut replay = Replay::new(trace);
    replay.seek(t);
    let blocked = replay.blocked().to_vec();
    grid_of(trace, |c| blocked[c])
}

/// The static map as MovingAI `.map` text: the cells that are obstacles at every step.
pub fn static_map(trace: &Trace) -> Result<String> {
    let mut replay = Replay::new(trace);
    let mut always = replay.blocked().to_vec();
    for t in 1..=trace.steps.len() {
        replay.seek(t);
        for (a, b) in always.iter_mut().zip(replay.blocked()) {
            *a &= *b;
        }
    }
    grid_of(trace, |c| always[c])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::display::scene::tests::small;

    #[test]
    fn plan_has_a_line_per_step_with_trailing_commas() {
        let plan = mapf_visualizer_plan(&small()).unwrap();
        assert_eq!(plan, "0:(0,0),(5,0),\n1:(1,0),(5,1),\n2:(2,0),(5,2),\n");
    }

    #[test]
    fn static_map_keeps_only_the_cells_blocked_throughout() {
        let t = small();
        let m = static_map(&t).unwrap();
        assert_eq!(
            m,
            "type octile\nheight 5\nwidth 6\nmap\n......\n.@....\n......\n......\n......\n"
        );
        let m = map_at(&t, 1).unwrap();
        assert!(m.contains("\n.@....\n..@...\n"), "{m}");
    }
}
