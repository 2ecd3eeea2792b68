//! Adaptive Dormand–Prince 5(4) with FSAL, PI step control and dense output.

use super::{all_finite, IntegrateError, Stats};
use core::borrow::Borrow;
use nalgebra::SVector;

// Butcher tableau of Dormand & Prince (1980), as in Hairer's CDOPRI.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// 5th-order weights (= row 7, FSAL); b2 = b7 = 0.
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error weights e = b − b̂ (b̂: embedded 4th-order weights); e2 = 0.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output of Shampine (1986), Hairer's CONTD5; d2 = 0.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// A step stretched to `t_end` ([`DopriSettings::reach_end`]) is tried when
/// the last accepted step's error, scaled to its length as `h⁵`, predicts
/// at most this.
const STRETCH_ERR: f64 = 1.0;

/// Floor of the PI controller's memory of the previous error (as in DOPRI5).
const FACOLD_MIN: f64 = 1e-4;

/// Settings of [`Dopri5`]. The defaults are those of Hairer's `DOPRI5`
/// with `rtol = 1e-6`, `atol = 1e-8`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DopriSettings {
    /// Relative tolerance (≥ 0). Default `1e-6`.
    pub rtol: f64,
    /// Absolute tolerance (> 0), same for all components. Default `1e-8`.
    pub atol: f64,
    /// Initial step size; `0` (default) selects Hairer's automatic `HINIT`.
    pub h_init: f64,
    /// Smallest step size the controller may choose (≥ 0). Default `0`; the
    /// effective floor is `max(h_min, 10·ε·|t|)`.
    pub h_min: f64,
    /// Largest step size (> 0). Default `∞`.
    pub h_max: f64,
    /// Maximum number of step attempts (accepted + rejected) per call.
    /// Default `100_000`.
    pub max_steps: usize,
    /// Safety factor of the step-size controller. Default `0.9`.
    pub safety: f64,
    /// Smallest step-size ratio `h_new/h` (> 0). Default `0.2`.
    pub fac_min: f64,
    /// Largest step-size ratio `h_new/h` (≥ 1). Default `10`.
    pub fac_max: f64,
    /// PI-controller exponent β on the previous error (`0` = I-controller).
    /// Default `0.04`.
    pub beta: f64,
    /// How the error norm scales each component. `None` (default): Hairer's
    /// component-wise scale `atol + rtol·|xᵢ|`. `Some(blocks)`: the state
    /// is a list of vectors (position, attitude, velocity, rates, ...) and
    /// every component of a block is scaled by the Euclidean magnitude of
    /// its whole block, `atol + rtol·‖x_block‖`, optionally floored by
    /// another block's magnitude times a factor ([`ErrorBlock`]). Such a
    /// norm does not depend on the orientation of the frames the vectors
    /// are resolved in, and a small component of a large vector is held
    /// to the vector's accuracy, not to `atol`.
    pub blocks: Option<&'static [ErrorBlock]>,
    /// A proposal that covers at least this fraction of the distance to
    /// `t_end` is stretched to reach it in one step, in (0, 1], if the last
    /// accepted step's error, scaled to the stretched length as `h⁵`,
    /// predicts that it passes, and `h_max` allows it (with the 1 % of the
    /// rule below: a tick's end, `t + dt`, lies an ulp past `dt`). Default `1`: only
    /// DOPRI5's own rule (within
    /// 1 % of the end). A driver that integrates from one tick to the next
    /// (a flight loop, where `t_end` is the next tick) saves the short step
    /// that would finish the tick: a proposal is the step the controller
    /// expects to pass with its safety factor's margin, so a slightly
    /// longer step often passes too, and is held to the same error per step
    /// when it does. A stretched step that fails is rejected and not
    /// stretched again.
    pub reach_end: f64,
}

/// One block of state components measured together by the error norm (see
/// [`DopriSettings::blocks`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorBlock {
    /// First component of the block.
    pub start: usize,
    /// Number of components.
    pub len: usize,
    /// `Some((j, f))`: the block's scale is at least `f` times the
    /// magnitude of block `j` (its index in the list), e.g. body rates
    /// measured against the speed over a reference length.
    pub floor: Option<(usize, f64)>,
}

/// Most blocks an error norm may have.
pub const MAX_ERROR_BLOCKS: usize = 8;

