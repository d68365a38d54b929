//! The streamed forward pass: the dynamics UKF and the navigation KF run
//! sample by sample, each estimate row written as it is produced.
use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::log::{stream, PerStream, StreamId};

use super::super::*;

use super::sources::*;

/// Everything the streamed pass hands back for the summary.
pub(super) struct StreamOut {
    /// The sensor errors over time (the batch pass's history states), the
    /// last state last.
    pub(super) sensor_errors: Vec<crate::estimator::history::SensorErrorSample>,
    pub(super) repairs: u64,
    pub(super) rejected_steps: u64,
    pub(super) rejected: Vec<(usize, f64)>,
    pub(super) nis: std::collections::BTreeMap<String, (f64, usize)>,
    /// What the self-repair's symptoms read of the position fixes.
    pub(super) symptoms: crate::estimator::repair::SymptomTally,
    pub(super) stats: PerStream<StampStats>,
    pub(super) bad: PerStream<(u64, Option<String>)>,
    pub(super) dups: PerStream<u64>,
}

/// The innovations' running tallies: the NIS sum and count per sensor (of
/// the accepted updates written) and the self-repair's symptoms.
#[derive(Default)]
struct Tallies {
    nis: std::collections::BTreeMap<String, (f64, usize)>,
    symptoms: crate::estimator::repair::SymptomTally,
}

