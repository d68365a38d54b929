//! The scaled unscented Kalman filter (eq. 2.29–2.30, Algorithm 2 of the thesis).
//!
//! Generic over the state dimension `N` and the measurement dimension `M`
//! (const generics, no allocation per step). The model owns its state-space
//! arithmetic through [`StateSpace`] (angle wrapping in `residual` / `add`);
//! the filter only combines sigma points.
//!
//! Numerical soundness with the thesis's α = 0.001 (weights near ±10⁶):
//! - means are formed relative to the central sigma point,
//!   x̄ = χ₀ ⊕ Σᵢ≥₁ wᵢ (χᵢ ⊖ χ₀), so the huge negative w₀ never multiplies a
//!   large number and nothing cancels catastrophically;
//! - covariances are sums of `wᵢ dᵢ dᵢᵀ` with deviations dᵢ = χᵢ ⊖ x̄ of the
//!   size α√(n+κ)σ, which the weights scale back to σ² exactly;
//! - every kept covariance is symmetrised and, if its Cholesky fails,
//!   repaired ([`crate::filter::linalg::repair`]); repairs are counted;
//! - a non-finite prediction or update is rejected (state kept, counted).
//!
//! Speed: the Cholesky factor that `repair`'s check computes for a kept
//! covariance is cached and reused by the next sigma-point draw (one
//! factorisation per step instead of two), and a prediction followed by a
//! linear update ([`Ukf::predict_update_linear`]) folds the predicted
//! covariance's check into the updated one's (one more fewer, same
//! numbers); measurements that are linear in
//! the state go through [`Ukf::update_linear`] (no sigma points; the
//! unscented transform of a linear map is exact, so the result is the same
//! up to rounding); [`Ukf::predict_only`] skips the cross-covariance that
//! only the smoother needs; a model that declares trailing passive states
//! ([`StateSpace::ACTIVE`]: states its transition shifts but does not read,
//! like a heading or a random-walk bias) has the 2(N − D) sigma points that
//! perturb only those taken from the central point, f(x ⊕ d) = f(x) ⊕ d,
//! instead of integrated (exact: the same prediction up to rounding).
use nalgebra::{SMatrix, SVector};

use crate::filter::linalg::{
    cholesky, finite, repair, repair_factor, spd_inverse_from_factor, symmetrize,
};

/// The result of an update before it is applied (see `Ukf::corrected`).
enum Corrected<const N: usize> {
    /// Refused for numerical reasons; `repaired`: P⁺ had been repaired.
    Failed { repaired: bool },
    /// Gated out (state kept).
    Gated(UpdateOutcome),
    /// Accepted: the new state and repaired covariance with its factor.
    Keep {
        outcome: UpdateOutcome,
        x: SVector<f64, N>,
        p: SMatrix<f64, N, N>,
        l: Option<SMatrix<f64, N, N>>,
        repaired: bool,
    },
}

/// Sigma-point parameters of the scaled unscented transform (eq. 2.29).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SigmaParams {
    /// Spread α of the sigma points around the mean, dimensionless (thesis: 0.001).
    pub alpha: f64,
    /// Prior-knowledge parameter β, dimensionless (2 is optimal for Gaussians).
    pub beta: f64,
    /// Secondary scaling κ, dimensionless (thesis: 0).
    pub kappa: f64,
}

impl Default for SigmaParams {
    fn default() -> Self {
        SigmaParams {
            alpha: 1e-3,
            beta: 2.0,
            kappa: 0.0,
        }
    }
}

/// Weights of the 2N+1 sigma points (eq. 2.30).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// Mean weight of the central point W₀⁽ᵐ⁾ = λ/(n+λ).
    pub wm0: f64,
    /// Covariance weight of the central point W₀⁽ᶜ⁾ = λ/(n+λ) + 1 − α² + β.
    pub wc0: f64,
    /// Weight of every other point Wᵢ = 1/(2(n+λ)).
    pub wi: f64,
    /// √(n+λ): the sigma-point spread in units of the Cholesky factor.
    pub gamma: f64,
}

impl Weights {
    /// Weights for an n-dimensional state.
    pub fn new(n: usize, s: &SigmaParams) -> Self {
        let n = n as f64;
        let lambda = s.alpha * s.alpha * (n + s.kappa) - n;
        Weights {
            wm0: lambda / (n + lambda),
            wc0: lambda / (n + lambda) + 1.0 - s.alpha * s.alpha + s.beta,
            wi: 1.0 / (2.0 * (n + lambda)),
            gamma: (n + lambda).sqrt(),
        }
    }
}

