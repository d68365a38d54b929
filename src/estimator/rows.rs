//! The output rows ([`StateRow`]) of a run: one per dynamics state, from
//! the dynamics states and the navigation KF's outputs for them, made so that
//! a long log's states, navigation outputs and rows are not all held at once.

use super::*;

/// The navigation KF's inputs besides the dynamics states: the fixes
/// (shifted by the latency, at the antenna), the configuration and the
/// prior σ of δs.
pub(super) struct NavIn<'a> {
    pub(super) vehicle: &'a Vehicle,
    pub(super) gps: &'a [preprocess::GpsIn],
    pub(super) cfg: &'a Config,
    pub(super) scale_sd: f64,
    /// Whether the rows go to a temporary file ([`SpilledRows`]).
    pub(super) spill_rows: bool,
    /// Whether the side slip is written NaN (a log without steering).
    pub(super) blank_side_slip: bool,
}

/// What a run's navigation pass gives: its output rows, its sensor-error
/// history, its innovations and the fixes it rejected.
pub(super) type RowsRun = (
    Rows,
    Vec<history::SensorErrorSample>,
    Vec<Innovation>,
    Vec<usize>,
);

impl NavIn<'_> {
    /// The output row of the dynamics state `s` and its navigation point
    /// `p` ([`estimate_row`]; the side slip blanked without steering).
    fn row(
        &self,
        frame: &crate::geo::LocalFrame,
        out_scale: f64,
        s: &dynamics::DynState,
        p: &nav::NavPoint,
    ) -> StateRow {
        let scale = out_scale * p.scale;
        let mut row = estimate_row(frame, s, &p.en, &p.cov, scale, &p.heading);
        if self.blank_side_slip {
            no_steering::blank_side_slip(std::slice::from_mut(&mut row));
        }
        row
    }
}

/// The output rows and sensor-error history of a smoothed run, made in the
/// navigation KF's backward pass from its smoothed points and the smoothed
/// dynamics `states` (the rows of [`PerState::into_rows`], bit for bit),
/// with the pass's innovations and rejected fixes. The navigation outputs
/// are never all held, and the states are freed behind the rows
/// ([`RELEASE_BLOCK`]): a long log's peak memory is the states or the rows,
/// not both with the outputs.
pub(super) fn smoothed_rows(
    states: nav::StatesIn,
    nav_in: &NavIn,
    frame: &crate::geo::LocalFrame,
    out_scale: f64,
    which: &history::Estimates,
) -> Result<RowsRun> {
    let antenna = nav_in.vehicle.mounting.gps_antenna_position_m;
    let fixes = match &states {
        nav::StatesIn::Held(states) => mounting::fixes_to_cog(nav_in.gps, states, antenna),
        nav::StatesIn::Spilled(states) => states.read_in_time_order(|each| {
            mounting::fixes_to_cog_in_order(nav_in.gps, each, states.len(), antenna)
        })?,
    };
    let nav_cfg = nav_config(nav_in.cfg);
    let n = states.len();
    let mut sink = if nav_in.spill_rows {
        RowSink::Spill(crate::spill::SpillWriter::new(
            <StateRow as crate::spill::SpillRecord>::LEN,
            n,
        )?)
    } else {
        RowSink::Held(Vec::with_capacity(n))
    };
    let mut sensor_errors = Vec::new();
    let run = nav::smoothed_pass_emitting(
        states,
        &fixes,
        &nav_cfg,
        nav_in.scale_sd,
        RELEASE_BLOCK,
        |s, p, kept| {
            let row = nav_in.row(frame, out_scale, s, p);
            match &mut sink {
                RowSink::Held(rows) => rows.push(row),
                RowSink::Spill(w) => w.push(&row),
            }
            if kept {
                sensor_errors.push(history::SensorErrorSample::of(which, s, p));
            }
        },
    )?;
    let rows = match sink {
        RowSink::Held(mut rows) => {
            rows.reverse();
            Rows::Held(rows)
        }
        RowSink::Spill(w) => Rows::Spilled(SpilledRows::last_first(w.finish()?.into_file())),
    };
    sensor_errors.reverse();
    Ok((rows, sensor_errors, run.innovations, run.rejected))
}

