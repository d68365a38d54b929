//! Fuzz target: the Racelogic VBOX `.vbo` reader (`rcv_est::io::vbo::parse_vbo`,
//! on the bytes decoded as `read_vbo` decodes a file).
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use rcv_est::io::vbo::parse_vbo;

include!("common.rs");

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match parse_vbo(&text, Path::new("fuzz.vbo")) {
        Ok(refs) => {
            check_times(refs.iter().map(|r| r.t));
            for r in &refs {
                assert!(r.lat.abs() <= 90.0 && r.lon.abs() <= 180.0);
            }
        }
        Err(e) => check_error_names(&e, "fuzz.vbo"),
    }
});