/// State-space arithmetic a model provides (angles live on a circle), and
/// what its transition promises about the states it does not read.
pub trait StateSpace<const N: usize> {
    /// D, the number of leading "active" states: the model promises that
    /// every transition f it passes to [`Ukf::predict`] / [`Ukf::predict_only`]
    /// with this state space shifts the trailing N − D ("passive") states
    /// through unchanged and does not read them,
    ///
    /// f(x ⊕ d) = f(x) ⊕ d  for every d with d₀ = … = d_{D−1} = 0
    ///
    /// (a state whose derivative depends on the active states only, like a
    /// heading ψ̇ = r, and a random-walk state, like a sensor bias, are
    /// passive; their process noise enters through Q, not f).
    ///
    /// Why it saves model evaluations exactly: the sigma points are
    /// x ⊕ ±γ Lⱼ with L the lower-triangular Cholesky factor of P, so for a
    /// column j ≥ D the perturbation γ Lⱼ is zero in every active component,
    /// and f(x ⊕ ±γ Lⱼ) = f(x) ⊕ ±γ Lⱼ: the prediction takes those 2(N − D)
    /// points from the central one without calling f. The result is the
    /// same as evaluating f at every point, up to rounding (the passive
    /// components are added in another order). The filter checks that the
    /// active components of such a column are exactly zero and calls f
    /// otherwise, so a wrong factor shape can never make it inexact.
    ///
    /// Default N: no passive states, f is evaluated at all 2N + 1 points.
    /// A layout whose passive states are not trailing must order its state
    /// so that they are (or keep the default).
    const ACTIVE: usize = N;

    /// a ⊖ b: the difference of two states (angles wrapped to (−π, π]).
    fn residual(&self, a: &SVector<f64, N>, b: &SVector<f64, N>) -> SVector<f64, N> {
        a - b
    }
    /// x ⊕ dx: a state moved by a difference (angles wrapped).
    fn add(&self, x: &SVector<f64, N>, dx: &SVector<f64, N>) -> SVector<f64, N> {
        x + dx
    }
}

/// What one prediction did, as the unscented RTS smoother needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictRecord<const N: usize> {
    /// x_{k+1|k}.
    pub x_pred: SVector<f64, N>,
    /// P_{k+1|k}.
    pub p_pred: SMatrix<f64, N, N>,
    /// Cross-covariance C = Cov(x_k, x_{k+1} | k).
    pub cross: SMatrix<f64, N, N>,
    /// The Cholesky factor of `p_pred` that the prediction's covariance
    /// check computed (None if it had none): the smoother's gain inverts
    /// P_{k+1|k} with it instead of factorising it again.
    pub p_pred_factor: Option<SMatrix<f64, N, N>>,
}

/// Result of a measurement update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateOutcome {
    /// Normalised innovation squared νᵀ S⁻¹ ν (NaN when the update could not be formed).
    pub nis: f64,
    /// Whether the update was applied (false: gated out or numerically rejected).
    pub accepted: bool,
    /// True when the update was refused for numerical reasons (S not PD, NaN).
    pub numerical_failure: bool,
    /// ln det S of the innovation covariance S (NaN when S could not be
    /// formed); with `nis`, the Gaussian log-likelihood of the innovation is
    /// −½ (nis + ln det S + M ln 2π).
    pub ln_det_s: f64,
}

impl UpdateOutcome {
    /// An update refused for numerical reasons (S not positive-definite, NaN).
    pub const FAILED: UpdateOutcome = UpdateOutcome {
        nis: f64::NAN,
        accepted: false,
        numerical_failure: true,
        ln_det_s: f64::NAN,
    };
}

/// ln det S of a symmetric positive-definite S (2 Σ ln Lᵢᵢ of its Cholesky
/// factor); NaN when S is not positive-definite.
pub(crate) fn ln_det_spd<const M: usize>(s: &SMatrix<f64, M, M>) -> f64 {
    cholesky(s).map(|l| ln_det_factor(&l)).unwrap_or(f64::NAN)
}

/// ln det S = 2 Σ ln Lᵢᵢ from the Cholesky factor L of S.
fn ln_det_factor<const M: usize>(l: &SMatrix<f64, M, M>) -> f64 {
    2.0 * (0..M).map(|i| l[(i, i)].ln()).sum::<f64>()
}

