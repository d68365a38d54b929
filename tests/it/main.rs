//! The one integration-test binary. Each module covers one user-facing area;
//! `common` holds the small helpers they share.
mod common;

mod badinput;
mod calibrate;
mod cep;
mod cep_by;
mod cli;
mod csv;
mod exports;
mod faults;
mod fleet;
mod fuse;
mod imu_axes;
mod mcap;
mod mounting;
mod nmea_real;
mod plot;
mod provenance;
mod range;
mod reallogs;
mod references;
mod ros2bag;
mod selfcheck;
mod sim;
mod simcar;
mod stream;
mod tune;