impl Default for DopriSettings {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: 1e-8,
            h_init: 0.0,
            h_min: 0.0,
            h_max: f64::INFINITY,
            max_steps: 100_000,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 10.0,
            beta: 0.04,
            blocks: None,
            reach_end: 1.0,
        }
    }
}

impl DopriSettings {
    /// Default settings with the given tolerances.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol,
            ..Self::default()
        }
    }

    /// Panics with a clear message if the settings are inconsistent.
    fn validate(&self) {
        assert!(
            self.rtol >= 0.0 && self.rtol.is_finite(),
            "DopriSettings: rtol must be >= 0, got {}",
            self.rtol
        );
        assert!(
            self.atol > 0.0 && self.atol.is_finite(),
            "DopriSettings: atol must be > 0, got {}",
            self.atol
        );
        assert!(
            self.h_init >= 0.0 && self.h_init.is_finite(),
            "DopriSettings: h_init must be >= 0"
        );
        assert!(
            self.h_min >= 0.0 && self.h_min.is_finite(),
            "DopriSettings: h_min must be >= 0"
        );
        assert!(
            self.h_max > 0.0 && self.h_max >= self.h_min,
            "DopriSettings: need h_max > 0 and h_max >= h_min"
        );
        assert!(
            self.safety > 0.0 && self.safety < 1.0,
            "DopriSettings: safety must be in (0, 1)"
        );
        assert!(
            self.fac_min > 0.0 && self.fac_min < 1.0 && self.fac_max >= 1.0,
            "DopriSettings: need 0 < fac_min < 1 <= fac_max"
        );
        assert!(
            (0.0..0.2).contains(&self.beta),
            "DopriSettings: beta must be in [0, 0.2)"
        );
        assert!(
            self.reach_end > 0.0 && self.reach_end <= 1.0,
            "DopriSettings: reach_end must be in (0, 1], got {}",
            self.reach_end
        );
    }

    /// Panics with a clear message unless the blocks partition `0..n`
    /// (each component in exactly one block) with valid floors.
    fn validate_blocks(&self, n: usize) {
        let Some(blocks) = self.blocks else {
            return;
        };
        assert!(
            !blocks.is_empty() && blocks.len() <= MAX_ERROR_BLOCKS,
            "DopriSettings: 1 to {MAX_ERROR_BLOCKS} error blocks, got {}",
            blocks.len()
        );
        let mut next = 0;
        for (k, b) in blocks.iter().enumerate() {
            assert!(
                b.start == next && b.len > 0,
                "DopriSettings: error block {k} must start at component {next} and not be empty"
            );
            next += b.len;
            if let Some((j, f)) = b.floor {
                assert!(
                    j < blocks.len() && j != k && f.is_finite() && f >= 0.0,
                    "DopriSettings: error block {k}: floor ({j}, {f}) must name another block and a factor >= 0"
                );
            }
        }
        assert!(
            next == n,
            "DopriSettings: the error blocks cover {next} components of {n}"
        );
    }
}

/// The stages of one Dormand–Prince step (k1 is supplied by the caller).
struct Stages<const N: usize> {
    k2: SVector<f64, N>,
    k3: SVector<f64, N>,
    k4: SVector<f64, N>,
    k5: SVector<f64, N>,
    k6: SVector<f64, N>,
    /// f(t1, y1): the FSAL derivative of the next step.
    k7: SVector<f64, N>,
    /// 5th-order solution at t1.
    y1: SVector<f64, N>,
}

impl<const N: usize> Stages<N> {
    /// All stages and the solution finite, given the error norm `err`?
    ///
    /// A NaN or ∞ in k1, k3..k7 reaches `err` (all their error weights are
    /// non-zero, and NaN/∞ propagate through the sum of squares), so only
    /// `k2` (error weight 0) and `y1` need a separate check.
    #[inline]
    fn finite(&self, err: f64) -> bool {
        err.is_finite() & all_finite(&self.k2) & all_finite(&self.y1)
    }

    /// Embedded error estimate `h·Σ eᵢkᵢ` (the 5th minus the 4th order result).
    #[inline]
    fn error(&self, k1: &SVector<f64, N>, h: f64) -> SVector<f64, N> {
        (k1 * E1 + self.k3 * E3 + self.k4 * E4 + self.k5 * E5 + self.k6 * E6 + self.k7 * E7) * h
    }
}

