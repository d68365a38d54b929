//! Fuzz target: a CSV log directory (`rcv_est::io::csv::read_log_from_bytes`,
//! the same code as `read_log_dir` without the disk) and then the checks of
//! `finish_log`.
//!
//! Input: the files imu.csv, wheels.csv, steering.csv, gps.csv, road.csv,
//! truth.csv in this order, separated by NUL bytes; fewer parts leave the
//! later (optional) files out. Each input is read strictly and with
//! `skip_bad_rows`.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use rcv_est::io::csv::read_log_from_bytes;
use rcv_est::io::ReadOptions;

include!("common.rs");

const FILES: [&str; 6] = [
    "imu.csv",
    "wheels.csv",
    "steering.csv",
    "gps.csv",
    "road.csv",
    "truth.csv",
];

fuzz_target!(|data: &[u8]| {
    let files: Vec<(&str, &[u8])> = FILES.iter().copied().zip(data.split(|b| *b == 0)).collect();
    for skip_bad_rows in [false, true] {
        let opts = ReadOptions {
            skip_bad_rows,
            ..ReadOptions::default()
        };
        match read_log_from_bytes(Path::new("fuzzlog"), &files, &opts) {
            Ok(log) => check_log(&log),
            Err(e) => check_error_names(&e, "fuzzlog"),
        }
    }
});
