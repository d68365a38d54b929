//! Tests of the accuracy metrics against numbers worked out by hand or by
//! independent tools.
use super::*;

const LAT0: f64 = 59.65;
const LON0: f64 = 17.93;

/// A reference driving east at `v` m/s from (LAT0, LON0), sampled every `dt`.
fn east_reference(n: usize, dt: f64, v: f64) -> (LocalFrame, Vec<RefSample>) {
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let refs = (0..n)
        .map(|i| {
            let t = i as f64 * dt;
            let (lat, lon) = f.to_geodetic(v * t, 0.0);
            RefSample {
                t,
                lat,
                lon,
                alt: None,
                vx: Some(v),
                vy: Some(0.0),
                yaw: Some(0.0),
                yaw_rate: Some(0.0),
            }
        })
        .collect();
    (f, refs)
}

fn pt(f: &LocalFrame, t: f64, x: f64, y: f64) -> TrackPoint {
    let (lat, lon) = f.to_geodetic(x, y);
    TrackPoint::at(t, lat, lon)
}

#[test]
fn percentile_linear_between_order_statistics() {
    // numpy.percentile([1, 2, 3, 4], 50) = 2.5, 95 → 3.85.
    let v = [1.0, 2.0, 3.0, 4.0];
    assert!((percentile_sorted(&v, 0.5) - 2.5).abs() < 1e-12);
    assert!((percentile_sorted(&v, 0.95) - 3.85).abs() < 1e-12);
    assert_eq!(percentile_sorted(&[7.0], 0.95), 7.0);
}

#[test]
fn eq237_puts_the_smaller_sigma_on_062() {
    assert!((cep_eq237(1.0, 3.0) - (0.62 + 1.68)).abs() < 1e-12);
    assert!((cep_eq237(3.0, 1.0) - (0.62 + 1.68)).abs() < 1e-12);
}

#[test]
fn interpolation_at_hand_computed_points() {
    // Reference stands at x = 0..4 m (east, 1 m/s) at t = 0..4 s; the
    // trajectory has samples at t = 0 (x=0, y=0) and t = 4 (x=4, y=2):
    // at t = 1 it is at (1, 0.5) → error (0, 0.5); at t = 3 → (0, 1.5).
    let (f, refs) = east_reference(5, 1.0, 1.0);
    let traj = vec![pt(&f, 0.0, 0.0, 0.0), pt(&f, 4.0, 4.0, 2.0)];
    let ev = evaluate(&traj, &refs, &CepOptions::default()).unwrap();
    assert_eq!(ev.accuracy.n, 5);
    for (k, e) in ev.errors.iter().enumerate() {
        assert!(e.ex.abs() < 1e-6, "{e:?}");
        assert!((e.ey - 0.5 * k as f64).abs() < 1e-6, "{e:?}");
        // Travel is along +x: along = ex, cross = ey.
        assert!((e.cross - e.ey).abs() < 1e-6 && (e.along - e.ex).abs() < 1e-6);
    }
    // mean_y = (0 + .5 + 1 + 1.5 + 2)/5 = 1; sigma_y = sqrt(7.5/5).
    assert!((ev.accuracy.mean_y_m - 1.0).abs() < 1e-6);
    assert!((ev.accuracy.sigma_y_m - (7.5f64 / 5.0).sqrt()).abs() < 1e-6);
    assert!((ev.accuracy.max_m - 2.0).abs() < 1e-6);
    assert!((ev.accuracy.cep50_m - 1.0).abs() < 1e-6);
}

#[test]
fn no_extrapolation_past_the_ends() {
    let (f, refs) = east_reference(11, 1.0, 1.0);
    // Trajectory from t = 2.5 to t = 7.2: reference epochs 3..7 are inside.
    let traj = vec![pt(&f, 2.5, 2.5, 1.0), pt(&f, 7.2, 7.2, 1.0)];
    let ev = evaluate(&traj, &refs, &CepOptions::default()).unwrap();
    assert_eq!(ev.accuracy.n, 5);
    assert_eq!(ev.errors.first().unwrap().t, 3.0);
    assert_eq!(ev.errors.last().unwrap().t, 7.0);
    // No overlap at all is an error, not zeros.
    let late = vec![pt(&f, 20.0, 0.0, 0.0), pt(&f, 21.0, 0.0, 0.0)];
    assert!(evaluate(&late, &refs, &CepOptions::default()).is_err());
}

