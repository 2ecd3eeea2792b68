//! Continuous turbulence by the Dryden model of MIL-F-8785C (§3.7.2,
//! also MIL-HDBK-1797), with forming filters discretised exactly.
//!
//! # Spectra (one-sided in the temporal frequency ω, rad/s)
//! For an aircraft of span `b` at airspeed `V` through a frozen field
//! (ω = VΩ), with `τ = L/V`:
//!
//! ```text
//! Φ_u(ω) = σ_u² (2L_u/πV) / (1 + (τ_u ω)²)
//! Φ_v(ω) = σ_v² (L_v/πV) (1 + 3(τ_v ω)²) / (1 + (τ_v ω)²)²        (w alike)
//! Φ_p(ω) = σ_w² (0.8/V) (π/4b)^(1/3) / (L_w^(2/3) (1 + (4bω/πV)²))
//! Φ_q(ω) = (ω/V)² / (1 + (4bω/πV)²) · Φ_w(ω)
//! Φ_r(ω) = (ω/V)² / (1 + (3bω/πV)²) · Φ_v(ω)
//! ```
//!
//! `∫₀^∞ Φ_u dω = σ_u²`, and so on. The forming filters are the spectra's
//! minimum-phase factors, `Φ = |H(jω)|²/π` with unit white noise:
//!
//! ```text
//! H_u = σ_u √(2L_u/V) / (1 + τ_u s)
//! H_v = σ_v √(L_v/V) (1 + √3 τ_v s) / (1 + τ_v s)²                (w alike)
//! H_p = σ_w √(0.8π/V) (π/4b)^(1/6) L_w^(−1/3) / (1 + (4b/πV) s)
//! H_q = −(s/V) / (1 + (4b/πV) s) · H_w,    H_r = +(s/V) / (1 + (3b/πV) s) · H_v
//! ```
//!
//! The signs of `q_g` and `r_g`: the air-relative body rates are `ω − ω_g`
//! (the convention of [`crate::dynamics::AirMotion`]); a frozen field met
//! at speed V has `∂w_g/∂x = ẇ_g/V` along the body axis, and a rigid
//! rotation of the air with that gradient has `q_g = −∂w_g/∂x`,
//! `r_g = +∂v_g/∂x`. The first-order lags are the spec's span averaging.
//!
//! # Scale lengths and intensities (MIL-F-8785C §3.7.2.1–3)
//! With `h` the height above ground in ft (clipped below at 10 ft):
//! - low altitude (h ≤ 1000 ft): `L_w = h`,
//!   `L_u = L_v = h / (0.177 + 0.000823 h)^1.2`; `σ_w = 0.1 W₂₀`,
//!   `σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4`, with the wind speed at
//!   20 ft `W₂₀` = 15 / 30 / 45 kt for light / moderate / severe;
//! - medium/high altitude (h ≥ 2000 ft): `L_u = L_v = L_w = 1750 ft`, and
//!   `σ_u = σ_v = σ_w` from the probability-of-exceedance curves of the
//!   spec's Fig. 7: 10⁻² (light), 10⁻³ (moderate), 10⁻⁵ (severe);
//! - in between, both linearly interpolated in h.
//!
//! A given `σ` ([`Intensity::Sigma`]) replaces `σ_w`; `σ_u = σ_v` keep the
//! altitude ratio.
//!
//! # Discretisation
//! Each filter is a linear system `ẋ = A x + g n` (n unit white noise)
//! with output `y = C x`. Over a step `dt` the state moves *exactly* as
//! `x_{k+1} = Φ x_k + η_k` with `Φ = e^{A dt}` and `η_k` Gaussian of
//! covariance `Q_d = ∫₀^dt e^{As} g gᵀ e^{Aᵀs} ds` (Van Loan's matrix
//! exponential): the sampled process has the continuous spectrum (aliased),
//! for any `dt`, unlike the Euler form `x += dt (A x) + √dt g ν`. The
//! filters start in their stationary distribution (no start-up transient).
//! `Φ` and `Q_d` are recomputed when the airspeed or height moved by more
//! than 3 % ([`STALE`]) or `dt` changed, and the v/r and w/q blocks'
//! canonical states are then rescaled by the change of their `a = V/L`
//! ([`Dryden::step`]), so that the normalised states, and the output, go
//! on where they were.