/// Computes stages 2..7 of a step of size `h` from `(t, x)` with `k1 = f(t, x)`;
/// `t1` is the end time (`t + h`, or exactly `t_end` for a clipped last step).
#[inline(always)]
fn stages<F, const N: usize>(
    f: &mut F,
    t: f64,
    x: &SVector<f64, N>,
    k1: &SVector<f64, N>,
    h: f64,
    t1: f64,
) -> Stages<N>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let k2 = f(t + C2 * h, &(x + k1 * (A21 * h)));
    let k3 = f(t + C3 * h, &(x + (k1 * A31 + k2 * A32) * h));
    let k4 = f(t + C4 * h, &(x + (k1 * A41 + k2 * A42 + k3 * A43) * h));
    let k5 = f(
        t + C5 * h,
        &(x + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h),
    );
    let k6 = f(
        t1,
        &(x + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h),
    );
    let y1 = x + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * h;
    let k7 = f(t1, &y1);
    Stages {
        k2,
        k3,
        k4,
        k5,
        k6,
        k7,
        y1,
    }
}

/// One bare Dormand–Prince 5(4) step of fixed size `h` from `(t, x)`:
/// returns `(x₁, err)` with `x₁` the 5th-order solution at `t + h` and `err`
/// the embedded error estimate vector (5th minus 4th order solution, local
/// error `O(h⁵)`). Costs 7 evaluations (no FSAL reuse, no finiteness check,
/// no step control); use [`Dopri5`] for adaptive integration.
#[inline]
pub fn dopri5_step<F, const N: usize>(
    f: &mut F,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> (SVector<f64, N>, SVector<f64, N>)
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let k1 = f(t, x);
    let st = stages(f, t, x, &k1, h, t + h);
    let err = st.error(&k1, h);
    (st.y1, err)
}

/// The scale of each component in the error norm: Hairer's
/// `atol + rtol·max(|xᵢ|, |yᵢ|)`, or with `blocks` the same with the
/// magnitude of the block holding `i` (and its floor), see
/// [`DopriSettings::blocks`].
#[inline]
fn scales<const N: usize>(
    x: &SVector<f64, N>,
    y: &SVector<f64, N>,
    rtol: f64,
    atol: f64,
    blocks: Option<&[ErrorBlock]>,
) -> SVector<f64, N> {
    match blocks {
        None => SVector::from_fn(|i, _| atol + rtol * x[i].abs().max(y[i].abs())),
        Some(blocks) => {
            let mut size = [0.0f64; MAX_ERROR_BLOCKS];
            for (k, b) in blocks.iter().enumerate() {
                let (mut m0, mut m1) = (0.0, 0.0);
                for i in b.start..b.start + b.len {
                    m0 += x[i] * x[i];
                    m1 += y[i] * y[i];
                }
                size[k] = f64::max(m0, m1).sqrt();
            }
            let mut sk = SVector::<f64, N>::zeros();
            for (k, b) in blocks.iter().enumerate() {
                let m = match b.floor {
                    Some((j, f)) => size[k].max(f * size[j]),
                    None => size[k],
                };
                for i in b.start..b.start + b.len {
                    sk[i] = atol + rtol * m;
                }
            }
            sk
        }
    }
}

/// Hairer's error norm: RMS of `errᵢ / skᵢ` with the [`scales`] `sk`.
#[inline]
fn error_norm<const N: usize>(
    err: &SVector<f64, N>,
    x: &SVector<f64, N>,
    y1: &SVector<f64, N>,
    rtol: f64,
    atol: f64,
    blocks: Option<&[ErrorBlock]>,
) -> f64 {
    let sk = scales(x, y1, rtol, atol, blocks);
    let mut sum = 0.0;
    for i in 0..N {
        let r = err[i] / sk[i];
        sum += r * r;
    }
    (sum / N.max(1) as f64).sqrt()
}

/// Cached derivative `dx = f(t, x)` (first-same-as-last).
#[derive(Debug, Clone, Copy)]
struct Fsal<const N: usize> {
    t: f64,
    x: SVector<f64, N>,
    dx: SVector<f64, N>,
}