/// The output rows (with `with_rows`; else none) and sensor-error history
/// of a forward run over a long pass's dynamics `states` in their temporary
/// file (read in time order), with the pass's innovations and rejected
/// fixes: each row made as the navigation KF makes its point and written
/// to a temporary file in time order, so that neither the states, the
/// navigation outputs nor the rows are held (the rows of
/// [`PerState::into_rows`], bit for bit).
pub(super) fn forward_rows_spilled(
    states: &crate::spill::Spilled<dynamics::DynState>,
    nav_in: &NavIn,
    frame: &crate::geo::LocalFrame,
    out_scale: f64,
    which: &history::Estimates,
    with_rows: bool,
) -> Result<RowsRun> {
    let antenna = nav_in.vehicle.mounting.gps_antenna_position_m;
    let n = states.len();
    let fixes = states
        .read_in_time_order(|each| mounting::fixes_to_cog_in_order(nav_in.gps, each, n, antenna))?;
    let nav_cfg = nav_config(nav_in.cfg);
    let mut rows = if with_rows {
        let len = <StateRow as crate::spill::SpillRecord>::LEN;
        Some(crate::spill::SpillWriter::new(len, n)?)
    } else {
        None
    };
    let run =
        nav::forward_pass_in_order(states, &fixes, &nav_cfg, nav_in.scale_sd, &mut |s, p| {
            if let Some(w) = &mut rows {
                w.push(&nav_in.row(frame, out_scale, s, p));
            }
        })?;
    let sensor_errors =
        states.read_in_time_order(|each| history::of_run_in_order(which, each, &run.history))?;
    let rows = match rows {
        Some(w) => Rows::Spilled(SpilledRows::in_order(w.finish()?.into_file())),
        None => Rows::Held(Vec::new()),
    };
    Ok((rows, sensor_errors, run.innovations, run.rejected))
}

/// Where [`smoothed_rows`] puts the rows it makes, last first.
enum RowSink {
    Held(Vec<StateRow>),
    Spill(crate::spill::SpillWriter),
}

/// The output rows of a run, in time order: held, or (a long log's, when
/// its pre-processed streams spill) in a temporary file.
#[derive(Debug, Clone)]
pub enum Rows {
    Held(Vec<StateRow>),
    Spilled(SpilledRows),
}

/// Output rows spilled to a temporary file as the navigation KF's backward
/// pass makes them (the last first), and read back in time order a block
/// at a time ([`crate::spill::Spilled::for_each`]), by every writer and
/// check in turn: a long log's rows are never all held.
pub type SpilledRows = crate::spill::Spilled<StateRow>;

impl crate::spill::SpillRecord for StateRow {
    const LEN: usize = 16;
    fn store(&self, out: &mut [f64]) {
        out.copy_from_slice(&self.values());
    }
    fn load(src: &[f64]) -> Self {
        let mut v = [0.0; 16];
        v.copy_from_slice(src);
        StateRow::from_values(v)
    }
}

/// What the rows are made of, one entry per dynamics state: the smoothed
/// (or forward) dynamics states and the navigation KF's outputs for them.
pub(super) struct PerState {
    pub(super) states: Vec<dynamics::DynState>,
    pub(super) en: Vec<[f64; 2]>,
    pub(super) cov: Vec<[f64; 3]>,
    pub(super) scale: Vec<f64>,
    pub(super) heading: Vec<nav::HeadingFix>,
}

/// Entries [`PerState::into_rows`] converts between two releases of the
/// inputs' memory.
const RELEASE_BLOCK: usize = 1 << 14;

impl PerState {
    /// The output rows ([`estimate_row`]), in time order. Built from the
    /// last entry to the first while the inputs are cut and their memory
    /// handed back every [`RELEASE_BLOCK`] entries, so that the inputs and
    /// the rows are not all held at once (a long log's peak memory).
    pub(super) fn into_rows(
        mut self,
        frame: &crate::geo::LocalFrame,
        out_scale: f64,
    ) -> Vec<StateRow> {
        let n = self.states.len().min(self.en.len()).min(self.cov.len());
        let n = n.min(self.scale.len()).min(self.heading.len());
        let mut rows = Vec::with_capacity(n);
        for i in (0..n).rev() {
            rows.push(estimate_row(
                frame,
                &self.states[i],
                &self.en[i],
                &self.cov[i],
                out_scale * self.scale[i],
                &self.heading[i],
            ));
            if i % RELEASE_BLOCK == 0 {
                release(&mut self.states, i);
                release(&mut self.en, i);
                release(&mut self.cov, i);
                release(&mut self.scale, i);
                release(&mut self.heading, i);
            }
        }
        rows.reverse();
        rows
    }
}