/// An unscented Kalman filter with state x and covariance P.
#[derive(Debug, Clone)]
pub struct Ukf<const N: usize> {
    /// State estimate x.
    pub x: SVector<f64, N>,
    /// State covariance P: private, so only the filter's own steps set it
    /// and its cached factor can never be stale (read it with [`Ukf::p`]).
    p: SMatrix<f64, N, N>,
    /// Sigma-point weights.
    pub w: Weights,
    /// Covariance repairs so far.
    pub repairs: u64,
    /// Steps rejected for numerical reasons so far.
    pub rejected: u64,
    sigma: Vec<SVector<f64, N>>,
    prop: Vec<SVector<f64, N>>,
    /// γ L of the last draw: column j is the spread of sigma points 1 + j
    /// (⊕ the column) and 1 + N + j (⊕ its negative).
    spread: SMatrix<f64, N, N>,
    /// The Cholesky factor of `p` from the last `repair` check, reused by
    /// the next `draw`; `None` when `p` was set without one.
    factor: Option<SMatrix<f64, N, N>>,
}

impl<const N: usize> Ukf<N> {
    /// Largest state dimension: 2N+1 sigma points must fit the fixed
    /// measurement buffer of [`Ukf::update`].
    pub const MAX_N: usize = 31;

    /// A filter at x with covariance P.
    pub fn new(x: SVector<f64, N>, p: SMatrix<f64, N, N>, params: &SigmaParams) -> Self {
        assert!(
            N <= Self::MAX_N,
            "state dimension {N} above {}",
            Self::MAX_N
        );
        Ukf {
            x,
            p,
            w: Weights::new(N, params),
            repairs: 0,
            rejected: 0,
            sigma: vec![SVector::zeros(); 2 * N + 1],
            prop: vec![SVector::zeros(); 2 * N + 1],
            spread: SMatrix::zeros(),
            factor: None,
        }
    }

    /// The state covariance P. Callers read it here; it is set only by the
    /// filter's own steps, so the cached Cholesky factor is never stale.
    pub fn p(&self) -> &SMatrix<f64, N, N> {
        &self.p
    }

    /// Keeps a new covariance (already repaired) with its factor.
    fn keep(&mut self, x: SVector<f64, N>, p: SMatrix<f64, N, N>, l: Option<SMatrix<f64, N, N>>) {
        self.x = x;
        self.p = p;
        self.factor = l;
    }

    /// Fills `self.sigma` with the 2N+1 sigma points of (x, P).
    fn draw<S: StateSpace<N>>(&mut self, ss: &S) -> bool {
        // γ L straight from the cached factor (no copy of L first).
        let gamma = self.w.gamma;
        if let Some(l) = &self.factor {
            self.spread = l * gamma;
        } else {
            let l = match cholesky(&self.p) {
                Some(l) => l,
                None => {
                    if repair(&mut self.p) {
                        self.repairs += 1;
                    }
                    match cholesky(&self.p) {
                        Some(l) => l,
                        None => return false,
                    }
                }
            };
            self.spread = l * gamma;
        }
        self.sigma[0] = self.x;
        for j in 0..N {
            let col: SVector<f64, N> = self.spread.column(j).into_owned();
            self.sigma[1 + j] = ss.add(&self.x, &col);
            self.sigma[1 + N + j] = ss.add(&self.x, &(-col));
        }
        true
    }

    /// Propagates the sigma points through f into `self.prop`, taking the
    /// points of the passive columns (see [`StateSpace::ACTIVE`]) from the
    /// central one: f(x ⊕ ±γLⱼ) = f(x) ⊕ ±γLⱼ.
    fn propagate<S: StateSpace<N>>(
        &mut self,
        ss: &S,
        mut f: impl FnMut(&SVector<f64, N>) -> SVector<f64, N>,
    ) {
        let active = S::ACTIVE.min(N);
        self.prop[0] = f(&self.sigma[0]);
        for j in 0..N {
            // Lower-triangular L: column j ≥ D is zero in rows 0..D; checked,
            // so that a full factor could only cost evaluations, never exactness.
            if j >= active && (0..active).all(|i| self.spread[(i, j)] == 0.0) {
                let col: SVector<f64, N> = self.spread.column(j).into_owned();
                self.prop[1 + j] = ss.add(&self.prop[0], &col);
                self.prop[1 + N + j] = ss.add(&self.prop[0], &(-col));
            } else {
                self.prop[1 + j] = f(&self.sigma[1 + j]);
                self.prop[1 + N + j] = f(&self.sigma[1 + N + j]);
            }
        }
    }

