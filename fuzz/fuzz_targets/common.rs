// Checks shared by the fuzz targets: what every reader promises whatever
// the bytes (included with `include!`, so each target stays one file).

/// An error of a reader must name the file it came from (SPEC section 1).
#[allow(dead_code)]
fn check_error_names(err: &rcv_est::Error, name: &str) {
    let msg = err.to_string();
    assert!(
        msg.contains(name),
        "error does not name the file `{name}`: {msg}"
    );
}

/// Times that a reader returns are finite and never go backwards.
#[allow(dead_code)]
fn check_times(times: impl Iterator<Item = f64>) {
    let mut previous = f64::NEG_INFINITY;
    for t in times {
        assert!(t.is_finite(), "non-finite time {t}");
        assert!(t >= previous, "time goes backwards: {t} after {previous}");
        previous = t;
    }
}

/// What a log reader promises of a `Log` it returns: every stream's times
/// finite and in order, GPS latitudes and longitudes in range, the
/// required IMU and wheel values finite.
#[allow(dead_code)]
fn check_log(log: &rcv_est::log::Log) {
    check_times(log.imu.iter().map(|s| s.t));
    check_times(log.wheels.iter().map(|s| s.t));
    check_times(log.steering.iter().map(|s| s.t));
    check_times(log.gps.iter().map(|s| s.t));
    check_times(log.road.iter().map(|s| s.t));
    check_times(log.truth.iter().map(|s| s.t));
    for g in &log.gps {
        assert!((-90.0..=90.0).contains(&g.lat) && (-180.0..=180.0).contains(&g.lon));
    }
    for s in &log.imu {
        assert!(s.ay.is_finite() && s.gz.is_finite());
    }
    for s in &log.wheels {
        assert!(s.speed.iter().all(|v| v.is_finite()));
    }
}
