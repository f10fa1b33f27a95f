//! The multi-agent path finding core beyond the paper: the parts the joint planners share.
//!
//! - [`sipp`]: safe-interval path planning of one robot around the others' paths in the
//!   reservation table, windowed or over the whole plan.

pub(crate) mod distances;
pub(crate) mod planner;
pub(crate) mod refine;
pub(crate) mod sipp;
