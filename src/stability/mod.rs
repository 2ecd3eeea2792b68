//! Flight-dynamic stability of trim points: linearization of the full
//! nonlinear model, eigenvalues and eigenvectors, mode identification, the
//! yaw-perturbation deviation metrics, and maps of both over the trim space
//! (Pons & Cirak §5, Eq. 5–7; SPEC §4 "Stability").
//!
//! # Linearization (Eq. 5–6)
//! The paper linearizes `ż = S(z, v)` about the trim state by the Jacobian
//! `∂S/∂z`. Here the state carries a unit quaternion, whose norm direction
//! is not a degree of freedom, so the Jacobian is taken in a minimal
//! 12-state *error* form ([`linearize`]):
//!
//! ```text
//! δx = [δv_b (3), δω_b (3), δθ (3), δr_n (3)]
//! v = v_tr + δv,   ω = ω_tr + δω,   q = q_tr ⊗ exp(δθ/2),   r = r_tr(t) + δr
//! ```
//!
//! δθ is a small rotation in *body* axes applied after the trim attitude;
//! `δθ̇ = J_r⁻¹(δθ)(ω − C(δθ)ᵀω_tr)` exactly (= δω for the straight-flight
//! trims of [`crate::trim`], which have ω_tr = 0) and
//! `δṙ = C_nb v − C_nb,tr v_tr` (position relative to the trim straight
//! line). `A = ∂δẋ/∂δx` at δx = 0 by central differences of
//! [`Model::rhs`](crate::dynamics::Model::rhs) with the steps of
//! [`JacobianSteps::for_speed`] (`1e-5·U` m/s, `1e-5·U` rad/s, `1e-5` rad,
//! `1e-2` m — near the ε^{1/3} optimum; the section tables are piecewise
//! linear, so at a table knot the difference averages the two slopes).
//! Nothing depends on position (constant density and gravity), so the δr
//! columns are zero and the 9×9 block `[δv, δω, δθ]` is closed; it has one
//! zero eigenvalue, the heading (rotation about the NED vertical), and the
//! 12-state matrix three more (position). The modes are the remaining 8.
//!
//! # Eigenvalues and eigenvectors
//! [`eigen`]: balanced real Schur form (nalgebra) for the eigenvalues,
//! complex inverse iteration for the eigenvectors, residuals `‖Av − λv‖`
//! reported.
//!
//! # Coordinates around the velocity vector
//! The paper transforms the modes "to orientation coordinates defined
//! around the velocity vector". [`flight_coordinates`] are
//! `y = [V, α, β, p_s, q_s, r_s, μ, γ, χ]`: airspeed and air angles of the
//! reference point S (α = atan2(w, u), β = asin(v/V)), the body rates in
//! *stability* axes (body axes turned by α about y:
//! `p_s = p cos α + r sin α`, `r_s = −p sin α + r cos α`), and the 3-2-1
//! Euler angles of the *wind* axes (x along the velocity, z in the body x–z
//! plane) relative to NED: bank about the velocity μ, flight-path angle γ
//! (climb positive) and heading of the velocity χ. In symmetric level
//! flight these are Etkin's stability-axis `u, α, β, p, q, r, φ, θ − α, ψ +
//! β`. `T = ∂y/∂δx₉` is taken by central differences (step 1e-6), the matrix
//! `T A₉ T⁻¹` is formed, and its χ column — zero by heading invariance,
//! checked as [`ModeSet::heading_coupling`] — is dropped, leaving the
//! 8-state matrix whose eigenpairs are the modes. The χ component of a mode
//! is recovered as `χ = (a_χ · y)/λ`.
//!
//! # Mode identification
//! Eigenvector components are compared after scaling: `δV/U`, angles in
//! rad, rates divided by |λ| (the angle a rate sweeps in one time unit of
//! the mode); the *share* of a coordinate is its fraction of the scaled
//! squared norm. A mode's *longitudinal share* is the sum over (V, α, q, γ),
//! its lateral share the rest, (β, p, r, μ, χ). Each real eigenvalue or
//! conjugate pair (a *unit*) is labelled by the standard definitions (Etkin
//! & Reid, *Dynamics of Flight*, 3rd ed., ch. 6–7; Cook, *Flight Dynamics
//! Principles*, 3rd ed., ch. 6–7), scored by the shape:
//!
//! | label | fitness (shares) |
//! |---|---|
//! | short period | α + (q + γ)/2 |
//! | phugoid | V + (q + γ)/2 |
//! | Dutch roll | β + r/2 |
//! | roll subsidence | p + μ/2 |
//! | spiral | χ + (r + μ)/2 |
//! | roll–spiral oscillation | (p + μ + r + χ)/2 |
//!
//! (a coordinate that two labels commonly share counts half for each, so
//! that short period and phugoid are told apart by α against speed, the
//! textbook signatures — the short period at nearly constant speed, the
//! phugoid at nearly constant α — and roll from spiral by p against χ).
//!
//! The labels are assigned jointly, maximising the total fitness (weighted
//! by 2 for a pair; exhaustive search over the ≤ 8 units) subject to what
//! the names mean: short period, phugoid and Dutch roll each take one pair
//! or up to two reals (a pair split on the real axis, reported
//! `oscillatory = false`); roll subsidence takes one real; spiral one unit;
//! the roll–spiral oscillation ([`ModeKind::RollSpiral`], Etkin's
//! "lateral phugoid") is a pair that replaces both roll and spiral; every
//! short-period unit is faster (|λ|) than every phugoid unit, and the
//! spiral slower than the roll and the Dutch roll. In symmetric flight this is exactly the
//! textbook split (two longitudinal pairs, fast = short period; a lateral
//! pair = Dutch roll; fast real = roll, slow real = spiral); at strongly
//! coupled asymmetric points it still gives every eigenvalue its most
//! plausible name.
//!
//! Every eigenvalue gets a label; the shares and a `coupled` flag (< 80 %
//! of the mode in its label's own axis) say how clean it is. Per mode: ω_n = |λ|, ζ = −σ/ω_n,
//! damped period 2π/ω_d, time to half (ln 2/|σ|) or double (ln 2/σ)
//! amplitude.
//!
//! # Yaw-perturbation metrics (Eq. 7)
//! [`yaw_deviation`]: the attitude is turned by Δψ = 0.05 rad about the NED
//! down axis through S while the NED velocity is kept as trimmed, so the
//! disturbance is a sideslip step (β ≈ β_tr − Δψ) — turning the velocity
//! with the body would be a pure heading change, a neutral direction with
//! no dynamics. The paper perturbs its Euler yaw angle with the velocity
//! held in its own frame, which is the same sideslip disturbance. The
//! nonlinear model runs to t_end = 15 s with Dormand–Prince (rtol 1e-8,
//! atol 1e-10); then `δψ = |ψ(t_end) − ψ_tr|/Δψ`, `δφ = |φ(t_end) −
//! φ_tr|/Δψ` with ψ, φ the 3-2-1 Euler yaw and roll of the body relative to
//! NED (ψ unwrapped along the run; φ_tr = the trim roll, 0 in the paper).
//! A run that fails to integrate or departs (airspeed outside 0.3–3 U or
//! |α| > 80°) stops early and is flagged `diverged`; one whose attitude
//! strays beyond 90° of roll or 180° of yaw from the trim runs on to t_end
//! and is flagged too (the metric then measures a departure, not a
//! perturbation response).
//!
//! # Approximations
//! Linearization of a quasisteady model (no unsteady aerodynamics) by
//! finite differences; the trim residual (~1e-10) is ignored; wing morph
//! angles are frozen at their trim values (open loop, perfect actuators).
//!
//! # Maps
//! [`dutch_roll_map`] (Fig. 7A) and [`deviation_map`] over points
//! `(α, β, Option<TrimPoint>)`, parallel on all cores with a progress
//! callback; CSV via [`dutch_roll_csv`] / [`deviation_csv`], SVG heatmaps
//! over (β, α) in degrees via [`crate::plot::write_heatmap`].