use nalgebra::{Matrix3, SMatrix, Vector3};
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Metres per foot.
const FT: f64 = 0.3048;
/// Metres per second per knot.
const KT: f64 = 1852.0 / 3600.0;

/// Turbulence severity (MIL-F-8785C §3.7.2.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// W₂₀ = 15 kt; high altitude 10⁻² probability of exceedance.
    Light,
    /// W₂₀ = 30 kt; 10⁻³.
    Moderate,
    /// W₂₀ = 45 kt; 10⁻⁵.
    Severe,
}

impl Severity {
    /// All severities, mildest first.
    pub const ALL: [Severity; 3] = [Severity::Light, Severity::Moderate, Severity::Severe];

    /// The name used in specs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Severity::Light => "light",
            Severity::Moderate => "moderate",
            Severity::Severe => "severe",
        }
    }

    /// Parse a name.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == s)
    }

    /// Wind speed at 20 ft, m/s.
    pub fn w20(self) -> f64 {
        KT * match self {
            Severity::Light => 15.0,
            Severity::Moderate => 30.0,
            Severity::Severe => 45.0,
        }
    }

    /// Row of [`POE_SIGMA_FT_S`].
    fn poe_row(self) -> usize {
        match self {
            Severity::Light => 2,
            Severity::Moderate => 3,
            Severity::Severe => 5,
        }
    }
}

/// How strong the turbulence is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Intensity {
    /// By severity, from the height.
    Severity(Severity),
    /// A given vertical intensity σ_w, m/s.
    Sigma(f64),
}

/// Altitudes (ft) of the columns of [`POE_SIGMA_FT_S`].
const POE_ALT_FT: [f64; 12] = [
    500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0, 55000.0, 65000.0, 75000.0,
    80000.0,
];
/// High-altitude turbulence intensity σ (ft/s) against altitude for the
/// probabilities of exceedance 10⁻¹, 2·10⁻², 10⁻², 10⁻³, 10⁻⁴, 10⁻⁵, 10⁻⁶
/// (MIL-F-8785C Fig. 7, as tabulated in JSBSim's `FGWinds`).
const POE_SIGMA_FT_S: [[f64; 12]; 7] = [
    [3.2, 2.2, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [4.2, 3.6, 3.3, 1.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0],
    [8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0],
    [
        11.8, 13.0, 16.0, 15.1, 11.6, 9.7, 8.1, 8.2, 7.9, 4.9, 3.2, 2.1,
    ],
    [
        15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1,
    ],
    [
        18.7, 21.5, 28.4, 30.2, 30.7, 31.0, 25.2, 23.1, 17.5, 10.7, 8.4, 7.2,
    ],
];

fn poe_sigma(row: usize, h_ft: f64) -> f64 {
    let t = &POE_SIGMA_FT_S[row];
    if h_ft <= POE_ALT_FT[0] {
        return t[0] * FT;
    }
    for i in 1..POE_ALT_FT.len() {
        if h_ft <= POE_ALT_FT[i] {
            let s = (h_ft - POE_ALT_FT[i - 1]) / (POE_ALT_FT[i] - POE_ALT_FT[i - 1]);
            return (t[i - 1] + s * (t[i] - t[i - 1])) * FT;
        }
    }
    t[t.len() - 1] * FT
}

/// Scale lengths (m) and intensities (m/s) of the three linear components.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    /// `L_u, L_v, L_w`, m.
    pub length: [f64; 3],
    /// `σ_u, σ_v, σ_w`, m/s.
    pub sigma: [f64; 3],
}

