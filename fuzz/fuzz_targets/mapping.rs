//! Fuzz target: the column/topic mapping file (`Mapping::from_toml`); a
//! mapping that parses is then used to read a small fixed log, so the
//! renames, units, scales and offsets are exercised too.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use rcv_est::io::csv::read_log_from_bytes;
use rcv_est::io::mapping::Mapping;
use rcv_est::io::ReadOptions;

include!("common.rs");

const IMU: &[u8] = b"t,ax,ay,gz\n0.0,0.1,0.2,0.01\n0.01,0.1,0.2,0.01\n";
const WHEELS: &[u8] = b"t,w_fl,w_fr,w_rl,w_rr\n0.0,1,1,1,1\n0.03,1,1,1,1\n";
const STEERING: &[u8] = b"t,sw\n0.0,0.1\n0.02,0.1\n";
const GPS: &[u8] = b"t,lat,lon\n0.0,59.65,17.93\n0.25,59.65,17.93\n";

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let mapping = match Mapping::from_toml(&text, Path::new("fuzz-mapping.toml")) {
        Ok(m) => m,
        Err(e) => {
            check_error_names(&e, "fuzz-mapping.toml");
            return;
        }
    };
    // The fixed log under the file names the mapping asks for.
    let names: Vec<String> = ["imu", "wheels", "steering", "gps"]
        .iter()
        .map(|s| mapping.file(s))
        .collect();
    let files: Vec<(&str, &[u8])> = names
        .iter()
        .map(String::as_str)
        .zip([IMU, WHEELS, STEERING, GPS])
        .collect();
    let opts = ReadOptions {
        skip_bad_rows: false,
        mapping,
    };
    match read_log_from_bytes(Path::new("fuzzlog"), &files, &opts) {
        Ok(log) => check_times(log.imu.iter().map(|s| s.t)),
        Err(e) => check_error_names(&e, "fuzzlog"),
    }
});
