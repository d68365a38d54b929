//! The multi-rate event loop of the dynamics UKF: the sensor merge, the
//! held wheel and steering inputs, and [`filter_pass`] / [`run_method`] over a
//! prepared log.

use super::*;
use crate::estimator::preprocess::{SteerIn, WheelsIn};
use crate::estimator::streams::{Cursors, Firsts, Streams};
use crate::filter::smoother::{second_core, GainSender, GAIN_THREAD_MIN_STEPS};
use crate::filter::ukf::PredictRecord;

/// The result of a dynamics pass: one state per IMU sample.
#[derive(Debug, Clone, Default)]
pub struct DynRun {
    /// One state per IMU sample: filtered, or smoothed; empty when the
    /// smoothed states are spilled ([`DynRun::spilled_states`]).
    pub states: Vec<DynState>,
    /// The states of a long pass on the run's streams
    /// ([`PassStreams::Shared`], above `cfg.spill`'s threshold), in a
    /// temporary file (a forward pass's in time order, a smoothed pass's
    /// the last first); None when they are in `states`.
    pub spilled_states: Option<crate::spill::Spilled<DynState>>,
    /// The filtered (forward) states of a smoothed pass, one per IMU
    /// sample, when asked for ([`run_method`]'s `keep_forward`); else empty.
    pub forward: Vec<DynState>,
    pub innovations: Vec<Innovation>,
    pub repairs: u64,
    pub rejected_steps: u64,
}

/// What a dynamics pass keeps of the forward filter for its backward pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Smoothing {
    /// None: the forward (filtered) states.
    Off,
    /// The RTS smoother: smoothed states and σ.
    Full,
    /// The smoothed means alone (the gain-form backward pass without its
    /// covariance recursion, [`smooth_backward_as`]): the states' σ are
    /// NaN. For the latency fit, which reads only the means.
    Means,
}

/// A smoothed pass's forward step before its smoother gain is formed: what
/// the [`GainStep`] constructors take.
enum Pending<const N: usize> {
    /// A prediction from the filtered (x_k, P_k).
    Predicted {
        x: SVector<f64, N>,
        p: SMatrix<f64, N, N>,
        rec: PredictRecord<N>,
    },
    /// A rejected prediction from x_k ([`GainStep::carried`]).
    Carried(SVector<f64, N>),
    /// The last state (x, P) ([`GainStep::last`]).
    Last(SVector<f64, N>, SMatrix<f64, N, N>),
}

impl<const N: usize> Pending<N> {
    /// The step in gain form; `means_only`: without A_k
    /// ([`GainStep::gain_only`]).
    fn gain(self, means_only: bool) -> GainStep<N> {
        match self {
            Pending::Predicted { x, rec, .. } if means_only => GainStep::gain_only(
                &x,
                &rec.x_pred,
                &rec.p_pred,
                rec.p_pred_factor.as_ref(),
                &rec.cross,
            ),
            Pending::Predicted { x, p, rec } => GainStep::with_factor(
                &x,
                &p,
                &rec.x_pred,
                &rec.p_pred,
                rec.p_pred_factor.as_ref(),
                &rec.cross,
            ),
            Pending::Carried(x) => GainStep::carried(&x),
            Pending::Last(x, p) => GainStep::last(&x, &p),
        }
    }
}

pub(super) enum Ev {
    Steer(SteerIn),
    Wheels(WheelsIn),
    Imu(ImuIn),
    Gps(usize),
}

/// The streams merged into one time-ordered sequence of events, on the fly
/// (ties: steering, wheels, IMU, GPS). Each stream is time-sorted (an
/// invariant of [`crate::log::Log`] that `preprocess` and `latency::shift`
/// keep), so no event list is built; the sensor streams are read through
/// [`Cursors`] (from memory, or from their files on a long log).
pub(super) struct Merge<'a> {
    streams: Cursors<'a>,
    gps: &'a [GpsIn],
    /// Next fix.
    next_gps: usize,
}

impl<'a> Merge<'a> {
    pub(super) fn new(streams: Cursors<'a>, gps: &'a [GpsIn]) -> Self {
        Merge {
            streams,
            gps,
            next_gps: 0,
        }
    }

    /// Time stamp of the next sample of stream k (steering, wheels, IMU,
    /// GPS; ∞ when exhausted).
    #[inline]
    pub(super) fn peek_t(&self, k: usize) -> f64 {
        let c = &self.streams;
        let t = match k {
            0 => c.steer.peek().map(|s| s.t),
            1 => c.wheels.peek().map(|s| s.t),
            2 => c.imu.peek().map(|s| s.t),
            _ => self.gps.get(self.next_gps).map(|s| s.t),
        };
        t.unwrap_or(f64::INFINITY)
    }