/// The MIL-F-8785C scales at height `h` above ground (m).
pub fn scales(height: f64, intensity: Intensity) -> Scales {
    let h = (height / FT).max(10.0);
    let low = |h: f64| {
        let k = 0.177 + 0.000823 * h;
        let l_u = h / k.powf(1.2);
        let ratio = 1.0 / k.powf(0.4);
        ([l_u, l_u, h], ratio)
    };
    let sigma_w = |h: f64| match intensity {
        Intensity::Sigma(s) => s,
        Intensity::Severity(v) => {
            if h <= 1000.0 {
                0.1 * v.w20()
            } else if h >= 2000.0 {
                poe_sigma(v.poe_row(), h)
            } else {
                let s = (h - 1000.0) / 1000.0;
                0.1 * v.w20() + s * (poe_sigma(v.poe_row(), h) - 0.1 * v.w20())
            }
        }
    };
    let sw = sigma_w(h);
    let (len_ft, ratio) = if h <= 1000.0 {
        low(h)
    } else if h >= 2000.0 {
        ([1750.0; 3], 1.0)
    } else {
        let s = (h - 1000.0) / 1000.0;
        let l = 1000.0 + s * 750.0;
        ([l; 3], 1.0)
    };
    Scales {
        length: len_ft.map(|l| l * FT),
        sigma: [sw * ratio, sw * ratio, sw],
    }
}

/// A turbulence component.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Component {
    /// Longitudinal velocity u_g.
    U,
    /// Lateral velocity v_g.
    V,
    /// Vertical velocity w_g.
    W,
    /// Roll rate p_g.
    P,
    /// Pitch rate q_g.
    Q,
    /// Yaw rate r_g.
    R,
}

impl Component {
    /// All six, in output order.
    pub const ALL: [Component; 6] = [
        Component::U,
        Component::V,
        Component::W,
        Component::P,
        Component::Q,
        Component::R,
    ];

    /// Its name.
    pub fn name(self) -> &'static str {
        ["u", "v", "w", "p", "q", "r"][self as usize]
    }
}

/// The model's one-sided PSD of `c` at ω (rad/s), airspeed `v` (m/s),
/// span `b` (m), scales `sc` (units² per rad/s).
pub fn psd(c: Component, omega: f64, v: f64, b: f64, sc: &Scales) -> f64 {
    let pi = std::f64::consts::PI;
    let second = |k: usize| {
        let (s, l) = (sc.sigma[k], sc.length[k]);
        let x = (l * omega / v).powi(2);
        s * s * l / (pi * v) * (1.0 + 3.0 * x) / ((1.0 + x) * (1.0 + x))
    };
    match c {
        Component::U => {
            let (s, l) = (sc.sigma[0], sc.length[0]);
            s * s * 2.0 * l / (pi * v) / (1.0 + (l * omega / v).powi(2))
        }
        Component::V => second(1),
        Component::W => second(2),
        Component::P => {
            let (s, l) = (sc.sigma[2], sc.length[2]);
            s * s * (0.8 / v) * (pi / (4.0 * b)).powf(1.0 / 3.0)
                / (l.powf(2.0 / 3.0) * (1.0 + (4.0 * b * omega / (pi * v)).powi(2)))
        }
        Component::Q => {
            (omega / v).powi(2) / (1.0 + (4.0 * b * omega / (pi * v)).powi(2)) * second(2)
        }
        Component::R => {
            (omega / v).powi(2) / (1.0 + (3.0 * b * omega / (pi * v)).powi(2)) * second(1)
        }
    }
}

/// A third-order block: a second-order velocity filter and the first-order
/// lag of its rate, `x = [x₁, x₂, x₃]`, noise into `x₂`.
type M3 = Matrix3<f64>;