    /// Weighted mean of points, formed relative to the central point.
    fn mean_of<const K: usize>(
        &self,
        pts: &[SVector<f64, K>],
        residual: impl Fn(&SVector<f64, K>, &SVector<f64, K>) -> SVector<f64, K>,
        add: impl Fn(&SVector<f64, K>, &SVector<f64, K>) -> SVector<f64, K>,
    ) -> SVector<f64, K> {
        let c = pts[0];
        let mut acc = SVector::<f64, K>::zeros();
        for p in &pts[1..] {
            acc += residual(p, &c);
        }
        add(&c, &(acc * self.w.wi))
    }

    /// Time update: x ← f(x), P ← Σ W (χ⁺ − x̄)(χ⁺ − x̄)ᵀ + Q.
    /// `f` maps a state to the predicted state; it is called at the central
    /// point and at the 2D points of the active columns only
    /// ([`StateSpace::ACTIVE`] = D), the others are shifts of the central one.
    /// Returns the record for the smoother, or None if the prediction was
    /// rejected (non-finite).
    pub fn predict<S: StateSpace<N>>(
        &mut self,
        ss: &S,
        q: &SMatrix<f64, N, N>,
        f: impl FnMut(&SVector<f64, N>) -> SVector<f64, N>,
    ) -> Option<PredictRecord<N>> {
        let (xm, p, c) = self.predict_raw(ss, q, f, true)?;
        let p = self.check_prediction(xm, p)?;
        // The kept factor, when the check found one, is that of `p`.
        let l = self.factor;
        Some(PredictRecord {
            x_pred: xm,
            p_pred: p,
            cross: c,
            p_pred_factor: l,
        })
    }

    /// [`Ukf::predict`] without the cross-covariance (for a forward-only
    /// filter); returns false if the prediction was rejected.
    pub fn predict_only<S: StateSpace<N>>(
        &mut self,
        ss: &S,
        q: &SMatrix<f64, N, N>,
        f: impl FnMut(&SVector<f64, N>) -> SVector<f64, N>,
    ) -> bool {
        self.predict_raw(ss, q, f, false)
            .and_then(|(xm, p, _)| self.check_prediction(xm, p))
            .is_some()
    }

    /// The unscented prediction before its covariance check: x̄, the
    /// unsymmetrised P and (with `cross`) C; None (counted) if the draw
    /// failed or a propagated point is not finite.
    fn predict_raw<S: StateSpace<N>>(
        &mut self,
        ss: &S,
        q: &SMatrix<f64, N, N>,
        f: impl FnMut(&SVector<f64, N>) -> SVector<f64, N>,
        cross: bool,
    ) -> Option<(SVector<f64, N>, SMatrix<f64, N, N>, SMatrix<f64, N, N>)> {
        if !self.draw(ss) {
            self.rejected += 1;
            return None;
        }
        self.propagate(ss, f);
        if !self.prop.iter().all(|v| finite(v.as_slice())) {
            self.rejected += 1;
            return None;
        }
        let xm = self.mean_of(&self.prop, |a, b| ss.residual(a, b), |a, b| ss.add(a, b));
        let mut p = *q;
        let mut c = SMatrix::<f64, N, N>::zeros();
        for i in 0..(2 * N + 1) {
            let wc = if i == 0 { self.w.wc0 } else { self.w.wi };
            let d = ss.residual(&self.prop[i], &xm);
            p.ger(wc, &d, &d, 1.0);
            if cross {
                let d0 = ss.residual(&self.sigma[i], &self.x);
                c.ger(wc, &d0, &d, 1.0);
            }
        }
        Some((xm, p, c))
    }

    /// The covariance check of a prediction: repairs P (counted), rejects
    /// a non-finite one (counted, state kept), keeps (x̄, P) with its factor.
    fn check_prediction(
        &mut self,
        xm: SVector<f64, N>,
        mut p: SMatrix<f64, N, N>,
    ) -> Option<SMatrix<f64, N, N>> {
        let (repaired, l) = repair_factor(&mut p);
        if repaired {
            self.repairs += 1;
        }
        if !finite(p.as_slice()) {
            self.rejected += 1;
            return None;
        }
        self.keep(xm, p, l);
        Some(p)
    }

