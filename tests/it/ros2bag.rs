//! A real ROS 2 bag (robot_localization's Husky test bag as MCAP, BSD,
//! `tests/data/ros2/LICENSE.robot_localization`): `inspect` of any MCAP file,
//! types decoded from the bag's own schema, a mapping with `field` paths, one
//! vehicle speed, no steering.
use std::path::PathBuf;

use crate::common::{rcv_est, root};
use crate::mcap::{python_has, python_json};
use rcv_est::io::mapping::Mapping;
use rcv_est::io::ReadOptions;

fn bag() -> PathBuf {
    root().join("tests/data/ros2/husky-test1.mcap")
}

fn mapping() -> PathBuf {
    root().join("docs/examples/husky-mapping.toml")
}

/// Message counts of an independent reader (the Python `mcap` package's
/// summary of the file).
const COUNTS: [(&str, u64); 3] = [
    ("/imu/data", 11_865),
    ("/fix", 989),
    ("/husky_velocity_controller/odom", 3_952),
];

#[test]
fn inspect_lists_every_channel_of_a_bag_it_cannot_fuse_and_exits_0() {
    for with_mapping in [false, true] {
        let mut cmd = rcv_est();
        cmd.arg("inspect").arg(bag()).arg("--json");
        if with_mapping {
            cmd.arg("--mapping").arg(mapping());
        }
        let out = cmd.assert().success().get_output().stdout.clone();
        let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
        let ch = v["channels"].as_array().unwrap();
        assert_eq!(ch.len(), 3);
        for (topic, n) in COUNTS {
            let c = ch.iter().find(|c| c["topic"] == topic).unwrap();
            assert_eq!(c["messages"].as_u64(), Some(n), "{topic}");
            assert_eq!(c["message_encoding"], "cdr");
            assert_eq!(c["schema_encoding"], "ros2msg");
        }
        let imu = ch.iter().find(|c| c["topic"] == "/imu/data").unwrap();
        assert_eq!(imu["schema"], "sensor_msgs/msg/Imu");
        // 11,865 messages over 395 s: about 30 Hz.
        let rate = imu["rate_hz"].as_f64().unwrap();
        assert!((rate - 30.0).abs() < 0.5, "{rate}");
        let src = |s: &str| {
            v["sources"]
                .as_array()
                .unwrap()
                .iter()
                .find(|x| x["stream"] == s)
                .unwrap()
                .clone()
        };
        if with_mapping {
            assert!(v.get("error").is_none(), "{}", v["error"]);
            assert_eq!(src("imu")["messages"].as_u64(), Some(11_865));
            assert_eq!(src("wheels")["usable"], true);
            assert_eq!(v["streams"][0]["samples"].as_u64(), Some(11_865));
        } else {
            // Neither /imu nor /wheels: both named, with the keys to set.
            let e = v["error"].as_str().unwrap();
            assert!(e.contains("`/imu`") && e.contains("`/wheels`"), "{e}");
            assert_eq!(src("wheels")["usable"], false);
            let note = src("wheels")["note"].as_str().unwrap().to_string();
            assert!(
                note.contains("[wheels.columns]") && note.contains("v = "),
                "{note}"
            );
        }
    }
    // The table too.
    let out = rcv_est().arg("inspect").arg(bag()).assert().success();
    let text = String::from_utf8_lossy(&out.get_output().stdout).to_string();
    assert!(
        text.contains("/husky_velocity_controller/odom") && text.contains("3952"),
        "{text}"
    );
    assert!(text.contains("MISSING"), "{text}");
}

#[test]
fn fuse_names_every_missing_stream_at_once() {
    let d = tempfile::tempdir().unwrap();
    let out = rcv_est()
        .arg("fuse")
        .arg(bag())
        .arg("-o")
        .arg(d.path())
        .assert()
        .failure();
    let e = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(e.contains("`/imu`") && e.contains("`/wheels`"), "{e}");
    assert!(e.contains("[wheels.columns]"), "{e}");
}

const PY_HUSKY: &str = r#"
import json, sys
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
out = {"imu": [], "odom": []}
with open(sys.argv[1], "rb") as f:
    r = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, m in r.iter_decoded_messages(
            topics=["/imu/data", "/husky_velocity_controller/odom"]):
        st = [m.header.stamp.sec, m.header.stamp.nanosec]
        if channel.topic == "/imu/data":
            a, g = m.linear_acceleration, m.angular_velocity
            out["imu"].append(st + [a.x, a.y, a.z, g.x, g.y, g.z])
        else:
            out["odom"].append(st + [m.twist.twist.linear.x])
print(json.dumps(out))
"#;

