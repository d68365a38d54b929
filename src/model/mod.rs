//! Vehicle models: tyres and the planar double-track / single-track bodies.
//!
//! Pure functions of a [`crate::Vehicle`]: no state, no I/O. The estimator
//! (`estimator/`) and the simulator (`sim/`) both drive them.
pub mod double_track;
pub mod slip;
pub mod tyre;

pub use double_track::{BodyForces, DoubleTrack, WheelInputs};
pub use tyre::TyreModel;
