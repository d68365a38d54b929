//! Covariance health: symmetrisation, Cholesky with repair.
//!
//! The thesis's α = 0.001 gives sigma-point weights near ±10⁶; rounding can
//! then leave a covariance slightly indefinite. Every covariance that a filter
//! keeps goes through [`repair`]: symmetrised, and if its Cholesky factor
//! fails, its eigenvalues are clamped to a floor relative to its trace.
use nalgebra::{SMatrix, SVector};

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
    nalgebra::linalg::Cholesky::new(*p).map(|c| c.l())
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

/// True when every entry of a vector is finite.
pub fn all_finite<const N: usize>(v: &SVector<f64, N>) -> bool {
    finite(v.as_slice())
}

/// Whether every number of a slice is finite. The finiteness checks run on
/// a matrix's storage slice (`as_slice`, column-major, every element once),
/// not on nalgebra's element iterator: that one steps through rows and
/// columns (≈ 20 instructions per element), this one is a plain loop the
/// compiler vectorises. Same answer, element for element.
#[inline]
fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Inverse of a small symmetric positive-definite matrix via Cholesky.
pub fn spd_inverse<const M: usize>(s: &SMatrix<f64, M, M>) -> Option<SMatrix<f64, M, M>> {
    if !finite(s.as_slice()) {
        return None;
    }
    nalgebra::linalg::Cholesky::new(*s).map(|c| c.inverse())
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

    #[test]
    fn repair_leaves_a_good_matrix_alone() {
        let mut p = Matrix2::new(2.0, 0.5, 0.5, 1.0);
        assert!(!repair(&mut p));
        assert_eq!(p, Matrix2::new(2.0, 0.5, 0.5, 1.0));
    }
}