    /// Time of the next IMU sample or fix: the next prediction point.
    pub(super) fn next_predict_t(&self) -> f64 {
        self.peek_t(2).min(self.peek_t(3))
    }

    /// The first read error of a spilled stream, which ended it early.
    pub(super) fn failed(&mut self) -> Option<crate::error::Error> {
        self.streams.failed()
    }
}

impl Iterator for Merge<'_> {
    type Item = (f64, Ev);
    fn next(&mut self) -> Option<(f64, Ev)> {
        let mut best = None;
        let mut bt = f64::INFINITY;
        for k in 0..4 {
            let t = self.peek_t(k);
            // Strictly earlier wins, so ties go to the lower stream index.
            if t < bt {
                bt = t;
                best = Some(k);
            }
        }
        let c = &mut self.streams;
        let ev = match best? {
            0 => Ev::Steer(c.steer.take()?),
            1 => Ev::Wheels(c.wheels.take()?),
            2 => Ev::Imu(c.imu.take()?),
            _ => {
                self.next_gps += 1;
                Ev::Gps(self.next_gps - 1)
            }
        };
        Some((bt, ev))
    }
}

/// The steering input over the interval being predicted: the angles held
/// now, and ∫δ dt since the interval began when they changed inside it.
pub(super) struct HeldSteer {
    /// ∫δ dt from the interval start to `since`, rad s.
    integral: [f64; 4],
    /// Start of the current angles' stretch, s.
    since: f64,
    /// Whether the angles changed inside the interval.
    changed: bool,
}

impl HeldSteer {
    pub(super) fn new(t: f64) -> Self {
        HeldSteer {
            integral: [0.0; 4],
            since: t,
            changed: false,
        }
    }

    /// The angles change from `cur` to others at time t.
    pub(super) fn change(&mut self, cur: &Steer, t: f64) {
        let dt = t - self.since;
        for i in 0..4 {
            self.integral[i] += cur.delta[i] * dt;
        }
        self.since = t;
        self.changed = true;
    }

    /// The input to predict with from t0 to t1 (current angles `cur`);
    /// restarts the integral at t1.
    pub(super) fn take(&mut self, cur: &Steer, t0: f64, t1: f64) -> Steer {
        let out = if self.changed && t1 > t0 {
            let dt = t1 - self.since;
            let mut d = [0.0; 4];
            for i in 0..4 {
                d[i] = (self.integral[i] + cur.delta[i] * dt) / (t1 - t0);
            }
            Steer::new(&d)
        } else {
            *cur
        };
        *self = HeldSteer::new(t1);
        out
    }
}

/// The dynamics UKF driven one sample at a time: the event loop of [`filter_pass`]
/// as an online filter. Feed it the merged streams in time order (ties:
/// steering, wheels, IMU, GPS) with, for wheel and steering samples, the
/// stamp of the next IMU sample or fix (∞ when none follows), which decides
/// whether the sample is held for the next prediction ([`HOLD_MAX_S`]).
/// [`filter_pass`] is a loop over it, so the batch pass and a streamed one give the
/// same numbers for the same samples. Without smoothing, [`DynFilter::imu`]
/// returns the state of each IMU sample as it is processed; the GPS
/// innovations gather in [`DynFilter::innovations`] (a streaming caller
/// drains them).
pub struct DynFilter<'a, M: DynModel<N>, const N: usize> {
    model: &'a M,
    cfg: &'a Config,
    smooth: bool,
    /// With `smooth`: keep what the smoothed means need, not the covariances
    /// ([`Smoothing::Means`]).
    means_only: bool,
    /// With `smooth`: the smoothed states go to a temporary file
    /// ([`DynRun::spilled_states`]) instead of [`DynRun::states`].
    spill_states: bool,
    ukf: Ukf<N>,
    u: Input,
    /// Stamp of the last prediction, s.
    t: f64,
    held: HeldSteer,
    /// Wheel samples (stamp, speeds in m/s) waiting for the next prediction.
    pending: Vec<(f64, [f64; 4])>,
    // Smoother bookkeeping: one gain-form step per prediction (closed when
    // the prediction from it is made; the open one is the current state);
    // each IMU row points at one, with the vx input of the row (all that
    // `read` takes from the input). Spilled to a temporary file on a long
    // pass (`cfg.spill`).
    steps: Steps<N>,
    /// Steps made so far (in `steps` or sent to `gains`).
    made: usize,
    /// The gain thread, when the pass has one ([`filter_pass`]).
    gains: Option<GainSender<Pending<N>>>,
    /// Per IMU row: its step, the vx input and its stamp, s (in a
    /// temporary file on a long pass).
    rows: crate::spill::Store<RowPoint>,
    /// The first failed write of `rows`, returned at the end of the pass.
    failed: Option<crate::error::Error>,
    r_gyro: SMatrix<f64, 1, 1>,
    h_gyro: SMatrix<f64, 1, N>,
    r_ay: SMatrix<f64, 1, 1>,
    r_wheel: SMatrix<f64, 4, 4>,
    /// One vehicle speed for four wheels: the rear pair's mean, with the
    /// noise of one wheel.
    r_single: SMatrix<f64, 1, 1>,
    r_speed: SMatrix<f64, 1, 1>,
    /// GPS course and speed innovations so far (in time order).
    pub innovations: Vec<Innovation>,
}