    /// [`Ukf::predict_only`] followed by [`Ukf::update_linear`], with one
    /// Cholesky factorisation fewer: returns (prediction accepted, update
    /// outcome), the same as the two calls in a row.
    ///
    /// Where the covariance check goes: the predicted P is not kept
    /// (nothing reads or draws from it), only updated, so its check is
    /// folded into the updated one's. When the update is accepted and the
    /// updated P⁺ = P − K S Kᵀ passes its own Cholesky check unrepaired,
    /// P⁺ is kept with that factor and P itself is never factorised:
    /// S ≻ 0 (its factor exists) and P⁺ ≻ 0 give P = P⁺ + K S Kᵀ ≻ 0, so
    /// P's check would have passed without a repair, and the two calls
    /// compute the same numbers from the same (symmetrised) P, bit for bit.
    /// In every other case (update gated, refused, P⁺ repaired or not
    /// finite, or P not finite) the prediction's check runs exactly as in
    /// [`Ukf::predict_only`] and then [`Ukf::update_linear`] runs on its
    /// result. (Only a P whose factorisation fails by rounding while P⁺'s
    /// and S's succeed would be repaired by the two calls and not here.)
    #[allow(clippy::too_many_arguments)]
    pub fn predict_update_linear<S: StateSpace<N>, const M: usize>(
        &mut self,
        ss: &S,
        q: &SMatrix<f64, N, N>,
        f: impl FnMut(&SVector<f64, N>) -> SVector<f64, N>,
        z: &SVector<f64, M>,
        h: &SMatrix<f64, M, N>,
        r: &SMatrix<f64, M, M>,
        zres: impl Fn(&SVector<f64, M>, &SVector<f64, M>) -> SVector<f64, M>,
        gate: Option<f64>,
    ) -> (bool, UpdateOutcome) {
        let Some((xm, mut p, _)) = self.predict_raw(ss, q, f, false) else {
            return (false, self.update_linear(ss, z, h, r, zres, gate));
        };
        symmetrize(&mut p);
        if finite(p.as_slice()) {
            let zm = h * xm;
            let pxz = p * h.transpose();
            let s = h * pxz + r;
            if let Corrected::Keep {
                outcome,
                x,
                p: pn,
                l: Some(l),
                repaired: false,
            } = Self::corrected(ss, &xm, &p, z, &zm, &s, &pxz, &zres, gate)
            {
                self.keep(x, pn, Some(l));
                return (true, outcome);
            }
        }
        let ok = self.check_prediction(xm, p).is_some();
        (ok, self.update_linear(ss, z, h, r, zres, gate))
    }

    /// Update with a measurement linear in the state, z = H x + v,
    /// v ~ N(0, R): the Kalman update, which is what the unscented update
    /// computes for a linear h (up to rounding), without drawing sigma
    /// points. `zres` and `gate` as in [`Ukf::update`].
    pub fn update_linear<S: StateSpace<N>, const M: usize>(
        &mut self,
        ss: &S,
        z: &SVector<f64, M>,
        h: &SMatrix<f64, M, N>,
        r: &SMatrix<f64, M, M>,
        zres: impl Fn(&SVector<f64, M>, &SVector<f64, M>) -> SVector<f64, M>,
        gate: Option<f64>,
    ) -> UpdateOutcome {
        let zm = h * self.x;
        let pxz = self.p * h.transpose();
        let s = h * pxz + r;
        self.correct(ss, z, &zm, &s, &pxz, zres, gate)
    }

    /// The common end of an update: gate, gain, state and covariance.
    #[allow(clippy::too_many_arguments)]
    fn correct<S: StateSpace<N>, const M: usize>(
        &mut self,
        ss: &S,
        z: &SVector<f64, M>,
        zm: &SVector<f64, M>,
        s: &SMatrix<f64, M, M>,
        pxz: &SMatrix<f64, N, M>,
        zres: impl Fn(&SVector<f64, M>, &SVector<f64, M>) -> SVector<f64, M>,
        gate: Option<f64>,
    ) -> UpdateOutcome {
        match Self::corrected(ss, &self.x, &self.p, z, zm, s, pxz, &zres, gate) {
            Corrected::Failed { repaired } => {
                if repaired {
                    self.repairs += 1;
                }
                self.rejected += 1;
                UpdateOutcome::FAILED
            }
            Corrected::Gated(o) => o,
            Corrected::Keep {
                outcome,
                x,
                p,
                l,
                repaired,
            } => {
                if repaired {
                    self.repairs += 1;
                }
                self.keep(x, p, l);
                outcome
            }
        }
    }

