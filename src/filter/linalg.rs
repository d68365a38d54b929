//! Covariance health: symmetrisation, Cholesky with repair.
//!
//! The thesis's α = 0.001 gives sigma-point weights near ±10⁶; rounding can
//! then leave a covariance slightly indefinite. Every covariance that a filter
//! keeps goes through [`repair`]: symmetrised, and if its Cholesky factor
//! fails, its eigenvalues are clamped to a floor relative to its trace.
use nalgebra::SMatrix;

/// Relative eigenvalue floor of a repaired covariance (times the mean diagonal).
pub const EIG_FLOOR_REL: f64 = 1e-12;

/// (P + Pᵀ) / 2.
pub fn symmetrize<const N: usize>(p: &mut SMatrix<f64, N, N>) {
    for i in 0..N {
        for j in (i + 1)..N {
            let m = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = m;
            p[(j, i)] = m;
        }
    }
}

/// Lower Cholesky factor L (P = L Lᵀ), or None if P is not positive-definite
/// or holds a non-finite entry.
pub fn cholesky<const N: usize>(p: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    if !finite(p.as_slice()) {
        return None;
    }
    factor(p)
}

/// The Cholesky factorisation itself (no finiteness check): nalgebra's
/// left-looking column algorithm (`Cholesky::new`), so that every entry of
/// L is computed by the same operations in the same order and the factor
/// is nalgebra's bit for bit (a test checks it). Column j: for k < j,
/// L[j.., j] += (−L[j, k]) · L[j.., k]; the pivot d = L[j, j] must be > 0
/// (nalgebra: not zero and ≥ 0; a NaN fails both); L[j, j] = √d and
/// L[j+1.., j] /= √d. Why by hand: the loops here run over whole columns
/// (a fixed trip count N, which the compiler unrolls and vectorises; the
/// entries above the diagonal are scratch, never read for L, and zeroed at
/// the end), where nalgebra's generic views run variable-length strided
/// loops.
fn factor<const N: usize>(p: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    // Column-major: a[j][i] = P[(i, j)].
    let mut a = p.data.0;
    for j in 0..N {
        for k in 0..j {
            let f = -a[k][j];
            let ck = a[k];
            let cj = &mut a[j];
            for i in 0..N {
                cj[i] += f * ck[i];
            }
        }
        let d = a[j][j];
        // Not `d <= 0.0`: a NaN pivot must fail as well.
        if d <= 0.0 || d.is_nan() {
            return None;
        }
        let s = d.sqrt();
        for v in a[j].iter_mut() {
            *v /= s;
        }
        a[j][j] = s;
    }
    for (j, col) in a.iter_mut().enumerate() {
        for (i, v) in col.iter_mut().enumerate() {
            if i < j {
                *v = 0.0;
            }
        }
    }
    Some(SMatrix::from_data(nalgebra::ArrayStorage(a)))
}

/// Makes P symmetric positive-definite in place; returns true if it had to
/// change more than the symmetrisation (a "repair", counted by the filters).
/// Returns false and leaves P alone if it contains non-finite values — the
/// caller must then reject the step.
pub fn repair<const N: usize>(p: &mut SMatrix<f64, N, N>) -> bool {
    repair_factor(p).0
}

/// [`repair`], also returning the Cholesky factor L of the final P (None if
/// P holds non-finite values or stays indefinite). The check already
/// factorises P; a filter keeps L so that its next sigma-point draw need not
/// factorise the same matrix again.
pub fn repair_factor<const N: usize>(
    p: &mut SMatrix<f64, N, N>,
) -> (bool, Option<SMatrix<f64, N, N>>) {
    symmetrize(p);
    if let Some(l) = cholesky(p) {
        return (false, Some(l));
    }
    if !finite(p.as_slice()) {
        return (false, None);
    }
    let mean_diag = (p.trace() / N as f64).abs().max(1e-300);
    let floor = EIG_FLOOR_REL * mean_diag;
    // Rare path: a dynamic matrix, since SymmetricEigen needs N − 1 as a type.
    let d = nalgebra::DMatrix::from_fn(N, N, |i, j| p[(i, j)]);
    let eig = nalgebra::linalg::SymmetricEigen::new(d);
    let vals = eig.eigenvalues.map(|l| l.max(floor));
    let r =
        &eig.eigenvectors * nalgebra::DMatrix::from_diagonal(&vals) * eig.eigenvectors.transpose();
    for i in 0..N {
        for j in 0..N {
            p[(i, j)] = r[(i, j)];
        }
    }
    symmetrize(p);
    (true, cholesky(p))
}

/// Whether every number of a slice is finite: the check of every kept
/// state and covariance, of every propagated sigma point and of every
/// matrix before its factorisation (about 10 slices per IMU step).
///
/// It runs on a matrix's storage slice (`as_slice`, column-major, every
/// element once), not on nalgebra's element iterator (that one steps
/// through rows and columns), and without an early exit: x · 0 is ±0 for
/// a finite x and NaN for ±∞ or NaN, and the comparisons are and-ed over
/// the whole slice, so the loop is branch-free and the compiler vectorises
/// it (`iter().all(is_finite)` stops at the first bad element, which keeps
/// it a scalar loop; the difference is in `docs/performance.md`). Same
/// answer, element for element.
#[inline]
pub(crate) fn finite(v: &[f64]) -> bool {
    v.iter().fold(true, |ok, x| ok & (x * 0.0 == 0.0))
}

