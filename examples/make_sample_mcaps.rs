//! Makes the MCAP copies of two sample logs, each written by rcv-est's MCAP
//! writer (JSON channels, zstd) so that both forms hold the same numbers:
//!
//! - `slalom.mcap` from `slalom/`, read by the CSV log reader;
//! - `comma2k19-rav4.mcap` from `comma2k19-rav4/`, its cells parsed here
//!   one by one with `str::parse`, as they are in the files (the CSV log
//!   reader writes a `-0.000000` cell as 0.0, not −0.0).
//!
//! ```text
//! cargo run --example make_sample_mcaps [-- DIR]    DIR: default sample-logs/
//! ```
//!
//! Overwrites the two files in DIR. Test
//! `mcap::sample_mcaps_are_remade_byte_for_byte` checks that the tracked
//! files are what this writes.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use rcv_est::io::{mcap::write_log, read_log, ReadOptions};
use rcv_est::log::{
    GpsFix, ImuSample, Log, RefSample, SteerAngle, SteeringSample, WheelSample, WheelUnit,
};

type Columns = BTreeMap<String, Vec<f64>>;

/// One all-numeric CSV file as {header: column}.
fn columns(path: &Path) -> Result<Columns, String> {
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let header: Vec<String> = r
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut cols: Columns = header.iter().map(|h| (h.clone(), Vec::new())).collect();
    for rec in r.records() {
        let rec = rec.map_err(|e| format!("{}: {e}", path.display()))?;
        for (h, cell) in header.iter().zip(rec.iter()) {
            let v = cell
                .parse()
                .map_err(|e| format!("{}: column {h}: {cell:?}: {e}", path.display()))?;
            if let Some(c) = cols.get_mut(h) {
                c.push(v);
            }
        }
    }
    Ok(cols)
}

/// The comma2k19 RAV4 CSV log (SPEC section 2 names; wheel speeds in m/s).
fn rav4(dir: &Path) -> Result<Log, String> {
    let read = |s: &str| columns(&dir.join(format!("{s}.csv")));
    let (imu, wh, st, gps, tr) = (
        read("imu")?,
        read("wheels")?,
        read("steering")?,
        read("gps")?,
        read("truth")?,
    );
    let col = |c: &Columns, k: &str| -> Result<Vec<f64>, String> {
        c.get(k)
            .cloned()
            .ok_or(format!("{}: no column {k}", dir.display()))
    };
    let (t, ax, ay, az) = (
        col(&imu, "t")?,
        col(&imu, "ax")?,
        col(&imu, "ay")?,
        col(&imu, "az")?,
    );
    let (gx, gy, gz) = (col(&imu, "gx")?, col(&imu, "gy")?, col(&imu, "gz")?);
    let imu = (0..t.len())
        .map(|i| ImuSample {
            t: t[i],
            ax: Some(ax[i]),
            ay: ay[i],
            az: Some(az[i]),
            gx: Some(gx[i]),
            gy: Some(gy[i]),
            gz: gz[i],
        })
        .collect();
    let v: Vec<Vec<f64>> = ["v_fl", "v_fr", "v_rl", "v_rr"]
        .iter()
        .map(|k| col(&wh, k))
        .collect::<Result<_, _>>()?;
    let wheels = col(&wh, "t")?
        .iter()
        .enumerate()
        .map(|(i, &t)| WheelSample {
            t,
            speed: [v[0][i], v[1][i], v[2][i], v[3][i]],
        })
        .collect();
    let sw = col(&st, "sw")?;
    let steering = col(&st, "t")?
        .iter()
        .zip(sw)
        .map(|(&t, sw)| SteeringSample {
            t,
            angle: SteerAngle::SteeringWheel(sw),
        })
        .collect();
    let g: Vec<Vec<f64>> = ["t", "lat", "lon", "alt", "course", "speed"]
        .iter()
        .map(|k| col(&gps, k))
        .collect::<Result<_, _>>()?;
    let gps = (0..g[0].len())
        .map(|i| GpsFix {
            t: g[0][i],
            lat: g[1][i],
            lon: g[2][i],
            alt: Some(g[3][i]),
            course: Some(g[4][i]),
            speed: Some(g[5][i]),
            hacc: None,
        })
        .collect();
    let r: Vec<Vec<f64>> = ["t", "lat", "lon", "alt", "vx", "vy", "yaw", "yaw_rate"]
        .iter()
        .map(|k| col(&tr, k))
        .collect::<Result<_, _>>()?;
    let truth = (0..r[0].len())
        .map(|i| RefSample {
            t: r[0][i],
            lat: r[1][i],
            lon: r[2][i],
            alt: Some(r[3][i]),
            vx: Some(r[4][i]),
            vy: Some(r[5][i]),
            yaw: Some(r[6][i]),
            yaw_rate: Some(r[7][i]),
        })
        .collect();
    Ok(Log {
        imu,
        wheel_unit: WheelUnit::LinearMPerS,
        wheels,
        steering,
        gps,
        truth,
        ..Log::default()
    })
}

fn make(dir: &Path) -> Result<(), String> {
    let rav4 = rav4(&dir.join("comma2k19-rav4"))?;
    let slalom =
        read_log(&dir.join("slalom"), &ReadOptions::default()).map_err(|e| e.to_string())?;
    for (log, name) in [(rav4, "comma2k19-rav4.mcap"), (slalom, "slalom.mcap")] {
        let out = dir.join(name);
        write_log(&log, &out, true, false).map_err(|e| e.to_string())?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    let dir = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("sample-logs"));
    match make(&dir) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
