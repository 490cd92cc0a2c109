//! Structural matrices of the N-link snake (Sec. IV and eq. 57).
//!
//! `D`, `A` ∈ R^{(N-1)×N}: `D[i,i] = 1, D[i,i+1] = -1`, `A[i,i] = A[i,i+1] = 1`.
//! Derived: `D̄ = Dᵀ(DDᵀ)⁻¹`, `B̄ = A D̄` (eq. 10), `V = Aᵀ(DDᵀ)⁻¹A`, `K = Aᵀ(DDᵀ)⁻¹D` (eq. 57).

use nalgebra::DMatrix;

/// Largest accepted number of links.
///
/// The model is dense in N: [`SnakeMatrices`] holds seven (N−1)×N to N×N matrices, the
/// dynamics keeps V, K and the mass matrix M_θ (eq. 58a) N×N, and every θ̈ evaluation
/// assembles M_θ in O(N²) and factors it (LLᵀ) in O(N³), four times per RK4 step. At N = 1000
/// that is ≈ 100 MB and ≈ 1.3 GFLOP per step, already seconds per control period; the paper's
/// snakes have 10 links. Beyond the cap the allocations alone would exhaust memory (10⁶
/// links: 8 TB per matrix), so the constructors refuse it with an error instead of aborting.
pub const MAX_LINKS: usize = 1000;

/// Error for invalid structural parameters: `given` is outside `[2, MAX_LINKS]`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkCountError {
    /// The link count that was given.
    pub given: usize,
}

/// `Ok(())` if `2 <= n_links <= MAX_LINKS`.
pub fn check_link_count(n_links: usize) -> Result<(), LinkCountError> {
    if (2..=MAX_LINKS).contains(&n_links) {
        Ok(())
    } else {
        Err(LinkCountError { given: n_links })
    }
}

/// The message of a link count outside `[2, MAX_LINKS]` (shared with `MbsError::LinkCount`).
pub(crate) fn link_count_message(
    f: &mut std::fmt::Formatter<'_>,
    given: usize,
) -> std::fmt::Result {
    if given < 2 {
        write!(
            f,
            "n_links must be an integer >= 2 (a snake needs at least one joint), got {given}"
        )
    } else {
        write!(
            f,
            "n_links must be an integer in [2, {MAX_LINKS}] (the multibody model is dense: N×N \
             matrices and an O(N³) factorisation per evaluation), got {given}"
        )
    }
}

impl std::fmt::Display for LinkCountError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        link_count_message(f, self.given)
    }
}

impl std::error::Error for LinkCountError {}

/// The structural matrices for `n_links` links.
#[derive(Debug, Clone)]
pub struct SnakeMatrices {
    /// Number of links N.
    pub n_links: usize,
    /// Difference matrix D, (N-1)×N.
    pub d: DMatrix<f64>,
    /// Addition matrix A, (N-1)×N.
    pub a: DMatrix<f64>,
    /// (D Dᵀ)⁻¹, (N-1)×(N-1).
    pub ddt_inv: DMatrix<f64>,
    /// D̄ = Dᵀ(DDᵀ)⁻¹, N×(N-1).
    pub d_bar: DMatrix<f64>,
    /// B̄ = A D̄, (N-1)×(N-1) (eq. 10).
    pub b_bar: DMatrix<f64>,
    /// V = Aᵀ(DDᵀ)⁻¹A, N×N (eq. 57).
    pub v: DMatrix<f64>,
    /// K = Aᵀ(DDᵀ)⁻¹D, N×N (eq. 57).
    pub k: DMatrix<f64>,
}

impl SnakeMatrices {
    /// Build the matrices; `n_links` must be in `[2, MAX_LINKS]`.
    pub fn new(n_links: usize) -> Result<Self, LinkCountError> {
        check_link_count(n_links)?;
        let n = n_links - 1;
        let mut d = DMatrix::zeros(n, n_links);
        let mut a = DMatrix::zeros(n, n_links);
        for i in 0..n {
            d[(i, i)] = 1.0;
            d[(i, i + 1)] = -1.0;
            a[(i, i)] = 1.0;
            a[(i, i + 1)] = 1.0;
        }
        let ddt = &d * d.transpose();
        // DDᵀ is the SPD tridiagonal (2, -1) matrix, so Cholesky never fails.
        let ddt_inv = ddt
            .cholesky()
            .expect("D Dᵀ is symmetric positive definite")
            .inverse();
        let d_bar = d.transpose() * &ddt_inv;
        let b_bar = &a * &d_bar;
        let v = a.transpose() * &ddt_inv * &a;
        let k = a.transpose() * &ddt_inv * &d;
        Ok(Self {
            n_links,
            d,
            a,
            ddt_inv,
            d_bar,
            b_bar,
            v,
            k,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_fewer_than_two_links() {
        assert_eq!(SnakeMatrices::new(1).unwrap_err().given, 1);
        assert!(SnakeMatrices::new(0).is_err());
        assert!(SnakeMatrices::new(MAX_LINKS).is_ok());
        let e = SnakeMatrices::new(MAX_LINKS + 1).unwrap_err();
        assert!(e.to_string().contains("[2, 1000]"), "{e}");
        assert!(SnakeMatrices::new(1 << 40).is_err());
        let g = crate::LinkGeometry::new(0.03, 0.006, 0.01, 1000.0).unwrap();
        let e = crate::SnakeMbs::new(1 << 40, g, crate::AddedMass::default()).unwrap_err();
        assert!(e.to_string().contains("[2, 1000]"), "{e}");
    }

    #[test]
    fn ddt_inverse_is_inverse_and_dbar_is_right_inverse_of_d() {
        for n in [2, 3, 8, 10] {
            let m = SnakeMatrices::new(n).unwrap();
            let id = &m.d * &m.d_bar;
            assert!((id - DMatrix::<f64>::identity(n - 1, n - 1)).norm() < 1e-12);
        }
    }

    #[test]
    fn d_annihilates_uniform_vector() {
        // Equal link angles give zero joint angles: D·1 = 0.
        let m = SnakeMatrices::new(6).unwrap();
        let ones = DMatrix::from_element(6, 1, 1.0);
        assert!((&m.d * ones).norm() < 1e-14);
    }
}