/// The continuous matrices of a velocity+rate block: `(A, g, c_vel, c_rate)`
/// with the velocity `c_vel·x` and the rate `c_rate·x`.
fn block(
    sigma: f64,
    l: f64,
    v: f64,
    tau_rate: f64,
    sign: f64,
) -> (M3, Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    // H = K (a² + √3 a s)/(s + a)², a = V/L, K = σ √(L/V): controllable
    // canonical form x₁' = x₂, x₂' = −a² x₁ − 2a x₂ + n, y = K(a² x₁ + √3 a x₂).
    let a = v / l;
    let k = sigma * (l / v).sqrt();
    let c_vel = Vector3::new(k * a * a, k * 3f64.sqrt() * a, 0.0);
    // Rate: x₃' = (y − x₃)/τ, rate = sign (y − x₃)/(V τ).
    let mut m = M3::zeros();
    m[(0, 1)] = 1.0;
    m[(1, 0)] = -a * a;
    m[(1, 1)] = -2.0 * a;
    m[(2, 0)] = c_vel[0] / tau_rate;
    m[(2, 1)] = c_vel[1] / tau_rate;
    m[(2, 2)] = -1.0 / tau_rate;
    let c_rate = sign / (v * tau_rate) * Vector3::new(c_vel[0], c_vel[1], -1.0);
    (m, Vector3::new(0.0, 1.0, 0.0), c_vel, c_rate)
}

/// `(Φ, L)` with `L Lᵀ = Q_d` for `ẋ = A x + g n` over `dt` (Van Loan).
fn discretize3(a: &M3, g: &Vector3<f64>, dt: f64) -> (M3, M3) {
    let mut m = SMatrix::<f64, 6, 6>::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-a * dt));
    m.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(g * g.transpose() * dt));
    m.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(a.transpose() * dt));
    let e = m.exp();
    let phi: M3 = e.fixed_view::<3, 3>(3, 3).transpose();
    let q = phi * e.fixed_view::<3, 3>(0, 3);
    (phi, sqrt_psd(&(0.5 * (q + q.transpose()))))
}

/// Stationary covariance `P` of `ẋ = A x + g n`: `A P + P Aᵀ + g gᵀ = 0`
/// (Kronecker form, 9 unknowns), as its square root.
fn stationary3(a: &M3, g: &Vector3<f64>) -> M3 {
    let i3 = M3::identity();
    let mut k = SMatrix::<f64, 9, 9>::zeros();
    // vec(A P + P Aᵀ) = (I ⊗ A + A ⊗ I) vec(P), column-major vec.
    for i in 0..3 {
        for j in 0..3 {
            for r in 0..3 {
                for c in 0..3 {
                    k[(3 * j + r, 3 * i + c)] += i3[(j, i)] * a[(r, c)] + a[(j, i)] * i3[(r, c)];
                }
            }
        }
    }
    let ggt = g * g.transpose();
    let rhs = SMatrix::<f64, 9, 1>::from_iterator(ggt.iter().map(|v| -v));
    let p = k
        .lu()
        .solve(&rhs)
        .map(|s| M3::from_iterator(s.iter().copied()))
        .unwrap_or_else(M3::zeros);
    sqrt_psd(&(0.5 * (p + p.transpose())))
}

/// A square root `L Lᵀ = Q` of a symmetric positive semidefinite matrix
/// (eigenvalues below zero, rounding, count as zero).
fn sqrt_psd(q: &M3) -> M3 {
    let e = q.symmetric_eigen();
    let d = M3::from_diagonal(&e.eigenvalues.map(|l| l.max(0.0).sqrt()));
    e.eigenvectors * d
}

/// Discretised filters for one (V, h, dt).
#[derive(Debug, Clone, PartialEq)]
struct Discrete {
    v: f64,
    h: f64,
    dt: f64,
    /// The blocks' `a = V/L` (v/r, w/q).
    a: (f64, f64),
    /// u and p: `(φ, √q)` of the scalar lags.
    u: (f64, f64),
    p: (f64, f64),
    /// v/r and w/q blocks: `(Φ, L, c_vel, c_rate)`.
    vr: (M3, M3, Vector3<f64>, Vector3<f64>),
    wq: (M3, M3, Vector3<f64>, Vector3<f64>),
    /// Stationary standard deviation of the u and p states and the square
    /// roots of the stationary covariances of the blocks (computed for the
    /// first step only).
    stationary: Option<(f64, f64, M3, M3)>,
}