    /// What an update of (x, P) gives (no counter or state touched):
    /// gate, gain, state and repaired covariance.
    #[allow(clippy::too_many_arguments)]
    fn corrected<S: StateSpace<N>, const M: usize>(
        ss: &S,
        x0: &SVector<f64, N>,
        p0: &SMatrix<f64, N, N>,
        z: &SVector<f64, M>,
        zm: &SVector<f64, M>,
        s: &SMatrix<f64, M, M>,
        pxz: &SMatrix<f64, N, M>,
        zres: &impl Fn(&SVector<f64, M>, &SVector<f64, M>) -> SVector<f64, M>,
        gate: Option<f64>,
    ) -> Corrected<N> {
        let fail = Corrected::Failed { repaired: false };
        // One factor of S for both S⁻¹ and ln det S.
        let Some(ls) = cholesky(s) else {
            return fail;
        };
        let s_inv = spd_inverse_from_factor(&ls);
        let nu = zres(z, zm);
        let nis = (nu.transpose() * s_inv * nu)[0];
        if !nis.is_finite() {
            return fail;
        }
        let ln_det_s = ln_det_factor(&ls);
        if gate.is_some_and(|g| nis > g) {
            return Corrected::Gated(UpdateOutcome {
                nis,
                accepted: false,
                numerical_failure: false,
                ln_det_s,
            });
        }
        let k = pxz * s_inv;
        let x = ss.add(x0, &(k * nu));
        let mut p = p0 - k * s * k.transpose();
        let (repaired, l) = repair_factor(&mut p);
        if !finite(x.as_slice()) || !finite(p.as_slice()) {
            return Corrected::Failed { repaired };
        }
        Corrected::Keep {
            outcome: UpdateOutcome {
                nis,
                accepted: true,
                numerical_failure: false,
                ln_det_s,
            },
            x,
            p,
            l,
            repaired,
        }
    }