#[test]
fn an_end_one_rounding_off_is_not_extrapolation() {
    // Reference epochs 0..10 s; a trajectory whose last sample is 1 ulp
    // before 10 s (a float sum of hhmmss) still covers the epoch at 10 s,
    // while 1e-8 of the span before it does not.
    let (f, refs) = east_reference(11, 1.0, 1.0);
    let end = 10.0f64;
    let ulp_before = f64::from_bits(end.to_bits() - 1);
    let traj = vec![pt(&f, 0.0, 0.0, 0.0), pt(&f, ulp_before, ulp_before, 0.0)];
    let ev = evaluate(&traj, &refs, &CepOptions::default()).unwrap();
    assert_eq!(ev.accuracy.n, 11);
    let short = vec![pt(&f, 0.0, 0.0, 0.0), pt(&f, end - 1e-7, end - 1e-7, 0.0)];
    let ev = evaluate(&short, &refs, &CepOptions::default()).unwrap();
    assert_eq!(ev.accuracy.n, 10);
}

#[test]
fn max_gap_drops_epochs_in_long_gaps() {
    let (f, refs) = east_reference(11, 1.0, 1.0);
    let traj = vec![
        pt(&f, 0.0, 0.0, 0.0),
        pt(&f, 1.0, 1.0, 0.0),
        pt(&f, 6.0, 6.0, 0.0),
        pt(&f, 10.0, 10.0, 0.0),
    ];
    let opts = CepOptions {
        max_gap_s: Some(4.5),
        ..CepOptions::default()
    };
    let ev = evaluate(&traj, &refs, &opts).unwrap();
    // Epochs 2..5 lie in the 5-s gap; 7..9 in the 4-s one (kept).
    assert_eq!(ev.accuracy.n, 7);
}

#[test]
fn a_track_is_not_interpolated_across_its_outage() {
    // Reference east at 1 m/s, 1 Hz, t = 0..40, but 30 m north during
    // t = 11..29 (a detour). The track has exact fixes at t = 0..10 and
    // 30..40 (median period 1 s, limit 3 s): the 20-s outage is not
    // scored, so every scored error is 0 and n = 22; with a 25-s limit
    // the 19 detour epochs are scored, each 30 m off.
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let detour = |t: f64| if t > 10.5 && t < 29.5 { 30.0 } else { 0.0 };
    let refs: Vec<RefSample> = (0..=40)
        .map(|i| {
            let t = i as f64;
            let (lat, lon) = f.to_geodetic(t, detour(t));
            RefSample::at(t, lat, lon)
        })
        .collect();
    let traj: Vec<TrackPoint> = (0..=40)
        .filter(|i| *i <= 10 || *i >= 30)
        .map(|i| pt(&f, i as f64, i as f64, 0.0))
        .collect();
    assert!((track_max_gap(&traj).unwrap() - 3.0).abs() < 1e-12);
    let a = evaluate(&traj, &refs, &CepOptions::default())
        .unwrap()
        .accuracy;
    assert_eq!(a.n, 22);
    assert!(a.max_m < 1e-6, "{a:?}");
    let wide = CepOptions {
        max_gap_s: Some(25.0),
        ..CepOptions::default()
    };
    let a = evaluate(&traj, &refs, &wide).unwrap().accuracy;
    assert_eq!(a.n, 41);
    // 19 epochs 30 m off (north), 22 on the line: RMS = 30·√(19/41).
    assert!(
        (a.rms_m - 30.0 * (19.0f64 / 41.0).sqrt()).abs() < 1e-3,
        "{a:?}"
    );
}

