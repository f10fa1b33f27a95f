//! Quickstart: a MovingAI benchmark map and scenario, half of the map's walls dynamic, stepped
//! one step at a time; each step prints the time, the obstacles that changed, the collisions
//! found and resolved, and where the first robots stand; the end prints the run's totals and
//! checks the executed motion with the independent validator.
//!
//! `cargo run -p rhoplan --example quickstart [MAP SCEN [ROBOTS]]` (default: the
//! `random-32-32-10` map and scenario of `tests/data/maps/`, 30 robots).

use std::error::Error;
use std::path::PathBuf;

use rhoplan::prelude::*;
use rhoplan::{check_scen, parse_movingai_map, parse_scen};

fn main() -> Result<(), Box<dyn Error>> {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/maps");
    let mut args = std::env::args().skip(1);
    let map_file = args
        .next()
        .map_or_else(|| data.join("random-32-32-10.map"), PathBuf::from);
    let scen_file = args
        .next()
        .map_or_else(|| data.join("random-32-32-10-random-1.scen"), PathBuf::from);
    let robots: usize = args.next().map_or(Ok(30), |s| s.parse())?;

    // The map and the scenario: the library reads text; files are the caller's business.
    let grid = parse_movingai_map(
        &std::fs::read_to_string(&map_file)?,
        rhoplan::map::DEFAULT_MAX_CELLS,
    )?;
    let entries = parse_scen(&std::fs::read_to_string(&scen_file)?)?;
    check_scen(&entries, &grid)?;
    let pairs: Vec<(Position, Position)> = entries
        .iter()
        .take(robots)
        .map(|e| (e.start, e.goal))
        .collect();

    // The paper's settings (Config::default is its Table I), on this map: half of its walls
    // dynamic, 1 % of them changing per step, the adaptive range ρ.
    let config = Settings {
        robots: pairs.len(),
        steps: 120,
        dynamic_share: 50.0,
        change_rate: 1.0,
        ..Settings::default()
    }
    .config()
    .unwrap();
    let scenario = Scenario::from_map(grid, &config, Some(&pairs))?;
    let mut sim = Simulation::new(&config, scenario)?.with_trace();

    println!(
        "{}: {}×{}, {} robots, policy {}",
        map_file.display(),
        sim.grid().width(),
        sim.grid().height(),
        config.scenario.robots,
        config.range_policy()
    );
    for _ in 0..config.scenario.steps {
        let m = sim.step();
        let first: Vec<String> = sim
            .positions()
            .iter()
            .take(3)
            .map(|&c| {
                let p = sim.grid().position(c);
                format!("({}, {})", p.x, p.y)
            })
            .collect();
        if m.t % 10 == 0 || m.t == 1 {
            println!(
                "t = {:3}: {:2} obstacles changed, {:2} collisions found, cs = {:2}, {:2} arrived; robots 0-2 at {}",
                m.t,
                m.changed_obstacles,
                m.collisions_found,
                m.cs,
                m.arrived,
                first.join(" ")
            );
        }
    }
    let outcome = sim.finish();
    let totals = &outcome.metrics;
    println!(
        "after {} steps: {} of {} robots arrived, cs = {}, cf = {}, executed collisions = {}",
        totals.steps,
        totals.arrived,
        totals.robots,
        totals.cs,
        totals.cf,
        totals.executed_collisions
    );
    let report = validate(outcome.trace.as_ref().ok_or("no trace was recorded")?);
    println!("validator: {report}");
    if !report.is_valid() {
        return Err("the executed motion broke a rule".into());
    }
    Ok(())
}
