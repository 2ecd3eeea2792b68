//! Fixed-step classic Runge–Kutta 4.

use super::{all_finite, IntegrateError, Stats};
use nalgebra::SVector;

/// Remainders below `SLIVER·h` count as "arrived"; the last step may be
/// stretched by up to this fraction of `h` instead of leaving a sliver.
const SLIVER: f64 = 1e-9;

/// One step of the classic fourth-order Runge–Kutta method from `(t, x)` with
/// step `h` (4 evaluations of `f`). Returns the state at `t + h`.
///
/// No finiteness check is made here; [`Rk4::advance`] does that.
#[inline]
pub fn rk4_step<F, const N: usize>(
    f: &mut F,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let h2 = 0.5 * h;
    let k1 = f(t, x);
    let k2 = f(t + h2, &(x + k1 * h2));
    let k3 = f(t + h2, &(x + k2 * h2));
    let k4 = f(t + h, &(x + k3 * h));
    x + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)
}

/// Fixed-step classic RK4 integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk4 {
    /// Step size (> 0).
    pub h: f64,
}

impl Rk4 {
    /// A fixed-step integrator with step `h`.
    #[inline]
    pub fn new(h: f64) -> Self {
        Self { h }
    }

    /// Integrates from `(*t, *x)` to `t_end`, updating `t` and `x` in place.
    ///
    /// Steps are taken on the grid `t₀ + k·h` (no accumulation of rounding in
    /// `t`); the last step is shortened to land exactly on `t_end`, or
    /// stretched by at most `1e-9·h` instead of leaving a sliver step; if
    /// the initial remainder is below `1e-9·h`, `t` is set to `t_end`
    /// without a step. On success `*t == t_end` exactly.
    ///
    /// `project` is called on the new state after every step (e.g. to
    /// renormalise a quaternion). Every new state (before and after
    /// projection) is checked for finiteness.
    ///
    /// # Errors
    ///
    /// [`IntegrateError::NonFinite`] if the initial state, a step result or
    /// a projected state is not finite (`t`, `x` are left at the start of the
    /// failing step, which is the reported `t`);
    /// [`IntegrateError::StepTooSmall`] if `h` is too small to advance `t`
    /// in floating point.
    ///
    /// # Panics
    ///
    /// If `h` is not positive and finite, or `t_end < *t` (or NaN).
    pub fn advance<F, P, const N: usize>(
        &mut self,
        f: &mut F,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_end: f64,
        project: &mut P,
    ) -> Result<Stats, IntegrateError>
    where
        F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
        P: FnMut(&mut SVector<f64, N>),
    {
        let h = self.h;
        assert!(
            h > 0.0 && h.is_finite(),
            "Rk4: step size must be positive and finite, got {h}"
        );
        assert!(t_end >= *t, "Rk4: t_end ({t_end}) must be >= t ({})", *t);
        let mut stats = Stats::default();
        if !all_finite(x) {
            return Err(IntegrateError::NonFinite { t: *t });
        }
        let t0 = *t;
        let mut k: usize = 0;
        loop {
            let rem = t_end - *t;
            if rem <= SLIVER * h {
                *t = t_end;
                return Ok(stats);
            }
            let t_next = if rem <= h * (1.0 + SLIVER) {
                t_end
            } else {
                t0 + (k + 1) as f64 * h
            };
            if t_next <= *t {
                return Err(IntegrateError::StepTooSmall { t: *t, h });
            }
            let mut xn = rk4_step(f, *t, x, t_next - *t);
            stats.rhs_evals += 4;
            if !all_finite(&xn) {
                return Err(IntegrateError::NonFinite { t: *t });
            }
            project(&mut xn);
            if !all_finite(&xn) {
                return Err(IntegrateError::NonFinite { t: *t });
            }
            *x = xn;
            *t = t_next;
            k += 1;
            stats.steps += 1;
        }
    }
}
