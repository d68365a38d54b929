//! `tune`: the fit recovers a known GPS noise on a simulated log, the tuned
//! config round-trips through `fuse --config`, bad inputs exit 1 naming the
//! file, and an existing output is kept without `--force`.
use rcv_est::config::Config;
use rcv_est::estimator::estimate_as_configured;
use rcv_est::metrics::cep::{evaluate, CepOptions, TrackPoint};
use rcv_est::sim::sensors::RAYLEIGH_MEDIAN;
use rcv_est::sim::{simulate, Scenario, SimConfig};
use rcv_est::tune::{tune, Objective, TuneSettings};
use rcv_est::{Log, Vehicle};

use crate::common::{rcv_est, sample};

/// The simulated GPS CEP50, m; its per-axis σ is CEP50 / √(2 ln 2) (the
/// Rayleigh median), 2.5 / 1.1774 = 2.123 m.
const CEP50_M: f64 = 2.5;

/// A slalom log whose GPS error is white (no Gauss–Markov share) and whose
/// fixes carry no `hacc`, so that the filter's R is `gps.sigma_m` and the
/// true value is known: σ = CEP50 / 1.1774 per axis.
fn white_gps_log(seed: u64) -> Log {
    let mut c = SimConfig::new(Scenario::Slalom);
    c.seed = seed;
    c.duration_s = Some(90.0);
    c.gps.cep50_m = CEP50_M;
    c.gps.bias_share = 0.0;
    let mut log = simulate(&c, &Vehicle::rcv());
    for g in &mut log.gps {
        g.hacc = None;
    }
    log
}

/// The base config: the filter's GPS model matches the simulation's (no
/// bias states, no latency) except for the σ being fitted.
fn base(sigma_m: f64) -> Config {
    let mut c = Config::default();
    c.nav.gps_bias = false;
    c.gps.latency_s = Some(0.0);
    c.gps.sigma_m = sigma_m;
    c
}

fn only_sigma(objective: Objective) -> TuneSettings {
    TuneSettings {
        objective,
        params: vec!["gps.sigma_m".into()],
        // A first step of 0.3 decades: from a start a whole decade off, the
        // search grid does not pass through the true value, so the result
        // shows the search's own convergence.
        initial_step_decades: 0.3,
        min_step_decades: 0.02,
        ..TuneSettings::default()
    }
}

/// Starting 10× too large and 10× too small, the innovation likelihood
/// brings `gps.sigma_m` back to the simulated σ within a factor 1.25.
///
/// Why 1.25: (a) the ML estimate of a variance from N two-dof innovations
/// has a relative standard error of 1/√N, so σ̂ has 1/(2√N); the 90 s log
/// has N ≈ 360 fixes, 2.6 %, about 8 % at 3 standard errors. (b) The search
/// ends with a step of 0.02 decades, so the optimum is found to within a
/// factor 10^0.02 = 1.047. (c) S = HPHᵀ + R: what the dead reckoning's P
/// gets wrong is absorbed by R; P between 4 Hz fixes is a few tenths of a
/// m² against R ≈ 4.5 m², a few % on σ. Together under 20 %; 25 % leaves
/// margin while still failing on a fit that stays a factor 10 (or even 1.3)
/// off.
#[test]
fn likelihood_recovers_the_gps_sigma_from_10x_off() {
    let truth_sigma = CEP50_M / RAYLEIGH_MEDIAN;
    let log = white_gps_log(11);
    let v = Vehicle::rcv();
    for start in [10.0 * truth_sigma, 0.1 * truth_sigma] {
        let (cfg, report) = tune(
            &log,
            &v,
            &base(start),
            None,
            &only_sigma(Objective::Innovations),
        )
        .unwrap();
        let got = cfg.gps.sigma_m;
        eprintln!(
            "start {start:.3} m → fitted {got:.3} m (simulated {truth_sigma:.3} m), {} evaluations",
            report.evaluations
        );
        assert!(
            got / truth_sigma < 1.25 && truth_sigma / got < 1.25,
            "start {start:.3} m: fitted σ {got:.3} m, simulated {truth_sigma:.3} m"
        );
        assert_eq!(report.params.len(), 1);
        assert_eq!(report.params[0].after, got);
        assert!(report.score_after < report.score_before);
        // The consequence to report: GPS NIS per dof near 1 (χ² mean of 2 dof over 2).
        let nis = report.after.nis_per_dof["gps"];
        assert!((0.7..1.4).contains(&nis), "NIS/dof {nis}");
        // Everything not fitted is the base's.
        let mut back = cfg.clone();
        back.gps.sigma_m = start;
        // A tuned config is run as it is (no self-repair).
        back.gps.auto_repair = true;
        assert_eq!(back, base(start));
    }
}