impl Discrete {
    fn new(v: f64, h: f64, dt: f64, b: f64, intensity: Intensity, first: bool) -> Self {
        let pi = std::f64::consts::PI;
        let sc = scales(h, intensity);
        // u: x' = −x/τ + g n, y = x; g = σ √(2V/L); stationary σ.
        let tau_u = sc.length[0] / v;
        let g_u = sc.sigma[0] * (2.0 * v / sc.length[0]).sqrt();
        let scalar = |tau: f64, g: f64| {
            let phi = (-dt / tau).exp();
            let q = g * g * tau / 2.0 * (1.0 - phi * phi);
            ((phi, q.max(0.0).sqrt()), (g * g * tau / 2.0).sqrt())
        };
        let (u, su) = scalar(tau_u, g_u);
        // p: gain G = σ_w √(0.8π/V) (π/4b)^(1/6) L_w^(−1/3), lag 4b/πV.
        let tau_p = 4.0 * b / (pi * v);
        let gain_p = sc.sigma[2]
            * (0.8 * pi / v).sqrt()
            * (pi / (4.0 * b)).powf(1.0 / 6.0)
            * sc.length[2].powf(-1.0 / 3.0);
        let (p, sp) = scalar(tau_p, gain_p / tau_p);
        let (av, gv, cv, crv) = block(sc.sigma[1], sc.length[1], v, 3.0 * b / (pi * v), 1.0);
        let (aw, gw, cw, crw) = block(sc.sigma[2], sc.length[2], v, 4.0 * b / (pi * v), -1.0);
        let (phi_v, l_v) = discretize3(&av, &gv, dt);
        let (phi_w, l_w) = discretize3(&aw, &gw, dt);
        Self {
            v,
            h,
            dt,
            a: (v / sc.length[1], v / sc.length[2]),
            u,
            p,
            vr: (phi_v, l_v, cv, crv),
            wq: (phi_w, l_w, cw, crw),
            stationary: first.then(|| (su, sp, stationary3(&av, &gv), stationary3(&aw, &gw))),
        }
    }

    fn stale(&self, v: f64, h: f64, dt: f64) -> bool {
        dt != self.dt || (v - self.v).abs() > STALE * self.v || (h - self.h).abs() > STALE * self.h
    }
}

/// Relative change of airspeed or height after which the filters are
/// discretised anew: the spectra's time scales L/V move by as much, a
/// shift of the spectrum along ω by under 3 % (a fraction of the
/// estimator's own scatter, and of the model's accuracy).
const STALE: f64 = 0.03;

/// Dryden turbulence along a flight: six components from four independent
/// seeded white-noise sources (ChaCha8, so a seed gives the same record on
/// every platform).
#[derive(Debug, Clone)]
pub struct Dryden {
    intensity: Intensity,
    span: f64,
    rng: ChaCha8Rng,
    /// Filter states: u, p, the v/r block, the w/q block.
    xu: f64,
    xp: f64,
    xv: Vector3<f64>,
    xw: Vector3<f64>,
    disc: Option<Discrete>,
}

/// Airspeed below which the filters use this one (m/s): the frozen-field
/// time scales divide by V.
const MIN_SPEED: f64 = 1.0;

impl Dryden {
    /// Turbulence of `intensity` for an aircraft of span `span` (m), seeded.
    pub fn new(intensity: Intensity, span: f64, seed: u64) -> Self {
        Self {
            intensity,
            span,
            rng: ChaCha8Rng::seed_from_u64(seed),
            xu: 0.0,
            xp: 0.0,
            xv: Vector3::zeros(),
            xw: Vector3::zeros(),
            disc: None,
        }
    }

    /// The intensity.
    pub fn intensity(&self) -> Intensity {
        self.intensity
    }

    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    fn normal3(&mut self) -> Vector3<f64> {
        Vector3::new(self.normal(), self.normal(), self.normal())
    }

