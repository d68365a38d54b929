//! The Rauch–Tung–Striebel backward pass.
//!
//! One routine serves both the linear KF and the UKF: the unscented RTS
//! smoother (Särkkä 2008) has the same form as the linear one once the
//! forward pass has, per step k, the filtered (x_k, P_k), the predicted
//! (x_{k+1|k}, P_{k+1|k}) and the cross-covariance C_{k+1} = Cov(x_k, x_{k+1}|k)
//! (for the linear KF, C = P_k Fᵀ):
//!   G_k = C_{k+1} P_{k+1|k}⁻¹,
//!   x_k^s = x_k + G_k (x_{k+1}^s ⊖ x_{k+1|k}),
//!   P_k^s = P_k + G_k (P_{k+1}^s − P_{k+1|k}) G_kᵀ.
//!
//! [`GainStep`] forms G_k (from two triangular solves with the Cholesky
//! factor of P_{k+1|k}) and A_k = P_k − G_k P_{k+1|k} G_kᵀ = P_k − G_k C_{k+1}ᵀ
//! (computed in the second form) in the forward pass, so that a step stores x_k, x_{k+1|k}, G_k and A_k (2N + 2N²
//! numbers) instead of the five blocks (2N + 3N²), and [`rts_smooth_gain`]
//! runs P_k^s = A_k + G_k P_{k+1}^s G_kᵀ. For the 7-state dynamics UKF that
//! is 896 instead of 1 288 bytes a step; the navigation KF uses it too.
use std::any::Any;
use std::sync::Mutex;

use nalgebra::{SMatrix, SVector};

use crate::error::Result;
use crate::filter::linalg::{cholesky, finite, repair};
use crate::spill::{SpillPolicy, SpillRecord, SpillWriter};

/// One forward step in gain form (see the module header).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainStep<const N: usize> {
    /// Filtered x_k; smoothed x_k^s after [`rts_smooth_gain`].
    pub x: SVector<f64, N>,
    /// Predicted x_{k+1|k}.
    pub x_pred: SVector<f64, N>,
    /// Smoother gain G_k = C_{k+1} P_{k+1|k}⁻¹.
    pub g: SMatrix<f64, N, N>,
    /// A_k = P_k − G_k P_{k+1|k} G_kᵀ; smoothed P_k^s after [`rts_smooth_gain`].
    pub a: SMatrix<f64, N, N>,
}

/// The smoother gain G = C P_{k+1|k}⁻¹, as Gᵀ = P⁻¹ Cᵀ (P symmetric): two
/// triangular solves with P_{k+1|k}'s Cholesky factor (`factor` when the
/// filter has it, else computed) instead of forming P⁻¹ and a product; None
/// when P_{k+1|k} is not positive definite.
fn gain<const N: usize>(
    p_pred: &SMatrix<f64, N, N>,
    factor: Option<&SMatrix<f64, N, N>>,
    cross: &SMatrix<f64, N, N>,
) -> Option<SMatrix<f64, N, N>> {
    let l = factor.copied().or_else(|| cholesky(p_pred))?;
    Some(
        nalgebra::linalg::Cholesky::pack_dirty(l)
            .solve(&cross.transpose())
            .transpose(),
    )
}

impl<const N: usize> GainStep<N> {
    /// The step from filtered (x, P), predicted (x_pred, P_pred) and the
    /// cross-covariance C. A degenerate P_pred (no inverse) gives G = 0, so
    /// the smoother keeps the filtered estimate there.
    pub fn new(
        x: &SVector<f64, N>,
        p: &SMatrix<f64, N, N>,
        x_pred: &SVector<f64, N>,
        p_pred: &SMatrix<f64, N, N>,
        cross: &SMatrix<f64, N, N>,
    ) -> Self {
        Self::with_factor(x, p, x_pred, p_pred, None, cross)
    }

    /// [`GainStep::new`] given the Cholesky factor of P_{k+1|k} when the
    /// filter has it (its covariance check computed it): the same numbers
    /// (it is the factor [`GainStep::new`] would compute), one 7 × 7
    /// factorisation fewer per prediction.
    pub fn with_factor(
        x: &SVector<f64, N>,
        p: &SMatrix<f64, N, N>,
        x_pred: &SVector<f64, N>,
        p_pred: &SMatrix<f64, N, N>,
        p_pred_factor: Option<&SMatrix<f64, N, N>>,
        cross: &SMatrix<f64, N, N>,
    ) -> Self {
        match gain(p_pred, p_pred_factor, cross) {
            // A = P − G P_{k+1|k} Gᵀ = P − G Cᵀ (G P_{k+1|k} = C): one
            // product instead of two.
            Some(g) => GainStep {
                x: *x,
                x_pred: *x_pred,
                g,
                a: p - g * cross.transpose(),
            },
            None => Self::last(x, p),
        }
    }

