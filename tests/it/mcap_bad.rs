//! Integration tests: MCAP logs that are wrong (SPEC section 3's errors):
//! truncated, corrupt or mutated files, wrong encodings, messages that do
//! not decode, missing topics. Files are made by hand (bytes) or with the
//! `mcap` crate's writer. The good files and `estimates.mcap` are in
//! `mcap.rs`.
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use proptest::prelude::*;
use rcv_est::error::Error;
use rcv_est::io::mcap::read_log;
use rcv_est::io::ReadOptions;
use rcv_est::log::SteerAngle;

use crate::mcap::{fixture, opts};

// ------------------------------------------------------------- bad input

/// One channel to write: topic, message encoding, schema (name, encoding)
/// or none, messages (log time ns, data).
pub(crate) type Chan = (
    &'static str,
    &'static str,
    Option<(&'static str, &'static str)>,
    Vec<(u64, Vec<u8>)>,
);

/// Writes an MCAP with the `mcap` crate: (topic, message encoding, schema
/// (name, encoding) or none, [(log time ns, data)]).
pub(crate) fn make_mcap(channels: &[Chan], compression: Option<mcap::Compression>) -> Vec<u8> {
    let mut buf = Cursor::new(Vec::new());
    {
        let mut w = mcap::WriteOptions::new()
            .compression(compression)
            .create(&mut buf)
            .unwrap();
        let mut msgs = Vec::new();
        for (topic, enc, schema, data) in channels {
            let sid = match schema {
                Some((name, senc)) => w.add_schema(name, senc, b"{}").unwrap(),
                None => 0,
            };
            let ch = w.add_channel(sid, topic, enc, &BTreeMap::new()).unwrap();
            for (t, d) in data {
                msgs.push((*t, ch, d.clone()));
            }
        }
        msgs.sort_by_key(|m| (m.0, m.1));
        for (t, ch, d) in msgs {
            w.write_to_known_channel(
                &MessageHeader {
                    channel_id: ch,
                    sequence: 0,
                    log_time: t,
                    publish_time: t,
                },
                &d,
            )
            .unwrap();
        }
        w.finish().unwrap();
    }
    buf.into_inner()
}

pub(crate) const JS: Option<(&str, &str)> = Some(("x", "jsonschema"));