/// With the truth objective, starting 10× too large, the fit is at least
/// as accurate as the config with the simulated σ (computed here directly
/// through the estimator and the CEP module), within 2 %.
#[test]
fn truth_objective_is_as_good_as_the_true_sigma() {
    let truth_sigma = CEP50_M / RAYLEIGH_MEDIAN;
    let log = white_gps_log(12);
    let v = Vehicle::rcv();
    let reference = log.truth.clone();
    let rms = |c: &Config| {
        let est = estimate_as_configured(&log, &v, c).unwrap();
        let pts = TrackPoint::from_estimates(&est.rows, Some(est.frame.heading0()));
        evaluate(&pts, &reference, &CepOptions::default())
            .unwrap()
            .accuracy
            .rms_m
    };
    let at_truth = rms(&base(truth_sigma));
    let start = base(10.0 * truth_sigma);
    let (cfg, report) = tune(
        &log,
        &v,
        &start,
        Some(&reference),
        &only_sigma(Objective::Truth),
    )
    .unwrap();
    let tuned = rms(&cfg);
    eprintln!(
        "truth objective: σ {:.3} m, RMS {tuned:.4} m (at the simulated σ {truth_sigma:.3} m: {at_truth:.4} m)",
        cfg.gps.sigma_m
    );
    assert!((report.score_after - tuned).abs() < 1e-9);
    assert!((report.score_before - rms(&start)).abs() < 1e-9);
    assert!(
        tuned <= at_truth * 1.02,
        "tuned RMS {tuned:.4} m, at the true σ {at_truth:.4} m"
    );
}

#[test]
fn truth_objective_needs_a_reference_and_names_unknown_params() {
    let log = white_gps_log(13);
    let v = Vehicle::rcv();
    let e = tune(&log, &v, &base(2.0), None, &only_sigma(Objective::Truth)).unwrap_err();
    assert!(e.to_string().contains("reference"), "{e}");
    let s = TuneSettings {
        params: vec!["gps.sigma".into()],
        ..TuneSettings::default()
    };
    let e = tune(&log, &v, &base(2.0), None, &s).unwrap_err();
    assert!(e.to_string().contains("gps.sigma"), "{e}");
}

/// A short run on the slalom sample (its fixes have hacc, so `gps.sigma_m`
/// is skipped): the file has its comment header, `fuse --config` accepts it
/// as it is, the fused run used exactly the tuned values, and it reproduces
/// the accuracy the report gives for the tuned config.
#[test]
fn tuned_config_round_trips_through_fuse() {
    let d = tempfile::tempdir().unwrap();
    let toml = d.path().join("tuned.toml");
    let truth = sample("slalom").join("truth.csv");
    let out = rcv_est()
        .arg("tune")
        .arg(sample("slalom"))
        .arg("--truth")
        .arg(&truth)
        .args(["--objective", "innovations"])
        .args([
            "--params",
            "gps.sigma_m,nav.position_noise,measurement.course_deg",
        ])
        .args(["--max-evals", "8", "--json", "-o"])
        .arg(&toml)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let j: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let report = &j["report"];
    assert_eq!(report["objective"], "innovations");
    assert!(report["evaluations"].as_u64().unwrap() <= 8);
    let fitted: Vec<&str> = report["params"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(fitted, ["nav.position_noise", "measurement.course_deg"]);
    assert_eq!(report["skipped"][0]["name"], "gps.sigma_m");
    assert!(report["skipped"][0]["reason"]
        .as_str()
        .unwrap()
        .contains("hacc"));

    let text = std::fs::read_to_string(&toml).unwrap();
    assert!(text.starts_with("# rcv-est"), "{text}");
    assert!(text.contains("# objective: innovations"), "{text}");
    assert!(text.contains("slalom"), "{text}");
    let cfg = Config::from_file(&toml).unwrap();
    let after = |name: &str| {
        report["params"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap()["after"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(cfg.nav.position_noise, after("nav.position_noise"));
    assert_eq!(cfg.measurement.course_deg, after("measurement.course_deg"));
    // The latency of the fit is written into the file.
    assert_eq!(
        cfg.gps.latency_s,
        Some(report["gps_latency_s"].as_f64().unwrap())
    );

    let run = d.path().join("run");
    rcv_est()
        .arg("fuse")
        .arg(sample("slalom"))
        .arg("--config")
        .arg(&toml)
        .arg("--truth")
        .arg(&truth)
        .arg("-o")
        .arg(&run)
        .assert()
        .success();
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("summary.json")).unwrap()).unwrap();
    let used: Config = serde_json::from_value(summary["config"].clone()).unwrap();
    assert_eq!(used, cfg);
    let fused = summary["cep"]["rms_m"].as_f64().unwrap();
    let reported = report["after"]["rms_m"].as_f64().unwrap();
    assert!((fused - reported).abs() < 1e-9, "{fused} vs {reported}");
}

#[test]
fn existing_output_is_kept_without_force() {
    let d = tempfile::tempdir().unwrap();
    let toml = d.path().join("tuned.toml");
    std::fs::write(&toml, "keep me\n").unwrap();
    let args = |force: bool| {
        let mut c = rcv_est();
        c.arg("tune")
            .arg(sample("slalom"))
            .args([
                "--params",
                "nav.position_noise",
                "--max-evals",
                "3",
                "-q",
                "-o",
            ])
            .arg(&toml);
        if force {
            c.arg("--force");
        }
        c
    };
    let out = args(false).assert().code(1).get_output().clone();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("tuned.toml") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&toml).unwrap(), "keep me\n");
    args(true).assert().success();
    let text = std::fs::read_to_string(&toml).unwrap();
    assert!(text.starts_with("# rcv-est"), "{text}");
    Config::from_file(&toml).unwrap();
}

