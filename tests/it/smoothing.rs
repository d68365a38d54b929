//! Integration tests: the RTS smoothers against the forward filters when
//! the fixes carry an error no filter can observe (issue 14's RAV4 minute,
//! docs/real-logs.md "Smoothed against forward").
//!
//! Expected values come from the filters' structure, not their output:
//! positions enter the navigation KF only as differences from the
//! predicted fix, so a constant offset of every fix moves every estimate
//! by that offset; and an RTS smoother, which conditions on all fixes,
//! beats its own forward filter on average over logs.
use rcv_est::config::Config;
use rcv_est::estimator::estimate;
use rcv_est::geo::Enu;
use rcv_est::log::Log;
use rcv_est::pipeline::score;
use rcv_est::sim::{simulate, Scenario, SimConfig};
use rcv_est::vehicle::Vehicle;

/// The log with every fix moved `de` m east and `dn` m north: a receiver
/// with a constant position bias (the RAV4 u-blox's, against its camera
/// reference, is E −0.39, N −0.10 m).
fn with_fix_offset(log: &Log, de: f64, dn: f64) -> Log {
    let mut out = log.clone();
    for g in &mut out.gps {
        let enu = Enu::new(g.lat, g.lon, 0.0);
        let (lat, lon, _) = enu.to_geodetic([de, dn, 0.0]);
        (g.lat, g.lon) = (lat, lon);
    }
    out
}

/// A simulated log with the GPS lagging 0.1 s (the RAV4 u-blox's lag) on
/// top of the simulator's Gauss–Markov error.
fn lagged(sc: Scenario, seed: u64) -> Log {
    let mut c = SimConfig::new(sc);
    c.seed = seed;
    c.gps.latency_s = 0.1;
    simulate(&c, &Vehicle::rcv())
}

fn config(smooth: bool) -> Config {
    Config {
        smooth,
        ..Default::default()
    }
}

/// A constant offset of every fix is not observable: the whole track,
/// forward and smoothed, moves by exactly that offset (within 5 mm over the
/// log; the latency fit and the χ² gate see only differences). So against
/// a reference, a receiver's constant bias passes into every estimate
/// whole, and which of two tracks scores better on one log depends on the
/// bias's direction, not on the tracks (the RAV4's forward track beats its
/// smoother only while its fixes' bias points west).
#[test]
fn a_constant_offset_of_every_fix_moves_the_track_by_that_offset() {
    let log = lagged(Scenario::Slalom, 2);
    let (de, dn) = (0.7, -0.4);
    let moved = with_fix_offset(&log, de, dn);
    for smooth in [false, true] {
        let a = estimate(&log, &Vehicle::rcv(), &config(smooth)).unwrap();
        let b = estimate(&moved, &Vehicle::rcv(), &config(smooth)).unwrap();
        assert_eq!(a.rows.len(), b.rows.len());
        assert_eq!(a.rejected_fixes.len(), b.rejected_fixes.len());
        let mut worst: f64 = 0.0;
        for (ra, rb) in a.rows.iter().zip(&b.rows) {
            let [e, n, _] = Enu::new(ra.lat, ra.lon, 0.0).to_enu(rb.lat, rb.lon, 0.0);
            worst = worst.max((e - de).hypot(n - dn));
        }
        assert!(worst < 0.005, "smooth {smooth}: off by {worst} m");
    }
}

/// Fixes with a constant bias (RAV4-like, E −0.39, N −0.10 m, and the
/// opposite), a 0.1 s lag and the simulator's Gauss–Markov error, over
/// three manoeuvres and seeds 1–3: the smoothed track's mean position RMS
/// against the reference is below the forward filter's for each bias (on
/// single logs either can win: the bias no filter observes dominates).
#[test]
fn smoothing_beats_forward_on_average_with_a_constant_bias_and_a_lag() {
    let rms = |log: &Log, smooth: bool| {
        let est = estimate(log, &Vehicle::rcv(), &config(smooth)).unwrap();
        score(&log.truth, &est.rows, est.frame.heading0(), log)
            .unwrap()
            .0
            .rms_m
    };
    for (de, dn) in [(-0.39, -0.10), (0.39, 0.10)] {
        let (mut smoothed, mut forward) = (0.0, 0.0);
        for sc in [Scenario::StraightUturn, Scenario::Slalom, Scenario::Circle] {
            for seed in 1..=3 {
                let log = with_fix_offset(&lagged(sc, seed), de, dn);
                smoothed += rms(&log, true) / 9.0;
                forward += rms(&log, false) / 9.0;
            }
        }
        assert!(
            smoothed < forward,
            "bias ({de}, {dn}) m: smoothed {smoothed:.3} m, forward {forward:.3} m"
        );
    }
}
