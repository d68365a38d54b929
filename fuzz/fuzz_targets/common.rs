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