/// Runs `rcv-est tune LOG ARGS... -o OUT`, expects exit 1, returns stderr.
fn tune_fails(log: &std::path::Path, args: &[&std::ffi::OsStr], out: &std::path::Path) -> String {
    let o = rcv_est()
        .arg("tune")
        .arg(log)
        .args(args)
        .arg("-o")
        .arg(out)
        .assert()
        .code(1)
        .get_output()
        .clone();
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bad_inputs_exit_1_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    let toml = d.path().join("t.toml");
    let missing = d.path().join("no-such-truth.csv");
    let err = tune_fails(
        &sample("slalom"),
        &["--truth".as_ref(), missing.as_os_str()],
        &toml,
    );
    assert!(err.contains("no-such-truth.csv"), "{err}");
    assert!(!toml.exists());

    let err = tune_fails(&d.path().join("no-such-log"), &[], &toml);
    assert!(err.contains("no-such-log"), "{err}");

    let bad_cfg = d.path().join("bad.toml");
    std::fs::write(&bad_cfg, "[gps]\nsigma_m = -1.0\n").unwrap();
    let err = tune_fails(
        &sample("slalom"),
        &["--config".as_ref(), bad_cfg.as_os_str()],
        &toml,
    );
    assert!(
        err.contains("bad.toml") && err.contains("gps.sigma_m"),
        "{err}"
    );

    for (args, needle) in [
        (["--objective", "truth"], "--truth"),
        (["--params", "gps.sigma"], "gps.sigma"),
        (["--max-evals", "0"], "--max-evals"),
    ] {
        let a: Vec<&std::ffi::OsStr> = args.iter().map(|x| x.as_ref()).collect();
        let err = tune_fails(&sample("slalom"), &a, &toml);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    assert!(!toml.exists());
}

/// The filters' ln det S is that of the innovation covariance before the
/// update, S = H P Hᵀ + R: with P = I₂, H = I₂, R = I₂, S = 2 I₂, ln det S =
/// 2 ln 2, and NIS = |ν|²/2. The UKF on the same linear model gives the same
/// (the unscented transform is exact for linear maps).
#[test]
fn filters_report_ln_det_s_of_the_prior_innovation_covariance() {
    use nalgebra::{Matrix2, Vector2};
    use rcv_est::filter::kf::Kf;
    use rcv_est::filter::ukf::{SigmaParams, StateSpace, Ukf};
    let z = Vector2::new(1.0, 2.0);
    let mut kf = Kf::<2>::new(Vector2::zeros(), Matrix2::identity());
    let o = kf.update(&z, &Matrix2::identity(), &Matrix2::identity(), None);
    assert!(
        (o.ln_det_s - 2.0 * 2f64.ln()).abs() < 1e-12,
        "{}",
        o.ln_det_s
    );
    assert!((o.nis - 2.5).abs() < 1e-12);
    // Gated out: still reported.
    let mut kf = Kf::<2>::new(Vector2::zeros(), Matrix2::identity());
    let o = kf.update(&z, &Matrix2::identity(), &Matrix2::identity(), Some(1.0));
    assert!(!o.accepted);
    assert!((o.ln_det_s - 2.0 * 2f64.ln()).abs() < 1e-12);

    struct Plain;
    impl StateSpace<2> for Plain {}
    let mut ukf = Ukf::<2>::new(
        Vector2::zeros(),
        Matrix2::identity(),
        &SigmaParams::default(),
    );
    let o = ukf.update(&Plain, &z, &Matrix2::identity(), |x| *x, |a, b| a - b, None);
    assert!(
        (o.ln_det_s - 2.0 * 2f64.ln()).abs() < 1e-9,
        "{}",
        o.ln_det_s
    );
    assert!((o.nis - 2.5).abs() < 1e-9);
}
