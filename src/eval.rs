//! Accuracy evaluation: simulate → fuse → score, over manoeuvres, seeds and
//! variants of the configuration, plus logs with a reference (the bundled
//! RAV4 log). The work behind `rcv-est eval`; the README's tables come from it.
//!
//! Every case is scored exactly as `cep` scores it (SPEC section 5): the
//! estimate and the raw GPS fixes against the log's reference, at the
//! reference's epochs.
use rayon::prelude::*;
use serde::Serialize;

use crate::config::Config;
use crate::estimator::estimate;
use crate::log::Log;
use crate::pipeline::score;
use crate::sim::{simulate, Scenario, SimConfig};
use crate::vehicle::Vehicle;

/// Faults and sensor errors to inject into the simulated logs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Injection {
    /// GPS latency, s.
    pub gps_latency_s: f64,
    /// Fraction of GPS fixes that jump 20–50 m.
    pub gps_outliers: f64,
    /// Effective rolling radius error, fraction.
    pub wheel_radius_error: f64,
    /// Gyro z bias, rad/s.
    pub gyro_bias_rad_s: f64,
}

/// A named configuration to evaluate.
#[derive(Debug, Clone)]
pub struct Variant {
    pub name: String,
    pub config: Config,
}

/// A log that carries its own reference (e.g. the RAV4 sample), with its vehicle.
#[derive(Debug, Clone)]
pub struct RealLog {
    pub name: String,
    pub log: Log,
    pub vehicle: Vehicle,
    /// Configuration overrides for this log (e.g. a known latency), applied to every variant.
    pub latency_s: Option<f64>,
}

/// What to evaluate.
#[derive(Debug, Clone)]
pub struct EvalSettings {
    pub scenarios: Vec<Scenario>,
    pub seeds: Vec<u64>,
    /// Vehicle simulated and estimated.
    pub vehicle: Vehicle,
    pub injection: Injection,
    pub variants: Vec<Variant>,
    pub real_logs: Vec<RealLog>,
}

/// One evaluated case.
#[derive(Debug, Clone, Serialize)]
pub struct EvalRow {
    /// Scenario name or log name.
    pub case: String,
    /// Seed (None for a real log).
    pub seed: Option<u64>,
    pub variant: String,
    /// Position RMS of the raw fixes, m.
    pub raw_rms_m: f64,
    /// Position RMS of the estimate, m.
    pub rms_m: f64,
    /// rms_m / raw_rms_m.
    pub ratio: f64,
    pub cep50_m: f64,
    pub cep95_m: f64,
    pub rms_vx: Option<f64>,
    pub rms_vy: Option<f64>,
    pub rms_yaw_rate: Option<f64>,
    pub nees_mean: Option<f64>,
    /// GPS latency applied (estimated or configured), s.
    pub latency_s: f64,
    /// True latency where known, s.
    pub latency_true_s: Option<f64>,
    pub wheel_scale: Option<f64>,
    pub wheel_scale_true: Option<f64>,
    pub gyro_bias_rad_s: Option<f64>,
    pub gyro_bias_true_rad_s: Option<f64>,
    pub rejected_fixes: usize,
    /// Injected GPS outliers in the log (None without injection).
    pub outliers: Option<usize>,
    /// Fraction of the injected outliers the gate rejected.
    pub outliers_rejected: Option<f64>,
    /// Fraction of the good fixes the gate rejected.
    pub good_rejected: Option<f64>,
    /// Largest distance, m, between the estimate and the estimate of the same
    /// log without outliers, within ±0.5 s of an outlier.
    pub outlier_shift_m: Option<f64>,
    pub runtime_s: f64,
    /// Why the case failed, if it did.
    pub error: Option<String>,
}

fn opt(v: &Option<Option<f64>>) -> Option<f64> {
    v.flatten()
}

fn evaluate_case(job: &Job, variant: &Variant) -> EvalRow {
    let (case, seed, log, vehicle, truth, clean) = (
        &job.case,
        job.seed,
        &job.log,
        &job.vehicle,
        job.truth,
        job.clean.as_ref(),
    );
    let start = std::time::Instant::now();
    let mut row = EvalRow {
        case: case.to_string(),
        seed,
        variant: variant.name.clone(),
        raw_rms_m: f64::NAN,
        rms_m: f64::NAN,
        ratio: f64::NAN,
        cep50_m: f64::NAN,
        cep95_m: f64::NAN,
        rms_vx: None,
        rms_vy: None,
        rms_yaw_rate: None,
        nees_mean: None,
        latency_s: f64::NAN,
        latency_true_s: truth.0,
        wheel_scale: None,
        wheel_scale_true: truth.1,
        gyro_bias_rad_s: None,
        gyro_bias_true_rad_s: truth.2,
        rejected_fixes: 0,
        outliers: None,
        outliers_rejected: None,
        good_rejected: None,
        outlier_shift_m: None,
        runtime_s: 0.0,
        error: None,
    };
    let result = estimate(log, vehicle, &variant.config).and_then(|est| {
        let (acc, raw) = score(&log.truth, &est.rows, est.frame.heading0(), log)?;
        Ok((est, acc, raw))
    });
    row.runtime_s = start.elapsed().as_secs_f64();
    match result {
        Ok((est, acc, raw)) => {
            row.rms_m = acc.rms_m;
            row.cep50_m = acc.cep50_m;
            row.cep95_m = acc.cep95_m;
            row.rms_vx = opt(&acc.rms_vx);
            row.rms_vy = opt(&acc.rms_vy);
            row.rms_yaw_rate = opt(&acc.rms_yaw_rate);
            row.nees_mean = acc.nees_mean;
            if let Some(r) = raw {
                row.raw_rms_m = r.rms_m;
                row.ratio = acc.rms_m / r.rms_m;
            }
            row.latency_s = est.gps_latency_s;
            row.wheel_scale = est.estimated.wheel_scale;
            row.gyro_bias_rad_s = est.estimated.gyro_bias_rad_s;
            row.rejected_fixes = est.rejected_fixes.len();
            if let Some(clean) = clean {
                outlier_stats(&mut row, log, clean, vehicle, variant, &est);
            }
        }
        Err(e) => row.error = Some(e.to_string()),
    }
    row
}

