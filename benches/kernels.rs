//! Criterion benchmarks of the estimator's kernels, one call each:
//!
//! - `model/*`: the vehicle model the dynamics UKF propagates its sigma
//!   points through ([`VehicleModel::derivatives`], [`VehicleModel::integrate`]
//!   over one 10 ms IMU interval, [`VehicleModel::hub_speeds`]);
//! - `dynamics_ukf/*`: the 7-state UKF of [`FullModel`] (x = [vx, vy, r, ψ,
//!   b_g, b_ay, k_w]) with `Config::default()` on `Vehicle::rcv()`: one
//!   prediction, each measurement update, and `imu_event` = predict + gyro
//!   update + lateral-accelerometer update, exactly what the event loop of
//!   `dynamics::run` does at an IMU sample;
//! - `nav_kf/*`: a 4-state KF step (predict + 2-D GPS update)
//!   and `nav::filter_pass` per dynamics state.
//!
//! Why: docs/performance.md compares the nanoseconds per call with the flop
//! count of each step (how close to the arithmetic limit the code runs), and
//! these numbers locate a regression that the whole-run benchmark only shows
//! as a total. Every UKF iteration starts from the same warmed-up filter
//! (cloned outside the timed region) so that millions of iterations do not
//! drift into another numerical regime.
//!
//! Run: `cargo bench --bench kernels` (add `-- --quick` for a fast pass).
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use nalgebra::{Matrix2, Matrix2x4, Matrix4, SMatrix, Vector1, Vector2, Vector4};

use rcv_est::config::Config;
use rcv_est::estimator::dynamics::{AyMemo, DynModel, DynState, FullModel, Input};
use rcv_est::estimator::nav;
use rcv_est::estimator::preprocess::GpsIn;
use rcv_est::estimator::vehicle_model::Steer;
use rcv_est::filter::kf::Kf;
use rcv_est::filter::ukf::Ukf;
use rcv_est::vehicle::Vehicle;

/// A steady left turn of the RCV: 8 m/s on a 20 m circle (r = 0.4 rad/s),
/// the `circle` scenario's operating point.
const VX: f64 = 8.0;
const R: f64 = 0.4;
const DELTA: [f64; 4] = [0.06, 0.06, -0.04, -0.04];
/// Mean spacing of the predictions of a simulated log (one per IMU sample,
/// 100 Hz, and per GPS fix, 4 Hz; wheel and steering samples are held for
/// the next one, see `dynamics.rs`), s.
const DT_EVENT: f64 = 1.0 / 104.0;

struct Setup {
    model: FullModel,
    cfg: Config,
    ukf: Ukf<7>,
    u: Input,
    gz: f64,
    ay: f64,
    wheels: [f64; 4],
}

/// The dynamics UKF after 2 s of consistent measurements (covariance settled).
fn setup() -> Setup {
    let cfg = Config::default();
    let model = FullModel::new(&Vehicle::rcv(), &cfg);
    let (x0, p0) = FullModel::init(&cfg, VX, R, 0.0);
    let mut ukf = Ukf::new(x0, p0, &cfg.ukf);
    let u = Input::new(&DELTA, VX);
    let gz = R;
    let ay = model.h_ay(&x0, &u);
    let wheels = model.h_wheels(&x0, &u).unwrap_or([VX; 4]);
    let mut s = Setup {
        model,
        cfg,
        ukf: ukf.clone(),
        u,
        gz,
        ay,
        wheels,
    };
    for k in 0..400 {
        predict(&s.model, &mut ukf, &s.u, DT_EVENT);
        imu_updates(&s, &mut ukf);
        if k % 3 == 0 {
            wheel_update(&s, &mut ukf);
        }
    }
    s.ukf = ukf;
    s
}

fn predict(model: &FullModel, ukf: &mut Ukf<7>, u: &Input, dt: f64) {
    let q = model.q(dt);
    let _ = ukf.predict_only(model, &q, |x| model.f(x, u, dt));
}

fn imu_updates(s: &Setup, ukf: &mut Ukf<7>) {
    let m = &s.cfg.measurement;
    let r_gyro = SMatrix::<f64, 1, 1>::new(m.gyro_rad_s.powi(2));
    let r_ay = SMatrix::<f64, 1, 1>::new(m.ay_m_s2.powi(2));
    let model = &s.model;
    let u = s.u;
    let ay = AyMemo::new();
    ukf.update_linear(
        model,
        &Vector1::new(s.gz),
        &model.gyro_row(),
        &r_gyro,
        |a, b| a - b,
        None,
    );
    ukf.update(
        model,
        &Vector1::new(s.ay),
        &r_ay,
        |x| Vector1::new(ay.h_ay(model, x, &u)),
        |a, b| a - b,
        None,
    );
}

fn wheel_update(s: &Setup, ukf: &mut Ukf<7>) {
    let r = SMatrix::<f64, 4, 4>::identity() * s.cfg.measurement.wheel_m_s.powi(2);
    let model = &s.model;
    let u = s.u;
    ukf.update(
        model,
        &Vector4::from_column_slice(&s.wheels),
        &r,
        |x| Vector4::from_column_slice(&model.h_wheels(x, &u).unwrap_or([0.0; 4])),
        |a, b| a - b,
        None,
    );
}

