//! The bad-input corpus (`tests/data/bad/`, see its README) and the replay
//! of every input the fuzzers crashed on (`tests/data/fuzz-crashes/`).
//!
//! Every bad input must give exit code 1 (never a panic, 101, or an abort)
//! and a message that names the file. Every fuzz crash must now be read
//! without a panic, by the library and by the binary.
use std::path::{Path, PathBuf};

use rcv_est::io::csv::read_log_from_bytes;
use rcv_est::io::mapping::Mapping;
use rcv_est::io::ReadOptions;

use crate::common::{dir_with, rcv_est, root};

/// A small log that reads and fuses: the background for bad references and
/// mappings.
fn good_log() -> tempfile::TempDir {
    dir_with(&[
        (
            "imu.csv",
            "t,ay,gz\n0.00,0.1,0.01\n0.01,0.1,0.01\n0.02,0.1,0.01\n",
        ),
        (
            "wheels.csv",
            "t,w_fl,w_fr,w_rl,w_rr\n0.00,1,1,1,1\n0.01,1,1,1,1\n0.02,1,1,1,1\n",
        ),
        ("steering.csv", "t,sw\n0.00,0.1\n0.01,0.1\n0.02,0.1\n"),
        ("gps.csv", "t,lat,lon\n0.00,59.65,17.93\n0.02,59.65,17.93\n"),
    ])
}

/// The `expect:` line of a WHY file.
fn expectation(why: &Path) -> String {
    let text = std::fs::read_to_string(why)
        .unwrap_or_else(|_| panic!("{} needs a WHY file ({})", why.display(), why.display()));
    let mut lines = text.lines();
    assert!(
        lines.next().is_some_and(|l| !l.trim().is_empty()),
        "{}: first line says what is wrong",
        why.display()
    );
    text.lines()
        .find_map(|l| l.strip_prefix("expect:"))
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|| panic!("{}: no `expect:` line", why.display()))
}

/// Runs one command and checks exit 1 and the message.
fn check(what: &Path, args: &[&std::ffi::OsStr], expect: &str) -> String {
    let o = rcv_est().args(args).output().expect("run rcv-est");
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}: {:?} exited {:?}\n{stderr}",
        what.display(),
        args,
        o.status.code()
    );
    assert!(
        stderr.contains(expect),
        "{}: the message does not contain `{expect}`:\n{stderr}",
        what.display()
    );
    stderr
}

/// `inspect` on a bad log directory: refused (exit 1, the message), or, for
/// a partial log (a required stream missing, clocks not overlapping),
/// described with a warning that says the same (issue 18 item 8).
fn inspect_describes_or_refuses(what: &Path, expect: &str) {
    let o = rcv_est()
        .args(["inspect".as_ref(), what.as_os_str()])
        .output()
        .expect("run rcv-est");
    if o.status.code() == Some(0) {
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        let warnings = text.split_once("warning").map(|(_, w)| w).unwrap_or("");
        assert!(
            warnings.contains(expect),
            "{}: inspect exited 0 without a warning containing `{expect}`:\n{text}",
            what.display()
        );
    } else {
        check(what, &["inspect".as_ref(), what.as_os_str()], expect);
    }
}

#[test]
fn every_bad_input_is_refused_with_a_message_naming_the_file() {
    let dir = root().join("tests/data/bad");
    let good = good_log();
    let out = tempfile::tempdir().expect("tempdir");
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/data/bad")
        .map(|e| e.expect("entry").path())
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            name != "README.md" && !name.ends_with(".why")
        })
        .collect();
    entries.sort();
    assert!(entries.len() >= 30, "{} entries", entries.len());
    let mut n = 0;
    for p in &entries {
        let name = p.file_name().and_then(|n| n.to_str()).expect("name");
        let os = |s: &Path| s.as_os_str().to_owned();
        if p.is_dir() {
            let expect = expectation(&p.join("WHY"));
            inspect_describes_or_refuses(p, &expect);
            let o = out.path().join(name);
            let msg = check(
                p,
                &["fuse".as_ref(), p.as_os_str(), "-o".as_ref(), o.as_os_str()],
                &expect,
            );
            // A failed run writes nothing.
            assert!(!o.join("estimates.csv").exists(), "{name}: {msg}");
        } else {
            let expect = expectation(&p.with_file_name(format!("{name}.why")));
            let g = os(good.path());
            if name.ends_with(".nmea") || name.ends_with(".vbo") || name.starts_with("truth-") {
                let o = out.path().join(name);
                check(
                    p,
                    &[
                        "fuse".as_ref(),
                        &g,
                        "-o".as_ref(),
                        o.as_os_str(),
                        "--truth".as_ref(),
                        p.as_os_str(),
                        // A bad NMEA sentence is otherwise skipped with a warning.
                        "--strict-nmea".as_ref(),
                    ],
                    &expect,
                );
            } else if name.starts_with("mapping-") {
                check(
                    p,
                    &["inspect".as_ref(), &g, "--mapping".as_ref(), p.as_os_str()],
                    &expect,
                );
            } else {
                check(p, &["inspect".as_ref(), p.as_os_str()], &expect);
            }
        }
        n += 1;
    }
    println!("bad-input corpus: {n} entries refused with exit 1");
}

