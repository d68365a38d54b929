//! Real receivers' NMEA logs (gpsd's test suite, `tests/data/nmea/`) and a
//! VBOX-Sport-like `.vbo`: what is good is read, what is bad is skipped and
//! named once, `--strict-nmea` refuses. Every number below is read by hand
//! from the sentences' digits (ddmm.mmmm → dd + mm.mmmm/60; hhmmss.ss →
//! seconds), not from the program.
use std::path::PathBuf;

use predicates::prelude::PredicateBooleanExt;
use rcv_est::io::nmea::read_nmea;
use rcv_est::io::reference::read_reference;
use rcv_est::io::ReadOptions;

use crate::common::{rcv_est, root};

fn data(name: &str) -> PathBuf {
    root().join("tests/data").join(name)
}

fn nmea(name: &str) -> PathBuf {
    data(&format!("nmea/{name}.nmea"))
}

#[test]
fn clean_logs_read_every_epoch_without_warnings() {
    // bu353-glonass: 9 epochs. Line 12, $GNRMC,081411.000,A,5541.1955,N,
    // 03737.2872,E: 08:14:11 = 29 651 s, an RMC alone (no height).
    let r = read_nmea(&nmea("bu353-glonass"), false).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    assert_eq!(r.epochs.len(), 9);
    let e = &r.epochs[0];
    assert_eq!(e.t, 29_651.0);
    assert!((e.lat - (55.0 + 41.1955 / 60.0)).abs() < 1e-12);
    assert!((e.lon - (37.0 + 37.2872 / 60.0)).abs() < 1e-12);
    assert_eq!(e.alt, None);
    // Line 14, $GPGGA,081412.000,...,66.2,M,14.5,M: 66.2 + 14.5 m.
    assert!((r.epochs[1].alt.unwrap() - 80.7).abs() < 1e-9);
    // beidou-bd: 5 no-fix epochs (quality 0, status V), then 5 fixes; the
    // first at 07:41:55.799 = 27 715.799 s, 156.9 + 8.3 m, 0.30 kn.
    let r = read_nmea(&nmea("beidou-bd"), false).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    assert_eq!(r.epochs.len(), 5);
    let e = &r.epochs[0];
    assert_eq!(e.t, 27_715.799);
    assert!((e.lat - (31.0 + 14.8770 / 60.0)).abs() < 1e-12);
    assert!((e.lon - (121.0 + 35.2463 / 60.0)).abs() < 1e-12);
    assert!((e.alt.unwrap() - 165.2).abs() < 1e-9);
    assert!((e.speed.unwrap() - 0.30 * 1852.0 / 3600.0).abs() < 1e-12);
}

#[test]
fn a_line_cut_short_loses_only_itself() {
    // ublox-8: 73 epochs from 00:09:41 to 00:10:53; the last, line 1018
    // `$GNRMC,001053.00,A,4404.14083,N,12118.85886,W,0.`, is cut off by the
    // logger (8 fields, no checksum): skipped and named, the 72 others read.
    let r = read_nmea(&nmea("ublox-8"), false).unwrap();
    assert_eq!(r.epochs.len(), 72);
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    let w = &r.warnings[0];
    assert!(
        w.contains("skipped 1 bad") && w.contains("line 1018: RMC: cut short"),
        "{w}"
    );
    let (a, b) = (&r.epochs[0], &r.epochs[71]);
    // Line 12: $GNGGA,000941.00,4404.13387,N,12118.85628,W,...,1144.8,M,-21.4,M.
    assert_eq!(a.t, 581.0);
    assert!((a.lat - (44.0 + 4.13387 / 60.0)).abs() < 1e-12);
    assert!((a.lon + (121.0 + 18.85628 / 60.0)).abs() < 1e-12);
    assert!((a.alt.unwrap() - 1123.4).abs() < 1e-9);
    // Line 1006: $GNGGA,001052.00,4404.14081,N,12118.85894,W.
    assert_eq!(b.t, 652.0);
    assert!((b.lat - (44.0 + 4.14081 / 60.0)).abs() < 1e-12);
    let err = read_nmea(&nmea("ublox-8"), true).unwrap_err().to_string();
    assert!(
        err.contains("ublox-8.nmea:1018") && err.contains("no checksum"),
        "{err}"
    );
}

