//! Fuzz target: the NMEA 0183 reader (`rcv_est::io::nmea::parse_nmea`, on
//! the bytes decoded as `read_nmea` decodes a file).
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use rcv_est::io::nmea::parse_nmea;

include!("common.rs");

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match parse_nmea(&text, Path::new("fuzz.nmea"), false) {
        Ok(read) => {
            let epochs = read.epochs;
            check_times(epochs.iter().map(|e| e.t));
            for e in &epochs {
                assert!((-90.0..=90.0).contains(&e.lat) && (-180.0..=180.0).contains(&e.lon));
                let r = e.to_reference();
                assert!(r.yaw.is_none_or(f64::is_finite));
            }
        }
        Err(e) => check_error_names(&e, "fuzz.nmea"),
    }
});