impl<'a, M: DynModel<N>, const N: usize> DynFilter<'a, M, N> {
    /// A filter at state and covariance `(x0, p0)`, starting at `t0` (s, the earliest stamp
    /// of any stream), with the first wheel speeds (m/s) and first road-wheel
    /// angles (rad) of the log as the initial inputs. `smooth` keeps what the
    /// RTS pass needs; `capacity` (IMU samples, fixes) reserves it exactly,
    /// or, above `cfg.spill`'s threshold, makes it spill to a temporary
    /// file (the error: that file cannot be created).
    pub fn new(
        model: &'a M,
        (x0, p0): (SVector<f64, N>, SMatrix<f64, N, N>),
        cfg: &'a Config,
        smooth: bool,
        first: (Option<[f64; 4]>, Option<[f64; 4]>),
        t0: f64,
        capacity: (usize, usize),
    ) -> crate::error::Result<Self> {
        let ukf = Ukf::new(x0, p0, &cfg.ukf);
        let mut u = Input::default();
        if let Some(w) = first.0 {
            model.wheel_input(&mut u, &w, &ukf.x);
        }
        if let Some(d) = first.1 {
            u.steer = Steer::new(&d);
        }
        let m = &cfg.measurement;
        let mut steps = Steps::none();
        let mut rows = crate::spill::Store::new(cfg.spill);
        if smooth {
            steps = Steps::new(&cfg.spill, capacity.0 + capacity.1 + 2)?;
            rows = crate::spill::Store::expecting(cfg.spill, capacity.0)?;
        }
        Ok(DynFilter {
            model,
            cfg,
            smooth,
            means_only: false,
            spill_states: false,
            ukf,
            u,
            t: t0,
            held: HeldSteer::new(t0),
            pending: Vec::new(),
            steps,
            made: 0,
            gains: None,
            rows,
            failed: None,
            r_gyro: SMatrix::<f64, 1, 1>::new(m.gyro_rad_s.powi(2)),
            h_gyro: model.gyro_row(),
            r_ay: SMatrix::<f64, 1, 1>::new(m.ay_m_s2.powi(2)),
            r_wheel: SMatrix::<f64, 4, 4>::identity() * m.wheel_m_s.powi(2),
            r_single: SMatrix::<f64, 1, 1>::new(m.wheel_m_s.powi(2)),
            r_speed: SMatrix::<f64, 1, 1>::new(m.speed_m_s.powi(2)),
            innovations: Vec::new(),
        })
    }

    /// Predicts from the last stamp to `te` with the held inputs, then
    /// applies the pending wheel samples.
    pub(super) fn advance(&mut self, te: f64) {
        self.advance_gyro(te, None);
    }