/// Cuts `v` to `len` entries and returns the memory past them.
fn release<T>(v: &mut Vec<T>, len: usize) {
    v.truncate(len);
    v.shrink_to_fit();
}

/// The output row of one dynamics state `s` with its navigation position
/// `en` (ENU, m), covariance `cov` ([ee, en, nn], m²) and speed-scale error
/// `scale` (the velocities are (1 + scale) × the dynamics block's) and
/// heading correction `heading` (zero when the dynamics' heading is
/// anchored by GPS courses; see `nav`), in the Local frame.
pub fn estimate_row(
    frame: &crate::geo::LocalFrame,
    s: &dynamics::DynState,
    en: &[f64; 2],
    cov: &[f64; 3],
    scale: f64,
    heading: &nav::HeadingFix,
) -> StateRow {
    let k = 1.0 + scale;
    let (sh, ch) = frame.heading0_sin_cos();
    let (x, y) = frame.enu_to_local(en[0], en[1]);
    let (lat, lon) = frame.to_geodetic(x, y);
    // Rotate the ENU covariance into the Local frame: R = [[c, s], [−s, c]].
    let (cee, cen, cnn) = (cov[0], cov[1], cov[2]);
    let vxx = ch * ch * cee + 2.0 * ch * sh * cen + sh * sh * cnn;
    let vyy = sh * sh * cee - 2.0 * ch * sh * cen + ch * ch * cnn;
    let speed = s.vx.hypot(s.vy);
    StateRow {
        t: s.t,
        x,
        y,
        lat,
        lon,
        yaw: crate::geo::wrap_pi(s.psi + heading.dpsi).to_degrees(),
        vx: k * s.vx,
        vy: k * s.vy,
        yaw_rate: s.r + heading.dr,
        beta: if speed > 0.5 { s.vy.atan2(s.vx) } else { 0.0 },
        sd_x: vxx.max(0.0).sqrt(),
        sd_y: vyy.max(0.0).sqrt(),
        sd_yaw: if heading.var > 0.0 {
            heading.var.sqrt()
        } else {
            s.sd_psi
        }
        .to_degrees(),
        sd_vx: k * s.sd_vx,
        sd_vy: k * s.sd_vy,
        sd_yaw_rate: s.sd_r,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` dynamics states 10 ms apart whose every output moves.
    fn wavy_states(n: usize) -> Vec<dynamics::DynState> {
        let x = |i: usize, k: f64| (i as f64 * k).sin();
        (0..n)
            .map(|i| dynamics::DynState {
                t: i as f64 * 0.01,
                vx: 8.0 + x(i, 0.001),
                vy: 0.3 * x(i, 0.002),
                r: 0.4 * x(i, 0.003),
                psi: x(i, 0.0005) * 3.0,
                sd_vx: 0.1,
                sd_vy: 0.05 + 0.01 * x(i, 0.1),
                sd_r: 0.01,
                sd_psi: 0.02,
                wheel_scale: 1.0,
                ..Default::default()
            })
            .collect()
    }

    /// The rows built from the last entry to the first, with the inputs
    /// released block by block, are the rows of the plain forward map, in
    /// the same order (over more than two release blocks and a partial one).
    #[test]
    fn rows_built_backwards_with_releases_are_the_forward_rows() {
        let n = 2 * RELEASE_BLOCK + 37;
        let frame = crate::geo::LocalFrame::new(59.65, 17.93, 30.0, 0.4);
        let x = |i: usize, k: f64| (i as f64 * k).sin();
        let per_state = PerState {
            states: wavy_states(n),
            en: (0..n)
                .map(|i| [x(i, 0.01) * 20.0, x(i, 0.011) * 20.0])
                .collect(),
            cov: (0..n).map(|i| [0.5, 0.01 * x(i, 0.2), 0.4]).collect(),
            scale: (0..n).map(|i| 0.01 * x(i, 0.05)).collect(),
            heading: (0..n)
                .map(|i| nav::HeadingFix {
                    dpsi: 0.01 * x(i, 0.07),
                    var: if i % 3 == 0 { 0.0 } else { 1e-4 },
                    dr: 1e-3 * x(i, 0.09),
                })
                .collect(),
        };
        let p = &per_state;
        let forward: Vec<StateRow> = (0..n)
            .map(|i| {
                let k = 0.5 * p.scale[i];
                estimate_row(&frame, &p.states[i], &p.en[i], &p.cov[i], k, &p.heading[i])
            })
            .collect();
        let rows = per_state.into_rows(&frame, 0.5);
        assert_eq!(rows.len(), n);
        assert!(rows == forward, "the same rows, bit for bit, in time order");
    }

    /// The rows and history [`smoothed_rows`] makes in the navigation KF's
    /// backward pass are those of the smoothed [`nav::filter_pass`]'s
    /// columns through [`PerState::into_rows`] and [`history::of_run`],
    /// bit for bit (over more than one release block of states).
    #[test]
    fn rows_made_in_the_backward_pass_are_the_rows_of_the_columns() {
        let n = RELEASE_BLOCK + 501;
        let frame = crate::geo::LocalFrame::new(59.65, 17.93, 30.0, 0.4);
        let x = |i: usize, k: f64| (i as f64 * k).sin();
        let states = wavy_states(n);
        let gps: Vec<preprocess::GpsIn> = (0..n / 10)
            .map(|i| preprocess::GpsIn {
                t: i as f64 * 0.1,
                index: i,
                e: 0.8 * i as f64 + x(i, 0.3),
                n: 5.0 * x(i, 0.01),
                course: None,
                speed: None,
                hacc: Some(0.7),
            })
            .collect();
        let cfg = Config::default();
        let vehicle = Vehicle::rcv();
        let which = history::Estimates::of(&cfg, true, true);
        let nav_in = NavIn {
            vehicle: &vehicle,
            gps: &gps,
            cfg: &cfg,
            scale_sd: 0.01,
            spill_rows: false,
            blank_side_slip: false,
        };
        let (rows, hist, inn, rejected) = smoothed_rows(
            nav::StatesIn::Held(states.clone()),
            &nav_in,
            &frame,
            1.0,
            &which,
        )
        .expect("a pass");
        let Rows::Held(rows) = rows else {
            panic!("rows held when not spilled")
        };
        // Spilled: the same rows, read back in time order, bit for bit.
        let spilling = NavIn {
            spill_rows: true,
            ..nav_in
        };
        let (spilled, ..) = smoothed_rows(
            nav::StatesIn::Held(states.clone()),
            &spilling,
            &frame,
            1.0,
            &which,
        )
        .expect("a pass");
        let Rows::Spilled(spilled) = spilled else {
            panic!("rows spilled when asked")
        };
        assert_eq!(spilled.len(), n);
        let mut back = Vec::new();
        for _ in 0..2 {
            back.clear();
            spilled
                .for_each(|r| {
                    back.push(*r);
                    Ok(())
                })
                .expect("read back");
            assert!(
                back.iter()
                    .zip(&rows)
                    .all(|(a, b)| a.values().map(f64::to_bits) == b.values().map(f64::to_bits)),
                "the spilled rows are the held rows, bit for bit"
            );
        }
        let run = nav_pass(&vehicle, &states, &gps, &cfg, 0.01, true, true).expect("a pass");
        let want_hist = history::of_run(&which, &states, &run.history);
        let per_state = PerState {
            states,
            en: run.en,
            cov: run.cov,
            scale: run.scale,
            heading: run.heading,
        };
        let want = per_state.into_rows(&frame, 1.0);
        assert_eq!(rows.len(), n);
        assert!(rows == want, "the same rows, bit for bit, in time order");
        assert!(hist == want_hist, "the same history");
        assert!(inn == run.innovations && rejected == run.rejected);
    }
}