/// Gate statistics against the same log simulated without outliers (the
/// simulator draws outliers from their own random stream, so the two logs
/// differ only in the jumped fixes).
fn outlier_stats(
    row: &mut EvalRow,
    log: &Log,
    clean: &Log,
    vehicle: &Vehicle,
    variant: &Variant,
    est: &crate::estimator::EstimatorOutput,
) {
    if clean.gps.len() != log.gps.len() {
        return;
    }
    let outlier: Vec<bool> = log
        .gps
        .iter()
        .zip(&clean.gps)
        .map(|(a, b)| a.lat != b.lat || a.lon != b.lon)
        .collect();
    let n_out = outlier.iter().filter(|o| **o).count();
    let rejected: std::collections::HashSet<usize> =
        est.rejected_fixes.iter().map(|r| r.0).collect();
    let rej_out = (0..outlier.len())
        .filter(|&i| outlier[i] && rejected.contains(&i))
        .count();
    let rej_good = (0..outlier.len())
        .filter(|&i| !outlier[i] && rejected.contains(&i))
        .count();
    row.outliers = Some(n_out);
    row.outliers_rejected = (n_out > 0).then(|| rej_out as f64 / n_out as f64);
    row.good_rejected = Some(rej_good as f64 / (outlier.len() - n_out).max(1) as f64);
    if let Ok(base) = estimate(clean, vehicle, &variant.config) {
        let mut worst: f64 = 0.0;
        for (i, g) in log.gps.iter().enumerate().filter(|(i, _)| outlier[*i]) {
            let _ = i;
            for (a, b) in est.rows.iter().zip(&base.rows) {
                if (a.t - g.t).abs() <= 0.5 {
                    worst = worst.max((a.x - b.x).hypot(a.y - b.y));
                }
            }
        }
        row.outlier_shift_m = Some(worst);
    }
}

/// One log to evaluate.
struct Job {
    case: String,
    seed: Option<u64>,
    log: Log,
    vehicle: Vehicle,
    /// True (latency, wheel scale, gyro bias) where known.
    truth: (Option<f64>, Option<f64>, Option<f64>),
    /// Latency to configure instead of estimating it.
    latency: Option<f64>,
    /// The same log without the injected GPS outliers.
    clean: Option<Log>,
}

/// Runs every case × variant (in parallel); rows in a stable order.
pub fn evaluate(s: &EvalSettings) -> Vec<EvalRow> {
    evaluate_with_progress(s, &|_, _| {})
}

/// [`evaluate`], telling `progress` (done, total) each time a case × variant
/// finishes: `done` counts up by one from 1 to `total` (the calls are made
/// one at a time, in that order, from the worker threads).
pub fn evaluate_with_progress(
    s: &EvalSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<EvalRow> {
    let mut jobs: Vec<Job> = Vec::new();
    for &sc in &s.scenarios {
        for &seed in &s.seeds {
            let mut c = SimConfig::new(sc);
            c.seed = seed;
            c.gps.latency_s = s.injection.gps_latency_s;
            c.gps.outlier_rate = s.injection.gps_outliers;
            c.wheels.radius_error = s.injection.wheel_radius_error;
            c.imu.gyro_bias_rad_s = s.injection.gyro_bias_rad_s;
            let log = simulate(&c, &s.vehicle);
            let clean = (c.gps.outlier_rate > 0.0).then(|| {
                let mut c0 = c.clone();
                c0.gps.outlier_rate = 0.0;
                simulate(&c0, &s.vehicle)
            });
            let truth = (
                Some(s.injection.gps_latency_s),
                Some(1.0 + s.injection.wheel_radius_error),
                Some(s.injection.gyro_bias_rad_s),
            );
            jobs.push(Job {
                case: sc.name().to_string(),
                seed: Some(seed),
                log,
                vehicle: s.vehicle.clone(),
                truth,
                latency: None,
                clean,
            });
        }
    }
    for r in &s.real_logs {
        jobs.push(Job {
            case: r.name.clone(),
            seed: None,
            log: r.log.clone(),
            vehicle: r.vehicle.clone(),
            truth: (None, None, None),
            latency: r.latency_s,
            clean: None,
        });
    }
    let cases: Vec<(usize, usize)> = (0..jobs.len())
        .flat_map(|j| (0..s.variants.len()).map(move |v| (j, v)))
        .collect();
    let total = cases.len();
    let done = std::sync::Mutex::new(0usize);
    cases
        .par_iter()
        .map(|&(j, v)| {
            let job = &jobs[j];
            let mut variant = s.variants[v].clone();
            if job.latency.is_some() {
                variant.config.gps.latency_s = job.latency;
            }
            let row = evaluate_case(job, &variant);
            // Under the lock, so that the counts arrive in order.
            let mut n = done.lock().unwrap_or_else(|e| e.into_inner());
            *n += 1;
            progress(*n, total);
            row
        })
        .collect()
}

/// Mean and maximum of a field over rows.
pub fn mean_max(rows: &[&EvalRow], f: impl Fn(&EvalRow) -> Option<f64>) -> (f64, f64) {
    let v: Vec<f64> = rows
        .iter()
        .filter_map(|r| f(r))
        .filter(|x| x.is_finite())
        .collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    (
        v.iter().sum::<f64>() / v.len() as f64,
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    )
}