/// The streamed forward pass: reads the streams, runs [`DynFilter`] and
/// [`NavFilter`] sample by sample, writes each row and innovation as it is
/// produced.
///
/// [`DynFilter`]: crate::estimator::dynamics::DynFilter
/// [`NavFilter`]: crate::estimator::nav::NavFilter
#[allow(clippy::too_many_arguments)]
pub(super) fn stream_pass<M: crate::estimator::dynamics::DynModel<N>, const N: usize>(
    model: &M,
    init: (nalgebra::SVector<f64, N>, nalgebra::SMatrix<f64, N, N>),
    st: &mut Streams,
    s: &FuseSettings,
    frame: &crate::geo::LocalFrame,
    origin: (
        crate::geo::Enu,
        f64,
        Option<crate::estimator::preprocess::GpsIn>,
        bool,
    ),
    (latency, (scale_sd, scale_out)): (f64, (f64, bool)),
    est_w: &mut dyn Write,
    inn_w: &mut dyn Write,
    paths: (&Path, &Path),
) -> Result<StreamOut> {
    use crate::estimator::dynamics::{first_stamp, DynFilter, DynState, Innovation};
    use crate::estimator::nav::NavFilter;
    use crate::estimator::preprocess::{ImuIn, SteerIn, WheelsIn};
    use crate::log::WheelUnit;
    let cfg = &s.config;
    let vehicle = &s.vehicle;
    let (enu, h0, first_fix, has_course) = origin;
    let anchored = crate::estimator::nav::heading_anchored(cfg, has_course);
    let scale = match st.wheel_unit {
        WheelUnit::AngularRadPerS => vehicle.tyre_radius_m,
        WheelUnit::LinearMPerS => 1.0,
    };
    let mut stats: PerStream<StampStats> = Default::default();
    // Road bank window: the last sample at or before t and the next after.
    let mut road_prev: Option<crate::log::RoadSample> = None;
    let bank_at = |st: &mut Streams,
                   prev: &mut Option<crate::log::RoadSample>,
                   stats: &mut StampStats,
                   t: f64|
     -> Result<f64> {
        let Some(road) = st.road.as_mut() else {
            return Ok(cfg.road.bank_rad);
        };
        while let Some(r) = road.peek()? {
            if r.t > t {
                break;
            }
            if let Some(r) = road.next()? {
                stats.push(r.t);
                *prev = Some(r);
            }
        }
        let next = road.peek()?.copied();
        Ok(match (*prev, next) {
            (Some(a), Some(b)) => {
                let w = if b.t > a.t {
                    (t - a.t) / (b.t - a.t)
                } else {
                    0.0
                };
                a.bank + w * (b.bank - a.bank)
            }
            (Some(a), None) => a.bank,
            (None, Some(b)) => b.bank,
            (None, None) => cfg.road.bank_rad,
        })
    };
    let gps_t = |st: &mut Streams| -> Result<f64> {
        Ok(match st.gps.as_mut() {
            Some(g) => g.peek()?.map(|x| x.t - latency).unwrap_or(f64::INFINITY),
            None => f64::INFINITY,
        })
    };
    let peek_t = |st: &mut Streams| -> Result<NextStamps> {
        let inf = f64::INFINITY;
        Ok(NextStamps {
            steering: st.steering.peek()?.map(|x| x.t).unwrap_or(inf),
            wheels: st.wheels.peek()?.map(|x| x.t).unwrap_or(inf),
            imu: st.imu.peek()?.map(|x| x.t).unwrap_or(inf),
            gps: gps_t(st)?,
        })
    };
    let first_w = st.wheels.peek()?.map(|w| w.speed.map(|x| x * scale));
    let first_s = st
        .steering
        .peek()?
        .map(|x| vehicle.road_wheel_angles(&x.angle));
    let p0 = peek_t(st)?;
    let fin = |x: f64| x.is_finite().then_some(x);
    let t0 = first_stamp([p0.steering, p0.wheels, p0.imu, p0.gps].map(fin));
    let mut dynf = DynFilter::new(model, init, cfg, false, (first_w, first_s), t0, (0, 0))?;
    let nav_cfg = crate::estimator::nav_config(cfg);
    let mut nav: Option<NavFilter> = None;
    let mut pending: Option<DynState> = None;
    let mut fixes: std::collections::VecDeque<crate::estimator::preprocess::GpsIn> =
        Default::default();
    let mut dyn_q: std::collections::VecDeque<Innovation> = Default::default();
    let mut fix_t: Vec<f64> = Vec::new();
    let mut rejected: Vec<(usize, f64)> = Vec::new();
    let mut tallies = Tallies::default();
    let mut line: Vec<u8> = Vec::with_capacity(256);
    let (est_path, inn_path) = paths;
    let mut emit = |i: &Innovation, tallies: &mut Tallies| -> Result<()> {
        tallies.symptoms.add(i);
        // The row is written first; a written, accepted update joins the NIS mean.
        if write_innovation(inn_w, i).map_err(|e| Error::io(inn_path, e))? && i.accepted {
            let e = tallies.nis.entry(i.sensor.to_string()).or_default();
            e.0 += i.nis;
            e.1 += 1;
        }
        Ok(())
    };
    let first_en = first_fix.map(|g| (g.e, g.n));
    let mut history = Vec::new();
    let mut last_point = None;
    // The navigation step of a dynamics state, once every fix up to its
    // stamp is known; the row is written and the innovations up to its stamp.
    let mut flush =
        |b: DynState,
         fixes: &mut std::collections::VecDeque<crate::estimator::preprocess::GpsIn>,
         dyn_q: &mut std::collections::VecDeque<Innovation>,
         tallies: &mut Tallies,
         rejected: &mut Vec<(usize, f64)>,
         fix_t: &[f64]|
         -> Result<()> {
            let p = match &mut nav {
                None => {
                    let mut f =
                        NavFilter::new(&nav_cfg, false, first_en, b.sd_psi, scale_sd, anchored, 0)?;
                    let p = f.step(&b, std::iter::empty());
                    nav = Some(f);
                    p
                }
                Some(f) => {
                    let used: Vec<_> = fixes.drain(..).collect();
                    f.step(&b, &used)
                }
            };
            let Some(f) = nav.as_mut() else {
                return Ok(());
            };
            for &i in &f.out.rejected {
                rejected.push((i, fix_t.get(i).copied().unwrap_or(f64::NAN)));
            }
            f.out.rejected.clear();
            let navi = std::mem::take(&mut f.out.innovations);
            // Merge by time, the dynamics' first on ties (the batch path's stable sort).
            let mut j = 0;
            while let Some(d) = dyn_q.front() {
                if d.t > b.t {
                    break;
                }
                while j < navi.len() && navi[j].t < d.t {
                    emit(&navi[j], tallies)?;
                    j += 1;
                }
                if let Some(d) = dyn_q.pop_front() {
                    emit(&d, tallies)?;
                }
            }
            for n in &navi[j..] {
                emit(n, tallies)?;
            }
            history.extend(f.out.history.drain(..).map(|(_, p)| (b, p)));
            if let Some(p) = p {
                last_point = Some((b, p));
                // The output velocities take the positions' scale only when
                // the dynamics block has no speed evidence of its own.
                let nav_scale = if scale_out { p.scale } else { 0.0 };
                let row =
                    crate::estimator::estimate_row(frame, &b, &p.en, &p.cov, nav_scale, &p.heading);
                line.clear();
                crate::io::estimates::push_row(&mut line, &row);
                est_w.write_all(&line).map_err(|e| Error::io(est_path, e))?;
            }
            Ok(())
        };
    let mut gi = 0usize;
    let mut seen_state = false;
    while let Some((k, te)) = peek_t(st)?.earliest() {
        if let Some(b) = pending {
            if te > b.t {
                pending = None;
                flush(
                    b,
                    &mut fixes,
                    &mut dyn_q,
                    &mut tallies,
                    &mut rejected,
                    &fix_t,
                )?;
            }
        }
        match k {
            Merged::Steering => {
                let Some(x) = st.steering.next()? else { break };
                stats[StreamId::Steering].push(x.t);
                let sx = SteerIn {
                    t: x.t,
                    delta: vehicle.road_wheel_angles(&x.angle),
                };
                let n = peek_t(st)?;
                dynf.steer(sx.t, &sx.delta, n.prediction());
            }
            Merged::Wheels => {
                let Some(x) = st.wheels.next()? else { break };
                stats[StreamId::Wheels].push(x.t);
                let w = WheelsIn {
                    t: x.t,
                    v: x.speed.map(|v| v * scale),
                };
                let n = peek_t(st)?;
                dynf.wheels(w.t, &w.v, n.prediction());
            }
            Merged::Imu => {
                let Some(x) = st.imu.next()? else { break };
                stats[StreamId::Imu].push(x.t);
                let bank = bank_at(st, &mut road_prev, &mut stats[StreamId::Road], x.t)?;
                let imu = ImuIn {
                    t: x.t,
                    ay: x.ay - crate::vehicle::G * bank.sin(),
                    gz: x.gz,
                };
                if let Some(b) = dynf.imu(&imu) {
                    seen_state = true;
                    pending = Some(b);
                }
                // The truth stream is only counted: taken along with the
                // IMU from an MCAP file, which interleaves it with the
                // others (a CSV file is read at the end).
                if let (Some(tr), true) = (st.truth.as_mut(), st.mcap.is_some()) {
                    while let Some(r) = tr.peek()? {
                        if r.t > x.t {
                            break;
                        }
                        if let Some(r) = tr.next()? {
                            stats[StreamId::Truth].push(r.t);
                        }
                    }
                }
            }
            Merged::Gps => {
                let Some(g) = st.gps.as_mut() else { break };
                let Some(x) = g.next()? else { break };
                stats[StreamId::Gps].push(x.t);
                fix_t.push(x.t);
                let mut gin = gps_in(&enu, h0, gi, &x);
                gi += 1;
                gin.t -= latency;
                dynf.gps(&gin);
                dyn_q.extend(dynf.innovations.drain(..));
                // The batch navigation KF skips fixes before the first state.
                if seen_state {
                    fixes.push_back(gin);
                }
            }
        }
    }
    if let Some(b) = pending.take() {
        flush(
            b,
            &mut fixes,
            &mut dyn_q,
            &mut tallies,
            &mut rejected,
            &fix_t,
        )?;
    }
    while let Some(d) = dyn_q.pop_front() {
        emit(&d, &mut tallies)?;
    }
    // The last state closes the history, as in the batch pass.
    if let Some((b, p)) = last_point {
        if history.last().map(|h| h.0.t) != Some(b.t) {
            history.push((b, p));
        }
    }
    // Road samples after the last IMU sample.
    if let Some(road) = st.road.as_mut() {
        while let Some(r) = road.next()? {
            stats[StreamId::Road].push(r.t);
        }
    }
    if let Some(tr) = st.truth.as_mut() {
        while let Some(r) = tr.next()? {
            stats[StreamId::Truth].push(r.t);
        }
    }
    let run = dynf.finish()?;
    let bad = |b: u64, w: Option<String>| (b, w);
    let file = |n: &str| s.read.mapping.file(n);
    let mut badv: PerStream<(u64, Option<String>)> = Default::default();
    let mut dups: PerStream<u64> = Default::default();
    badv[StreamId::Imu] = bad(st.imu.bad(), st.imu.bad_row_warning(&file(stream::IMU)));
    dups[StreamId::Imu] = st.imu.duplicates();
    badv[StreamId::Wheels] = bad(
        st.wheels.bad(),
        st.wheels.bad_row_warning(&file(stream::WHEELS)),
    );
    dups[StreamId::Wheels] = st.wheels.duplicates();
    badv[StreamId::Steering] = bad(
        st.steering.bad(),
        st.steering.bad_row_warning(&file(stream::STEERING)),
    );
    dups[StreamId::Steering] = st.steering.duplicates();
    if let Some(g) = &st.gps {
        badv[StreamId::Gps] = bad(g.bad(), g.bad_row_warning(&file(stream::GPS)));
        dups[StreamId::Gps] = g.duplicates();
    }
    if let Some(r) = &st.road {
        badv[StreamId::Road] = bad(r.bad(), r.bad_row_warning(&file(stream::ROAD)));
        dups[StreamId::Road] = r.duplicates();
    }
    if let Some(r) = &st.truth {
        badv[StreamId::Truth] = bad(r.bad(), r.bad_row_warning(&file(stream::TRUTH)));
        dups[StreamId::Truth] = r.duplicates();
    }
    let which =
        crate::estimator::history::Estimates::of(cfg, stats[StreamId::Gps].n > 0, scale_out);
    let sensor_errors = history
        .iter()
        .map(|(b, p)| crate::estimator::history::SensorErrorSample::of(&which, b, p))
        .collect();
    Ok(StreamOut {
        sensor_errors,
        repairs: run.repairs,
        rejected_steps: run.rejected_steps,
        rejected,
        nis: tallies.nis,
        symptoms: tallies.symptoms,
        stats,
        bad: badv,
        dups,
    })
}
