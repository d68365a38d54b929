//! TUM trajectory files (`t x y z qx qy qz qw`), for evo and friends.
//!
//! Why: `fuse --format tum` writes `estimates.tum` (SPEC section 4) so that
//! `evo_ape`, `evo_traj` etc. can read the estimate. Positions are East,
//! North, Up metres in the ENU plane of a given origin (the estimate's Local
//! frame origin); z is 0 (the estimator is planar). The orientation is the
//! yaw alone: q = (0, 0, sin ψ/2, cos ψ/2) with ψ the ENU yaw
//! (counter-clockwise from east). One line per pose, space-separated, time
//! in seconds with 9 decimals, positions with 6 (1 µm).
//!
//! [`read_tum`] splits lines itself rather than through the csv crate: TUM
//! files are separated by runs of whitespace and carry `#` comments, which
//! the csv crate's single-byte delimiter does not model.
use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::geo::{Enu, LocalFrame};
use crate::io::output::write_atomic;
use crate::log::RefSample;
use crate::trajectory::StateRow;

/// One TUM pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TumPose {
    /// Time, s.
    pub t: f64,
    /// Position x, y, z (ENU), m.
    pub p: [f64; 3],
    /// Orientation quaternion qx, qy, qz, qw.
    pub q: [f64; 4],
}

/// The quaternion (qx, qy, qz, qw) of a rotation by `yaw` rad about z.
pub fn yaw_quaternion(yaw: f64) -> [f64; 4] {
    let (s, c) = (0.5 * yaw).sin_cos();
    [0.0, 0.0, s, c]
}

/// State rows as TUM poses: `x, y` of `frame` turned into its ENU plane,
/// yaw (degrees ENU) into a quaternion.
pub fn estimate_poses(rows: &[StateRow], frame: &LocalFrame) -> Vec<TumPose> {
    rows.iter()
        .map(|r| {
            let (e, n) = frame.local_to_enu(r.x, r.y);
            TumPose {
                t: r.t,
                p: [e, n, 0.0],
                q: yaw_quaternion(r.yaw.to_radians()),
            }
        })
        .collect()
}

/// Reference samples as TUM poses in the ENU plane `enu` (at its origin's
/// height, z = 0); the yaw, when absent, gives the identity orientation.
pub fn reference_poses(refs: &[RefSample], enu: &Enu) -> Vec<TumPose> {
    refs.iter()
        .map(|r| {
            let [e, n, _] = enu.to_enu(r.lat, r.lon, enu.h0);
            TumPose {
                t: r.t,
                p: [e, n, 0.0],
                q: yaw_quaternion(r.yaw.unwrap_or(0.0).to_radians()),
            }
        })
        .collect()
}

/// Writes poses as a TUM file, atomically.
pub fn write_tum_poses(path: &Path, poses: &[TumPose], force: bool) -> Result<()> {
    write_atomic(path, force, |w| {
        for p in poses {
            writeln!(
                w,
                "{:.9} {:.6} {:.6} {:.6} {:.9} {:.9} {:.9} {:.9}",
                p.t, p.p[0], p.p[1], p.p[2], p.q[0], p.q[1], p.q[2], p.q[3]
            )
            .map_err(|e| Error::io(path, e))?;
        }
        Ok(())
    })
}

/// Writes `estimates.tum`: the rows in the ENU plane of their Local `frame`.
pub fn write_tum(path: &Path, rows: &[StateRow], frame: &LocalFrame, force: bool) -> Result<()> {
    write_tum_poses(path, &estimate_poses(rows, frame), force)
}

/// Writes a reference as a TUM file in the ENU plane `enu`.
pub fn write_tum_reference(path: &Path, refs: &[RefSample], enu: &Enu, force: bool) -> Result<()> {
    write_tum_poses(path, &reference_poses(refs, enu), force)
}

/// Reads a TUM file (blank lines and `#` comments skipped).
pub fn read_tum(path: &Path) -> Result<Vec<TumPose>> {
    let text = std::fs::read_to_string(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => Error::MissingFile { path: path.into() },
        _ => Error::io(path, e),
    })?;
    const NAMES: [&str; 8] = ["t", "x", "y", "z", "qx", "qy", "qz", "qw"];
    let mut out = Vec::new();
    for (i, l) in text.lines().enumerate() {
        let line = i as u64 + 1;
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() != 8 {
            return Err(Error::BadRow {
                path: path.into(),
                line,
                message: format!("{} fields, expected 8 (t x y z qx qy qz qw)", f.len()),
            });
        }
        let mut v = [0.0; 8];
        for k in 0..8 {
            v[k] = f[k]
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| Error::BadCell {
                    path: path.into(),
                    line,
                    column: NAMES[k].into(),
                    message: format!("not a finite number: {:?}", f[k]),
                })?;
        }
        out.push(TumPose {
            t: v[0],
            p: [v[1], v[2], v[3]],
            q: [v[4], v[5], v[6], v[7]],
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternion_of_a_quarter_turn() {
        let q = yaw_quaternion(std::f64::consts::FRAC_PI_2);
        let h = 0.5f64.sqrt();
        assert!((q[2] - h).abs() < 1e-12 && (q[3] - h).abs() < 1e-12);
    }

    #[test]
    fn round_trip() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("a.tum");
        let frame = LocalFrame::new(59.0, 18.0, 0.0, std::f64::consts::FRAC_PI_2);
        let rows = [StateRow {
            t: 1.5,
            x: 2.0,
            y: 1.0,
            yaw: 180.0,
            ..StateRow::default()
        }];
        write_tum(&path, &rows, &frame, false).unwrap();
        assert!(write_tum(&path, &rows, &frame, false).is_err()); // no silent overwrite
        let p = read_tum(&path).unwrap();
        // Local x along north: (x=2, y=1) → east −1, north 2.
        assert!((p[0].p[0] + 1.0).abs() < 1e-6 && (p[0].p[1] - 2.0).abs() < 1e-6);
        assert!((p[0].q[2] - 1.0).abs() < 1e-9 && p[0].q[3].abs() < 1e-9);
    }
}
