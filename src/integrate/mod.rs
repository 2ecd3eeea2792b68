//! ODE integrators for the flight model: adaptive Dormand–Prince 5(4) and
//! fixed-step classic Runge–Kutta 4.
//!
//! The state is a `nalgebra::SVector<f64, N>` (for the aircraft `N = 13`:
//! position 3, attitude quaternion 4, velocity 3, angular rate 3) and the
//! right-hand side is any closure `FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>`
//! mapping `(t, x)` to `ẋ`. Everything is generic over the const `N`, lives on
//! the stack and allocates nothing per step, so the cost of a step is the
//! cost of its right-hand-side evaluations.
//!
//! # Methods
//!
//! * [`rk4_step`] / [`Rk4`]: the classic fourth-order Runge–Kutta method with
//!   a fixed step `h` (4 evaluations per step, global error `O(h⁴)`).
//!   [`Rk4::advance`] takes steps of `h` on the grid `t₀ + k·h`; the last step
//!   is shortened (or stretched by at most `1e-9·h`, so that no sliver step
//!   is ever taken) to land exactly on `t_end`.
//! * [`Dopri5`]: the explicit embedded Runge–Kutta pair of Dormand & Prince
//!   (1980) of orders 5(4), the method behind MATLAB's `ode45` and Hairer's
//!   `DOPRI5`. Seven stages, "first same as last" (FSAL): the last stage
//!   `f(t+h, x₁)` is the first stage of the next step, so an accepted step
//!   costs 6 evaluations. The solution is propagated with the 5th-order
//!   weights (local extrapolation), the difference to the embedded 4th-order
//!   solution is the error estimate. [`dopri5_step`] exposes one bare step of
//!   fixed size (7 evaluations) for users who want a fixed-step 5th-order
//!   method, and for testing.
//! * Dense output ([`Dopri5::integrate_dense`], [`Dopri5::dense_output`]):
//!   the 4th-order continuous extension of Shampine (1986) used by Hairer's
//!   `CONTD5`, built from the stages already computed (no extra evaluation),
//!   so output samples never shorten steps.
//!
//! # Coefficients
//!
//! All coefficients (`c`, `a`, `b`, the error weights `e = b − b̂` and the
//! dense-output weights `d`) are those of the subroutine `CDOPRI` of the
//! Fortran code `DOPRI5` by E. Hairer and G. Wanner, i.e. of
//! J. R. Dormand & P. J. Prince, "A family of embedded Runge–Kutta formulae",
//! J. Comp. Appl. Math. 6 (1980) 19–26, as tabulated in E. Hairer,
//! S. P. Nørsett & G. Wanner, *Solving Ordinary Differential Equations I*,
//! 2nd ed., Springer 1993, §II.4 (Table 5.2 for the pair, §II.6 for the dense
//! output), with the step-size control of §II.4 and of the `DOPRI5` code.
//!
//! # Step-size control ([`Dopri5`])
//!
//! * Error norm (Hairer): `err = sqrt( (1/N) Σᵢ (errᵢ / skᵢ)² )` with
//!   `skᵢ = atol + rtol·max(|xᵢ|, |x₁ᵢ|)`; a step is accepted iff `err ≤ 1`.
//! * PI controller as in `DOPRI5`: `h_new = h · clamp(safety /
//!   (err^(0.2 − 0.75β) · err_old^(−β)), fac_min, fac_max)` with `err_old` the
//!   error of the previous accepted step (floored at `1e-4`). `β = 0.04` by
//!   default; `β = 0` gives the plain I-controller `h·safety·err^(−1/5)`.
//!   After a rejection the step is reduced by `max(fac_min, safety·err^(−(0.2−0.75β)))`
//!   and the step following a rejection is not allowed to grow.
//! * Initial step: [`DopriSettings::h_init`]` = 0` selects the automatic
//!   choice of Hairer's `HINIT` (one explicit Euler trial step, one extra
//!   evaluation).
//! * The last step of [`Dopri5::advance`] is clipped to hit `t_end` exactly
//!   (if within 1 % of the proposal it is taken as is, as in `DOPRI5`, to
//!   avoid a sliver step); the unclipped proposal is remembered for the next
//!   call, so advancing frame by frame with a short frame period does not
//!   shrink the steps beyond the frame period itself. With
//!   [`DopriSettings::reach_end`] below 1 a proposal that covers that share
//!   of the rest is stretched to `t_end` (not past `h_max` by more than the
//!   same 1 %) when the last
//!   step's error predicts it passes.
//! * A step whose stages or result are not finite (NaN/∞) is treated as
//!   rejected and retried with `fac_min·h`; if the step size has to drop
//!   below the floor `max(h_min, 10·ε·|t|)` this way the integrator reports
//!   [`IntegrateError::NonFinite`]; if accuracy alone drives it below the
//!   floor it reports [`IntegrateError::StepTooSmall`]. Non-finite values
//!   are never zeroed or otherwise hidden.
//!
//! Defaults ([`DopriSettings::default`]): `rtol = 1e-6`, `atol = 1e-8`,
//! `h_init = 0` (automatic), `h_min = 0`, `h_max = ∞`, `max_steps = 100 000`
//! per call, `safety = 0.9`, `fac_min = 0.2`, `fac_max = 10`, `β = 0.04`
//! (all as in `DOPRI5`).
//!
//! # Projection
//!
//! Both integrators call a caller-supplied `project(&mut x)` after every
//! accepted step; the flight model renormalises the attitude quaternion
//! there. Because the projected state differs from the one at which the FSAL
//! derivative was evaluated, [`Dopri5`] compares the state before and after
//! `project`: if it changed (bitwise), the FSAL derivative is discarded and
//! `f` is re-evaluated at the projected state at the start of the next step
//! (7 evaluations per step instead of 6); if `project` left the state
//! untouched the FSAL derivative is reused. A projection that only
//! renormalises when the norm drift exceeds a threshold therefore keeps most
//! of the FSAL saving.
//!
//! # Limits
//!
//! * Explicit methods: not suited to stiff problems (stiffness shows up as
//!   many rejected tiny steps and eventually [`IntegrateError::StepTooSmall`]
//!   or [`IntegrateError::MaxSteps`]); there is no stiffness detection.
//! * Forward integration only (`t_end ≥ t`); scalar tolerances.
//! * No event location; discontinuities of the right-hand side should be
//!   placed at `t_end` of an [`Dopri5::advance`] call.
//! * When the closure changes between calls (e.g. new control inputs
//!   captured by it) call [`Dopri5::invalidate_derivative`] so that the
//!   cached FSAL derivative of the old right-hand side is not reused; when the
//!   state is changed by the caller this is detected automatically.
//!
//! # Example
//!
//! ```
//! use morphwing::integrate::{Dopri5, DopriSettings};
//! use nalgebra::SVector;
//!
//! // Harmonic oscillator x'' = -x.
//! let mut f = |_t: f64, x: &SVector<f64, 2>| SVector::<f64, 2>::new(x[1], -x[0]);
//! let mut stepper = Dopri5::new(DopriSettings { rtol: 1e-9, atol: 1e-12, ..Default::default() });
//! let (mut t, mut x) = (0.0, SVector::<f64, 2>::new(1.0, 0.0));
//! stepper.advance(&mut f, &mut t, &mut x, 1.0, &mut |_x: &mut SVector<f64, 2>| {}).unwrap();
//! assert_eq!(t, 1.0);
//! assert!((x[0] - 1.0f64.cos()).abs() < 1e-8);
//! ```