/// Coefficients of the continuous extension over the last step `[t0, t1]`.
#[derive(Debug, Clone, Copy)]
struct Dense<const N: usize> {
    t0: f64,
    t1: f64,
    h: f64,
    r: [SVector<f64, N>; 5],
}

impl<const N: usize> Dense<N> {
    #[inline]
    fn new(
        t0: f64,
        t1: f64,
        h: f64,
        x0: &SVector<f64, N>,
        k1: &SVector<f64, N>,
        st: &Stages<N>,
    ) -> Self {
        let ydiff = st.y1 - x0;
        let bspl = k1 * h - ydiff;
        let r3 = ydiff - st.k7 * h - bspl;
        let r4 = (k1 * D1 + st.k3 * D3 + st.k4 * D4 + st.k5 * D5 + st.k6 * D6 + st.k7 * D7) * h;
        Self {
            t0,
            t1,
            h,
            r: [*x0, ydiff, bspl, r3, r4],
        }
    }

    /// `x(θ) = r0 + θ(r1 + (1−θ)(r2 + θ(r3 + (1−θ) r4)))`, θ = (t − t0)/h.
    #[inline]
    fn eval(&self, t: f64) -> SVector<f64, N> {
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        let r = &self.r;
        r[0] + (r[1] + (r[2] + (r[3] + r[4] * th1) * th) * th1) * th
    }
}

/// Adaptive Dormand–Prince 5(4) stepper (see the [module docs](super)).
///
/// Keeps the step-size proposal, the PI-controller memory and the FSAL
/// derivative across calls, so a simulation can call [`advance`](Self::advance)
/// once per frame at almost no extra cost. The cached derivative is tied to
/// the `(t, x)` it was computed at and is recomputed automatically if the
/// caller's `t` or `x` differ; if the *right-hand side* changes between calls
/// (new control inputs), call [`invalidate_derivative`](Self::invalidate_derivative).
#[derive(Debug, Clone)]
pub struct Dopri5<const N: usize> {
    /// Tolerances and controller parameters (may be changed between calls).
    pub settings: DopriSettings,
    /// Next step-size proposal; 0 = not yet chosen.
    h: f64,
    /// `ln max(err_prev, 1e-4)` of the previous accepted step (PI memory).
    ln_facold: f64,
    /// Length and error of the last accepted step (for `reach_end`).
    last: Option<(f64, f64)>,
    fsal: Option<Fsal<N>>,
    dense: Option<Dense<N>>,
    total: Stats,
}

impl<const N: usize> Default for Dopri5<N> {
    fn default() -> Self {
        Self::new(DopriSettings::default())
    }
}

impl<const N: usize> Dopri5<N> {
    /// A fresh stepper.
    ///
    /// # Panics
    ///
    /// If the settings are inconsistent (e.g. `atol <= 0`, `fac_min >= 1`).
    pub fn new(settings: DopriSettings) -> Self {
        settings.validate();
        settings.validate_blocks(N);
        Self {
            settings,
            h: 0.0,
            ln_facold: FACOLD_MIN.ln(),
            last: None,
            fsal: None,
            dense: None,
            total: Stats::default(),
        }
    }

    /// Forgets everything learnt about the trajectory (FSAL derivative, step
    /// size, controller memory, dense output), as after a discontinuous
    /// change of the state such as a new initial condition. The accumulated
    /// [`stats`](Self::stats) are kept.
    pub fn reset(&mut self) {
        self.h = 0.0;
        self.ln_facold = FACOLD_MIN.ln();
        self.last = None;
        self.fsal = None;
        self.dense = None;
    }

    /// Forgets only the cached FSAL derivative, keeping the step size: call
    /// this when the right-hand side itself changed (e.g. new control inputs)
    /// while the state continues.
    #[inline]
    pub fn invalidate_derivative(&mut self) {
        self.fsal = None;
    }

    /// The step size the next step will try (0 before the first step or
    /// after [`reset`](Self::reset)).
    #[inline]
    pub fn step_size(&self) -> f64 {
        self.h
    }

    /// Work counters accumulated over the life of the stepper.
    #[inline]
    pub fn stats(&self) -> Stats {
        self.total
    }