    /// Measurement update with z = h(x) + v, v ~ N(0, R).
    ///
    /// `zres(a, b)` is a ⊖ b in measurement space (angles wrapped). With
    /// `gate = Some(g)`, the update is skipped when NIS > g (g in units of
    /// χ² with M degrees of freedom).
    pub fn update<S: StateSpace<N>, const M: usize>(
        &mut self,
        ss: &S,
        z: &SVector<f64, M>,
        r: &SMatrix<f64, M, M>,
        h: impl Fn(&SVector<f64, N>) -> SVector<f64, M>,
        zres: impl Fn(&SVector<f64, M>, &SVector<f64, M>) -> SVector<f64, M>,
        gate: Option<f64>,
    ) -> UpdateOutcome {
        let fail = UpdateOutcome::FAILED;
        if !self.draw(ss) {
            self.rejected += 1;
            return fail;
        }
        let mut zs = [SVector::<f64, M>::zeros(); 64];
        let zs = &mut zs[..2 * N + 1];
        for i in 0..(2 * N + 1) {
            zs[i] = h(&self.sigma[i]);
        }
        // Mean relative to the central point (zres wraps angles).
        let c = zs[0];
        let mut acc = SVector::<f64, M>::zeros();
        for zi in &zs[1..] {
            acc += zres(zi, &c);
        }
        let zm = c + acc * self.w.wi;
        let mut s = *r;
        let mut pxz = SMatrix::<f64, N, M>::zeros();
        for i in 0..(2 * N + 1) {
            let wc = if i == 0 { self.w.wc0 } else { self.w.wi };
            let dz = zres(&zs[i], &zm);
            let dx = ss.residual(&self.sigma[i], &self.x);
            s.ger(wc, &dz, &dz, 1.0);
            pxz.ger(wc, &dx, &dz, 1.0);
        }
        self.correct(ss, z, &zm, &s, &pxz, zres, gate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix1, Matrix2, Vector1, Vector2};

    struct Plain;
    impl StateSpace<2> for Plain {}

    /// On a linear model the UKF must equal the linear KF exactly (up to rounding):
    /// the unscented transform is exact for linear maps, whatever α.
    #[test]
    fn ukf_equals_kalman_on_a_linear_model() {
        for alpha in [1e-3, 0.5, 1.0] {
            let params = SigmaParams {
                alpha,
                beta: 2.0,
                kappa: 0.0,
            };
            let f = Matrix2::new(1.0, 0.1, 0.0, 1.0);
            let q = Matrix2::new(1e-3, 0.0, 0.0, 2e-3);
            let h = nalgebra::Matrix1x2::new(1.0, 0.0);
            let r = Matrix1::new(0.25);
            let mut ukf = Ukf::new(
                Vector2::new(1.0, 0.5),
                Matrix2::new(2.0, 0.3, 0.3, 1.0),
                &params,
            );
            let (mut x, mut p) = (ukf.x, ukf.p);
            for k in 0..50 {
                ukf.predict(&Plain, &q, |s| f * s);
                x = f * x;
                p = f * p * f.transpose() + q;
                let z = Vector1::new((k as f64 * 0.37).sin() * 3.0);
                ukf.update(&Plain, &z, &r, |s| h * s, |a, b| a - b, None);
                let s = h * p * h.transpose() + r;
                let kg = p * h.transpose() * s.try_inverse().unwrap();
                x += kg * (z - h * x);
                p -= kg * s * kg.transpose();
            }
            assert!(
                (ukf.x - x).norm() < 1e-6 * x.norm().max(1.0),
                "alpha {alpha}: {} vs {}",
                ukf.x,
                x
            );
            assert!((ukf.p - p).norm() < 1e-6 * p.norm(), "alpha {alpha}");
        }
    }

    /// The linear update is the Kalman update: equal to the unscented one on
    /// a linear h (whatever α), and to the closed form.
    #[test]
    fn update_linear_equals_the_unscented_update_on_a_linear_h() {
        let x0 = Vector2::new(1.0, -0.5);
        let p0 = Matrix2::new(2.0, 0.3, 0.3, 1.0);
        let h = nalgebra::Matrix1x2::new(1.0, 1.0);
        let r = Matrix1::new(0.5);
        let z = Vector1::new(2.0);
        let mut a = Ukf::new(x0, p0, &SigmaParams::default());
        let mut b = a.clone();
        let oa = a.update_linear(&Plain, &z, &h, &r, |u, v| u - v, None);
        let ob = b.update(&Plain, &z, &r, |s| h * s, |u, v| u - v, None);
        assert!(oa.accepted && ob.accepted);
        // By hand: S = 2 + 1 + 2·0.3 + 0.5 = 4.1, ν = 2 − 0.5 = 1.5,
        // K = P Hᵀ / S = (2.3, 1.3) / 4.1.
        assert!((oa.nis - 1.5 * 1.5 / 4.1).abs() < 1e-12);
        assert!((a.x[0] - (1.0 + 2.3 / 4.1 * 1.5)).abs() < 1e-12);
        assert!((a.x[1] - (-0.5 + 1.3 / 4.1 * 1.5)).abs() < 1e-12);
        assert!((a.x - b.x).norm() < 1e-6);
        assert!((a.p - b.p).norm() < 1e-6);
        assert!((oa.nis - ob.nis).abs() < 1e-6);
    }

    /// The cached Cholesky factor is always that of the current P: the
    /// next draw may use it instead of factorising P again.
    #[test]
    fn the_cached_factor_is_that_of_p() {
        let mut ukf = Ukf::new(
            Vector2::new(0.0, 0.0),
            Matrix2::new(4.0, 1.0, 1.0, 3.0),
            &SigmaParams::default(),
        );
        let q = Matrix2::new(1e-2, 0.0, 0.0, 2e-2);
        let h = nalgebra::Matrix1x2::new(1.0, 0.0);
        let r = Matrix1::new(0.25);
        for k in 0..5 {
            assert!(ukf.predict_only(&Plain, &q, |s| *s));
            let z = Vector1::new(k as f64);
            ukf.update(&Plain, &z, &r, |s| h * s, |a, b| a - b, None);
            if let Some(l) = ukf.factor {
                assert!((l * l.transpose() - ukf.p).norm() < 1e-12 * ukf.p.norm());
            }
        }
        assert!(ukf.factor.is_some(), "the steps keep a factor");
    }

    /// The fused prediction + linear update gives bit for bit what the two
    /// calls give (accepted update: the folded check; gated update: the
    /// fallback), with the same counters.
    #[test]
    fn predict_update_linear_equals_the_two_calls() {
        let f = Matrix2::new(1.0, 0.1, -0.2, 0.95);
        let q = Matrix2::new(1e-3, 2e-4, 2e-4, 2e-3);
        let h = nalgebra::Matrix1x2::new(0.3, 1.0);
        let r = Matrix1::new(0.25);
        for (z, gate) in [(0.7, None), (0.7, Some(9.0)), (40.0, Some(9.0))] {
            let mut a = Ukf::new(
                Vector2::new(1.0, 0.5),
                Matrix2::new(2.0, 0.3, 0.3, 1.0),
                &SigmaParams::default(),
            );
            let mut b = a.clone();
            let mut gated = false;
            for _ in 0..5 {
                let pa = a.predict_only(&Plain, &q, |s| f * s);
                let oa = a.update_linear(&Plain, &Vector1::new(z), &h, &r, |u, v| u - v, gate);
                let (pb, ob) = b.predict_update_linear(
                    &Plain,
                    &q,
                    |s| f * s,
                    &Vector1::new(z),
                    &h,
                    &r,
                    |u, v| u - v,
                    gate,
                );
                assert!(pa && pb);
                assert_eq!(oa.accepted, ob.accepted, "z {z}");
                gated |= !ob.accepted;
                assert_eq!(oa.nis.to_bits(), ob.nis.to_bits());
                assert_eq!((a.x, a.p), (b.x, b.p), "z {z}");
                assert_eq!((a.repairs, a.rejected), (b.repairs, b.rejected));
            }
            // The outlier was gated (the fallback ran), the others not.
            assert_eq!(gated, z > 10.0, "z {z}");
        }
    }

    /// x = [a, b] with b passive (D = 1): the transition f = F x below
    /// shifts b by dt·a, never reads b.
    struct OnePassive;
    impl StateSpace<2> for OnePassive {
        const ACTIVE: usize = 1;
    }

    /// With a passive state the prediction calls f at 3 points instead of
    /// 5 and still equals the Kalman prediction of the linear model
    /// (closed form: x = F x₀, P = F P₀ Fᵀ + Q, C = P₀ Fᵀ), whatever α.
    #[test]
    fn passive_states_are_shifted_not_evaluated() {
        let f = Matrix2::new(0.9, 0.0, 0.1, 1.0);
        let q = Matrix2::new(1e-3, 0.0, 0.0, 2e-3);
        let (x0, p0) = (Vector2::new(1.0, -2.0), Matrix2::new(2.0, 0.7, 0.7, 1.0));
        for alpha in [1e-3, 0.5, 1.0] {
            let params = SigmaParams {
                alpha,
                beta: 2.0,
                kappa: 0.0,
            };
            let mut calls = 0;
            let mut ukf = Ukf::new(x0, p0, &params);
            let rec = ukf
                .predict(&OnePassive, &q, |s| {
                    calls += 1;
                    f * s
                })
                .expect("finite prediction");
            assert_eq!(calls, 3, "alpha {alpha}");
            let (x, p, c) = (f * x0, f * p0 * f.transpose() + q, p0 * f.transpose());
            assert!(
                (rec.x_pred - x).norm() < 1e-9,
                "alpha {alpha}: {}",
                rec.x_pred
            );
            assert!(
                (rec.p_pred - p).norm() < 1e-9,
                "alpha {alpha}: {}",
                rec.p_pred
            );
            assert!(
                (rec.cross - c).norm() < 1e-9,
                "alpha {alpha}: {}",
                rec.cross
            );
            // Without the declaration: every point is evaluated.
            let mut calls = 0;
            Ukf::new(x0, p0, &params).predict(&Plain, &q, |s| {
                calls += 1;
                f * s
            });
            assert_eq!(calls, 5);
        }
    }

    #[test]
    fn weights_sum_to_one() {
        let w = Weights::new(7, &SigmaParams::default());
        assert!((w.wm0 + 14.0 * w.wi - 1.0).abs() < 1e-6);
        // The thesis's parameters give the huge weights the field notes warn about.
        assert!(w.wm0 < -1e5);
    }

    #[test]
    fn gate_rejects_an_outlier_and_keeps_the_state() {
        let mut ukf = Ukf::new(
            Vector2::new(0.0, 0.0),
            Matrix2::identity(),
            &SigmaParams::default(),
        );
        let h = |s: &Vector2<f64>| Vector1::new(s[0]);
        let out = ukf.update(
            &Plain,
            &Vector1::new(100.0),
            &Matrix1::new(1.0),
            h,
            |a, b| a - b,
            Some(9.0),
        );
        assert!(!out.accepted);
        assert!((out.nis - 100.0 * 100.0 / 2.0).abs() < 1e-3);
        assert_eq!(ukf.x, Vector2::zeros());
        let out = ukf.update(
            &Plain,
            &Vector1::new(1.0),
            &Matrix1::new(1.0),
            h,
            |a, b| a - b,
            Some(9.0),
        );
        assert!(out.accepted);
        assert!((ukf.x[0] - 0.5).abs() < 1e-6);
    }
}