    /// Advance by `dt` at airspeed `v` and height `h` (m): returns
    /// `[u_g, v_g, w_g]` (m/s, turbulence axes) and `[p_g, q_g, r_g]`
    /// (rad/s, body axes) at the end of the step. The first call draws the
    /// filters from their stationary distribution instead.
    pub fn step(&mut self, dt: f64, v: f64, h: f64) -> ([f64; 3], [f64; 3]) {
        let v = v.max(MIN_SPEED);
        let h = h.max(10.0 * FT);
        let first = self.disc.is_none();
        if self.disc.as_ref().is_none_or(|d| d.stale(v, h, dt)) {
            let new = Discrete::new(v, h, dt, self.span, self.intensity, first);
            if let Some(old) = &self.disc {
                // The blocks' canonical states scale with a = V/L (x₁ has
                // stationary variance 1/4a³, x₂ 1/4a, x₃ is the output's
                // lag): carried over as they are, a state built up at a
                // low airspeed came out at a high one multiplied by
                // (a'/a)^1.5 (a tumbling flight's turbulence ran away to
                // 100 times σ). Rescaled, the normalised states a^1.5 x₁,
                // a^0.5 x₂ — and with them the output, σ (x̃₁ + √3 x̃₂) —
                // go on where they were: the same air, met at another
                // speed.
                for (x, (a0, a1)) in [
                    (&mut self.xv, (old.a.0, new.a.0)),
                    (&mut self.xw, (old.a.1, new.a.1)),
                ] {
                    let r = a0 / a1;
                    x[0] *= r.powf(1.5);
                    x[1] *= r.sqrt();
                }
            }
            self.disc = Some(new);
        }
        let Some(d) = self.disc.as_ref() else {
            return ([0.0; 3], [0.0; 3]);
        };
        let (u, p, vr, wq) = (
            d.u,
            d.p,
            (d.vr.0, d.vr.1, d.vr.2, d.vr.3),
            (d.wq.0, d.wq.1, d.wq.2, d.wq.3),
        );
        if let (true, Some((su, sp, lv, lw))) = (first, d.stationary) {
            self.xu = su * self.normal();
            self.xp = sp * self.normal();
            self.xv = lv * self.normal3();
            self.xw = lw * self.normal3();
        } else {
            let (nu, np, nv, nw) = (self.normal(), self.normal(), self.normal3(), self.normal3());
            self.xu = u.0 * self.xu + u.1 * nu;
            self.xp = p.0 * self.xp + p.1 * np;
            self.xv = vr.0 * self.xv + vr.1 * nv;
            self.xw = wq.0 * self.xw + wq.1 * nw;
        }
        let lin = [self.xu, vr.2.dot(&self.xv), wq.2.dot(&self.xw)];
        let rot = [self.xp, wq.3.dot(&self.xw), vr.3.dot(&self.xv)];
        (lin, rot)
    }
}

/// Welch's estimate of the one-sided PSD (units² per rad/s) of a record
/// sampled every `dt`: Hann-windowed segments of `seg` samples overlapping
/// by half, mean removed per segment. Returns `(ω, Φ)` for the bins
/// `1 ..= seg/2`.
pub fn welch_psd(x: &[f64], dt: f64, seg: usize) -> (Vec<f64>, Vec<f64>) {
    use rustfft::{num_complex::Complex, FftPlanner};
    let seg = seg.max(4);
    if x.len() < seg {
        return (Vec::new(), Vec::new());
    }
    let w: Vec<f64> = (0..seg)
        .map(|n| 0.5 - 0.5 * (std::f64::consts::TAU * n as f64 / seg as f64).cos())
        .collect();
    let u: f64 = w.iter().map(|v| v * v).sum();
    let fft = FftPlanner::new().plan_fft_forward(seg);
    let half = seg / 2;
    let mut acc = vec![0.0; half + 1];
    let mut count = 0usize;
    let mut start = 0;
    let mut buf = vec![Complex::new(0.0, 0.0); seg];
    while start + seg <= x.len() {
        let chunk = &x[start..start + seg];
        let mean = chunk.iter().sum::<f64>() / seg as f64;
        for (b, (v, wn)) in buf.iter_mut().zip(chunk.iter().zip(&w)) {
            *b = Complex::new((v - mean) * wn, 0.0);
        }
        fft.process(&mut buf);
        for (a, b) in acc.iter_mut().zip(&buf) {
            *a += b.norm_sqr();
        }
        count += 1;
        start += seg / 2;
    }
    // Two-sided density in Hz: dt |X|² / U; one-sided in rad/s: × 2 / 2π.
    let scale = dt / (u * count as f64) / std::f64::consts::PI;
    let d_omega = std::f64::consts::TAU / (seg as f64 * dt);
    let omega = (1..=half).map(|k| k as f64 * d_omega).collect();
    let phi = (1..=half)
        .map(|k| acc[k] * scale * if k == half { 0.5 } else { 1.0 })
        .collect();
    (omega, phi)
}

