//! Fuzz target: the MCAP log reader (`rcv_est::io::mcap::read_log_from_bytes`,
//! the code of `read_log` without the disk: records, chunks, JSON and ROS 2
//! CDR messages, then `finish_log`), and the CDR decoders
//! (`io::mcap::ros2::decode_imu`, `decode_navsatfix`) on the raw bytes.
//!
//! Input: an MCAP file. Each input is read strictly and with
//! `skip_bad_rows`. The same bytes are also decoded as one CDR message of
//! each type, so that the CDR code is fuzzed without having to get through
//! a chunk CRC first.
//!
//! Known panic let through: mcap 0.26's `LinearReader` subtracts an inner
//! record's length from an uncompressed chunk's remaining size without a
//! check (`sans_io/linear_reader.rs`; a panic with overflow checks, a wrap
//! in release builds). `read_log` catches it and returns an error (test
//! `inner_record_longer_than_its_uncompressed_chunk_is_an_error_not_a_crash`),
//! but libFuzzer's panic hook would abort first, so the hook installed
//! below lets panics in that one file of the mcap crate unwind to
//! `read_log`'s `catch_unwind`; every other panic still aborts (a crash).
#![no_main]
use std::path::Path;
use std::sync::Once;

use libfuzzer_sys::fuzz_target;
use rcv_est::io::mcap::{read_log_from_bytes, ros2};
use rcv_est::io::ReadOptions;

include!("common.rs");

static HOOK: Once = Once::new();

fn install_hook() {
    HOOK.call_once(|| {
        let fuzzer_hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let known = info.location().is_some_and(|l| {
                l.file().contains("mcap-0.26") && l.file().ends_with("linear_reader.rs")
            });
            if !known {
                fuzzer_hook(info);
            }
        }));
    });
}

fuzz_target!(|data: &[u8]| {
    install_hook();
    for skip_bad_rows in [false, true] {
        let opts = ReadOptions {
            skip_bad_rows,
            ..ReadOptions::default()
        };
        match read_log_from_bytes(Path::new("fuzz.mcap"), data, &opts) {
            Ok(log) => check_log(&log),
            Err(e) => check_error_names(&e, "fuzz.mcap"),
        }
    }
    let _ = ros2::decode_imu(data);
    let _ = ros2::decode_navsatfix(data);
});