#[test]
fn wrong_checksums_are_skipped_the_rest_read() {
    // firefly-II: each GGA (lines 6, 9, ..., 72) fails its checksum (its
    // fix-quality field is empty); the 23 RMC of 00:59:47 … 01:00:09 are good.
    let r = read_nmea(&nmea("firefly-II"), false).unwrap();
    assert_eq!(r.epochs.len(), 23);
    assert_eq!(r.epochs[0].t, 3587.0);
    assert_eq!(r.epochs[22].t, 3609.0);
    assert!((r.epochs[0].lat - (37.0 + 15.6616 / 60.0)).abs() < 1e-12);
    assert!((r.epochs[22].lon + (121.0 + 57.6699 / 60.0)).abs() < 1e-12);
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    let w = &r.warnings[0];
    assert!(w.contains("skipped 23 bad"), "{w}");
    assert!(
        w.contains("line 6: GGA: wrong checksum (*54 in the file"),
        "{w}"
    );
    assert!(w.contains("line 18:") && w.contains("and 18 more"), "{w}");
    let err = read_nmea(&nmea("firefly-II"), true)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("firefly-II.nmea:6") && err.contains("checksum"),
        "{err}"
    );
}

#[test]
fn checksum_less_sentences_are_read_and_counted() {
    // hp58534a: two GGA without checksum, lines 8 and 15: 22:24:49 and
    // 22:24:50, 33° 49.0337' S, 18° 43.9282' E, 115.4 + 33.3 m.
    let r = read_nmea(&nmea("hp58534a"), false).unwrap();
    assert_eq!(r.epochs.len(), 2);
    assert_eq!((r.epochs[0].t, r.epochs[1].t), (80_689.0, 80_690.0));
    assert!((r.epochs[0].lat + (33.0 + 49.0337 / 60.0)).abs() < 1e-12);
    assert!((r.epochs[0].lon - (18.0 + 43.9282 / 60.0)).abs() < 1e-12);
    assert!((r.epochs[0].alt.unwrap() - 148.7).abs() < 1e-9);
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    assert!(r.warnings[0].contains("2 GGA/RMC sentence(s) without a checksum"));
    assert!(r.warnings[0].contains("line 8, 15"), "{:?}", r.warnings);
}

#[test]
fn no_fix_at_all_says_what_was_skipped() {
    // skytraq: 17 GGA of quality 0 and 17 RMC of status V, nothing else.
    let err = read_nmea(&nmea("skytraq"), false).unwrap_err().to_string();
    assert!(err.contains("17 GGA of fix quality 0"), "{err}");
    assert!(err.contains("17 RMC of status V"), "{err}");
}

#[test]
fn cep_prints_the_warning_and_strict_refuses() {
    let f = nmea("ublox-8");
    let out = rcv_est()
        .args(["cep", "--json", "--truth"])
        .arg(&f)
        .arg(&f)
        .assert()
        .success();
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    // Once for the reference, once for the EST (the same file).
    assert_eq!(stderr.matches("warning: ").count(), 2, "{stderr}");
    assert!(stderr.contains("line 1018"), "{stderr}");
    let j: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(j["n"], 72);
    let out = rcv_est()
        .args(["cep", "--strict-nmea", "--truth"])
        .arg(&f)
        .arg(&f)
        .assert()
        .code(1);
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(stderr.contains("ublox-8.nmea:1018"), "{stderr}");
}