    /// Integrates from `(*t, *x)` to exactly `t_end` (on success
    /// `*t == t_end`), updating `t` and `x` in place. Returns the work done
    /// in this call.
    ///
    /// The last step is clipped to hit `t_end`; the unclipped step size is
    /// kept for the next call. `project(&mut x)` is called after every
    /// accepted step; if it changes `x`, the FSAL derivative is recomputed at
    /// the projected state (see the module docs).
    ///
    /// # Errors
    ///
    /// [`IntegrateError::NonFinite`], [`IntegrateError::StepTooSmall`],
    /// [`IntegrateError::MaxSteps`] (`settings.max_steps` step attempts made
    /// in this call without reaching `t_end`). `t` and `x` are then left at the last accepted
    /// state.
    ///
    /// # Panics
    ///
    /// If `t_end < *t` (or either is NaN), or the settings are inconsistent.
    pub fn advance<F, P>(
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
        self.begin(*t, t_end);
        self.dense = None;
        let mut call = Stats::default();
        let mut res = Ok(());
        while *t < t_end {
            res = self.step_impl::<F, P, false>(f, t, x, t_end, project, &mut call);
            if res.is_err() {
                break;
            }
        }
        self.total += call;
        res.map(|()| call)
    }

    /// Takes one accepted adaptive step from `(*t, *x)` towards `t_end`
    /// (not beyond it), with any rejected attempts it needs, and prepares
    /// [`dense_output`](Self::dense_output) for the step. This is the
    /// building block for observing every accepted step:
    ///
    /// ```
    /// # use morphwing::integrate::Dopri5;
    /// # use nalgebra::SVector;
    /// let mut f = |_t: f64, x: &SVector<f64, 1>| -x;
    /// let mut stepper = Dopri5::<1>::default();
    /// let (mut t, mut x) = (0.0, SVector::<f64, 1>::new(1.0));
    /// while t < 1.0 {
    ///     stepper.step(&mut f, &mut t, &mut x, 1.0, &mut |_x: &mut SVector<f64, 1>| {})?;
    ///     println!("accepted step to t = {t}: x = {}", x[0]);
    /// }
    /// assert_eq!(t, 1.0);
    /// # Ok::<(), morphwing::integrate::IntegrateError>(())
    /// ```
    ///
    /// Does nothing if `*t == t_end`. Errors and panics as for
    /// [`advance`](Self::advance) (`max_steps` bounds the attempts of this
    /// one step).
    pub fn step<F, P>(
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
        self.begin(*t, t_end);
        let mut call = Stats::default();
        let mut res = Ok(());
        if *t < t_end {
            res = self.step_impl::<F, P, true>(f, t, x, t_end, project, &mut call);
        }
        self.total += call;
        res.map(|()| call)
    }

    /// The 4th-order continuous extension of the last step taken by
    /// [`step`](Self::step) or [`integrate_dense`](Self::integrate_dense),
    /// evaluated at `t` in that step's interval `[t_old, t_new]` (the
    /// unprojected solution; `project` is not applied). `None` if `t` is
    /// outside the interval or no such step is available (after
    /// [`advance`](Self::advance), [`reset`](Self::reset), or a failed step).
    pub fn dense_output(&self, t: f64) -> Option<SVector<f64, N>> {
        self.dense
            .as_ref()
            .filter(|d| d.t0 <= t && t <= d.t1)
            .map(|d| d.eval(t))
    }

