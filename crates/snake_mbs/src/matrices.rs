//! Structural matrices of the N-link snake (Sec. IV and eq. 57).
//!
//! `D`, `A` ∈ R^{(N-1)×N}: `D[i,i] = 1, D[i,i+1] = -1`, `A[i,i] = A[i,i+1] = 1`.
//! Derived: `D̄ = Dᵀ(DDᵀ)⁻¹`, `B̄ = A D̄` (eq. 10), `V = Aᵀ(DDᵀ)⁻¹A`, `K = Aᵀ(DDᵀ)⁻¹D` (eq. 57).

use nalgebra::DMatrix;

/// Error for invalid structural parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkCountError {
    /// The link count that was given.
    pub given: usize,
}

impl std::fmt::Display for LinkCountError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "n_links must be an integer >= 2 (a snake needs at least one joint), got {}",
            self.given
        )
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
    /// Build the matrices; `n_links` must be at least 2.
    pub fn new(n_links: usize) -> Result<Self, LinkCountError> {
        if n_links < 2 {
            return Err(LinkCountError { given: n_links });
        }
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