    /// [`Self::advance`], then the linear gyro update with `gz` (rad/s)
    /// when given. Without smoothing and without pending wheel samples, the
    /// prediction and the gyro update are one
    /// [`Ukf::predict_update_linear`]: the same numbers as the two steps,
    /// one covariance factorisation fewer (the predicted covariance is
    /// only updated, never drawn from; its check is folded into the
    /// updated one's, see there). With smoothing the prediction is checked
    /// and factorised on its own, as its P enters the smoother's step.
    pub(super) fn advance_gyro(&mut self, te: f64, gz: Option<f64>) {
        let scalar = |a: &Vector1<f64>, b: &Vector1<f64>| a - b;
        let mut gyro_done = false;
        let model = self.model;
        let dt = te - self.t;
        if dt > 0.0 {
            let q = model.q(dt);
            let up = Input {
                steer: self.held.take(&self.u.steer, self.t, te),
                vx: self.u.vx,
            };
            if self.smooth {
                let (x, p) = (self.ukf.x, *self.ukf.p());
                let rec = self.ukf.predict(model, &q, |x| model.f(x, &up, dt));
                self.push_step(match rec {
                    Some(rec) => Pending::Predicted { x, p, rec },
                    // Rejected prediction: the state carries over unchanged.
                    None => Pending::Carried(x),
                });
            } else if let Some(gz) = gz.filter(|_| self.pending.is_empty()) {
                self.ukf.predict_update_linear(
                    model,
                    &q,
                    |x| model.f(x, &up, dt),
                    &Vector1::new(gz),
                    &self.h_gyro,
                    &self.r_gyro,
                    scalar,
                    None,
                );
                gyro_done = true;
            } else {
                self.ukf.predict_only(model, &q, |x| model.f(x, &up, dt));
            }
            self.t = te;
        }
        let uu = self.u;
        for (_, v) in self.pending.drain(..) {
            if v[1] == v[0] && v[2] == v[0] && v[3] == v[0] {
                // One vehicle speed in all four columns (phone, OBD and many
                // CAN logs): four equal speeds in a turn would contradict
                // the yaw rate, so it is taken as what such a speed is, the
                // mean of the rear hub speeds (= vx at the rear axle).
                // Four equal speeds of a real four-wheel log (standstill,
                // straight ahead) say the same.
                if model.h_wheels(&self.ukf.x, &uu).is_some() {
                    let rear = |x: &SVector<f64, N>| {
                        let h = model.h_wheels(x, &uu).unwrap_or([0.0; 4]);
                        Vector1::new(0.5 * (h[2] + h[3]))
                    };
                    self.ukf.update(
                        model,
                        &Vector1::new(v[0]),
                        &self.r_single,
                        rear,
                        |a, b| a - b,
                        None,
                    );
                }
                continue;
            }
            if model.h_wheels(&self.ukf.x, &uu).is_some() {
                let z = Vector4::from_column_slice(&v);
                self.ukf.update(
                    model,
                    &z,
                    &self.r_wheel,
                    |x| Vector4::from_column_slice(&model.h_wheels(x, &uu).unwrap_or([0.0; 4])),
                    |a, b| a - b,
                    None,
                );
            }
        }
        if let Some(gz) = gz.filter(|_| !gyro_done) {
            self.ukf.update_linear(
                model,
                &Vector1::new(gz),
                &self.h_gyro,
                &self.r_gyro,
                scalar,
                None,
            );
        }
    }

    /// A steering sample at `te` (road-wheel angles, rad); `next_predict_t`:
    /// stamp of the next IMU sample or fix, s.
    pub fn steer(&mut self, te: f64, delta: &[f64; 4], next_predict_t: f64) {
        if next_predict_t - te > HOLD_MAX_S {
            // A gap: predict to this sample's own stamp first.
            self.advance(te);
        }
        if te > self.t {
            self.held.change(&self.u.steer, te);
        }
        self.u.steer = Steer::new(delta);
    }

    /// A wheel sample at `te` (speeds, m/s); `next_predict_t` as for [`Self::steer`].
    pub fn wheels(&mut self, te: f64, v: &[f64; 4], next_predict_t: f64) {
        if next_predict_t - te > HOLD_MAX_S {
            self.advance(te);
        }
        self.model.wheel_input(&mut self.u, v, &self.ukf.x);
        self.pending.push((te, *v));
        if te - self.t <= next_predict_t - te {
            // Nearer the last prediction than the next: update now,
            // at the last prediction's stamp (no prediction of its own).
            let now = self.t;
            self.advance(now);
        }
    }

    /// An IMU sample: predict to its stamp, update with gyro and lateral
    /// accelerometer. Returns the state (forward filter only; None when smoothing).
    pub fn imu(&mut self, s: &ImuIn) -> Option<DynState> {
        self.advance_gyro(s.t, Some(s.gz));
        let model = self.model;
        let uu = self.u;
        let scalar = |a: &Vector1<f64>, b: &Vector1<f64>| a - b;
        let ay = AyMemo::new();
        self.ukf.update(
            model,
            &Vector1::new(s.ay),
            &self.r_ay,
            |x| Vector1::new(ay.h_ay(model, x, &uu)),
            scalar,
            None,
        );
        if self.smooth {
            let row = RowPoint {
                step: self.made,
                vx: self.u.vx,
                t: s.t,
            };
            if let Err(e) = self.rows.push(row) {
                self.failed.get_or_insert(e);
            }
            None
        } else {
            Some(self.state_at(s.t))
        }
    }

