//! Filters, generic and pure: estimates go in and come out.
//!
//! [`ukf`] is the scaled unscented Kalman filter of eq. 2.29–2.30 /
//! Algorithm 2, [`kf`] the linear Kalman filter, [`smoother`] their
//! Rauch–Tung–Striebel backward passes, [`linalg`] covariance repair. A
//! filter knows nothing about vehicles: a model supplies the process
//! function and its state-space arithmetic through [`ukf::StateSpace`].
pub mod kf;
pub mod linalg;
pub mod smoother;
pub mod ukf;