    /// The step of a pass whose smoothed covariances are not wanted
    /// ([`smooth_backward_as`] without covariances): G_k as [`GainStep::with_factor`] forms
    /// it (the same numbers), without A_k, which only the covariance
    /// recursion reads (left NaN, so that nothing reads it by mistake).
    pub fn gain_only(
        x: &SVector<f64, N>,
        x_pred: &SVector<f64, N>,
        p_pred: &SMatrix<f64, N, N>,
        p_pred_factor: Option<&SMatrix<f64, N, N>>,
        cross: &SMatrix<f64, N, N>,
    ) -> Self {
        // As `with_factor`, which without a factor keeps x_k (`last`).
        let (x_pred, g) = match gain(p_pred, p_pred_factor, cross) {
            Some(g) => (*x_pred, g),
            None => (*x, SMatrix::zeros()),
        };
        GainStep {
            x: *x,
            x_pred,
            g,
            a: SMatrix::from_element(f64::NAN),
        }
    }

    /// A step without a successor (the last one) or where the smoother must
    /// keep the filtered estimate: G = 0, A = P.
    pub fn last(x: &SVector<f64, N>, p: &SMatrix<f64, N, N>) -> Self {
        GainStep {
            x: *x,
            x_pred: *x,
            g: SMatrix::zeros(),
            a: *p,
        }
    }

    /// A step whose prediction was rejected (the state carried over
    /// unchanged: x_{k+1|k} = x_k, P_{k+1|k} = C = P_k): G = I, A = 0.
    pub fn carried(x: &SVector<f64, N>) -> Self {
        GainStep {
            x: *x,
            x_pred: *x,
            g: SMatrix::identity(),
            a: SMatrix::zeros(),
        }
    }
}