    /// A GPS fix (already shifted by the latency): predict to its stamp,
    /// update with course and speed above `min_speed_m_s`.
    pub fn gps(&mut self, g: &GpsIn) {
        self.advance(g.t);
        let model = self.model;
        let cfg = self.cfg;
        let m = &cfg.measurement;
        let uu = self.u;
        let scalar = |a: &Vector1<f64>, b: &Vector1<f64>| a - b;
        let angle = |a: &Vector1<f64>, b: &Vector1<f64>| Vector1::new(wrap(a[0] - b[0]));
        // The fix's own speed decides whether its course means anything;
        // a receiver that writes no speed (GGA-only logs, many exports)
        // still has a course worth using when the filter's own speed says
        // the car moves.
        let speed = match g.speed {
            Some(s) => s,
            None => model.h_speed(&self.ukf.x, &uu).unwrap_or(uu.vx.abs()),
        };
        if speed < m.min_speed_m_s {
            return;
        }
        if let Some(c) = g.course.filter(|_| cfg.gps.use_course) {
            let sd = m.course_deg.to_radians().hypot(m.course_speed_m_s / speed);
            let r = SMatrix::<f64, 1, 1>::new(sd * sd);
            let o = self.ukf.update(
                model,
                &Vector1::new(c),
                &r,
                |x| Vector1::new(model.h_course(x, &uu)),
                angle,
                Some(cfg.gps.gate_nis_per_dof * 2.0),
            );
            self.innovations
                .push(Innovation::of_update(g.t, "gps_course", 1, &o));
        }
        let Some(speed) = g.speed else { return };
        if cfg.gps.use_speed && model.h_speed(&self.ukf.x, &uu).is_some() {
            let o = self.ukf.update(
                model,
                &Vector1::new(speed),
                &self.r_speed,
                |x| Vector1::new(model.h_speed(x, &uu).unwrap_or(0.0)),
                scalar,
                Some(cfg.gps.gate_nis_per_dof * 2.0),
            );
            self.innovations
                .push(Innovation::of_update(g.t, "gps_speed", 1, &o));
        }
    }

    /// The filter's counters: (covariance repairs, numerically rejected steps).
    pub fn counters(&self) -> (u64, u64) {
        (self.ukf.repairs, self.ukf.rejected)
    }

    /// Ends the pass: applies wheel samples after the last IMU sample and
    /// fix, runs the RTS pass when smoothing, and returns the counters, the
    /// innovations not drained and, when smoothing, the smoothed states.
    /// The error: a spilled pass whose temporary file could not be written
    /// or read back.
    pub fn finish(self) -> crate::error::Result<DynRun> {
        self.finish_with(Steps::none)
    }

    /// Stores a smoothed pass's step, or hands it to the gain thread.
    fn push_step(&mut self, step: Pending<N>) {
        self.made += 1;
        match &mut self.gains {
            Some(w) => w.push(step),
            None => self.steps.push(step.gain(self.means_only)),
        }
    }

    /// [`Self::finish`]; `join` waits for the gain thread, when the pass
    /// has one, and returns the steps it stored.
    fn finish_with(mut self, join: impl FnOnce() -> Steps<N>) -> crate::error::Result<DynRun> {
        if !self.pending.is_empty() {
            let te = self
                .t
                .max(self.pending.last().map(|p| p.0).unwrap_or(self.t));
            self.advance(te);
        }
        let mut out = DynRun::default();
        if self.smooth {
            let model = self.model;
            self.push_step(Pending::Last(self.ukf.x, *self.ukf.p()));
            let steps = match self.gains.take() {
                Some(mut w) => {
                    w.flush();
                    // Dropping the sender ends the worker's loop.
                    drop(w);
                    join()
                }
                None => std::mem::replace(&mut self.steps, Steps::none()),
            };
            // The rows point at nondecreasing steps; the backward pass gives
            // the steps last first, so the rows are filled from the end.
            if let Some(e) = self.failed.take() {
                return Err(e);
            }
            let rows = std::mem::replace(&mut self.rows, crate::spill::Store::new(self.cfg.spill));
            let rows = rows.finish()?;
            let n = rows.len();
            let mut sink = if self.spill_states {
                let len = <DynState as crate::spill::SpillRecord>::LEN;
                StatesSink::Spilled(crate::spill::SpillWriter::new(len, n)?, n)
            } else {
                StatesSink::Held(vec![DynState::default(); n])
            };
            let mut back = rows.last_first();
            let mut r = n;
            let means_only = self.means_only;
            let emit = |k: usize, st: &GainStep<N>| {
                while let Some(p) = back.take_if(|p| p.step == k) {
                    r -= 1;
                    let uu = Input {
                        steer: Steer::default(),
                        vx: p.vx,
                    };
                    let mut s = model.read(p.t, &st.x, &st.a, &uu);
                    if means_only {
                        s.forget_sd();
                    }
                    sink.put(r, s);
                }
            };
            let residual = |a: &SVector<f64, N>, b: &SVector<f64, N>| model.residual(a, b);
            let add = |a: &SVector<f64, N>, b: &SVector<f64, N>| model.add(a, b);
            smooth_backward_as(steps, residual, add, !means_only, emit)?;
            if let Some(e) = back.failed() {
                return Err(e);
            }
            match sink {
                StatesSink::Held(states) => out.states = states,
                StatesSink::Spilled(mut w, next) => {
                    for _ in 0..next {
                        w.push(&DynState::default());
                    }
                    let file = w.finish()?.into_file();
                    out.spilled_states = Some(crate::spill::Spilled::last_first(file));
                }
            }
        }
        out.innovations = std::mem::take(&mut self.innovations);
        out.repairs = self.ukf.repairs;
        out.rejected_steps = self.ukf.rejected;
        Ok(out)
    }

