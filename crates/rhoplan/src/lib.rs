//! rhoplan: collision-free path planning of a group of robots on a grid map whose obstacles
//! keep moving, with the adaptive collision-avoidance range ρ.
//!
//! The model of the paper "Collision-Free Path Planning Algorithm for Group of Robots in
//! Spatio-Situational Uncertainty", one module per concept, in the order data flows through
//! a step ([`simulation::Simulation::step`]):
//!
//! - [`map`]: the map E (and [`map::formats`]: MovingAI `.map`/`.scen` and plain text grids);
//! - [`scenario`]: map, starts and targets from one seed;
//! - [`environment`]: the dynamic environment, ω % of obstacles changing per step;
//! - [`analysis`]: environment analysis, the map difference and the estimate ω̂;
//! - [`belief`]: limited visibility and communication: each robot's belief of the map, its
//!   group, the robots it knows;
//! - [`planning`]: trajectory planning (breadth-first search, A*, space-time A*);
//! - [`repair`]: local repair of a blocked path, the large-map alternative to replanning;
//! - [`path`]: a robot's path L_k in time;
//! - [`distribution`]: target distribution (group planning);
//! - [`collision_search`]: collision search over a space-time index (cf);
//! - [`avoidance`]: collision avoidance with minimal change to the path (cs);
//! - [`range`]: the range policy ρ (none, fixed, adaptive, time window);
//! - [`motion`]: robot motion control, the one-step safety check;
//! - [`metrics`]: what a run measures;
//! - [`trace`]: the public record of a run, and [`validation`], its independent check;
//! - [`config`]: every setting, defaulting to the paper's Table I;
//! - [`experiments`]: the paper's two-stage study as data: run list, seeds, statistics, the
//!   derived ρ table and the reduction factors.
//!
//! The library never prints, reads files, parses arguments or draws: the `rhoplan` command does.
//!
//! # Example
//! ```
//! let config = rhoplan::config::Config { steps: 20, ..Default::default() };
//! let outcome = rhoplan::simulation::run(&config).unwrap();
//! assert_eq!(outcome.metrics.executed_collisions, 0);
//! ```

pub mod analysis;
pub mod avoidance;
pub mod belief;
pub mod collision_search;
pub mod config;
pub mod distribution;
pub mod environment;
pub mod experiments;
pub mod map;
pub mod metrics;
pub mod motion;
pub mod path;
pub mod planning;
pub mod range;
pub mod repair;
pub mod scenario;
pub mod simulation;
pub mod trace;
mod union_find;
pub mod validation;
