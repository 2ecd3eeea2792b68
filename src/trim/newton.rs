//! A small bounded Newton solver with a finite-difference Jacobian and a
//! backtracking line search (Armijo on ½‖r‖²), generic over a residual.
//!
//! Bounds are handled by projection: every trial point is clamped into the
//! box. When the iteration stalls with controls pinned at their bounds, the
//! pinned control is reported as the limiting one: the target is outside the
//! region the bounded controls can reach (the trim space).

use nalgebra::{SMatrix, SVector};

/// A square nonlinear system `r(x) = 0` on a box.
pub trait Residual<const N: usize> {
    /// The residual at `x`.
    fn residual(&self, x: &SVector<f64, N>) -> SVector<f64, N>;
    /// Lower and upper bounds of the unknowns.
    fn bounds(&self) -> (SVector<f64, N>, SVector<f64, N>);
    /// Names of the unknowns (for reports and errors).
    fn names(&self) -> [super::Limit; N];
}

/// Solver settings, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    /// Converged when ‖r‖₂ ≤ `tol`. Default 1e-9 (residuals here are
    /// accelerations in m/s² and rad/s²).
    pub tol: f64,
    /// Iteration cap. Default 40.
    pub max_iter: usize,
    /// Relative finite-difference step for the Jacobian. Default 1e-7.
    pub fd_step: f64,
    /// Smallest line-search step fraction before giving up. Default 1/256.
    pub min_lambda: f64,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            tol: 1e-9,
            max_iter: 40,
            fd_step: 1e-7,
            min_lambda: 1.0 / 256.0,
        }
    }
}

/// Outcome of a solve that converged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution<const N: usize> {
    /// The root.
    pub x: SVector<f64, N>,
    /// ‖r(x)‖₂.
    pub residual_norm: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Residual evaluations (including the Jacobian's).
    pub evaluations: usize,
}

/// Why a solve failed (always with the best point found).
#[derive(Debug, Clone, PartialEq)]
pub enum Failure<const N: usize> {
    /// The iteration stalled or hit the cap with every unknown free.
    NoConvergence {
        /// Best point.
        x: SVector<f64, N>,
        /// Its residual norm.
        residual_norm: f64,
        /// Iterations taken.
        iterations: usize,
    },
    /// The iteration stalled with unknowns pinned at their bounds.
    AtBounds {
        /// Best point.
        x: SVector<f64, N>,
        /// Its residual norm.
        residual_norm: f64,
        /// Iterations taken.
        iterations: usize,
        /// Index of the pinned unknown that the Newton step pushes hardest
        /// against its bound.
        limiting: usize,
    },
}

fn clamp<const N: usize>(
    x: &SVector<f64, N>,
    lo: &SVector<f64, N>,
    hi: &SVector<f64, N>,
) -> SVector<f64, N> {
    SVector::<f64, N>::from_fn(|i, _| x[i].clamp(lo[i], hi[i]))
}

/// Gaussian elimination with partial pivoting (`None` if singular).
pub fn solve_linear<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
) -> Option<SVector<f64, N>> {
    let mut m = *a;
    let mut x = *b;
    let scale = a.amax().max(1e-300);
    for k in 0..N {
        let (mut p, mut best) = (k, m[(k, k)].abs());
        for i in k + 1..N {
            if m[(i, k)].abs() > best {
                best = m[(i, k)].abs();
                p = i;
            }
        }
        if best <= 1e-14 * scale {
            return None;
        }
        if p != k {
            m.swap_rows(p, k);
            x.swap_rows(p, k);
        }
        for i in k + 1..N {
            let l = m[(i, k)] / m[(k, k)];
            if l != 0.0 {
                for j in k..N {
                    m[(i, j)] -= l * m[(k, j)];
                }
                x[i] -= l * x[k];
            }
        }
    }
    for k in (0..N).rev() {
        let mut s = x[k];
        for j in k + 1..N {
            s -= m[(k, j)] * x[j];
        }
        x[k] = s / m[(k, k)];
    }
    Some(x)
}

/// Solve `r(x) = 0` from `x0` within the residual's bounds.
pub fn solve<R: Residual<N>, const N: usize>(
    r: &R,
    x0: &SVector<f64, N>,
    s: &NewtonSettings,
) -> Result<Solution<N>, Failure<N>> {
    solve_cached(r, x0, s, &mut None)
}