    /// The current (filtered) state in layout-free form, at the last stamp.
    pub fn state(&self) -> DynState {
        self.state_at(self.t)
    }

    /// The current (filtered) state in layout-free form, stamped `t`.
    fn state_at(&self, t: f64) -> DynState {
        self.model.read(t, &self.ukf.x, self.ukf.p(), &self.u)
    }
}

/// The earliest stamp of the four streams, s (0 when all are empty).
pub fn first_stamp(stamps: [Option<f64>; 4]) -> f64 {
    let t = stamps.into_iter().flatten().fold(f64::INFINITY, f64::min);
    if t.is_finite() {
        t
    } else {
        0.0
    }
}

/// Runs one dynamics pass (forward UKF, then the unscented RTS smoother as
/// `smoothing` says), with GPS fixes already shifted by the latency: a loop of
/// [`DynFilter`] over the merged streams. A smoothed pass with
/// `keep_forward` also returns its filtered states ([`DynRun::forward`]):
/// the states a pass without smoothing gives (the forward filter takes the
/// same steps either way). The error: a spilled smoother whose temporary
/// file could not be written ([`crate::spill`]).
#[allow(clippy::too_many_arguments)]
pub fn filter_pass<M: DynModel<N>, const N: usize>(
    model: &M,
    x0: SVector<f64, N>,
    p0: SMatrix<f64, N, N>,
    prep: &Prepared,
    gps: &[GpsIn],
    cfg: &Config,
    smoothing: Smoothing,
    keep_forward: bool,
) -> crate::error::Result<DynRun> {
    let thread = prep.imu.len() >= GAIN_THREAD_MIN_STEPS && second_core();
    filter_pass_on(
        model,
        (x0, p0),
        (prep, gps),
        cfg,
        smoothing,
        keep_forward,
        thread,
    )
}

/// The pre-processed streams a dynamics pass reads: borrowed, or a share
/// of the run's [`Streams`] ([`run_method_on`]), which on a long log are
/// read from their files as the forward filter goes, and whose pass keeps
/// its states in a temporary file (the streams, the states and the rows of
/// a long log are never held whole).
pub enum PassStreams<'a> {
    Borrowed(&'a Prepared),
    Shared(Streams),
}

impl PassStreams<'_> {
    /// IMU samples.
    fn imu_len(&self) -> usize {
        match self {
            PassStreams::Borrowed(p) => p.imu.len(),
            PassStreams::Shared(s) => s.imu_len(),
        }
    }

    /// The first sample of each stream.
    fn firsts(&self) -> Firsts {
        match self {
            PassStreams::Borrowed(p) => Firsts::of(p),
            PassStreams::Shared(s) => s.firsts(),
        }
    }

    /// The initial heading from the fixes, rad ENU.
    fn heading0(&self) -> Option<f64> {
        match self {
            PassStreams::Borrowed(p) => p.heading0,
            PassStreams::Shared(s) => s.head().heading0,
        }
    }

    /// The streams from their first sample.
    fn cursors(&self) -> Cursors<'_> {
        match self {
            PassStreams::Borrowed(p) => Cursors::held(p),
            PassStreams::Shared(s) => s.cursors(),
        }
    }
}