fn model_benches(c: &mut Criterion) {
    let s = setup();
    let vm = &s.model.vm;
    // The steering trigonometry is formed once per prediction, not per call.
    let st = Steer::new(&DELTA);
    let mut g = c.benchmark_group("model");
    g.bench_function("derivatives", |b| {
        b.iter(|| vm.derivatives(black_box(VX), black_box(0.1), black_box(R), black_box(&st)))
    });
    g.bench_function("integrate_10ms", |b| {
        b.iter(|| {
            vm.integrate(
                black_box(VX),
                black_box(0.1),
                black_box(R),
                black_box(0.3),
                black_box(&st),
                black_box(0.01),
            )
        })
    });
    g.bench_function("hub_speeds", |b| {
        b.iter(|| vm.hub_speeds(black_box(VX), black_box(0.1), black_box(R), black_box(&st)))
    });
    g.finish();
}

fn ukf_benches(c: &mut Criterion) {
    let s = setup();
    let mut g = c.benchmark_group("dynamics_ukf");
    g.bench_function("predict", |b| {
        b.iter_batched_ref(
            || s.ukf.clone(),
            |ukf| predict(&s.model, ukf, &s.u, black_box(DT_EVENT)),
            BatchSize::SmallInput,
        )
    });
    g.bench_function("update_gyro", |b| {
        let m = &s.cfg.measurement;
        let r = SMatrix::<f64, 1, 1>::new(m.gyro_rad_s.powi(2));
        b.iter_batched_ref(
            || s.ukf.clone(),
            |ukf| {
                ukf.update_linear(
                    &s.model,
                    &Vector1::new(black_box(s.gz)),
                    &s.model.gyro_row(),
                    &r,
                    |a, b| a - b,
                    None,
                )
            },
            BatchSize::SmallInput,
        )
    });
    g.bench_function("update_wheels", |b| {
        b.iter_batched_ref(
            || s.ukf.clone(),
            |ukf| wheel_update(&s, ukf),
            BatchSize::SmallInput,
        )
    });
    g.bench_function("imu_event", |b| {
        b.iter_batched_ref(
            || s.ukf.clone(),
            |ukf| {
                predict(&s.model, ukf, &s.u, black_box(DT_EVENT));
                imu_updates(&s, ukf);
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

fn nav_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("nav_kf");
    // One predict + one 2-D position update of a 4-state KF (the navigation KF's first
    // shape; `filter_pass` below times the real 7-state step).
    let mut h = Matrix2x4::zeros();
    h[(0, 0)] = 1.0;
    h[(1, 1)] = 1.0;
    h[(0, 2)] = 1.0;
    h[(1, 3)] = 1.0;
    let phi = (-0.01f64 / 30.0).exp();
    let mut f = Matrix4::identity();
    f[(2, 2)] = phi;
    f[(3, 3)] = phi;
    let q = Matrix4::from_diagonal(&Vector4::new(1e-4, 1e-4, 1e-4, 1e-4));
    let r = Matrix2::identity() * 2.0;
    let kf0 = Kf::new(
        Vector4::new(0.0, 0.0, 0.0, 0.0),
        Matrix4::from_diagonal(&Vector4::new(4.0, 4.0, 1.0, 1.0)),
    );
    g.bench_function("predict", |b| {
        b.iter_batched_ref(
            || kf0.clone(),
            |kf| kf.predict(&f, black_box(&Vector4::new(0.08, 0.0, 0.0, 0.0)), &q),
            BatchSize::SmallInput,
        )
    });
    g.bench_function("predict_update", |b| {
        b.iter_batched_ref(
            || kf0.clone(),
            |kf| {
                kf.predict(&f, black_box(&Vector4::new(0.08, 0.0, 0.0, 0.0)), &q);
                kf.update(&black_box(Vector2::new(0.5, -0.3)), &h, &r, Some(18.0))
            },
            BatchSize::SmallInput,
        )
    });
    // nav::filter_pass over 1000 dynamics states at 100 Hz with 4 Hz fixes: per state.
    let cfg = Config::default();
    let n = 1000;
    let states: Vec<DynState> = (0..n)
        .map(|k| {
            let t = k as f64 * 0.01;
            DynState {
                t,
                vx: VX,
                r: R,
                psi: R * t,
                sd_vx: 0.05,
                sd_vy: 0.05,
                sd_r: 0.01,
                sd_psi: 0.01,
                wheel_scale: 1.0,
                ..Default::default()
            }
        })
        .collect();
    let gps: Vec<GpsIn> = (0..n / 25)
        .map(|i| {
            let t = i as f64 * 0.25 + 0.001;
            GpsIn {
                t,
                index: i,
                e: 20.0 * (R * t).sin(),
                n: 20.0 * (1.0 - (R * t).cos()),
                course: None,
                speed: Some(VX),
                hacc: Some(1.5),
            }
        })
        .collect();
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("run_1000_states", |b| {
        b.iter(|| nav::filter_pass(black_box(&states), black_box(&gps), &cfg, 0.01, false))
    });
    g.finish();
}

/// The cost of the libm calls the model made per wheel (for the flop
/// budget of docs/performance.md): one `atan` and one `sin_cos`, against
/// the estimator's own arctangent (`model::slip`, inlined) and its
/// four-wheel slip-angle block.
fn libm_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("libm");
    g.bench_function("atan", |b| b.iter(|| black_box(0.123f64).atan()));
    g.bench_function("sin_cos", |b| b.iter(|| black_box(0.06f64).sin_cos()));
    g.bench_function("slip_atan", |b| {
        b.iter(|| rcv_est::model::slip::atan(black_box(0.123f64)))
    });
    g.bench_function("slip_angles_4", |b| {
        b.iter(|| {
            rcv_est::model::slip::slip_angles(
                black_box(&[0.3, 0.31, -0.05, -0.04]),
                black_box(&[8.0, 8.1, 7.9, 8.0]),
            )
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    model_benches,
    ukf_benches,
    nav_benches,
    libm_benches
);
criterion_main!(benches);
