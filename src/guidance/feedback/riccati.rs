//! The discrete algebraic Riccati equation by the structure-preserving
//! doubling algorithm, its residual, and the spectral radius.

use super::*;

/// The stabilizing solution of the discrete algebraic Riccati equation
/// `X = AᵀXA − AᵀXB(R + BᵀXB)⁻¹BᵀXA + Q` by the structure-preserving
/// doubling algorithm (quadratic convergence; `A_k → 0` exactly when the
/// closed loop is stable).
pub fn solve_dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, DesignError> {
    let mut sda = Sda::new(a, b, q, r)?;
    loop {
        if let Some(x) = sda.step()? {
            return Ok(x);
        }
    }
}

/// Most doubling iterations before [`DesignError::NoConvergence`].
pub(super) const SDA_MAX_ITER: usize = 64;

/// The doubling iteration of [`solve_dare`], one step at a time (so that a
/// design can be spread over guidance ticks).
#[derive(Debug, Clone, PartialEq)]
pub struct Sda {
    ak: DMatrix<f64>,
    gk: DMatrix<f64>,
    hk: DMatrix<f64>,
    iter: usize,
}

impl Sda {
    /// Start the iteration for `(A, B, Q, R)`.
    pub fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
    ) -> Result<Self, DesignError> {
        let rinv = r.clone().try_inverse().ok_or(DesignError::Singular)?;
        Ok(Self {
            ak: a.clone(),
            gk: b * &rinv * b.transpose(),
            hk: q.clone(),
            iter: 0,
        })
    }

    /// One doubling step: `Some(X)` once converged.
    pub fn step(&mut self) -> Result<Option<DMatrix<f64>>, DesignError> {
        if self.iter >= SDA_MAX_ITER {
            return Err(DesignError::NoConvergence);
        }
        self.iter += 1;
        let n = self.ak.nrows();
        let eye = DMatrix::<f64>::identity(n, n);
        let (ak, gk, hk) = (&self.ak, &self.gk, &self.hk);
        let w = (&eye + gk * hk)
            .lu()
            .try_inverse()
            .ok_or(DesignError::Singular)?;
        let aw = ak * &w;
        let g_next = gk + &aw * gk * ak.transpose();
        let h_next = hk + ak.transpose() * hk * &w * ak;
        let a_next = &aw * ak;
        let dh = (&h_next - hk).norm();
        let scale = h_next.norm();
        self.ak = a_next;
        self.gk = (&g_next + g_next.transpose()) * 0.5;
        self.hk = (&h_next + h_next.transpose()) * 0.5;
        if !scale.is_finite() {
            return Err(DesignError::NonFinite);
        }
        if dh <= 1e-13 * scale {
            // A_k = (Ad − Bd·K)^(2^k) up to a similarity: it vanishes
            // exactly when the closed loop is stable.
            if self.ak.norm() > 1e-6 {
                return Err(DesignError::Unstable(self.ak.norm()));
            }
            return Ok(Some(self.hk.clone()));
        }
        Ok(None)
    }
}

/// The DARE residual relative to ‖X‖.
pub fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    x: &DMatrix<f64>,
) -> f64 {
    let s = r + b.transpose() * x * b;
    let Some(si) = s.try_inverse() else {
        return f64::INFINITY;
    };
    let ric = a.transpose() * x * a - x - a.transpose() * x * b * si * b.transpose() * x * a + q;
    ric.norm() / x.norm().max(f64::MIN_POSITIVE)
}

/// Spectral radius of a square matrix (`∞` if the eigenvalues fail).
pub fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    match eigen::eigenvalues(m) {
        Ok(ev) => ev.iter().fold(0.0f64, |r, l| r.max(l.norm())),
        Err(_) => f64::INFINITY,
    }
}
