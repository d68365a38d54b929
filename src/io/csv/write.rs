//! Writing a log directory (for `simulate`).

use super::*;

pub(super) struct Table {
    header: Vec<&'static str>,
    rows: Vec<String>,
}

pub(super) fn opt_cols<T>(samples: &[T], get: impl Fn(&T) -> Option<f64>) -> bool {
    !samples.is_empty() && samples.iter().all(|s| get(s).is_some())
}

pub(super) fn push(line: &mut String, v: f64, decimals: usize) {
    let _ = write!(line, ",{v:.decimals$}");
}

pub(super) fn write_table(path: &Path, table: &Table, force: bool) -> Result<()> {
    write_atomic(path, force, |w| {
        let e = |err: std::io::Error| Error::io(path, err);
        writeln!(w, "{}", table.header.join(",")).map_err(e)?;
        for r in &table.rows {
            writeln!(w, "{r}").map_err(e)?;
        }
        Ok(())
    })
}

/// Writes `log` as a CSV log directory: `imu.csv`, `wheels.csv`,
/// `steering.csv`, `gps.csv` and, when not empty, `road.csv` and `truth.csv`.
/// Optional columns are written when every sample has them.
pub fn write_log_dir(log: &Log, dir: &Path, force: bool) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut tables: Vec<(&str, Table)> = Vec::new();

    // IMU
    {
        let ax = opt_cols(&log.imu, |s| s.ax);
        let az = opt_cols(&log.imu, |s| s.az);
        let gx = opt_cols(&log.imu, |s| s.gx);
        let gy = opt_cols(&log.imu, |s| s.gy);
        let mut header = vec!["t"];
        for (on, name) in [
            (ax, "ax"),
            (true, "ay"),
            (az, "az"),
            (gx, "gx"),
            (gy, "gy"),
            (true, "gz"),
        ] {
            if on {
                header.push(name);
            }
        }
        let rows = log
            .imu
            .iter()
            .map(|s| {
                let mut l = format!("{:.6}", s.t);
                for (on, v) in [
                    (ax, s.ax),
                    (true, Some(s.ay)),
                    (az, s.az),
                    (gx, s.gx),
                    (gy, s.gy),
                    (true, Some(s.gz)),
                ] {
                    if on {
                        push(&mut l, v.unwrap_or(f64::NAN), 6);
                    }
                }
                l
            })
            .collect();
        tables.push(("imu.csv", Table { header, rows }));
    }
    // Wheels
    {
        let header = match log.wheel_unit {
            WheelUnit::AngularRadPerS => vec!["t", "w_fl", "w_fr", "w_rl", "w_rr"],
            WheelUnit::LinearMPerS => vec!["t", "v_fl", "v_fr", "v_rl", "v_rr"],
        };
        let rows = log
            .wheels
            .iter()
            .map(|s| {
                let mut l = format!("{:.6}", s.t);
                for v in s.speed {
                    push(&mut l, v, 5);
                }
                l
            })
            .collect();
        tables.push(("wheels.csv", Table { header, rows }));
    }
    // Steering: road-wheel angles if any sample has them, else sw.
    {
        let road = log
            .steering
            .iter()
            .any(|s| matches!(s.angle, SteerAngle::RoadWheels(_)));
        let header = if road {
            vec!["t", "d_fl", "d_fr", "d_rl", "d_rr"]
        } else {
            vec!["t", "sw"]
        };
        let rows = log
            .steering
            .iter()
            .map(|s| {
                let mut l = format!("{:.6}", s.t);
                match s.angle {
                    SteerAngle::RoadWheels(d) => d.iter().for_each(|v| push(&mut l, *v, 6)),
                    SteerAngle::SteeringWheel(sw) if road => {
                        [sw, sw, 0.0, 0.0].iter().for_each(|v| push(&mut l, *v, 6))
                    }
                    SteerAngle::SteeringWheel(sw) => push(&mut l, sw, 6),
                }
                l
            })
            .collect();
        tables.push(("steering.csv", Table { header, rows }));
    }
    // GPS
    {
        let g = &log.gps;
        let alt = opt_cols(g, |s| s.alt);
        let course = opt_cols(g, |s| s.course);
        let speed = opt_cols(g, |s| s.speed);
        let hacc = opt_cols(g, |s| s.hacc);
        let mut header = vec!["t", "lat", "lon"];
        for (on, n) in [
            (alt, "alt"),
            (course, "course"),
            (speed, "speed"),
            (hacc, "hacc"),
        ] {
            if on {
                header.push(n);
            }
        }
        let rows = g
            .iter()
            .map(|s| {
                let mut l = format!("{:.6},{:.9},{:.9}", s.t, s.lat, s.lon);
                for (on, v, d) in [
                    (alt, s.alt, 3),
                    (course, s.course, 3),
                    (speed, s.speed, 3),
                    (hacc, s.hacc, 3),
                ] {
                    if on {
                        push(&mut l, v.unwrap_or(f64::NAN), d);
                    }
                }
                l
            })
            .collect();
        tables.push(("gps.csv", Table { header, rows }));
    }
    if !log.road.is_empty() {
        let rows = log
            .road
            .iter()
            .map(|s| format!("{:.6},{:.6},{:.6}", s.t, s.bank, s.slope))
            .collect();
        tables.push((
            "road.csv",
            Table {
                header: vec!["t", "bank", "slope"],
                rows,
            },
        ));
    }
    if !log.truth.is_empty() {
        let r = &log.truth;
        let alt = opt_cols(r, |s| s.alt);
        let vx = opt_cols(r, |s| s.vx);
        let vy = opt_cols(r, |s| s.vy);
        let yaw = opt_cols(r, |s| s.yaw);
        let yr = opt_cols(r, |s| s.yaw_rate);
        let mut header = vec!["t", "lat", "lon"];
        for (on, n) in [
            (alt, "alt"),
            (vx, "vx"),
            (vy, "vy"),
            (yaw, "yaw"),
            (yr, "yaw_rate"),
        ] {
            if on {
                header.push(n);
            }
        }
        let rows = r
            .iter()
            .map(|s| {
                let mut l = format!("{:.6},{:.10},{:.10}", s.t, s.lat, s.lon);
                for (on, v, d) in [
                    (alt, s.alt, 4),
                    (vx, s.vx, 4),
                    (vy, s.vy, 4),
                    (yaw, s.yaw, 4),
                    (yr, s.yaw_rate, 5),
                ] {
                    if on {
                        push(&mut l, v.unwrap_or(f64::NAN), d);
                    }
                }
                l
            })
            .collect();
        tables.push(("truth.csv", Table { header, rows }));
    }
    for (name, _) in &tables {
        crate::io::output::check_writable(&dir.join(name), force)?;
    }
    for (name, table) in &tables {
        write_table(&dir.join(name), table, force)?;
    }
    Ok(())
}