#[test]
fn the_good_background_log_is_good() {
    // Otherwise the reference and mapping entries would fail for the wrong reason.
    let good = good_log();
    rcv_est().arg("inspect").arg(good.path()).assert().success();
}

/// The inputs of the fuzz target `csv_log`: files separated by NUL bytes.
fn csv_log_parts(data: &[u8]) -> Vec<(&'static str, &[u8])> {
    const FILES: [&str; 6] = [
        "imu.csv",
        "wheels.csv",
        "steering.csv",
        "gps.csv",
        "road.csv",
        "truth.csv",
    ];
    FILES.iter().copied().zip(data.split(|b| *b == 0)).collect()
}

#[test]
fn every_fuzz_crash_is_read_without_a_panic() {
    // One file per crash the fuzzers found, named after the target (see
    // docs/reliability.md): `nmea-*`, `vbo-*`, `mapping-*`, `truth_csv-*`,
    // `csv_log-*`, `mcap-*`. Each must now give Ok or a typed error, never a panic.
    let dir = root().join("tests/data/fuzz-crashes");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).expect("tests/data/fuzz-crashes") {
        let p = e.expect("entry").path();
        let name = p
            .file_name()
            .and_then(|n| n.to_str())
            .expect("name")
            .to_string();
        if name.ends_with(".md") {
            continue;
        }
        let bytes = std::fs::read(&p).expect("read");
        let text = String::from_utf8_lossy(&bytes);
        let target = name.split(['-', '.']).next().unwrap_or("");
        match target {
            "nmea" => {
                for strict in [false, true] {
                    let _ = rcv_est::io::nmea::parse_nmea(&text, &p, strict);
                    let _ = rcv_est::io::nmea::read_nmea(&p, strict);
                }
            }
            "vbo" => {
                let _ = rcv_est::io::vbo::parse_vbo(&text, &p);
            }
            "mapping" => {
                let _ = Mapping::from_toml(&text, &p);
            }
            "truth_csv" => {
                let _ =
                    rcv_est::io::csv::read_truth_csv_from_bytes(&bytes, &p, &Mapping::default());
            }
            "csv_log" => {
                for skip_bad_rows in [false, true] {
                    let opts = ReadOptions {
                        skip_bad_rows,
                        ..ReadOptions::default()
                    };
                    let _ = read_log_from_bytes(&p, &csv_log_parts(&bytes), &opts);
                }
            }
            "mcap" => {
                for skip_bad_rows in [false, true] {
                    let opts = ReadOptions {
                        skip_bad_rows,
                        ..ReadOptions::default()
                    };
                    let _ = rcv_est::io::mcap::read_log_from_bytes(&p, &bytes, &opts);
                    let _ = rcv_est::io::read_log(&p, &opts);
                }
            }
            other => panic!("{name}: unknown fuzz target `{other}`"),
        }
        // The binary too: a reference crash through `fuse --truth`, exit 0
        // or 1, never 101 (panic).
        if matches!(target, "nmea" | "vbo" | "truth_csv") {
            let good = good_log();
            let out = tempfile::tempdir().expect("tempdir");
            let o = rcv_est()
                .arg("fuse")
                .arg(good.path())
                .arg("-o")
                .arg(out.path())
                .arg("--truth")
                .arg(&p)
                .output()
                .expect("run");
            assert!(
                matches!(o.status.code(), Some(0 | 1)),
                "{name}: exit {:?}\n{}",
                o.status.code(),
                String::from_utf8_lossy(&o.stderr)
            );
        }
        n += 1;
    }
    assert!(n > 0, "no fuzz crashes to replay");
    println!("replayed {n} fuzz crash(es)");
}