/// [`filter_pass`]; `gain_thread`: a smoothed pass forms its gains on a
/// second thread.
pub(super) fn filter_pass_on<M: DynModel<N>, const N: usize>(
    model: &M,
    x0p0: (SVector<f64, N>, SMatrix<f64, N, N>),
    (prep, gps): (&Prepared, &[GpsIn]),
    cfg: &Config,
    smoothing: Smoothing,
    keep_forward: bool,
    gain_thread: bool,
) -> crate::error::Result<DynRun> {
    let on = (PassStreams::Borrowed(prep), gps);
    filter_pass_releasing(model, x0p0, on, cfg, smoothing, keep_forward, gain_thread)
}

/// Where a backward pass puts the smoothed states, which come last first:
/// a vector filled from its end, or a temporary file written in that order
/// (with the index of the state written last: a state the backward pass
/// does not reach is the default, as in the vector).
enum StatesSink {
    Held(Vec<DynState>),
    Spilled(crate::spill::SpillWriter, usize),
}

impl StatesSink {
    /// State `r` (below every state put so far).
    fn put(&mut self, r: usize, s: DynState) {
        match self {
            StatesSink::Held(v) => v[r] = s,
            StatesSink::Spilled(w, next) => {
                while *next > r + 1 {
                    w.push(&DynState::default());
                    *next -= 1;
                }
                w.push(&s);
                *next = r;
            }
        }
    }
}

/// One IMU row of a smoothed pass: the step whose smoothed state it reads
/// (the prediction it followed), its vx input, m/s (all that `read` takes
/// from the input), and its stamp, s.
#[derive(Debug, Clone, Copy)]
struct RowPoint {
    step: usize,
    vx: f64,
    t: f64,
}

impl crate::spill::SpillRecord for RowPoint {
    const LEN: usize = 3;
    fn store(&self, out: &mut [f64]) {
        // A step index is exact in an f64 up to 2⁵³.
        out.copy_from_slice(&[self.step as f64, self.vx, self.t]);
    }
    fn load(v: &[f64]) -> Self {
        RowPoint {
            step: v[0] as usize,
            vx: v[1],
            t: v[2],
        }
    }
}

/// The states a pass keeps as its forward filter runs: in memory, or, on a
/// pass on the run's streams ([`PassStreams::Shared`]) long enough to
/// spill (`cfg.spill`), in a temporary file ([`DynRun::spilled_states`],
/// read in time order by the navigation KF).
enum Kept {
    Memory(Vec<DynState>),
    Spilled(crate::spill::SpillWriter),
}

impl Kept {
    fn push(&mut self, s: DynState) {
        match self {
            Kept::Memory(v) => v.push(s),
            Kept::Spilled(w) => w.push(&s),
        }
    }
}

impl crate::spill::SpillRecord for DynState {
    const LEN: usize = 15;
    fn store(&self, out: &mut [f64]) {
        out.copy_from_slice(&[
            self.t,
            self.vx,
            self.vy,
            self.r,
            self.psi,
            self.sd_vx,
            self.sd_vy,
            self.sd_r,
            self.sd_psi,
            self.gyro_bias,
            self.ay_bias,
            self.wheel_scale,
            self.sd_gyro_bias,
            self.sd_ay_bias,
            self.sd_wheel_scale,
        ]);
    }
    fn load(v: &[f64]) -> Self {
        DynState {
            t: v[0],
            vx: v[1],
            vy: v[2],
            r: v[3],
            psi: v[4],
            sd_vx: v[5],
            sd_vy: v[6],
            sd_r: v[7],
            sd_psi: v[8],
            gyro_bias: v[9],
            ay_bias: v[10],
            wheel_scale: v[11],
            sd_gyro_bias: v[12],
            sd_ay_bias: v[13],
            sd_wheel_scale: v[14],
        }
    }
}