/// The backward pass over gain-form steps, in place: on return `steps[k].x`
/// and `steps[k].a` hold the smoothed x_k^s and P_k^s.
pub fn rts_smooth_gain<const N: usize>(
    steps: &mut [GainStep<N>],
    residual: impl Fn(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
    add: impl Fn(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
) {
    if steps.len() < 2 {
        return;
    }
    for k in (0..steps.len() - 1).rev() {
        let next_x = steps[k + 1].x;
        let next_p = steps[k + 1].a;
        let s = &mut steps[k];
        let x = add(&s.x, &(s.g * residual(&next_x, &s.x_pred)));
        let mut p = s.a + s.g * next_p * s.g.transpose();
        repair(&mut p);
        if finite(x.as_slice()) && finite(p.as_slice()) {
            s.x = x;
            s.a = p;
        }
    }
}

impl<const N: usize> SpillRecord for GainStep<N> {
    const LEN: usize = 2 * N + 2 * N * N;
    fn store(&self, out: &mut [f64]) {
        let (x, rest) = out.split_at_mut(N);
        let (xp, rest) = rest.split_at_mut(N);
        let (g, a) = rest.split_at_mut(N * N);
        x.copy_from_slice(self.x.as_slice());
        xp.copy_from_slice(self.x_pred.as_slice());
        g.copy_from_slice(self.g.as_slice());
        a.copy_from_slice(self.a.as_slice());
    }
    fn load(src: &[f64]) -> Self {
        GainStep {
            x: SVector::from_column_slice(&src[..N]),
            x_pred: SVector::from_column_slice(&src[N..2 * N]),
            g: SMatrix::from_column_slice(&src[2 * N..2 * N + N * N]),
            a: SMatrix::from_column_slice(&src[2 * N + N * N..]),
        }
    }
}

/// The forward steps of a smoothed pass, kept in memory or spilled to a
/// temporary file ([`crate::spill`]) when the pass is long.
pub enum Steps<const N: usize> {
    Memory(Vec<GainStep<N>>),
    Spilled(SpillWriter),
}

impl<const N: usize> Steps<N> {
    /// A store for about `expected` steps: spilled when `policy` says so
    /// for that many, else in memory with that capacity reserved.
    pub fn new(policy: &SpillPolicy, expected: usize) -> Result<Self> {
        if policy.spills(expected) {
            Ok(Steps::Spilled(SpillWriter::new(
                <GainStep<N> as SpillRecord>::LEN,
                expected,
            )?))
        } else {
            Ok(Steps::Memory(take_spare(expected)))
        }
    }

    /// An empty in-memory store (a pass without smoothing).
    pub fn none() -> Self {
        Steps::Memory(Vec::new())
    }

    /// Appends a step (a spill write error is kept for [`smooth_backward`]).
    pub fn push(&mut self, s: GainStep<N>) {
        match self {
            Steps::Memory(v) => v.push(s),
            Steps::Spilled(w) => w.push(&s),
        }
    }

    /// Steps stored.
    pub fn len(&self) -> usize {
        match self {
            Steps::Memory(v) => v.len(),
            Steps::Spilled(w) => w.records(),
        }
    }

    /// Whether no step is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Steps a [`GainSender`] hands over at once (one channel message).
const GAIN_CHUNK: usize = 256;

/// Passes with fewer steps form their smoother gains on the filter's own
/// thread: a second thread is not worth its start there.
pub const GAIN_THREAD_MIN_STEPS: usize = 2048;

/// The sending end of a smoothed pass's gain thread: the forward filter's
/// steps, before their gains are formed (`P`), go to it in chunks, and it
/// forms their gains and stores them while the filter runs on. Dropping it
/// ends the thread's loop.
pub struct GainSender<P> {
    buf: Vec<P>,
    tx: std::sync::mpsc::SyncSender<Vec<P>>,
}

impl<P> GainSender<P> {
    /// A sender on the channel `tx`.
    pub fn new(tx: std::sync::mpsc::SyncSender<Vec<P>>) -> Self {
        GainSender {
            buf: Vec::with_capacity(GAIN_CHUNK),
            tx,
        }
    }

    /// Adds a step, sending the chunk when it is full.
    pub fn push(&mut self, p: P) {
        self.buf.push(p);
        if self.buf.len() == GAIN_CHUNK {
            self.flush();
        }
    }

    /// Sends the chunk so far (a send to a thread that has panicked fails;
    /// the join reports its panic).
    pub fn flush(&mut self) {
        if !self.buf.is_empty() {
            let full = std::mem::replace(&mut self.buf, Vec::with_capacity(GAIN_CHUNK));
            let _ = self.tx.send(full);
        }
    }
}

/// Whether this machine has a second core for a gain thread.
pub fn second_core() -> bool {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get())) >= 2
}

/// The memory of the last in-memory store a backward pass went through,
/// emptied, for the next [`Steps::new`]. The smoothed passes of one run
/// (the latency fit's, then the configured run's dynamics UKF and
/// navigation KF) store steps of one size one after the other: a store
/// that takes over the last one's memory finds its pages already mapped,
/// where a new allocation of that size is handed back to the system when
/// freed and faulted in again page by page. [`release_spare`] frees it.
static SPARE: Mutex<Option<Box<dyn Any + Send>>> = Mutex::new(None);

/// An empty vector with room for `expected` steps: the spare's memory when
/// it is of this step type and between one and two times that size (a much
/// larger one would hold more memory than the pass needs), else a new one.
fn take_spare<const N: usize>(expected: usize) -> Vec<GainStep<N>> {
    let spare = SPARE.lock().ok().and_then(|mut s| s.take());
    match spare.and_then(|b| b.downcast::<Vec<GainStep<N>>>().ok()) {
        Some(v) if (expected..=expected.saturating_mul(2)).contains(&v.capacity()) => *v,
        _ => Vec::with_capacity(expected),
    }
}

/// Keeps the memory of a store the backward pass is done with as the spare.
fn keep_spare<const N: usize>(mut v: Vec<GainStep<N>>) {
    v.clear();
    if let Ok(mut s) = SPARE.lock() {
        *s = Some(Box::new(v));
    }
}

/// Frees the spare store memory (see [`SPARE`]): for the end of a run, so
/// that no memory outlives the run that used it.
pub fn release_spare() {
    if let Ok(mut s) = SPARE.lock() {
        *s = None;
    }
}

/// The backward pass over gain-form steps from a store, the last step
/// first: calls `emit(k, step)` with step k smoothed (x_k^s in `x`, P_k^s in
/// `a`) for k = len − 1 down to 0. The arithmetic of [`rts_smooth_gain`],
/// so a spilled pass gives the in-memory one's numbers bit for bit. The
/// error is a spill that could not be written or read back.
pub fn smooth_backward<const N: usize>(
    steps: Steps<N>,
    residual: impl Fn(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
    add: impl Fn(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
    emit: impl FnMut(usize, &GainStep<N>),
) -> Result<()> {
    smooth_backward_as(steps, residual, add, true, emit)
}

/// [`smooth_backward`]; without `covariances`, the smoothed means alone:
/// x_k^s = x_k + G_k (x_{k+1}^s ⊖ x_{k+1|k}) does not read P_k^s, so the
/// covariance recursion and its check are skipped, for a pass whose
/// consumer reads only the means (the latency fit), over steps made by
/// [`GainStep::gain_only`] or the other constructors; `emit` then gets
/// x_k^s in `x` and `a` unsmoothed. The means are the full pass's bit for
/// bit wherever its smoothed covariances stay finite (where one does not,
/// the full pass keeps that step's filtered mean and this one does not).
pub fn smooth_backward_as<const N: usize>(
    steps: Steps<N>,
    residual: impl Fn(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
    add: impl Fn(&SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
    covariances: bool,
    mut emit: impl FnMut(usize, &GainStep<N>),
) -> Result<()> {
    let mut next: Option<(SVector<f64, N>, SMatrix<f64, N, N>)> = None;
    let mut back = |k: usize, mut s: GainStep<N>| {
        if let Some((next_x, next_p)) = &next {
            let x = add(&s.x, &(s.g * residual(next_x, &s.x_pred)));
            if !covariances {
                if finite(x.as_slice()) {
                    s.x = x;
                }
            } else {
                let mut p = s.a + s.g * next_p * s.g.transpose();
                repair(&mut p);
                if finite(x.as_slice()) && finite(p.as_slice()) {
                    s.x = x;
                    s.a = p;
                }
            }
        }
        emit(k, &s);
        next = Some((s.x, s.a));
    };
    match steps {
        Steps::Memory(v) => {
            for k in (0..v.len()).rev() {
                back(k, v[k]);
            }
            keep_spare(v);
        }
        Steps::Spilled(w) => {
            let mut r = w.finish()?;
            while let Some(s) = r.next_back::<GainStep<N>>()? {
                back(r.remaining(), s);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix1, Vector1};

    /// A random walk observed twice: the smoothed estimate at the first epoch
    /// uses both measurements. Closed form: x₀ ~ N(0, 1), x₁ = x₀ + w, w ~ N(0, q);
    /// z₀ = x₀ + v, z₁ = x₁ + v, v ~ N(0, r). With q = 1, r = 1, z₀ = 1, z₁ = 3:
    /// filtered x₀ = 0.5, P₀ = 0.5; predicted x₁ = 0.5, P = 1.5; filtered
    /// x₁ = 0.5 + 0.6·2.5 = 2.0, P₁ = 0.6; G = 0.5/1.5 = 1/3;
    /// smoothed x₀ = 0.5 + (2.0 − 0.5)/3 = 1.0, P₀ˢ = 0.5 + (0.6 − 1.5)/9 = 0.4.
    #[test]
    fn two_step_random_walk_by_hand() {
        let mut gain: Vec<GainStep<1>> = vec![
            GainStep::new(
                &Vector1::new(0.5),
                &Matrix1::new(0.5),
                &Vector1::new(0.5),
                &Matrix1::new(1.5),
                &Matrix1::new(0.5),
            ),
            GainStep::last(&Vector1::new(2.0), &Matrix1::new(0.6)),
        ];
        rts_smooth_gain(&mut gain, |a, b| a - b, |a, b| a + b);
        assert!((gain[0].x[0] - 1.0).abs() < 1e-12);
        assert!((gain[0].a[(0, 0)] - 0.4).abs() < 1e-12);
        assert!((gain[1].x[0] - 2.0).abs() < 1e-12);
    }

    /// The backward pass from a store gives [`rts_smooth_gain`]'s numbers
    /// bit for bit, in memory and spilled (more steps than a read block).
    #[test]
    fn smooth_backward_equals_the_in_place_pass_in_memory_and_spilled() {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut rnd = || crate::filter::linalg::test_uniform(&mut seed);
        let n = crate::spill::READ_BLOCK_RECORDS + 300;
        let mut steps = Vec::with_capacity(n);
        let mut x = SVector::<f64, 3>::zeros();
        let mut p = SMatrix::<f64, 3, 3>::identity();
        for k in 0..n {
            let f = SMatrix::<f64, 3, 3>::identity() + SMatrix::from_fn(|_, _| 0.05 * rnd());
            let q = SMatrix::<f64, 3, 3>::identity() * 0.01;
            let (c, pp) = (p * f.transpose(), f * p * f.transpose() + q);
            let xp = f * x;
            steps.push(if k + 1 == n {
                GainStep::last(&x, &p)
            } else if k % 97 == 5 {
                GainStep::carried(&x)
            } else {
                GainStep::new(&x, &p, &xp, &pp, &c)
            });
            // A measurement of the first state pulls x and shrinks P.
            let z = SVector::<f64, 3>::from_fn(|_, _| rnd());
            let gain = pp.column(0) / (pp[(0, 0)] + 0.5);
            x = xp + gain * (z[0] - xp[0]);
            p = pp - gain * pp.row(0);
        }
        let mut want = steps.clone();
        rts_smooth_gain(&mut want, |a, b| a - b, |a, b| a + b);
        for above in [None, Some(0)] {
            let policy = SpillPolicy { above_steps: above };
            let mut store = Steps::<3>::new(&policy, n).expect("a store");
            assert_eq!(matches!(store, Steps::Spilled(_)), above.is_some());
            for s in &steps {
                store.push(*s);
            }
            let mut got = vec![None; n];
            let mut order = Vec::new();
            smooth_backward(
                store,
                |a, b| a - b,
                |a, b| a + b,
                |k, s| {
                    order.push(k);
                    got[k] = Some(*s);
                },
            )
            .expect("smoothed");
            assert!(order.iter().rev().copied().eq(0..n), "last first");
            for k in 0..n {
                let g = got[k].expect("every step");
                assert!(
                    g.x.iter().chain(g.a.iter()).map(|v| v.to_bits()).eq(want[k]
                        .x
                        .iter()
                        .chain(want[k].a.iter())
                        .map(|v| v.to_bits())),
                    "step {k}, spill {above:?}"
                );
            }
        }
    }

    /// A store made after a backward pass (on the spare's memory when no
    /// other test took it) starts empty and gives the same numbers.
    #[test]
    fn a_store_on_the_spare_memory_starts_empty_and_smooths_the_same() {
        let n = 500;
        let steps: Vec<GainStep<1>> = (0..n)
            .map(|k| {
                let x = Vector1::new(k as f64);
                if k + 1 == n {
                    GainStep::last(&x, &Matrix1::new(0.6))
                } else {
                    let (p, pp) = (Matrix1::new(0.5), Matrix1::new(1.5));
                    GainStep::new(&x, &p, &Vector1::new(k as f64 + 0.5), &pp, &p)
                }
            })
            .collect();
        let policy = SpillPolicy { above_steps: None };
        let mut runs = Vec::new();
        for _ in 0..2 {
            let mut store = Steps::<1>::new(&policy, n).expect("a store");
            assert!(store.is_empty());
            for s in &steps {
                store.push(*s);
            }
            let mut bits = Vec::new();
            smooth_backward(
                store,
                |a, b| a - b,
                |a, b| a + b,
                |_, s| {
                    bits.extend([s.x[0].to_bits(), s.a[(0, 0)].to_bits()]);
                },
            )
            .expect("smoothed");
            runs.push(bits);
        }
        release_spare();
        assert_eq!(runs[0], runs[1]);
    }

    /// The gain step of a linear model x_{k+1} = F x_k + w against the
    /// textbook formulas with an explicit inverse: C = P Fᵀ,
    /// P_{k+1|k} = F P Fᵀ + Q, G = C P_{k+1|k}⁻¹, A = P − G P_{k+1|k} Gᵀ.
    #[test]
    fn gain_step_equals_the_explicit_inverse_formulas() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut rnd = || crate::filter::linalg::test_uniform(&mut seed);
        for _ in 0..50 {
            let b = SMatrix::<f64, 7, 7>::from_fn(|_, _| rnd());
            let p = b * b.transpose() + SMatrix::identity() * 0.1;
            let f = SMatrix::<f64, 7, 7>::identity() + SMatrix::from_fn(|_, _| 0.1 * rnd());
            let q = SMatrix::<f64, 7, 7>::identity() * 0.01;
            let (c, pp) = (p * f.transpose(), f * p * f.transpose() + q);
            let x = SVector::<f64, 7>::from_fn(|_, _| rnd());
            let step = GainStep::new(&x, &p, &(f * x), &pp, &c);
            let g = c * pp.try_inverse().unwrap_or_default();
            let a = p - g * pp * g.transpose();
            assert!(
                (step.g - g).norm() < 1e-12 * g.norm().max(1.0),
                "{}",
                step.g - g
            );
            assert!((step.a - a).norm() < 1e-12 * p.norm(), "{}", step.a - a);
        }
    }
}
