//! Accuracy metrics: how far a trajectory is from a reference.
//!
//! Pure computation (no I/O): [`cep`] scores a trajectory ([`cep::TrackPoint`]s)
//! against reference samples ([`crate::log::RefSample`]) as SPEC section 5
//! defines it (CEP eq. 2.37, σ per axis eq. 2.36, percentiles, DRMS, NEES).
//! Used by `rcv-est cep`, `fuse --truth`, `plot` and `report`.
pub mod cep;

pub use cep::{
    evaluate, evaluate_estimates, reference_frame, Accuracy, CepOptions, EpochError, Evaluation,
    TrackPoint,
};