/// The schema-driven decoder against the Python `mcap_ros2` reader on the
/// same bytes: every IMU and odometry message, values bit for bit (the
/// mapping's scale −1 is exact), stamps to the nanosecond.
#[test]
fn fields_by_path_equal_the_python_mcap_ros2_reader() {
    if !python_has("mcap_ros2.decoder") {
        return;
    }
    let py = python_json(PY_HUSKY, &bag());
    let opts = ReadOptions {
        mapping: Mapping::from_file(&mapping()).unwrap(),
        ..ReadOptions::default()
    };
    let log = rcv_est::io::read_log(&bag(), &opts).unwrap();
    let stamp = |r: &[f64]| r[0] + r[1] / 1e9;
    let rows = |k: &str| -> Vec<Vec<f64>> {
        py[k]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect()
    };
    let mut imu = rows("imu");
    imu.sort_by(|a, b| stamp(a).total_cmp(&stamp(b)));
    assert_eq!(log.imu.len(), imu.len());
    for (s, r) in log.imu.iter().zip(&imu) {
        assert!((s.t - stamp(r)).abs() < 1e-6, "{} {}", s.t, stamp(r));
        let body = [-r[4], -r[2], r[3], -r[7], -r[5], r[6]];
        let ours = [
            s.ax.unwrap(),
            s.ay,
            s.az.unwrap(),
            s.gx.unwrap(),
            s.gy.unwrap(),
            s.gz,
        ];
        assert_eq!(ours, body, "t = {}", s.t);
    }
    let mut odom = rows("odom");
    odom.sort_by(|a, b| stamp(a).total_cmp(&stamp(b)));
    assert_eq!(log.wheels.len(), odom.len());
    for (w, r) in log.wheels.iter().zip(&odom) {
        assert!((w.t - stamp(r)).abs() < 1e-6);
        assert_eq!(w.speed, [r[2]; 4]);
    }
    assert!(log.steering.is_empty());
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("one vehicle speed `v`") && w.contains("3952 messages")),
        "{:?}",
        log.warnings
    );
}

/// Without the self-repair (`gps.auto_repair = false`) the configured run
/// stands: its track is further from the fixes than their stated scatter
/// allows (σ_b 1 m, more than the fixes' own 0.9 m; see the test below), the
/// estimate check says so, and no GPS-bias variant is run.
#[test]
fn without_the_self_repair_the_husky_track_is_warned_about() {
    let d = tempfile::tempdir().unwrap();
    let cfg = d.path().join("no-repair.toml");
    std::fs::write(&cfg, "[gps]\nauto_repair = false\n").unwrap();
    let out = rcv_est()
        .arg("fuse")
        .arg(bag())
        .arg("--mapping")
        .arg(mapping())
        .arg("--config")
        .arg(&cfg)
        .arg("-o")
        .arg(d.path().join("out"))
        .assert()
        .success();
    let err = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(
        err.contains("estimate check: the fused track is") && err.contains("stated scatter"),
        "{err}"
    );
    assert!(!err.contains("re-ran with the GPS bias σ"), "{err}");
}