#[test]
fn frame_x_axis_follows_initial_travel() {
    // A reference driving north-east: x along the travel, so a trajectory
    // offset 1 m to the left of the travel has ey = +1, ex = 0.
    let east = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let psi = 45f64.to_radians();
    let (c, s) = (psi.cos(), psi.sin());
    let refs: Vec<RefSample> = (0..20)
        .map(|i| {
            let d = i as f64;
            let (lat, lon) = east.to_geodetic(d * c, d * s);
            RefSample::at(d, lat, lon)
        })
        .collect();
    let traj: Vec<TrackPoint> = (0..20)
        .map(|i| {
            let d = i as f64;
            pt(&east, d, d * c - s, d * s + c)
        })
        .collect();
    let ev = evaluate(&traj, &refs, &CepOptions::default()).unwrap();
    assert!((ev.frame.heading0() - psi).abs() < 1e-6);
    assert!((ev.accuracy.mean_y_m - 1.0).abs() < 1e-6);
    assert!(ev.accuracy.mean_x_m.abs() < 1e-6);
    assert!((ev.accuracy.cross_rms_m - 1.0).abs() < 1e-6);
    assert!(ev.accuracy.along_rms_m < 1e-6);
    assert!(ev.accuracy.nees_mean.is_none());
}

#[test]
fn nees_with_a_rotated_covariance() {
    // Reference east; trajectory frame heading 90° (x north). sd_x = 2 m
    // (north), sd_y = 1 m (west). Error 2 m north → eᵀP⁻¹e = 4/4 = 1;
    // error 1 m north + 1 m east → 1/4 + 1/1 = 1.25.
    let (f, refs) = east_reference(3, 1.0, 1.0);
    let rows: Vec<StateRow> = [(0.0, 0.0, 2.0), (1.0, 2.0, 1.0), (2.0, 3.0, 1.0)]
        .iter()
        .map(|&(t, e, n)| {
            let (lat, lon) = f.to_geodetic(e, n);
            StateRow {
                t,
                lat,
                lon,
                sd_x: 2.0,
                sd_y: 1.0,
                ..StateRow::default()
            }
        })
        .collect();
    let traj = TrackPoint::from_estimates(&rows, Some(std::f64::consts::FRAC_PI_2));
    let ev = evaluate(&traj, &refs, &CepOptions::default()).unwrap();
    let nees: Vec<f64> = ev.errors.iter().map(|e| e.nees.unwrap()).collect();
    assert!((nees[0] - 1.0).abs() < 1e-6, "{nees:?}");
    assert!((nees[1] - 1.25).abs() < 1e-6, "{nees:?}");
    assert!((nees[2] - 1.25).abs() < 1e-6, "{nees:?}");
}

#[test]
fn fitted_estimate_frame_heading() {
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.7);
    let rows: Vec<StateRow> = (0..10)
        .map(|i| {
            let (x, y) = (i as f64 * 3.0, (i as f64).powi(2) * 0.2);
            let (lat, lon) = f.to_geodetic(x, y);
            StateRow {
                t: i as f64,
                x,
                y,
                lat,
                lon,
                ..StateRow::default()
            }
        })
        .collect();
    assert!((estimate_frame_heading(&rows).unwrap() - 0.7).abs() < 1e-6);
}

#[test]
fn offset_search_finds_a_known_lag() {
    // Reference on a circle (so the lag is observable in every direction);
    // the trajectory is the same path stamped 0.13 s late.
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let (rad, w) = (50.0, 0.2);
    let pos = |t: f64| (rad * (w * t).sin(), rad * (1.0 - (w * t).cos()));
    let refs: Vec<RefSample> = (0..600)
        .map(|i| {
            let t = i as f64 * 0.05;
            let (x, y) = pos(t);
            let (lat, lon) = f.to_geodetic(x, y);
            RefSample::at(t, lat, lon)
        })
        .collect();
    let traj: Vec<TrackPoint> = (0..300)
        .map(|i| {
            let t = i as f64 * 0.1;
            let (x, y) = pos(t);
            pt(&f, t + 0.13, x, y)
        })
        .collect();
    let opts = CepOptions {
        estimate_offset: true,
        ..CepOptions::default()
    };
    let ev = evaluate(&traj, &refs, &opts).unwrap();
    assert!(
        (ev.accuracy.time_offset_s + 0.13).abs() < 1e-3,
        "{:?}",
        ev.accuracy
    );
    // Chord error of linear interpolation on a 50-m circle at 10 m/s,
    // 0.1-s steps: at most the sagitta r(1 − cos(wΔt/2)) = 2.5 mm.
    let sagitta = rad * (1.0 - (w * 0.1 / 2.0).cos());
    assert!(ev.accuracy.max_m < sagitta + 1e-4, "{:?}", ev.accuracy);
}

