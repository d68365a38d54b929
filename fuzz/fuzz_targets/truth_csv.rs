//! Fuzz target: the reference (`--truth`) CSV reader
//! (`rcv_est::io::csv::read_truth_csv_from_bytes`).
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use rcv_est::io::csv::read_truth_csv_from_bytes;
use rcv_est::io::mapping::Mapping;

include!("common.rs");

fuzz_target!(|data: &[u8]| {
    match read_truth_csv_from_bytes(data, Path::new("fuzz-truth.csv"), &Mapping::default()) {
        Ok(refs) => {
            check_times(refs.iter().map(|r| r.t));
            for r in &refs {
                assert!((-90.0..=90.0).contains(&r.lat) && (-180.0..=180.0).contains(&r.lon));
            }
        }
        Err(e) => check_error_names(&e, "fuzz-truth.csv"),
    }
});
