//! Progress: the library's callbacks (`tune_with_progress`,
//! `eval::evaluate_with_progress`) report monotone progress that ends at done,
//! and the command line draws no bar when stderr is not a terminal.
use rcv_est::config::Config;
use rcv_est::eval::{evaluate_with_progress, EvalSettings, Injection, Variant};
use rcv_est::sim::{simulate, Scenario, SimConfig};
use rcv_est::tune::{tune_with_progress, TuneSettings};
use rcv_est::Vehicle;

use crate::common::{rcv_est, sample};

/// Every call of `tune`'s progress: one after the scoring run before the
/// search, one per evaluation, and the final 1; the fractions never fall,
/// stay in (0, 1] and only the last is 1 (the search stopped at
/// `max_evals`, so nothing jumps).
#[test]
fn tune_progress_rises_to_one_once_per_run() {
    let mut c = SimConfig::new(Scenario::Slalom);
    c.duration_s = Some(30.0);
    let log = simulate(&c, &Vehicle::rcv());
    let mut base = Config::default();
    base.gps.latency_s = Some(0.0);
    let s = TuneSettings {
        params: vec!["nav.position_noise".into()],
        max_evals: 4,
        ..TuneSettings::default()
    };
    let mut seen = Vec::new();
    let (_, report) = tune_with_progress(&log, &Vehicle::rcv(), &base, None, &s, &mut |f| {
        seen.push(f)
    })
    .unwrap();
    assert_eq!(seen.len(), report.evaluations + 2, "{seen:?}");
    assert!(seen.windows(2).all(|w| w[1] >= w[0]), "{seen:?}");
    assert!(seen.iter().all(|f| *f > 0.0 && *f <= 1.0), "{seen:?}");
    assert_eq!(seen.last().copied(), Some(1.0));
    assert!(seen[..seen.len() - 1].iter().all(|f| *f < 1.0), "{seen:?}");
    // Evaluation k of n = max_evals is run 1 + k of n + 2.
    let n = s.max_evals as f64 + 2.0;
    for (k, f) in seen[1..seen.len() - 1].iter().enumerate() {
        assert!((f - (k as f64 + 2.0) / n).abs() < 1e-12, "{seen:?}");
    }
}

/// `eval` reports (done, total) once per case × variant, done counting
/// 1, 2, …, total in order, from parallel workers.
#[test]
fn eval_progress_counts_every_case_once_in_order() {
    let base = Config::default();
    let s = EvalSettings {
        scenarios: vec![Scenario::Circle, Scenario::Slalom],
        seeds: vec![1, 2],
        vehicle: Vehicle::rcv(),
        injection: Injection::default(),
        variants: vec![Variant {
            name: "default".into(),
            config: base,
        }],
        real_logs: Vec::new(),
    };
    let seen = std::sync::Mutex::new(Vec::new());
    let rows = evaluate_with_progress(&s, &|done, total| seen.lock().unwrap().push((done, total)));
    let seen = seen.into_inner().unwrap();
    assert_eq!(rows.len(), 4);
    let want: Vec<(usize, usize)> = (1..=4).map(|k| (k, 4)).collect();
    assert_eq!(seen, want);
}

/// With stderr a pipe (not a terminal), `tune` and a single `fuse` that runs
/// longer than the spinner's delay print no progress: stderr holds no
/// carriage return or bar, only what the commands say.
#[test]
fn no_progress_when_stderr_is_not_a_terminal() {
    let d = tempfile::tempdir().unwrap();
    let o = rcv_est()
        .arg("tune")
        .arg(sample("slalom"))
        .args(["--max-evals", "3", "--no-smooth", "-o"])
        .arg(d.path().join("t.toml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains('\r') && !err.contains("tune ["), "{err:?}");
    let o = rcv_est()
        .arg("fuse")
        .arg(sample("comma2k19-rav4"))
        .args(["--vehicle", "rav4", "-o"])
        .arg(d.path().join("f"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains('\r') && !err.contains("fusing"), "{err:?}");
}