/// Mean of the estimated and of the model PSD over each octave band
/// `[ω₀·2^k, ω₀·2^(k+1))` up to `omega_max`: `(band start, estimate,
/// model)` for the bands with at least one bin.
pub fn octave_bands(
    omega: &[f64],
    estimate: &[f64],
    model: impl Fn(f64) -> f64,
    omega_min: f64,
    omega_max: f64,
) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    let mut lo = omega_min;
    while lo < omega_max * (1.0 - 1e-12) {
        let hi = (2.0 * lo).min(omega_max);
        let (mut se, mut sm, mut n) = (0.0, 0.0, 0usize);
        for (w, e) in omega.iter().zip(estimate) {
            if *w >= lo && *w < hi {
                se += e;
                sm += model(*w);
                n += 1;
            }
        }
        if n > 0 {
            out.push((lo, se / n as f64, sm / n as f64));
        }
        lo = hi;
    }
    out
}

/// A generated record's spectra against the model's: the check of
/// `morphwing turbulence`.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectrumCheck {
    /// Scales of the record.
    pub scales: Scales,
    /// Welch bin frequencies, rad/s.
    pub omega: Vec<f64>,
    /// Estimated PSD per component (order of [`Component::ALL`]).
    pub estimate: [Vec<f64>; 6],
    /// Model PSD at the same frequencies.
    pub model: [Vec<f64>; 6],
    /// Octave bands: (component, band start rad/s, estimate, model).
    pub bands: Vec<(Component, f64, f64, f64)>,
    /// Sample standard deviation of each component.
    pub sigma: [f64; 6],
}

impl SpectrumCheck {
    /// Largest relative band error.
    pub fn worst(&self) -> f64 {
        self.bands
            .iter()
            .map(|(_, _, e, m)| (e / m - 1.0).abs())
            .fold(0.0, f64::max)
    }
}