mod dopri;
mod rk4;
#[cfg(test)]
mod tests;

pub use dopri::{dopri5_step, Dopri5, DopriSettings, ErrorBlock, MAX_ERROR_BLOCKS};
pub use rk4::{rk4_step, Rk4};

use nalgebra::SVector;

/// Failure of an integration call.
///
/// In every case the caller's `t` and `x` are left at the last finite,
/// accepted state, so the run can be inspected or continued.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    /// The state, a derivative, or the projected state became NaN or infinite.
    #[error(
        "non-finite state or derivative in the step starting at t = {t} \
         (state left at the last finite value)"
    )]
    NonFinite {
        /// Time of the last finite state (equal to the caller's `t`); the
        /// non-finite value arose at `t` or within the smallest permitted step
        /// after it.
        t: f64,
    },
    /// The step size needed to meet the tolerance fell below the floor
    /// `max(h_min, 10·ε·|t|)` (singularity, discontinuity or stiffness).
    #[error(
        "step size {h:e} too small at t = {t}: tolerance cannot be met \
         (singularity, discontinuity or stiff problem?)"
    )]
    StepTooSmall {
        /// Time of the last accepted state.
        t: f64,
        /// The step size that would have been needed next.
        h: f64,
    },
    /// The maximum number of step attempts of one call was reached.
    #[error("maximum number of steps ({steps}) reached at t = {t} before reaching t_end")]
    MaxSteps {
        /// Time of the last accepted state.
        t: f64,
        /// Step attempts (accepted and rejected) made in this call.
        steps: usize,
    },
}

/// Work counters of an integration call (or accumulated over a stepper's life).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected step attempts (error too large or non-finite stages).
    pub rejected: usize,
    /// Evaluations of the right-hand side.
    pub rhs_evals: usize,
}

impl core::ops::AddAssign for Stats {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        self.steps += o.steps;
        self.rejected += o.rejected;
        self.rhs_evals += o.rhs_evals;
    }
}

impl core::ops::Add for Stats {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}

/// `true` iff every component is finite (branch-free, vectorisable).
#[inline]
pub(crate) fn all_finite<const N: usize>(v: &SVector<f64, N>) -> bool {
    v.iter().fold(true, |ok, e| ok & e.is_finite())
}
