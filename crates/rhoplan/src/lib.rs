//! rhoplan: collision-free path planning of a group of robots on a grid map whose obstacles
//! keep moving, with the adaptive collision-avoidance range ρ.
//!
//! # Start here
//!
//! A [`Settings`] holds every setting as a flat key (its defaults are the paper's Table I),
//! and [`Settings::resolve`] turns it into a [`Config`], the same settings by the stage of the
//! step that reads them, with the keys the others make moot; a [`Scenario`] is
//! a map with the robots' starts and targets ([`Scenario::generate`] from the config's seed,
//! or [`Scenario::from_map`] for a MovingAI map read with [`parse_movingai_map`] and
//! [`parse_scen`]); a [`Simulation`] steps it ([`Simulation::step`] returns the step's
//! [`StepMetrics`]) or runs it to the end ([`Simulation::run`] gives a [`RunOutcome`]). A run
//! recorded with [`Simulation::with_trace`] gives a [`Trace`], which [`validate`] checks on
//! its own. `use rhoplan::prelude::*;` brings these names in; `examples/quickstart.rs` steps a
//! MovingAI scenario one step at a time.
//!
//! ```
//! use rhoplan::prelude::*;
//! let settings = Settings { robots: 10, steps: 30, policy: RangePolicy::Fixed(1), ..Settings::default() };
//! let config = settings.config()?; // the flat keys by stage, checked
//! let outcome = Simulation::new(&config, Scenario::generate(&config)?)?.with_trace().run();
//! assert_eq!(outcome.metrics.executed_collisions, 0);
//! assert!(validate(&outcome.trace.unwrap()).is_valid());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # The paper's modules
//!
//! One module per concept of the paper "Collision-Free Path Planning Algorithm for Group of
//! Robots in Spatio-Situational Uncertainty", in the order data flows through a step:
//!
//! - [`map`]: the map E (and [`map::formats`]: MovingAI `.map`/`.scen` and plain text grids);
//! - [`scenario`]: map, starts and targets from one seed;
//! - [`environment`]: the dynamic environment change module, ω % of obstacles per step;
//! - [`analysis`]: the environmental analysis module, the map difference and the estimate ω̂;
//! - [`belief`]: Table I's visibility and communication radii: each robot's belief of the map,
//!   its group, the robots it knows;
//! - [`planning`]: the trajectory algorithm (breadth-first search, A*);
//! - [`repair`]: replanning at scale, local repair of a blocked path;
//! - [`path`]: a robot's path L_k in time;
//! - [`distribution`]: the module for planning group operations (target distribution);
//! - [`joint_plan`]: beyond the paper, the robots' first paths planned together in
//!   space-time (prioritized planning and large-neighbourhood refinement);
//! - [`collision_search`]: the collision search function (cf);
//! - [`avoidance`]: the collision avoidance algorithm with minimal change to the path (cs);
//! - [`range`]: the range policy ρ (none, fixed, adaptive, time window) and the range rule;
//! - [`motion`]: the robot motion control module, the one-step safety check;
//! - [`tasks`]: beyond the paper, lifelong tasks: a robot that reaches its target gets the
//!   next one;
//! - [`turning`]: beyond the paper, robots that turn (the action model MAPF_T: forward, turn
//!   90° either way, wait), and [`lorr`], the League of Robot Runners' problems, rules of
//!   errands and output files;
//! - [`simulation`]: Fig. 3, the interconnection of the modules: one step, a run;
//! - [`solve`]: beyond the paper, one-shot MAPF on a map that stands still (lacam3's
//!   problem): a collision-free plan to the makespan, with its cost and lower bounds;
//! - [`metrics`]: what a run measures; [`trace`]: the public record of a run (the map display's
//!   input), and [`validation`], its independent check;
//! - [`config`]: every setting, defaulting to the paper's Table I;
//! - [`experiments`]: the paper's two-stage study as data: run list, seeds, statistics, the
//!   derived and empirical ρ tables and the reduction factors.
//!
//! The library never prints, reads files, parses arguments or draws: the `rhoplan` command does.

pub mod analysis;
pub mod avoidance;
pub mod belief;
pub mod collision_search;
pub mod config;
pub mod distribution;
pub mod environment;
pub mod experiments;
pub mod joint_plan;
pub mod lorr;
pub mod map;
pub(crate) mod mapf;
pub mod metrics;
pub mod motion;
pub mod path;
pub mod planning;
pub mod range;
pub mod repair;
mod reservations;
pub mod scenario;
pub mod simulation;
pub mod solve;
mod stamps;
pub mod tasks;
pub mod trace;
pub mod turning;
mod union_find;
pub mod validation;

pub use config::{Config, ConfigError, Settings};
pub use map::formats::{
    check_scen, parse_movingai_map, parse_scen, parse_text_grid, scen_map_mismatch,
    write_movingai_map, FormatError, ScenEntry,
};
pub use map::{Cell, Grid, GridError, Position};
pub use metrics::{RunMetrics, StepMetrics, Timings};
pub use range::{RangePolicy, RangeRule, RangeTable};
pub use scenario::{Scenario, ScenarioError};
pub use simulation::{run, RevealError, RunOutcome, Simulation, TaskError};
pub use trace::Trace;
pub use validation::{validate, Report};

/// The names most programs need: `use rhoplan::prelude::*;`.
pub mod prelude {
    pub use crate::config::{Config, Settings};
    pub use crate::map::{Cell, Grid, Position};
    pub use crate::metrics::{RunMetrics, StepMetrics};
    pub use crate::range::{RangePolicy, RangeRule};
    pub use crate::scenario::Scenario;
    pub use crate::simulation::{run, RunOutcome, Simulation};
    pub use crate::trace::Trace;
    pub use crate::validation::validate;
}
