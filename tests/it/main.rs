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
mod mounting;
mod plot;
mod reallogs;
mod selfcheck;
mod sim;
mod simcar;
mod stream;
mod tune;