    /// Integrates from `(*t, *x)` to `t_end` with full adaptive steps
    /// (only the final one clipped or, with [`DopriSettings::reach_end`],
    /// stretched) and reports the solution at the given
    /// sample times to `observer(t_s, &x_s)` using the dense output, so
    /// sampling neither shortens the steps nor costs extra evaluations.
    ///
    /// `sample_times` is anything iterable over `f64` or `&f64` (a slice, an
    /// array, a `Vec`, an iterator); the times must be non-decreasing and not
    /// before the initial `*t`;
    /// samples after `t_end` are not reported (and not consumed beyond the
    /// first one), so an unbounded iterator such as
    /// `(0..).map(|k| t0 + k as f64 * dt)` is fine. A sample that falls
    /// exactly on a step end (or on the initial time) is reported with the
    /// actual state there; an interpolated sample is passed through `project`
    /// (applied to the interpolated copy) first, so the observer sees e.g.
    /// unit quaternions.
    /// `project` is also applied to the state after every accepted step, as
    /// in [`advance`](Self::advance).
    ///
    /// On success `*t == t_end` and `x` holds the final state.
    ///
    /// # Errors
    ///
    /// As [`advance`](Self::advance); the samples before the failure have
    /// been reported.
    ///
    /// # Panics
    ///
    /// If `t_end < *t`, or the sample times decrease, start before `*t`, or
    /// are NaN.
    #[allow(clippy::too_many_arguments)]
    pub fn integrate_dense<F, P, I, O>(
        &mut self,
        f: &mut F,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_end: f64,
        sample_times: I,
        project: &mut P,
        observer: &mut O,
    ) -> Result<Stats, IntegrateError>
    where
        F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
        P: FnMut(&mut SVector<f64, N>),
        I: IntoIterator,
        I::Item: Borrow<f64>,
        O: FnMut(f64, &SVector<f64, N>),
    {
        self.begin(*t, t_end);
        let mut samples = sample_times.into_iter().peekable();
        let mut t_prev = *t;
        let mut emit = |stepper: &Self,
                        t_now: f64,
                        x_now: &SVector<f64, N>,
                        t_prev: f64,
                        project: &mut P| {
            while let Some(s) = samples.peek().map(|s| *s.borrow()) {
                if s > t_now || s > t_end {
                    break;
                }
                assert!(
                    s >= t_prev,
                    "integrate_dense: sample times must be non-decreasing and >= t0 (got {s} after {t_prev})"
                );
                if s == t_now {
                    observer(s, x_now);
                } else {
                    let mut xs = stepper
                        .dense_output(s)
                        .expect("sample inside the last step");
                    project(&mut xs);
                    observer(s, &xs);
                }
                samples.next();
            }
        };
        emit(self, *t, x, t_prev, project);
        let mut call = Stats::default();
        let mut res = Ok(());
        while *t < t_end {
            res = self.step_impl::<F, P, true>(f, t, x, t_end, project, &mut call);
            if res.is_err() {
                break;
            }
            emit(self, *t, x, t_prev, project);
            t_prev = *t;
        }
        self.total += call;
        res.map(|()| call)
    }

    /// Common argument checks of the public drivers.
    #[inline]
    fn begin(&self, t: f64, t_end: f64) {
        assert!(
            t_end >= t,
            "Dopri5: t_end ({t_end}) must be >= t ({t}); only forward integration"
        );
        self.settings.validate();
    }

    /// `f(t, x)`, from the FSAL cache if it belongs to exactly this `(t, x)`.
    #[inline]
    fn derivative_at<F>(
        &mut self,
        f: &mut F,
        t: f64,
        x: &SVector<f64, N>,
        call: &mut Stats,
    ) -> Result<SVector<f64, N>, IntegrateError>
    where
        F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    {
        if let Some(c) = &self.fsal {
            if c.t == t && c.x == *x {
                return Ok(c.dx);
            }
        }
        if !all_finite(x) {
            return Err(IntegrateError::NonFinite { t });
        }
        let dx = f(t, x);
        call.rhs_evals += 1;
        if !all_finite(&dx) {
            return Err(IntegrateError::NonFinite { t });
        }
        self.fsal = Some(Fsal { t, x: *x, dx });
        Ok(dx)
    }

