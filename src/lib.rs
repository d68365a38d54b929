//! rcv-est: offline vehicle state estimation.
//!
//! The library behind the `rcv-est` binary. Data flows one way:
//! files → [`io`] → [`log::Log`] → [`estimator`] (built from [`model`] and
//! [`filter`]) → estimates → [`metrics`], [`plot`], [`report`].
//! Files are read and written by [`io`], the binary's `cli`, and the modules that
//! drive a whole command: [`pipeline`] (a `fuse` run's outputs), [`plot`] (the
//! PNG figures) and [`report`] (the report files); the rest is computation
//! on values in memory, but for the smoothers' anonymous temporary files
//! on long logs ([`spill`]). See `ARCHITECTURE.md` for the code map.
#![forbid(unsafe_code)]
#![allow(clippy::needless_range_loop)]
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod calibrate;
pub mod config;
pub mod error;
pub mod estimator;
pub mod eval;
pub mod filter;
pub mod fleet;
pub mod geo;
pub mod inspect;
pub mod io;
pub mod log;
pub mod metrics;
pub mod model;
pub mod mounting;
pub mod pipeline;
pub mod plot;
pub mod provenance;
pub mod report;
pub mod sanity;
pub mod sim;
pub mod spill;
pub mod stats;
pub mod trajectory;
pub mod tune;
pub mod vehicle;

pub use error::{Error, Result};
pub use log::Log;
pub use vehicle::Vehicle;