pub mod eigen;
pub(crate) mod linearize;
mod map;
mod modes;
mod perturb;
#[cfg(test)]
mod tests;

use std::fmt;

use serde::Serialize;

pub use eigen::{EigenError, EigenPair, C64};
pub use linearize::{
    jacobian, linearize, linearize_state, ErrMatrix, ErrVec, JacobianSteps, Linearization, E_ATT,
    E_OMEGA, E_POS, E_VEL, N_ERR,
};
pub use map::{
    deviation_csv, deviation_map, dutch_roll_csv, dutch_roll_map, plot_deviation_maps,
    plot_dutch_roll_map, write_deviation_csv, write_dutch_roll_csv, DeviationCell, DutchRollCell,
    MapPoint, Progress,
};
pub use modes::{
    flight_coordinates, flight_transform, identify_modes, Mode, ModeKind, ModeSet, ShapeComponent,
    FLIGHT_COORDS, LATERAL, LONGITUDINAL, Y_ALPHA, Y_BETA, Y_CHI, Y_GAMMA, Y_MU, Y_P, Y_Q, Y_R,
    Y_V,
};
pub use perturb::{
    fit_damped_oscillation, simulate_constant, yaw_deviation, yaw_deviation_state,
    yaw_perturbed_state, OscillationFit, Response, YawDeviation, YawPerturbation,
};