    /// Hairer's `HINIT`: initial step from the sizes of x, f and a finite-
    /// difference estimate of the second derivative (one extra evaluation).
    fn hinit<F>(
        &self,
        f: &mut F,
        t: f64,
        x: &SVector<f64, N>,
        f0: &SVector<f64, N>,
        t_end: f64,
        call: &mut Stats,
    ) -> f64
    where
        F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    {
        let s = &self.settings;
        let sk = scales(x, x, s.rtol, s.atol, s.blocks);
        let dnf = f0.component_div(&sk).norm_squared();
        let dny = x.component_div(&sk).norm_squared();
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(s.h_max).min(t_end - t);
        let f1 = f(t + h, &(x + f0 * h));
        call.rhs_evals += 1;
        if !all_finite(&f1) {
            // Leave it to the step rejection logic to shrink further.
            return h;
        }
        let der2 = (f1 - f0).component_div(&sk).norm() / h;
        let der12 = der2.max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(0.2)
        };
        let h = (100.0 * h).min(h1).min(s.h_max);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6f64.min(t_end - t)
        }
    }

    /// One accepted step (with internal rejections) from `(*t, *x)` towards
    /// `t_end > *t`. On error `t`, `x` are unchanged.
    fn step_impl<F, P, const DENSE: bool>(
        &mut self,
        f: &mut F,
        t: &mut f64,
        x: &mut SVector<f64, N>,
        t_end: f64,
        project: &mut P,
        call: &mut Stats,
    ) -> Result<(), IntegrateError>
    where
        F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
        P: FnMut(&mut SVector<f64, N>),
    {
        let s = self.settings;
        let t0 = *t;
        let x0 = *x;
        self.dense = None;
        let k1 = self.derivative_at(f, t0, &x0, call)?;
        if self.h <= 0.0 {
            self.h = if s.h_init > 0.0 {
                s.h_init
            } else {
                self.hinit(f, t0, &x0, &k1, t_end, call)
            };
        }
        let floor = s
            .h_min
            .max(10.0 * f64::EPSILON * t0.abs())
            .max(f64::MIN_POSITIVE);
        let expo1 = 0.2 - 0.75 * s.beta;
        // `h` is the controller's (unclipped) proposal, `hs` the step taken.
        let mut h = self.h.max(floor).min(s.h_max);
        let mut rejected_before = false;
        loop {
            let attempts = call.steps + call.rejected;
            if attempts >= s.max_steps {
                return Err(IntegrateError::MaxSteps {
                    t: t0,
                    steps: attempts,
                });
            }
            let rem = t_end - t0;
            // As in DOPRI5: if within 1 % of the end, step exactly to it;
            // or, once, if the proposal covers `reach_end` of the way.
            let stretch = !rejected_before
                && rem <= 1.01 * s.h_max
                && h >= s.reach_end * rem
                && self
                    .last
                    .is_some_and(|(hl, el)| el * (rem / hl).powi(5) <= STRETCH_ERR);
            let last = 1.01 * h >= rem || stretch;
            let (hs, t1) = if last { (rem, t_end) } else { (h, t0 + h) };
            let st = stages(f, t0, &x0, &k1, hs, t1);
            call.rhs_evals += 6;
            let err = error_norm(&st.error(&k1, hs), &x0, &st.y1, s.rtol, s.atol, s.blocks);
            if !st.finite(err) {
                call.rejected += 1;
                rejected_before = true;
                h = hs * s.fac_min;
                if h < floor {
                    return Err(IntegrateError::NonFinite { t: t0 });
                }
                continue;
            }
            // Powers via one ln and one exp: q = err^expo1 / err_old^β.
            let ln_err = err.ln();
            if err <= 1.0 {
                let q = (expo1 * ln_err - s.beta * self.ln_facold).exp();
                let mut h_new = hs * (s.safety / q).min(s.fac_max).max(s.fac_min);
                if rejected_before {
                    h_new = h_new.min(hs);
                }
                if last && hs < h {
                    // Clipped to t_end: the short step says little about the
                    // step size, keep the unclipped proposal (or more, if the
                    // controller asks for it). Should the proposal be too
                    // long after all, the next step is rejected and shrunk.
                    h_new = h_new.max(h);
                } else {
                    self.ln_facold = ln_err.max(FACOLD_MIN.ln());
                }
                self.h = h_new.min(s.h_max);
                self.last = Some((hs, err));

                let mut xn = st.y1;
                project(&mut xn);
                if !all_finite(&xn) {
                    return Err(IntegrateError::NonFinite { t: t0 });
                }
                call.steps += 1;
                if DENSE {
                    self.dense = Some(Dense::new(t0, t1, hs, &x0, &k1, &st));
                }
                self.fsal = if xn == st.y1 {
                    Some(Fsal {
                        t: t1,
                        x: xn,
                        dx: st.k7,
                    })
                } else {
                    None
                };
                *t = t1;
                *x = xn;
                return Ok(());
            }
            call.rejected += 1;
            rejected_before = true;
            let fac11 = (expo1 * ln_err).exp();
            h = hs * (s.safety / fac11).max(s.fac_min);
            if h < floor {
                return Err(IntegrateError::StepTooSmall { t: t0, h });
            }
        }
    }
}
