//! Integration tests: `estimates.mcap`'s `log_time` on the log's UNIX clock
//! (SPEC section 3), read back with the `mcap` crate.
//!
//! The input is the slalom sample converted to MCAP with its messages'
//! `log_time` at a chosen UNIX epoch E plus their `t` (as a recorder on a
//! UNIX clock writes them) while each message's `t` stays in seconds from
//! the log's start: the estimate at t must then be logged at E + t.
use std::path::Path;

use rcv_est::io::ReadOptions;
use serde_json::Value;

use crate::common::{rcv_est, sample};

/// 2023-11-14T22:13:20.123456789Z, ns.
const EPOCH_NS: i64 = 1_700_000_000_123_456_789;

/// (topic, log_time, JSON body) of every message of an MCAP file, in file order.
fn messages(path: &Path) -> Vec<(String, u64, Value)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let body = serde_json::from_slice(&m.data).unwrap_or(Value::Null);
            (m.channel.topic.clone(), m.log_time, body)
        })
        .collect()
}

/// The first message on `topic` by log time.
fn first_on(msgs: &[(String, u64, Value)], topic: &str) -> (u64, Value) {
    msgs.iter()
        .filter(|m| m.0 == topic)
        .min_by_key(|m| m.1)
        .map(|m| (m.1, m.2.clone()))
        .unwrap_or_else(|| panic!("no message on {topic}"))
}

fn ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

#[test]
fn estimates_mcap_is_logged_at_the_logs_unix_time() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("slalom-unix.mcap");
    let mut log = rcv_est::io::read_log(&sample("slalom"), &ReadOptions::default()).unwrap();
    log.unix_offset_ns = Some(EPOCH_NS);
    rcv_est::io::mcap::write_log(&log, &input, false, false).unwrap();

    // The input as the mcap crate sees it: the IMU sample at t logged at E + t.
    let msgs = messages(&input);
    let (lt, body) = first_on(&msgs, "/imu");
    let t = body["t"].as_f64().unwrap();
    assert!(t < 1.0, "t is the log's own seconds: {t}");
    assert_eq!(lt as i64, EPOCH_NS + ns(t));
    // ... and as the reader sees it.
    let back = rcv_est::io::read_log(&input, &ReadOptions::default()).unwrap();
    assert_eq!(back.unix_offset_ns, Some(EPOCH_NS));

    let out = d.path().join("run");
    rcv_est()
        .arg("fuse")
        .arg(&input)
        .args(["--format", "csv,mcap", "-q", "-o"])
        .arg(&out)
        .assert()
        .success();
    let est = messages(&out.join("estimates.mcap"));
    for topic in ["/estimate", "/estimate/fix", "/gps/raw"] {
        let (lt, body) = first_on(&est, topic);
        let t = match topic {
            "/estimate" => body["t"].as_f64().unwrap(),
            _ => {
                // foxglove.LocationFix: its timestamp is the log time too.
                let s = &body["timestamp"];
                assert_eq!(
                    s["sec"].as_u64().unwrap() * 1_000_000_000 + s["nsec"].as_u64().unwrap(),
                    lt,
                    "{topic}"
                );
                continue;
            }
        };
        assert_eq!(lt as i64, EPOCH_NS + ns(t), "{topic}");
    }
    // The first estimate is in November 2023, not in 1970.
    let (lt, _) = first_on(&est, "/estimate");
    assert!((lt / 1_000_000_000) / 86_400 == 19_675, "{lt}");
}

#[test]
fn a_log_without_a_unix_clock_keeps_its_own_seconds() {
    // The slalom CSV log's t starts near 0 and has no date: log_time = t.
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("run");
    rcv_est()
        .arg("fuse")
        .arg(sample("slalom"))
        .args(["--format", "mcap", "-q", "-o"])
        .arg(&out)
        .assert()
        .success();
    let est = messages(&out.join("estimates.mcap"));
    let (lt, body) = first_on(&est, "/estimate");
    assert_eq!(lt as i64, ns(body["t"].as_f64().unwrap()));
}