/// Generate `duration` s of turbulence at `dt` (fixed airspeed `v`, height
/// `h`, span `b`), and compare its Welch spectra (segments of `seg`
/// samples) with the model per octave band over `[omega_min, omega_max]`.
/// `progress(done, total)` is told every 1 % of the samples.
#[allow(clippy::too_many_arguments)]
pub fn spectrum_check(
    intensity: Intensity,
    v: f64,
    h: f64,
    b: f64,
    dt: f64,
    duration: f64,
    seed: u64,
    seg: usize,
    (omega_min, omega_max): (f64, f64),
    progress: &dyn Fn(usize, usize),
) -> SpectrumCheck {
    let n = (duration / dt).round() as usize;
    let mut d = Dryden::new(intensity, b, seed);
    let mut rec: [Vec<f64>; 6] = Default::default();
    for r in rec.iter_mut() {
        r.reserve(n);
    }
    let every = (n / 100).max(1);
    for k in 0..n {
        let (l, r) = d.step(dt, v, h);
        for (i, x) in l.iter().chain(r.iter()).enumerate() {
            rec[i].push(*x);
        }
        if k % every == 0 {
            progress(k, n);
        }
    }
    let sc = scales(h, intensity);
    let mut omega = Vec::new();
    let mut estimate: [Vec<f64>; 6] = Default::default();
    let mut model: [Vec<f64>; 6] = Default::default();
    let mut bands = Vec::new();
    let mut sigma = [0.0; 6];
    for (i, c) in Component::ALL.into_iter().enumerate() {
        let x = &rec[i];
        let mean = x.iter().sum::<f64>() / x.len().max(1) as f64;
        sigma[i] =
            (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len().max(1) as f64).sqrt();
        let (om, ph) = welch_psd(x, dt, seg);
        model[i] = om.iter().map(|w| psd(c, *w, v, b, &sc)).collect();
        for (lo, e, m) in octave_bands(&om, &ph, |w| psd(c, w, v, b, &sc), omega_min, omega_max) {
            bands.push((c, lo, e, m));
        }
        estimate[i] = ph;
        omega = om;
    }
    SpectrumCheck {
        scales: sc,
        omega,
        estimate,
        model,
        bands,
        sigma,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn low_altitude_scales_follow_the_spec_formulas() {
        // 100 ft: L_w = 100 ft, L_u = 100/(0.177+0.0823)^1.2 ft.
        let s = scales(100.0 * FT, Intensity::Severity(Severity::Moderate));
        let k: f64 = 0.177 + 0.0823;
        assert!((s.length[2] - 100.0 * FT).abs() < 1e-9);
        assert!((s.length[0] - 100.0 / k.powf(1.2) * FT).abs() < 1e-9);
        assert!((s.sigma[2] - 3.0 * KT).abs() < 1e-12);
        assert!((s.sigma[0] - 3.0 * KT / k.powf(0.4)).abs() < 1e-12);
        // Continuous at 1000 and 2000 ft.
        for edge in [1000.0, 2000.0] {
            let a = scales((edge - 1e-6) * FT, Intensity::Severity(Severity::Severe));
            let b = scales((edge + 1e-6) * FT, Intensity::Severity(Severity::Severe));
            for i in 0..3 {
                assert!((a.length[i] - b.length[i]).abs() < 1e-3, "{edge} L{i}");
                assert!((a.sigma[i] - b.sigma[i]).abs() < 1e-3, "{edge} σ{i}");
            }
        }
    }

    #[test]
    fn the_discrete_filters_have_the_spectra_variances() {
        // Stationary variance of each output against ∫Φ dω (numerical
        // quadrature of the model spectrum): the filter and the PSD formula
        // are two independent routes to the same number.
        let (v, b, h) = (25.0, 2.0, 100.0);
        let sc = scales(h, Intensity::Severity(Severity::Light));
        let d = Discrete::new(v, h, 0.02, b, Intensity::Severity(Severity::Light), true);
        let st = d.stationary.expect("stationary");
        let var_of = |c: Vector3<f64>, l: &M3| (l.transpose() * c).norm_squared();
        let filt = [
            st.0.powi(2),
            var_of(d.vr.2, &st.2),
            var_of(d.wq.2, &st.3),
            st.1.powi(2),
            var_of(d.wq.3, &st.3),
            var_of(d.vr.3, &st.2),
        ];
        for (i, c) in Component::ALL.into_iter().enumerate() {
            // ∫₀^∞ Φ dω by the substitution ω = tan θ · ω₀ on a fine grid.
            let w0 = v / sc.length[2].min(b);
            let n = 200_000;
            let mut s = 0.0;
            for k in 0..n {
                let th = (k as f64 + 0.5) / n as f64 * std::f64::consts::FRAC_PI_2;
                let w = w0 * th.tan();
                s += psd(c, w, v, b, &sc) * w0 / th.cos().powi(2);
            }
            s *= std::f64::consts::FRAC_PI_2 / n as f64;
            let rel = (filt[i] - s).abs() / s;
            assert!(
                rel < 1e-3,
                "{}: filter {} vs ∫Φ {} ({rel})",
                c.name(),
                filt[i],
                s
            );
        }
    }
}
