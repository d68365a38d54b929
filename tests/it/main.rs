//! The one integration-test binary. Each module covers one user-facing area;
//! `common` holds the small helpers they share.
mod common;

mod badinput;
mod cep;
mod cli;
mod csv;
mod faults;
mod fleet;
mod fuse;
mod mcap;
mod plot;
mod reallogs;
mod ros2bag;
mod selfcheck;
mod sim;
mod stream;
mod tune;
