//! The multi-agent path finding core beyond the paper: the parts the joint planners and the
//! motion layers share, one file a concept.
//!
//! - [`distances`]: the distance table, per robot its breadth-first distances to its target on
//!   the current map (grown as far as read, repaired after a change, within a byte budget);
//! - [`field`]: one breadth-first distance field, made, grown, repaired and read;
//! - the reservation table is the space-time index of the paths ([`crate::reservations`]);
//! - [`sipp`]: safe-interval path planning of one robot around the others' paths, windowed or
//!   over the whole plan;
//! - [`pibt`]: priority inheritance with backtracking, one joint step;
//! - [`lacam`]: LaCAM's search over joint configurations, PIBT its successor generator;
//! - [`planner`]: a joint plan in the making (SIPP one robot at a time, prioritized planning,
//!   LaCAM's completion);
//! - [`rejoin`]: the repair of one robot's path over the window, back onto its old path;
//! - [`refine`]: large-neighbourhood refinement of a joint plan.

pub(crate) mod distances;
pub(crate) mod field;
pub(crate) mod lacam;
pub(crate) mod pibt;
pub(crate) mod planner;
pub(crate) mod refine;
pub(crate) mod rejoin;
pub(crate) mod sipp;