/// `fuse` of the bag with the example mapping: runs without steering (and
/// says so), writes no side slip, one row per IMU message, and a track no
/// further from the raw fixes than their stated scatter (issue 19's
/// target, met by the self-repair's GPS-bias step; see the bound below), so
/// no estimate-check warning about it.
#[test]
fn fuse_of_the_husky_bag_runs_without_steering_and_writes_no_side_slip() {
    let d = tempfile::tempdir().unwrap();
    let out = rcv_est()
        .arg("fuse")
        .arg(bag())
        .arg("--mapping")
        .arg(mapping())
        .arg("-o")
        .arg(d.path())
        .assert()
        .success();
    let err = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(err.contains("no steering angles"), "{err}");
    assert!(err.contains("one vehicle speed"), "{err}");
    assert!(!err.contains("estimate check: the fused track is"), "{err}");
    assert!(
        err.contains("re-ran with the GPS bias σ × ")
            && err.contains("to make this the configured run, set nav.gps_bias_sd_m = "),
        "{err}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("summary.json")).unwrap())
            .unwrap();
    let warnings = summary["warnings"].to_string();
    assert!(warnings.contains("no steering angles"), "{warnings}");
    let repair = summary["repair"].as_str().unwrap_or_default();
    assert!(repair.starts_with("the GPS bias σ × "), "{repair}");
    // estimates.csv: t, x, y, lat, lon, yaw, vx, vy, yaw_rate, beta, ...
    let text = std::fs::read_to_string(d.path().join("estimates.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (it, ilat, ilon, ivy, ibeta) = (col("t"), col("lat"), col("lon"), col("vy"), col("beta"));
    let mut track = Vec::new();
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        assert!(c[ivy].is_empty() || c[ivy] == "NaN", "vy = {}", c[ivy]);
        assert!(
            c[ibeta].is_empty() || c[ibeta] == "NaN",
            "beta = {}",
            c[ibeta]
        );
        let num = |i: usize| c[i].parse::<f64>().unwrap();
        track.push((num(it), num(ilat), num(ilon)));
    }
    assert_eq!(track.len(), 11_865);
    let opts = ReadOptions {
        mapping: Mapping::from_file(&mapping()).unwrap(),
        ..ReadOptions::default()
    };
    let log = rcv_est::io::read_log(&bag(), &opts).unwrap();
    assert_eq!(log.gps.len(), 989);
    // The track at each fix's time (nearest row, ≤ 17 ms away at 30 Hz),
    // distance on a local tangent plane (R = 6,371 km).
    let r = 6_371_000.0f64;
    let mut sum2 = 0.0;
    for g in &log.gps {
        let k = track.partition_point(|p| p.0 < g.t).min(track.len() - 1);
        let p = track[k];
        let dn = (p.1 - g.lat).to_radians() * r;
        let de = (p.2 - g.lon).to_radians() * r * g.lat.to_radians().cos();
        sum2 += dn * dn + de * de;
    }
    let rms = (sum2 / log.gps.len() as f64).sqrt();
    eprintln!("husky: track to raw fixes RMS {rms:.3} m");
    // The fixes state their σ per axis (position_covariance; 0.9 m on the
    // first), a 2-D scatter √(mean(2 σ²)) of 1.24 m RMS over the bag: issue
    // 19 asks for a track no further from its fixes than that. That held
    // (0.50 m) only while a log without steering left every hub speed at 0
    // (a zero steering input, cos δ = 0): the dynamics' vx was a fifth of
    // the odometry's and the track followed the fixes. With the odometry
    // used, the configured run's track is 2.05–2.15 m from its fixes. The
    // offset is slow (a 10 s moving mean of it is 1.97 m RMS) and, split
    // along the track's own direction of travel (from lat/lon; `x, y` are
    // in the Local frame, turned by the initial heading), 1.66 m RMS along
    // the track and 1.21 m across it: not a side slip. A sideways velocity
    // σ for the no-steering path did not close it: σ_vy = k·L·|r| (L the
    // wheelbase) in the dead reckoning's white Q_p gave 2.04 m at k = 5 and
    // 1.99 m at k = 20, where the simulated slalom without steering went
    // 2.04 → 2.21 m against its truth; a Gauss–Markov crab angle of
    // 0.02–0.05 rad of vx (τ 5–10 s) gave 2.02 m at best and the slalom
    // 2.28 m.
    // The GPS bias states take it (2.05 → 0.80 m with
    // nav.gps_bias = false), because the navigation KF trusts the dead
    // reckoning (nav.position_noise 0.05 m/√s; 0.15 gives 1.19 m, but on
    // the simulated slalom without steering, where the truth is known, 0.1
    // and 0.2 cost 2.04 → 2.05 and 2.10 m RMS, so it is not the default:
    // which of track and fixes is right here has no reference to say).
    // The bias's σ_b (nav.gps_bias_sd_m, 1 m) is larger than these fixes'
    // stated σ (0.9 m), so the white part of their error is held at its
    // floor (0.2 σ) and the bias states carry all of it. Tying σ_b to the
    // innovations does not help: their likelihood (`rcv-est tune --params
    // nav.gps_bias_sd_m`) is best at σ_b ≈ 1.5 m, since the bias absorbs
    // the dead reckoning's slow error between fixes. A consistent track
    // fitted to its fixes is no further from them than their stated
    // scatter (R − H P Hᵀ ≤ R), so beyond the estimate check's allowance
    // the self-repair halves σ_b until the track is within it (σ_b 0.5 m:
    // 1.48 m, not yet; 0.25 m: 0.92 m, when this bound was set). Bound:
    // 1 × the scatter, issue 19's target, from the fixes' own σ.
    let hacc: Vec<f64> = log.gps.iter().filter_map(|g| g.hacc).collect();
    assert_eq!(hacc.len(), log.gps.len(), "every fix has its σ");
    let scatter = (2.0 * hacc.iter().map(|h| h * h).sum::<f64>() / hacc.len() as f64).sqrt();
    assert!(rms <= scatter, "{rms} m against a scatter of {scatter} m");
    // vx is the odometry's speed (its mean over the moving samples within
    // 5 %; the odometry is read independently of the estimate here).
    let odo: Vec<f64> = log
        .wheels
        .iter()
        .map(|w| w.speed[0])
        .filter(|v| v.abs() > 0.1)
        .collect();
    let odo_mean = odo.iter().sum::<f64>() / odo.len() as f64;
    let ivx = col("vx");
    let vx: Vec<f64> = text
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(ivx)?.parse::<f64>().ok())
        .filter(|v| v.abs() > 0.1)
        .collect();
    let vx_mean = vx.iter().sum::<f64>() / vx.len() as f64;
    assert!(
        (vx_mean / odo_mean - 1.0).abs() < 0.05,
        "vx {vx_mean} m/s against the odometry's {odo_mean} m/s"
    );
}