/// A minimal valid JSON log: 10 messages per required stream, 0.1 s apart;
/// the IMU messages from `imu` (index → JSON text).
pub(crate) fn json_log(imu: impl Fn(usize) -> String) -> Vec<Chan> {
    let at = |i: usize| 1_000_000_000 + i as u64 * 100_000_000;
    let series =
        |f: &dyn Fn(usize) -> String| (0..10).map(|i| (at(i), f(i).into_bytes())).collect();
    vec![
        ("/imu", "json", JS, series(&imu)),
        (
            "/wheels",
            "json",
            JS,
            series(&|_| r#"{"v_fl":1,"v_fr":1,"v_rl":1,"v_rr":1}"#.into()),
        ),
        (
            "/steering",
            "json",
            None,
            series(&|_| r#"{"sw":0.5}"#.into()),
        ),
        (
            "/gps",
            "json",
            JS,
            series(&|_| r#"{"lat":59.6,"lon":17.9}"#.into()),
        ),
    ]
}

pub(crate) fn good_imu(i: usize) -> String {
    format!(r#"{{"ay":{i},"gz":0.25,"extra":[1,{{"a":"b"}}]}}"#)
}

pub(crate) fn write_tmp(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn mcap_error(e: Error) -> (u64, String) {
    match e {
        Error::Mcap {
            offset, message, ..
        } => (offset, message),
        e => panic!("expected an MCAP error, got {e}"),
    }
}

#[test]
fn minimal_json_log_reads_with_log_time_and_ignores_unknown_fields() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_tmp(dir.path(), "a.mcap", &make_mcap(&json_log(good_imu), None));
    let log = read_log(&p, &opts()).unwrap();
    assert_eq!(log.imu.len(), 10);
    assert_eq!(log.imu[3].t, 1.3);
    assert_eq!(log.imu[3].ay, 3.0);
    assert_eq!(log.imu[3].ax, None);
    assert_eq!(log.steering[0].angle, SteerAngle::SteeringWheel(0.5));
}

#[test]
fn truncated_file_keeps_whole_messages_and_warns_with_offset() {
    let full_path = fixture("rav4-10s-json-zstd.mcap");
    let bytes = std::fs::read(&full_path).unwrap();
    let full = read_log(&full_path, &opts()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for frac in [0.35, 0.67, 0.999] {
        let cut = (bytes.len() as f64 * frac) as usize;
        let p = write_tmp(dir.path(), "cut.mcap", &bytes[..cut]);
        let log = read_log(&p, &opts()).unwrap();
        // The 11 chunks fill about the first 2/3 of the file; message
        // indexes and the summary come after them.
        if frac < 0.5 {
            assert!(log.imu.len() < full.imu.len());
        }
        assert!(!log.imu.is_empty());
        // What was read is exactly the start of each stream.
        assert_eq!(log.imu[..], full.imu[..log.imu.len()]);
        assert_eq!(log.gps[..], full.gps[..log.gps.len()]);
        assert_eq!(log.wheels[..], full.wheels[..log.wheels.len()]);
        let w = log.warnings.join("\n");
        assert!(w.contains("truncated"), "{w}");
        assert!(w.contains(&format!("byte offset {cut}")), "{w}");
    }
}

#[test]
fn crc_mismatch_is_an_error_with_offset() {
    // Uncompressed chunks: change one digit of a JSON number, which still
    // parses; only the chunk CRC can tell.
    let mut bytes = make_mcap(&json_log(good_imu), None);
    let pos = bytes.windows(5).position(|w| w == b"\"gz\":").unwrap() + 7; // the `2` of 0.25
    assert_eq!(bytes[pos], b'2');
    bytes[pos] = b'3';
    let dir = tempfile::tempdir().unwrap();
    let p = write_tmp(dir.path(), "crc.mcap", &bytes);
    let (offset, message) = mcap_error(read_log(&p, &opts()).unwrap_err());
    assert!(message.contains("CRC"), "{message}");
    assert!(
        offset as usize > pos && offset as usize <= bytes.len(),
        "{offset}"
    );
    // The same corruption in a zstd file.
    let mut z = make_mcap(&json_log(good_imu), Some(mcap::Compression::Zstd));
    let mid = z.len() / 3;
    z[mid] ^= 0x55;
    let p = write_tmp(dir.path(), "crc2.mcap", &z);
    assert!(read_log(&p, &opts()).is_err());
}

#[test]
fn unsupported_encoding_on_a_wanted_topic_names_topic_and_encoding() {
    let dir = tempfile::tempdir().unwrap();
    let mut chans = json_log(good_imu);
    chans[0].1 = "protobuf";
    chans[0].2 = Some(("pkg.Imu", "protobuf"));
    let p = write_tmp(dir.path(), "pb.mcap", &make_mcap(&chans, None));
    let (_, m) = mcap_error(read_log(&p, &opts()).unwrap_err());
    assert!(m.contains("`/imu`") && m.contains("protobuf"), "{m}");
    // CDR, but not an IMU message.
    let mut chans = json_log(good_imu);
    chans[0].1 = "cdr";
    chans[0].2 = Some(("geometry_msgs/msg/Twist", "ros2msg"));
    let p = write_tmp(dir.path(), "twist.mcap", &make_mcap(&chans, None));
    let (_, m) = mcap_error(read_log(&p, &opts()).unwrap_err());
    assert!(
        m.contains("`/imu`") && m.contains("geometry_msgs/msg/Twist"),
        "{m}"
    );
    // The same encodings on a topic that is not wanted are ignored.
    let mut chans = json_log(good_imu);
    chans.push((
        "/camera",
        "protobuf",
        Some(("x", "protobuf")),
        vec![(5, vec![1, 2])],
    ));
    let p = write_tmp(dir.path(), "ok.mcap", &make_mcap(&chans, None));
    assert!(read_log(&p, &opts()).is_ok());
}

#[test]
fn message_that_does_not_decode_names_topic_time_and_field_or_is_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let bad_imu = |i: usize| {
        if i == 4 {
            r#"{"ay":"abc","gz":0.25}"#.to_string()
        } else {
            good_imu(i)
        }
    };
    let p = write_tmp(dir.path(), "bad.mcap", &make_mcap(&json_log(bad_imu), None));
    let (offset, m) = mcap_error(read_log(&p, &opts()).unwrap_err());
    assert!(m.contains("`/imu`"), "{m}");
    assert!(m.contains("1.400000000 s"), "{m}");
    assert!(m.contains("`ay`"), "{m}");
    assert!(offset > 0);
    let skip = ReadOptions {
        skip_bad_rows: true,
        ..ReadOptions::default()
    };
    let log = read_log(&p, &skip).unwrap();
    assert_eq!(log.imu.len(), 9);
    assert_eq!(log.bad_rows.get("imu"), Some(&1));
    assert!(
        log.warnings.iter().any(|w| w.contains("1 imu message")),
        "{:?}",
        log.warnings
    );
    // A required field missing, and a message that is not an object.
    for text in [r#"{"ay":1}"#, "[1,2]", "{\"ay\":1,"] {
        let f = |i: usize| {
            if i == 2 {
                text.to_string()
            } else {
                good_imu(i)
            }
        };
        let p = write_tmp(dir.path(), "bad2.mcap", &make_mcap(&json_log(f), None));
        let (_, m) = mcap_error(read_log(&p, &opts()).unwrap_err());
        assert!(m.contains("1.200000000 s"), "{text}: {m}");
        if text == r#"{"ay":1}"# {
            assert!(m.contains("`gz`: missing"), "{m}");
        }
    }
}

#[test]
fn cdr_message_that_does_not_decode_names_the_field() {
    use rcv_est::io::mcap::ros2;
    let imu = ros2::Imu::default();
    let good = ros2::encode(&imu).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut chans = json_log(good_imu);
    chans[0].1 = "cdr";
    chans[0].2 = Some(("sensor_msgs/msg/Imu", "ros2msg"));
    for (i, m) in chans[0].3.iter_mut().enumerate() {
        m.1 = good.clone();
        if i == 5 {
            // Cut inside angular_velocity, which starts after the 4-byte
            // header at 8 (stamp) + 4 + 1 (frame_id "", padded to 16)
            // + 32 (orientation) + 72 (covariance) = 120: 12 of its 24 bytes.
            m.1.truncate(4 + 132);
        }
    }
    let p = write_tmp(dir.path(), "cdr.mcap", &make_mcap(&chans, None));
    let (_, m) = mcap_error(read_log(&p, &opts()).unwrap_err());
    assert!(
        m.contains("`angular_velocity`") && m.contains("1.500000000 s"),
        "{m}"
    );
    // A frame_id claiming 4 GB is refused before anything is allocated.
    let mut huge = good.clone();
    huge[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    for m in chans[0].3.iter_mut() {
        m.1 = huge.clone();
    }
    let p = write_tmp(dir.path(), "cdr2.mcap", &make_mcap(&chans, None));
    let (_, m) = mcap_error(read_log(&p, &opts()).unwrap_err());
    assert!(m.contains("`header`") && m.contains("frame_id"), "{m}");
}

#[test]
fn required_topic_missing_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let mut chans = json_log(good_imu);
    chans.remove(1);
    let p = write_tmp(dir.path(), "nowheels.mcap", &make_mcap(&chans, None));
    match read_log(&p, &opts()).unwrap_err() {
        Error::BadLog { message, .. } => {
            assert!(message.contains("`/wheels`"), "{message}");
            assert!(message.contains("`/steering` (json)"), "{message}");
        }
        e => panic!("{e}"),
    }
    // Without GPS: dead reckoning, with a warning (as for CSV logs).
    let mut chans = json_log(good_imu);
    chans.remove(3);
    let p = write_tmp(dir.path(), "nogps.mcap", &make_mcap(&chans, None));
    let log = read_log(&p, &opts()).unwrap();
    assert!(log.gps.is_empty());
    assert!(log
        .warnings
        .iter()
        .any(|w| w.contains("`/gps`") && w.contains("dead reckoning")));
}

#[test]
fn json_fields_follow_the_csv_rules_for_degrees_and_steering() {
    let dir = tempfile::tempdir().unwrap();
    let mut chans = json_log(|_| r#"{"ay":1,"gz_deg_s":90}"#.to_string());
    chans[2].3 = (0..10)
        .map(|i| {
            (
                1_000_000_000 + i * 100_000_000,
                br#"{"d_fl":0.1,"d_fr":0.2,"sw":3}"#.to_vec(),
            )
        })
        .collect();
    let p = write_tmp(dir.path(), "deg.mcap", &make_mcap(&chans, None));
    let log = read_log(&p, &opts()).unwrap();
    assert_eq!(log.imu[0].gz, std::f64::consts::FRAC_PI_2);
    assert_eq!(
        log.steering[0].angle,
        SteerAngle::RoadWheels([0.1, 0.2, 0.0, 0.0])
    );
}

#[test]
fn out_of_order_messages_are_sorted_by_their_stamps() {
    let dir = tempfile::tempdir().unwrap();
    // IMU stamps (the `t` field) run backwards while log times run forwards.
    let imu = |i: usize| format!(r#"{{"t":{},"ay":{i},"gz":0}}"#, 1.9 - i as f64 * 0.1);
    let p = write_tmp(dir.path(), "order.mcap", &make_mcap(&json_log(imu), None));
    let log = read_log(&p, &opts()).unwrap();
    let t: Vec<f64> = log.imu.iter().map(|s| s.t).collect();
    assert!(t.windows(2).all(|w| w[0] < w[1]), "{t:?}");
    assert_eq!(log.imu[0].ay, 9.0);
    assert!(
        log.warnings.iter().any(|w| w.contains("sorted")),
        "{:?}",
        log.warnings
    );
}

/// MCAP magic + a header record.
fn magic_and_header() -> Vec<u8> {
    let mut b = b"\x89MCAP0\r\n".to_vec();
    b.push(0x01);
    b.extend_from_slice(&8u64.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b
}

#[test]
fn huge_record_length_is_an_error_not_an_allocation() {
    let dir = tempfile::tempdir().unwrap();
    for opcode in [0x05u8, 0x06, 0x03, 0x0F, 0x02] {
        let mut b = magic_and_header();
        b.push(opcode);
        b.extend_from_slice(&(1u64 << 60).to_le_bytes());
        b.extend_from_slice(&[0u8; 64]);
        let p = write_tmp(dir.path(), "huge.mcap", &b);
        let (offset, m) = mcap_error(read_log(&p, &opts()).unwrap_err());
        assert!(offset <= b.len() as u64, "{opcode}: {offset} {m}");
        assert!(!m.contains("decoder failed"), "{opcode}: {m}");
    }
}

#[test]
fn not_an_mcap_file() {
    let dir = tempfile::tempdir().unwrap();
    for bytes in [
        &b""[..],
        b"\x89MCA",
        b"hello, this is not an mcap file at all",
    ] {
        let p = write_tmp(dir.path(), "x.mcap", bytes);
        let (offset, m) = mcap_error(read_log(&p, &opts()).unwrap_err());
        assert_eq!(offset, 0);
        assert!(m.contains("not an MCAP file"), "{m}");
    }
}

fn small_valid() -> Vec<u8> {
    let mut chans = json_log(good_imu);
    for c in chans.iter_mut() {
        c.3.truncate(3);
    }
    make_mcap(&chans, Some(mcap::Compression::Lz4))
}

fn read_bytes_no_panic(bytes: &[u8]) -> Result<(), TestCaseError> {
    let dir = tempfile::tempdir().unwrap();
    let p = write_tmp(dir.path(), "f.mcap", bytes);
    if let Err(e) = read_log(&p, &opts()) {
        prop_assert!(!e.to_string().contains("decoder failed"), "{}", e);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_are_an_error_never_a_panic(
        body in proptest::collection::vec(any::<u8>(), 0..600),
        with_magic in any::<bool>(),
    ) {
        let mut b = if with_magic { magic_and_header() } else { Vec::new() };
        b.extend_from_slice(&body);
        read_bytes_no_panic(&b)?;
    }

    #[test]
    fn mutated_files_are_an_error_never_a_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in any::<prop::sample::Index>(),
        do_cut in any::<bool>(),
    ) {
        let mut b = small_valid();
        for (i, v) in edits {
            let k = i.index(b.len());
            b[k] = v;
        }
        if do_cut {
            b.truncate(cut.index(b.len()));
        }
        read_bytes_no_panic(&b)?;
    }
}

#[test]
fn cli_reports_a_corrupt_mcap_with_exit_1_and_the_byte_offset() {
    let dir = tempfile::tempdir().unwrap();
    let mut b = magic_and_header();
    b.push(0x05);
    b.extend_from_slice(&(1u64 << 60).to_le_bytes());
    let p = write_tmp(dir.path(), "huge.mcap", &b);
    crate::common::rcv_est()
        .arg("inspect")
        .arg(&p)
        .assert()
        .code(1)
        .stderr(predicates::str::contains("huge.mcap: byte offset "));
    // A truncated file is read, with the warning.
    let bytes = std::fs::read(fixture("rav4-10s-json-zstd.mcap")).unwrap();
    let p = write_tmp(dir.path(), "cut.mcap", &bytes[..bytes.len() / 3]);
    let out = crate::common::rcv_est()
        .arg("inspect")
        .arg(&p)
        .assert()
        .code(0);
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.get_output().stdout),
        String::from_utf8_lossy(&out.get_output().stderr)
    );
    assert!(
        text.contains(&format!("byte offset {}", bytes.len() / 3)),
        "{text}"
    );
}

#[test]
fn inner_record_longer_than_its_uncompressed_chunk_is_an_error_not_a_crash() {
    // An uncompressed chunk of 9 bytes whose one record claims 100 bytes.
    let mut chunk = Vec::new();
    chunk.extend_from_slice(&0u64.to_le_bytes()); // start time
    chunk.extend_from_slice(&0u64.to_le_bytes()); // end time
    chunk.extend_from_slice(&9u64.to_le_bytes()); // uncompressed size
    chunk.extend_from_slice(&0u32.to_le_bytes()); // CRC (none)
    chunk.extend_from_slice(&0u32.to_le_bytes()); // compression "" (none)
    chunk.extend_from_slice(&9u64.to_le_bytes()); // compressed size
    chunk.push(0x05);
    chunk.extend_from_slice(&100u64.to_le_bytes());
    let mut b = magic_and_header();
    b.push(0x06);
    b.extend_from_slice(&(chunk.len() as u64).to_le_bytes());
    b.extend_from_slice(&chunk);
    b.extend_from_slice(&[0u8; 200]);
    let dir = tempfile::tempdir().unwrap();
    let p = write_tmp(dir.path(), "inner.mcap", &b);
    // mcap 0.26's LinearReader subtracts the record length from the chunk's
    // remaining bytes without a check: with overflow checks (debug builds)
    // that panics, which read_log turns into an error; in release it wraps
    // and reading goes on into the bytes after the chunk. Either way: an
    // error, no abort.
    let e = read_log(&p, &opts()).unwrap_err();
    assert!(
        matches!(e, Error::Mcap { .. } | Error::BadLog { .. }),
        "{e}"
    );
}