/// As [`solve`], reusing a Jacobian from an earlier, nearby solve (natural
/// continuation: the guidance tick). With `cache = Some(J)` it first takes
/// up to four chord steps with Broyden rank-one updates of J — one residual
/// evaluation each instead of N + 1 — and falls back to full Newton (which
/// refreshes the cache) as soon as the residual does not at least halve.
/// Converged solutions meet the same tolerance either way.
pub fn solve_cached<R: Residual<N>, const N: usize>(
    r: &R,
    x0: &SVector<f64, N>,
    s: &NewtonSettings,
    cache: &mut Option<SMatrix<f64, N, N>>,
) -> Result<Solution<N>, Failure<N>> {
    let (lo, hi) = r.bounds();
    let mut x = clamp(x0, &lo, &hi);
    let mut f = r.residual(&x);
    let mut evals = 1;
    let mut norm = if f.iter().all(|v| v.is_finite()) {
        f.norm()
    } else {
        f64::INFINITY
    };
    let mut it = 0;
    if let Some(mut jac) = *cache {
        let mut chord = 0;
        while norm > s.tol && norm.is_finite() && chord < 4 {
            let Some(dx) = solve_linear(&jac, &(-f)) else {
                break;
            };
            let xt = clamp(&(x + dx), &lo, &hi);
            let ft = r.residual(&xt);
            evals += 1;
            let nt = ft.norm();
            if !(nt.is_finite() && nt <= 0.5 * norm) {
                break;
            }
            let step = xt - x;
            let ss = step.norm_squared();
            if ss > 0.0 {
                jac += ((ft - f) - jac * step) * step.transpose() / ss;
            }
            x = xt;
            f = ft;
            norm = nt;
            chord += 1;
        }
        it += chord;
        *cache = Some(jac);
        if norm <= s.tol {
            return Ok(Solution {
                x,
                residual_norm: norm,
                iterations: it,
                evaluations: evals,
            });
        }
    }
    let mut last_step = SVector::<f64, N>::zeros();
    loop {
        if norm <= s.tol {
            return Ok(Solution {
                x,
                residual_norm: norm,
                iterations: it,
                evaluations: evals,
            });
        }
        if it >= s.max_iter || !norm.is_finite() {
            break;
        }
        it += 1;
        // Forward-difference Jacobian, stepping away from the nearer bound.
        let mut jac = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            let mut h = s.fd_step * x[j].abs().max(1.0);
            if x[j] + h > hi[j] {
                h = -h;
            }
            let mut xp = x;
            xp[j] += h;
            let fp = r.residual(&xp);
            evals += 1;
            jac.set_column(j, &((fp - f) / h));
        }
        *cache = Some(jac);
        let step = match solve_linear(&jac, &(-f)) {
            Some(d) if d.iter().all(|v| v.is_finite()) => d,
            // Singular Jacobian: fall back to steepest descent on ½‖r‖².
            _ => -(jac.transpose() * f),
        };
        last_step = step;
        let mut lambda = 1.0;
        let mut accepted = false;
        while lambda >= s.min_lambda {
            let xt = clamp(&(x + step * lambda), &lo, &hi);
            let ft = r.residual(&xt);
            evals += 1;
            let nt = ft.norm();
            if nt.is_finite() && nt <= (1.0 - 1e-4 * lambda) * norm {
                x = xt;
                f = ft;
                norm = nt;
                accepted = true;
                break;
            }
            lambda *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    // Failed: is something pinned at a bound and pushed against it?
    let mut limiting = None;
    let mut worst = 0.0;
    for i in 0..N {
        let span = (hi[i] - lo[i]).max(1e-12);
        let at_hi = x[i] >= hi[i] - 1e-9 * span && last_step[i] > 0.0;
        let at_lo = x[i] <= lo[i] + 1e-9 * span && last_step[i] < 0.0;
        if at_hi || at_lo {
            let push = last_step[i].abs() / span;
            if push > worst {
                worst = push;
                limiting = Some(i);
            }
        }
    }
    match limiting {
        Some(limiting) => Err(Failure::AtBounds {
            x,
            residual_norm: norm,
            iterations: it,
            limiting,
        }),
        None => Err(Failure::NoConvergence {
            x,
            residual_norm: norm,
            iterations: it,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    struct Circle {
        radius: f64,
        hi: f64,
    }
    impl Residual<2> for Circle {
        fn residual(&self, x: &Vector2<f64>) -> Vector2<f64> {
            Vector2::new(
                x[0] * x[0] + x[1] * x[1] - self.radius * self.radius,
                x[0] - x[1],
            )
        }
        fn bounds(&self) -> (Vector2<f64>, Vector2<f64>) {
            (Vector2::new(-10.0, -10.0), Vector2::new(self.hi, 10.0))
        }
        fn names(&self) -> [crate::trim::Limit; 2] {
            [crate::trim::Limit::Thrust, crate::trim::Limit::Elevator]
        }
    }

    #[test]
    fn converges_quadratically_to_the_root() {
        let r = Circle {
            radius: 2.0,
            hi: 10.0,
        };
        let s = solve(&r, &Vector2::new(5.0, 1.0), &NewtonSettings::default()).unwrap();
        let e = 2.0 / 2f64.sqrt();
        assert!((s.x[0] - e).abs() < 1e-9 && (s.x[1] - e).abs() < 1e-9);
        assert!(s.iterations < 10);
    }

    #[test]
    fn a_root_beyond_a_bound_names_the_bound() {
        let r = Circle {
            radius: 2.0,
            hi: 1.0,
        };
        match solve(&r, &Vector2::new(0.5, 0.5), &NewtonSettings::default()) {
            Err(Failure::AtBounds { limiting, .. }) => assert_eq!(limiting, 0),
            other => panic!("expected AtBounds, got {other:?}"),
        }
    }
}