#[test]
fn heading_error_wraps_and_interpolates_along_the_shorter_arc() {
    // Reference at 180° throughout. The trajectory goes from 179° (t = 0)
    // to −179° (t = 2): along the shorter arc it is 180° at t = 1 (error
    // 0), −179° = 181° at t = 2 (error 1°), 179° at t = 0 (error −1°):
    // RMS = √((1 + 0 + 1)/3).
    let (f, mut refs) = east_reference(3, 1.0, 1.0);
    for r in &mut refs {
        r.yaw = Some(180.0);
    }
    let mut traj: Vec<TrackPoint> = vec![pt(&f, 0.0, 0.0, 0.0), pt(&f, 2.0, 2.0, 0.0)];
    traj[0].yaw = Some(179.0);
    traj[1].yaw = Some(-179.0);
    let opts = CepOptions {
        yaw: true,
        ..CepOptions::default()
    };
    let a = evaluate(&traj, &refs, &opts).unwrap().accuracy;
    let want = (2.0f64 / 3.0).sqrt();
    assert!(
        (a.rms_yaw_deg.flatten().unwrap() - want).abs() < 1e-9,
        "{a:?}"
    );
    assert!(a.rms_beta_deg.is_none());
    assert_eq!(wrap_deg(-180.0), 180.0);
    assert_eq!(wrap_deg(540.0 + 1.0), -179.0);
}

#[test]
fn side_slip_scored_only_above_three_metres_per_second() {
    // Reference: β = 0 at 10 m/s for t = 0..4, then 1 m/s for t = 5..9.
    // The trajectory carries β = 2° (vy = 10·tan 2°) at every epoch and a
    // wild vy at the slow epochs: only the fast five count, each 2° off.
    let f = LocalFrame::new(LAT0, LON0, 0.0, 0.0);
    let mut refs = Vec::new();
    let mut traj = Vec::new();
    for i in 0..10 {
        let t = i as f64;
        let x = 2.0 * t;
        let v = if i < 5 { 10.0 } else { 1.0 };
        let (lat, lon) = f.to_geodetic(x, 0.0);
        refs.push(RefSample {
            vx: Some(v),
            vy: Some(0.0),
            ..RefSample::at(t, lat, lon)
        });
        let mut p = pt(&f, t, x, 0.0);
        p.vx = Some(10.0);
        p.vy = Some(if i < 5 {
            10.0 * 2f64.to_radians().tan()
        } else {
            5.0
        });
        traj.push(p);
    }
    let opts = CepOptions {
        beta: true,
        ..CepOptions::default()
    };
    let a = evaluate(&traj, &refs, &opts).unwrap().accuracy;
    assert!(
        (a.rms_beta_deg.flatten().unwrap() - 2.0).abs() < 1e-9,
        "{a:?}"
    );
    // All epochs slow: no side-slip epoch, null.
    for r in &mut refs {
        r.vx = Some(1.0);
    }
    let a = evaluate(&traj, &refs, &opts).unwrap().accuracy;
    assert_eq!(a.rms_beta_deg, Some(None));
}

#[test]
fn json_has_exactly_the_spec_keys() {
    let (f, refs) = east_reference(5, 1.0, 1.0);
    let traj = vec![pt(&f, 0.0, 0.0, 0.0), pt(&f, 4.0, 4.0, 2.0)];
    let ev = evaluate(&traj, &refs, &CepOptions::default()).unwrap();
    let v = serde_json::to_value(&ev.accuracy).unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
    keys.sort();
    let mut want = vec![
        "n",
        "cep_m",
        "cep50_m",
        "cep95_m",
        "rms_m",
        "drms2_m",
        "max_m",
        "sigma_x_m",
        "sigma_y_m",
        "mean_x_m",
        "mean_y_m",
        "along_rms_m",
        "cross_rms_m",
        "nees_mean",
        "time_offset_s",
    ];
    want.sort();
    assert_eq!(keys, want);
    assert!(v["nees_mean"].is_null());
    let opts = CepOptions {
        vx: true,
        yaw_rate: true,
        ..CepOptions::default()
    };
    let ev = evaluate(&traj, &refs, &opts).unwrap();
    let v = serde_json::to_value(&ev.accuracy).unwrap();
    assert!(v["rms_vx"].is_null()); // trajectory has no vx: present, null
    assert!(v.get("rms_vy").is_none());
    assert!(v.as_object().unwrap().contains_key("rms_yaw_rate"));
}