#[test]
fn vbox_sport_column_name_with_a_space() {
    // 14 channels in [header], 15 words in [column names] ("battery vo").
    let r = read_reference(&data("vbox-sport.vbo"), &ReadOptions::default()).unwrap();
    let s = r.samples;
    assert_eq!(s.len(), 3);
    // 00:02:31.22 … 00:02:31.42, exact: 151.42, not 120 + 31.42.
    assert_eq!(s[0].t, 151.22);
    assert_eq!(s[2].t, 151.42);
    // 3574.812' / 60 = 59.5802° N; −1075.8' west-positive = 17.93° E.
    assert!((s[0].lat - 59.5802).abs() < 1e-12);
    assert!((s[0].lon - 17.93).abs() < 1e-12);
    assert!((s[0].vx.unwrap() - 10.0).abs() < 1e-12); // 36 km/h
                                                      // Scored against itself: no epoch lost at the end.
    let v = data("vbox-sport.vbo");
    let out = rcv_est()
        .args(["cep", "--json", "--truth"])
        .arg(&v)
        .arg(&v)
        .assert()
        .success();
    let j: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(j["n"], 3);
}

#[test]
fn vbo_field_count_mismatch_names_both_lists() {
    let text = std::fs::read_to_string(data("vbox-sport.vbo")).unwrap();
    let text = text.replace(" 4.11 031.5", " 031.5");
    let err = rcv_est::io::vbo::parse_vbo(&text, std::path::Path::new("s.vbo"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("s.vbo:34: 13 fields"), "{err}");
    assert!(
        err.contains("has 14 (sats, time, lat,") && err.contains("battery vo, temp)"),
        "{err}"
    );
    assert!(
        err.contains("[header] 14 channels (satellites, time,"),
        "{err}"
    );
    assert!(
        err.contains("battery voltage, internal temperature)"),
        "{err}"
    );
}

#[test]
fn a_bad_vbo_row_is_skipped_with_a_warning_unless_strict() {
    // The sample's rows are lines 32–34. A copy of line 33 with a time that
    // is not hhmmss.ss goes in as line 33, and the last row (now line 35)
    // loses a field: both skipped, counted and named in one warning; the
    // first two rows read.
    let text = std::fs::read_to_string(data("vbox-sport.vbo")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    assert!(lines[33].starts_with("010 000231.42"), "{}", lines[33]);
    let bad_time = lines[32].replacen("000231.32", "00:02:31", 1);
    lines.insert(32, bad_time);
    lines[34] = lines[34].replace(" 4.11 031.5", " 031.5");
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("bad.vbo");
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let r = read_reference(&p, &ReadOptions::default()).unwrap();
    assert_eq!(r.samples.len(), 2);
    assert_eq!((r.samples[0].t, r.samples[1].t), (151.22, 151.32));
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    let w = &r.warnings[0];
    assert!(w.contains("bad.vbo: skipped 2 bad row(s)"), "{w}");
    assert!(
        w.contains("(line 33: column `time`: not a time hhmmss.ss")
            && w.contains("; line 35: 13 fields"),
        "{w}"
    );
    assert!(w.contains("--strict-nmea"), "{w}");
    // Strict: the first bad row is the error, naming file and line.
    let strict = ReadOptions {
        strict_nmea: true,
        ..Default::default()
    };
    let err = read_reference(&p, &strict).unwrap_err().to_string();
    assert!(
        err.contains("bad.vbo:33: column `time`: not a time"),
        "{err}"
    );
    // The CLI prints the warning and scores the rest.
    rcv_est()
        .args(["cep", "--json", "--truth"])
        .arg(data("vbox-sport.vbo"))
        .arg(&p)
        .assert()
        .success()
        .stderr(predicates::str::contains("warning: ").and(predicates::str::contains("line 35")));
    rcv_est()
        .args(["cep", "--json", "--strict-nmea", "--truth"])
        .arg(data("vbox-sport.vbo"))
        .arg(&p)
        .assert()
        .failure()
        .stderr(predicates::str::contains("bad.vbo:33"));
}