/// [`filter_pass_on`] on [`PassStreams`].
fn filter_pass_releasing<M: DynModel<N>, const N: usize>(
    model: &M,
    (x0, p0): (SVector<f64, N>, SMatrix<f64, N, N>),
    (held, gps): (PassStreams<'_>, &[GpsIn]),
    cfg: &Config,
    smoothing: Smoothing,
    keep_forward: bool,
    gain_thread: bool,
) -> crate::error::Result<DynRun> {
    let shared = matches!(held, PassStreams::Shared(_));
    let first = held.firsts();
    let smooth = smoothing != Smoothing::Off;
    let t0 = first_stamp([
        first.steer.map(|s| s.t),
        first.wheels.map(|s| s.t),
        first.imu.map(|s| s.t),
        gps.first().map(|s| s.t),
    ]);
    let n = held.imu_len();
    let mut f = DynFilter::new(
        model,
        (x0, p0),
        cfg,
        smooth,
        (first.wheels.map(|w| w.v), first.steer.map(|s| s.delta)),
        t0,
        (n, gps.len()),
    )?;
    f.means_only = smoothing == Smoothing::Means;
    // A long pass on the run's streams spills its smoothed states too.
    f.spill_states = smooth && shared && cfg.spill.spills(n);
    let keep_forward = smooth && keep_forward;
    let mut states = if !smooth && shared && cfg.spill.spills(n) {
        Kept::Spilled(crate::spill::SpillWriter::new(
            <DynState as crate::spill::SpillRecord>::LEN,
            n,
        )?)
    } else if !smooth || keep_forward {
        Kept::Memory(Vec::with_capacity(n))
    } else {
        Kept::Memory(Vec::new())
    };
    // A smoothed pass forms its smoother gains (two triangular solves and a
    // product per prediction) on a second thread, beside the filter: the
    // same arithmetic in the same order, so the same numbers.
    let threaded = smooth && gain_thread;
    let mut out = std::thread::scope(|scope| {
        let worker = threaded.then(|| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<Pending<N>>>(2);
            let mut steps = std::mem::replace(&mut f.steps, Steps::none());
            let means_only = f.means_only;
            f.gains = Some(GainSender::new(tx));
            scope.spawn(move || {
                for chunk in rx {
                    for p in chunk {
                        steps.push(p.gain(means_only));
                    }
                }
                steps
            })
        });
        let mut evs = Merge::new(held.cursors(), gps);
        while let Some((te, ev)) = evs.next() {
            match ev {
                Ev::Steer(s) => f.steer(te, &s.delta, evs.next_predict_t()),
                Ev::Wheels(w) => f.wheels(te, &w.v, evs.next_predict_t()),
                Ev::Imu(s) => {
                    if let Some(st) = f.imu(&s) {
                        states.push(st);
                    } else if keep_forward {
                        states.push(f.state_at(s.t));
                    }
                }
                Ev::Gps(i) => f.gps(&gps[i]),
            }
        }
        if let Some(e) = evs.failed() {
            return Err(e);
        }
        f.finish_with(|| match worker {
            Some(h) => h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)),
            None => Steps::none(),
        })
    })?;
    match states {
        // A long forward pass's states stay in their file, read in time
        // order by the navigation KF.
        Kept::Spilled(w) => {
            out.spilled_states = Some(crate::spill::Spilled::in_order(w.finish()?.into_file()));
        }
        Kept::Memory(states) if !smooth => out.states = states,
        Kept::Memory(states) if keep_forward => out.forward = states,
        Kept::Memory(_) => {}
    }
    Ok(out)
}

/// Runs the dynamics pass of the configured method (`keep_forward` and the
/// error as [`filter_pass`]'s).
pub fn run_method(
    v: &Vehicle,
    prep: &Prepared,
    gps: &[GpsIn],
    cfg: &Config,
    smoothing: Smoothing,
    keep_forward: bool,
) -> crate::error::Result<DynRun> {
    run_method_on(
        v,
        PassStreams::Borrowed(prep),
        gps,
        cfg,
        smoothing,
        keep_forward,
    )
}

/// [`run_method`] on [`PassStreams`]: a long pass on the run's streams
/// ([`PassStreams::Shared`], spilled) reads them from their files as its
/// forward filter goes, and keeps its states (forward or smoothed) in a
/// temporary file.
pub fn run_method_on(
    v: &Vehicle,
    held: PassStreams<'_>,
    gps: &[GpsIn],
    cfg: &Config,
    smoothing: Smoothing,
    keep_forward: bool,
) -> crate::error::Result<DynRun> {
    let first = held.firsts();
    let vx0 = first.wheels.map(|w| wheel_mean(&w.v)).unwrap_or(0.0);
    let r0 = first.imu.map(|s| s.gz).unwrap_or(0.0);
    let psi0 = held.heading0().unwrap_or(0.0);
    let thread = held.imu_len() >= GAIN_THREAD_MIN_STEPS && second_core();
    let on = (held, gps);
    match cfg.method {
        Method::RcvEst => {
            let m = FullModel::new(v, cfg);
            let (x0, p0) = FullModel::init(cfg, vx0, r0, psi0);
            filter_pass_releasing(&m, (x0, p0), on, cfg, smoothing, keep_forward, thread)
        }
        Method::Thesis => {
            let m = ThesisModel::new(v, cfg);
            let (x0, p0) = ThesisModel::init(cfg, r0, psi0);
            filter_pass_releasing(&m, (x0, p0), on, cfg, smoothing, keep_forward, thread)
        }
    }
}