use crate::dynamics::Model;
use crate::trim::{Controls, TrimPoint, TrimTarget};

/// The stability analysis of one trim point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StabilityReport {
    /// The trim target.
    pub target: TrimTarget,
    /// The trim controls.
    pub controls: Controls,
    /// ‖(v̇, ω̇)‖ at the trim state.
    pub trim_residual: f64,
    /// The identified modes.
    pub modes: Vec<Mode>,
    /// Every mode stable.
    pub all_stable: bool,
    /// Eigenvalues `[re, im]` of the full 12-state matrix.
    pub spectrum_12: Vec<[f64; 2]>,
    /// Heading-invariance check (≈ 0).
    pub heading_coupling: f64,
    /// Difference steps of the Jacobian.
    pub jacobian_steps: JacobianSteps,
    /// Why no modes could be computed.
    pub error: Option<String>,
}

/// Linearize, decompose and label the modes at a trim point.
pub fn stability_report(model: &Model, point: &TrimPoint) -> StabilityReport {
    let lin = linearize(model, point);
    let trim_residual = lin.residual.fixed_rows::<6>(0).norm();
    let mut r = StabilityReport {
        target: point.target,
        controls: point.controls,
        trim_residual,
        modes: Vec::new(),
        all_stable: false,
        spectrum_12: Vec::new(),
        heading_coupling: f64::NAN,
        jacobian_steps: lin.steps,
        error: None,
    };
    match identify_modes(&lin) {
        Ok(ms) => {
            r.all_stable = ms.all_stable();
            r.spectrum_12 = ms.spectrum_12.iter().map(|z| [z.re, z.im]).collect();
            r.heading_coupling = ms.heading_coupling;
            r.modes = ms.modes;
        }
        Err(e) => r.error = Some(e.to_string()),
    }
    r
}

fn cell(v: Option<f64>, w: usize, p: usize) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:>w$.p$}"),
        _ => format!("{:>w$}", "-"),
    }
}

impl fmt::Display for StabilityReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = &self.target;
        writeln!(
            f,
            "Trim U = {:.2} m/s, alpha = {:.2} deg, beta = {:.2} deg, roll = {:.2} deg \
             (residual {:.1e}); Gamma = {:.3} rad",
            t.speed,
            t.alpha.to_degrees(),
            t.beta.to_degrees(),
            t.roll.to_degrees(),
            self.trim_residual,
            self.controls.config.gamma
        )?;
        if let Some(e) = &self.error {
            return writeln!(f, "no modes: {e}");
        }
        writeln!(
            f,
            "{:<17} {:>22} {:>9} {:>8} {:>9} {:>9} {:>9} {:>7} {:>8}",
            "mode",
            "eigenvalue (1/s)",
            "wn rad/s",
            "zeta",
            "period s",
            "t_half s",
            "t_dbl s",
            "stable",
            "lon/lat"
        )?;
        for m in &self.modes {
            let ev = if m.oscillatory {
                format!("{:.4} ± {:.4}i", m.re, m.im)
            } else {
                format!("{:.4}", m.re)
            };
            let name = match (m.kind, m.oscillatory) {
                (ModeKind::Spiral, true) => "spiral (osc.)".to_string(),
                (ModeKind::ShortPeriod | ModeKind::Phugoid | ModeKind::DutchRoll, false) => {
                    format!("{} (real)", m.kind.name())
                }
                _ => m.kind.name().to_string(),
            };
            writeln!(
                f,
                "{:<17} {:>22} {:>9.4} {:>8.4} {} {} {} {:>7} {:>3.0}/{:<3.0}{}",
                name,
                ev,
                m.omega_n,
                m.zeta,
                cell(m.period_s, 9, 3),
                cell(m.time_to_half_s, 9, 3),
                cell(m.time_to_double_s, 9, 3),
                if m.stable { "yes" } else { "NO" },
                100.0 * m.longitudinal_share,
                100.0 * m.lateral_share,
                if m.coupled { " coupled" } else { "" }
            )?;
        }
        writeln!(
            f,
            "{}",
            if self.all_stable {
                "all modes stable"
            } else {
                "UNSTABLE: at least one mode diverges"
            }
        )
    }
}