/// Inverse of a small symmetric positive-definite matrix via Cholesky.
pub fn spd_inverse<const M: usize>(s: &SMatrix<f64, M, M>) -> Option<SMatrix<f64, M, M>> {
    cholesky(s).map(|l| spd_inverse_from_factor(&l))
}

/// S⁻¹ from the Cholesky factor L of S ([`cholesky`]): nalgebra's
/// `Cholesky::inverse` on that factor (the same numbers as
/// `Cholesky::new(S).inverse()`, as the factor is nalgebra's bit for bit).
/// A scalar S (M = 1, every scalar update) is done inline: nalgebra's two
/// triangular solves of the identity are then 1/l and (1/l)/l.
pub fn spd_inverse_from_factor<const M: usize>(l: &SMatrix<f64, M, M>) -> SMatrix<f64, M, M> {
    if M == 1 {
        let d = l[(0, 0)];
        return SMatrix::from_element((1.0 / d) / d);
    }
    nalgebra::linalg::Cholesky::pack_dirty(*l).inverse()
}

/// A fixed pseudo-random sequence for the tests of `filter/` (xorshift64):
/// the next number, uniform in [−0.5, 0.5).
#[cfg(test)]
pub(crate) fn test_uniform(seed: &mut u64) -> f64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix2;

    #[test]
    fn repair_makes_an_indefinite_matrix_positive_definite() {
        let mut p = Matrix2::new(1.0, 2.0, 2.0, 1.0); // eigenvalues 3, -1
        assert!(repair(&mut p));
        assert!(cholesky(&p).is_some());
        // The positive eigen-direction is kept: (1,1)/√2 with eigenvalue 3.
        let v = nalgebra::Vector2::new(1.0, 1.0) / 2f64.sqrt();
        assert!(((v.transpose() * p * v)[0] - 3.0).abs() < 1e-9);
    }

    /// S⁻¹ from the factor: by hand, S = [[4, 2], [2, 3]] has det 8 and
    /// S⁻¹ = [[3, −2], [−2, 4]] / 8.
    #[test]
    fn inverse_from_the_factor() {
        let s = Matrix2::new(4.0, 2.0, 2.0, 3.0);
        let inv = spd_inverse_from_factor(&cholesky(&s).expect("positive-definite"));
        let want = Matrix2::new(3.0, -2.0, -2.0, 4.0) / 8.0;
        assert!((inv - want).abs().max() < 1e-15, "{inv}");
        assert_eq!(spd_inverse(&s), Some(inv));
        assert_eq!(spd_inverse(&Matrix2::new(1.0, 2.0, 2.0, 1.0)), None);
    }

    /// The hand-written factor is nalgebra's bit for bit, and fails where
    /// nalgebra's fails (indefinite, singular, NaN pivot), on matrices
    /// from a fixed pseudo-random sequence.
    #[test]
    fn factor_is_nalgebras_bit_for_bit() {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut rnd = || test_uniform(&mut seed);
        for case in 0..200 {
            let b = nalgebra::SMatrix::<f64, 7, 7>::from_fn(|_, _| rnd());
            let mut p = b * b.transpose();
            if case % 4 == 1 {
                p[(3, 3)] = -p[(3, 3)]; // indefinite
            }
            if case % 4 == 2 {
                let c = b.fixed_view::<7, 3>(0, 0);
                p = c * c.transpose(); // rank 3
            }
            let want = nalgebra::linalg::Cholesky::new(p).map(|c| c.l());
            assert_eq!(factor(&p), want, "case {case}");
            if let Some(l) = want {
                let inv = nalgebra::linalg::Cholesky::new(p).map(|c| c.inverse());
                assert_eq!(Some(spd_inverse_from_factor(&l)), inv, "case {case}");
            }
            let s = nalgebra::Matrix1::new(p[(0, 0)] * (1.0 + case as f64));
            let inv = nalgebra::linalg::Cholesky::new(s).map(|c| c.inverse());
            assert_eq!(spd_inverse(&s), inv, "case {case}");
        }
        let mut p = Matrix2::new(1.0, 0.0, 0.0, f64::NAN);
        assert_eq!(factor(&p), None);
        p[(1, 1)] = 0.0;
        assert_eq!(factor(&p), None);
    }

    #[test]
    fn finite_agrees_with_is_finite_element_for_element() {
        let special = [
            0.0,
            -0.0,
            1.0,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for (i, &a) in special.iter().enumerate() {
            for &b in &special[i..] {
                // Every position in slices of several lengths.
                for len in [1, 2, 7, 49] {
                    for at in 0..len {
                        let mut v = vec![0.5; len];
                        v[at] = a;
                        v[len - 1 - at] = b;
                        let want = v.iter().all(|x| x.is_finite());
                        assert_eq!(finite(&v), want, "{a} {b} len {len} at {at}");
                    }
                }
            }
        }
        assert!(finite(&[]));
    }

    #[test]
    fn repair_leaves_a_good_matrix_alone() {
        let mut p = Matrix2::new(2.0, 0.5, 0.5, 1.0);
        assert!(!repair(&mut p));
        assert_eq!(p, Matrix2::new(2.0, 0.5, 0.5, 1.0));
    }
}
