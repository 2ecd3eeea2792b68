//! Flight-dynamics coordinates around the velocity vector and mode
//! identification by eigenvector (see the module docs of
//! [`crate::stability`]).

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector};
use serde::Serialize;

use super::eigen::{eigen, EigenError, C64};
use super::linearize::{ErrVec, Linearization, N_ERR};
use crate::dynamics::frames::{air_angles, dcm_from_quat, euler_321, rot_y, rot_z};
use crate::dynamics::{StateVec, OMEGA, QUAT, VEL};

/// Names of the flight coordinates `y`, in order.
pub const FLIGHT_COORDS: [&str; 9] = [
    "V", "alpha", "beta", "p_s", "q_s", "r_s", "mu", "gamma", "chi",
];
/// Index of the airspeed V in `y`.
pub const Y_V: usize = 0;
/// Index of α.
pub const Y_ALPHA: usize = 1;
/// Index of β.
pub const Y_BETA: usize = 2;
/// Index of the stability-axis roll rate p_s.
pub const Y_P: usize = 3;
/// Index of the pitch rate q_s.
pub const Y_Q: usize = 4;
/// Index of the stability-axis yaw rate r_s.
pub const Y_R: usize = 5;
/// Index of the wind-axis bank angle μ.
pub const Y_MU: usize = 6;
/// Index of the flight-path angle γ.
pub const Y_GAMMA: usize = 7;
/// Index of the heading of the velocity χ.
pub const Y_CHI: usize = 8;

/// Longitudinal coordinates (V, α, q, γ).
pub const LONGITUDINAL: [usize; 4] = [Y_V, Y_ALPHA, Y_Q, Y_GAMMA];
/// Lateral coordinates (β, p, r, μ, χ).
pub const LATERAL: [usize; 5] = [Y_BETA, Y_P, Y_R, Y_MU, Y_CHI];

/// Difference step of the coordinate transform (in units of the error state).
const T_STEP: f64 = 1e-6;

fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    a - tau * ((a + std::f64::consts::PI) / tau).floor()
}

/// The nonlinear flight coordinates of a state:
/// `[V, α, β, p_s, q_s, r_s, μ, γ, χ]` — airspeed and air angles of S, body
/// rates in stability axes (body axes turned by α about y) and the 3-2-1
/// Euler angles (bank μ, path γ, heading χ) of the wind axes (x along the
/// velocity, z in the body x–z plane) relative to NED.
pub fn flight_coordinates(x: &StateVec) -> [f64; 9] {
    let v = x.fixed_rows::<3>(VEL).into_owned();
    let w = x.fixed_rows::<3>(OMEGA).into_owned();
    let (alpha, beta, speed) = air_angles(&v);
    let w_s = rot_y(alpha) * w;
    let c_bw: Matrix3<f64> = rot_y(-alpha) * rot_z(beta);
    let c_nw = dcm_from_quat(&x.fixed_rows::<4>(QUAT).into_owned()) * c_bw;
    let (mu, gamma, chi) = euler_321(&c_nw);
    [speed, alpha, beta, w_s.x, w_s.y, w_s.z, mu, gamma, chi]
}

/// The linear map `y = T δx₉` from `[δv_b, δω_b, δθ]` to the flight
/// coordinates, by central differences of [`flight_coordinates`].
pub fn flight_transform(lin: &Linearization) -> SMatrix<f64, 9, 9> {
    let mut t = SMatrix::<f64, 9, 9>::zeros();
    let y0 = flight_coordinates(&lin.x_trim);
    for j in 0..9 {
        let mut d = ErrVec::zeros();
        d[j] = T_STEP;
        let yp = flight_coordinates(&lin.state_of(&d));
        let ym = flight_coordinates(&lin.state_of(&(-d)));
        for i in 0..9 {
            let diff = if i >= Y_MU || i == Y_ALPHA || i == Y_BETA {
                wrap(yp[i] - y0[i]) - wrap(ym[i] - y0[i])
            } else {
                yp[i] - ym[i]
            };
            t[(i, j)] = diff / (2.0 * T_STEP);
        }
    }
    t
}

/// Conventional name of a mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeKind {
    /// Fast longitudinal mode (α, q).
    ShortPeriod,
    /// Slow longitudinal mode (V, γ/θ).
    Phugoid,
    /// Lateral oscillation (β, r).
    DutchRoll,
    /// Fast real lateral mode (p).
    RollSubsidence,
    /// Slow real lateral mode (μ/φ, χ/ψ).
    Spiral,
    /// Roll subsidence and spiral coalesced into an oscillation (the
    /// "lateral phugoid").
    RollSpiral,
}

impl ModeKind {
    /// Human name.
    pub fn name(self) -> &'static str {
        match self {
            ModeKind::ShortPeriod => "short period",
            ModeKind::Phugoid => "phugoid",
            ModeKind::DutchRoll => "Dutch roll",
            ModeKind::RollSubsidence => "roll subsidence",
            ModeKind::Spiral => "spiral",
            ModeKind::RollSpiral => "roll-spiral osc.",
        }
    }
}

/// One component of a mode shape.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShapeComponent {
    /// Coordinate name (see [`FLIGHT_COORDS`]).
    pub coord: &'static str,
    /// Scaled magnitude relative to the largest scaled component (0…1).
    pub magnitude: f64,
    /// Phase relative to the largest scaled component, degrees.
    pub phase_deg: f64,
    /// Share of the scaled squared norm (sums to 1 over the coordinates).
    pub share: f64,
}

/// One identified mode: a real eigenvalue or a complex-conjugate pair.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    /// The label.
    pub kind: ModeKind,
    /// Oscillatory (complex pair) or real (aperiodic).
    pub oscillatory: bool,
    /// Real part σ of the eigenvalue, 1/s.
    pub re: f64,
    /// Imaginary part ω_d ≥ 0 (the pair is `σ ± iω_d`), rad/s.
    pub im: f64,
    /// Natural frequency ω_n = |λ|, rad/s.
    pub omega_n: f64,
    /// Damping ratio ζ = −σ/|λ| (±1 for a real mode).
    pub zeta: f64,
    /// Damped period 2π/ω_d, s (oscillatory modes).
    pub period_s: Option<f64>,
    /// Time to half amplitude ln 2/|σ|, s (stable modes).
    pub time_to_half_s: Option<f64>,
    /// Time to double amplitude ln 2/σ, s (unstable modes).
    pub time_to_double_s: Option<f64>,
    /// σ < 0.
    pub stable: bool,
    /// Share of the scaled eigenvector in (V, α, q, γ).
    pub longitudinal_share: f64,
    /// Share in (β, p, r, μ, χ) (= 1 − longitudinal share).
    pub lateral_share: f64,
    /// The mode mixes the axes: less than 80 % of the scaled eigenvector
    /// lies in the label's own axis (longitudinal for short period and
    /// phugoid, lateral for the others).
    pub coupled: bool,
    /// Mode shape in the flight coordinates.
    pub shape: Vec<ShapeComponent>,
    /// Eigenvector (for σ + iω_d) in the 12 error coordinates
    /// `[δv_b, δω_b, δθ, δr_n]`, unit norm; position part from
    /// `δr = (A_r δx₉)/λ` (zero for λ = 0).
    #[serde(skip)]
    pub eigenvector: Vec<C64>,
    /// The same eigenvector in the 9 flight coordinates.
    #[serde(skip)]
    pub flight_vector: Vec<C64>,
    /// Residual ‖A₈w − λw‖ of the 8-state eigenvector (unit w).
    pub residual: f64,
}

impl Mode {
    /// The eigenvalue `σ + iω_d`.
    pub fn eigenvalue(&self) -> C64 {
        C64::new(self.re, self.im)
    }

    fn new(kind: ModeKind, p: &Unit) -> Self {
        let (re, im) = (p.value.re, p.value.im.abs());
        let wn = p.value.norm();
        let osc = p.weight == 2;
        let ln2 = std::f64::consts::LN_2;
        Self {
            kind,
            oscillatory: osc,
            re,
            im,
            omega_n: wn,
            zeta: if wn > 0.0 { -re / wn } else { 0.0 },
            period_s: osc.then(|| std::f64::consts::TAU / im),
            time_to_half_s: (re < 0.0).then(|| ln2 / -re),
            time_to_double_s: (re > 0.0).then(|| ln2 / re),
            stable: re < 0.0,
            longitudinal_share: p.lon,
            lateral_share: 1.0 - p.lon,
            coupled: if matches!(kind, ModeKind::ShortPeriod | ModeKind::Phugoid) {
                p.lon < 0.8
            } else {
                1.0 - p.lon < 0.8
            },
            shape: p.shape.clone(),
            eigenvector: p.dx.clone(),
            flight_vector: p.y.clone(),
            residual: p.residual,
        }
    }
}

/// A real eigenvalue or a conjugate pair, with its shape.
#[derive(Debug, Clone)]
struct Unit {
    value: C64,
    weight: usize,
    lon: f64,
    /// Scaled squared shares per flight coordinate.
    share: [f64; 9],
    shape: Vec<ShapeComponent>,
    y: Vec<C64>,
    dx: Vec<C64>,
    residual: f64,
}

impl Unit {
    fn speed(&self) -> f64 {
        self.value.norm()
    }
}

/// The modes of a linearization and the matrices behind them.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSet {
    /// Identified modes, longitudinal first, each label in conventional
    /// order.
    pub modes: Vec<Mode>,
    /// Eigenvalues of the full 12-state matrix (incl. the zeros of the
    /// position and heading states).
    pub spectrum_12: Vec<C64>,
    /// The 9×9 matrix in flight coordinates `T A₉ T⁻¹`.
    pub a_flight: SMatrix<f64, 9, 9>,
    /// `T`: flight coordinates per error state `[δv, δω, δθ]`.
    pub transform: SMatrix<f64, 9, 9>,
    /// ‖heading column‖ / ‖A_flight‖: the heading χ must not feed back
    /// (≈ 0 for a model invariant under rotation about the vertical).
    pub heading_coupling: f64,
}

/// Scaled magnitudes: V per trim airspeed, angles in rad, rates divided by
/// |λ| (the angle a rate sweeps in one mode time unit), so that shares are
/// comparable across coordinates and modes.
fn scales(speed: f64, lambda: C64) -> [f64; 9] {
    let l = lambda.norm().max(1e-6);
    let mut s = [1.0; 9];
    s[Y_V] = 1.0 / speed.max(1e-9);
    s[Y_P] = 1.0 / l;
    s[Y_Q] = 1.0 / l;
    s[Y_R] = 1.0 / l;
    s
}

fn shape_of(y: &[C64], speed: f64, lambda: C64) -> ([f64; 9], Vec<ShapeComponent>, f64) {
    let sc = scales(speed, lambda);
    let z: Vec<C64> = y.iter().zip(sc).map(|(v, s)| v * s).collect();
    let tot: f64 = z.iter().map(|v| v.norm_sqr()).sum();
    let mut share = [0.0; 9];
    if tot > 0.0 && tot.is_finite() {
        for i in 0..9 {
            share[i] = z[i].norm_sqr() / tot;
        }
    }
    let zmax = z.iter().fold(C64::new(0.0, 0.0), |bz, v| {
        if v.norm() > bz.norm() {
            *v
        } else {
            bz
        }
    });
    let shape = (0..9)
        .map(|i| ShapeComponent {
            coord: FLIGHT_COORDS[i],
            magnitude: if zmax.norm() > 0.0 {
                z[i].norm() / zmax.norm()
            } else {
                0.0
            },
            phase_deg: if z[i].norm() > 0.0 && zmax.norm() > 0.0 {
                (z[i] / zmax).arg().to_degrees()
            } else {
                0.0
            },
            share: share[i],
        })
        .collect();
    let lon = LONGITUDINAL.iter().map(|&i| share[i]).sum();
    (share, shape, lon)
}

/// Eigen-decompose a linearization and label its modes (see the module docs
/// of [`crate::stability`] for the coordinates and the rules).
pub fn identify_modes(lin: &Linearization) -> Result<ModeSet, EigenError> {
    let speed = lin.x_trim.fixed_rows::<3>(VEL).norm();
    let a12 = DMatrix::from_iterator(N_ERR, N_ERR, lin.a.iter().copied());
    let spectrum_12 = super::eigen::eigenvalues(&a12)?;
    let t = flight_transform(lin);
    let t_inv = t.try_inverse().ok_or(EigenError::NonFinite)?;
    let a9 = lin.a9();
    let af = t * a9 * t_inv;
    let an = af.norm();
    let heading_coupling = if an > 0.0 {
        af.column(Y_CHI).norm() / an
    } else {
        0.0
    };
    // The 8-state matrix without the heading.
    let keep: Vec<usize> = (0..9).filter(|&i| i != Y_CHI).collect();
    let a8 = DMatrix::from_fn(8, 8, |i, j| af[(keep[i], keep[j])]);
    let pairs = eigen(&a8)?;
    let a_pos = lin.a.fixed_view::<3, 9>(9, 0).into_owned();
    let mut units: Vec<Unit> = Vec::new();
    let mut k = 0;
    while k < pairs.len() {
        let p = &pairs[k];
        let osc = p.value.im != 0.0;
        // Use the member with positive imaginary part; skip its conjugate.
        let weight = if osc { 2 } else { 1 };
        let mut y = vec![C64::new(0.0, 0.0); 9];
        for (i, &ki) in keep.iter().enumerate() {
            y[ki] = p.vector[i];
        }
        let chi_rate: C64 = keep
            .iter()
            .enumerate()
            .map(|(i, &ki)| p.vector[i] * af[(Y_CHI, ki)])
            .sum();
        y[Y_CHI] = if p.value.norm() > 0.0 {
            chi_rate / p.value
        } else {
            C64::new(0.0, 0.0)
        };
        // Back to error coordinates.
        let yv = DVector::from_vec(y.clone());
        let tc = t_inv.map(|v| C64::new(v, 0.0));
        let dx9: SVector<C64, 9> =
            SVector::from_iterator((0..9).map(|i| (0..9).map(|j| tc[(i, j)] * yv[j]).sum::<C64>()));
        let mut dx: Vec<C64> = dx9.iter().copied().collect();
        for i in 0..3 {
            let r: C64 = (0..9).map(|j| dx9[j] * a_pos[(i, j)]).sum();
            dx.push(if p.value.norm() > 0.0 {
                r / p.value
            } else {
                C64::new(0.0, 0.0)
            });
        }
        let n: f64 = dx.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        if n > 0.0 {
            dx.iter_mut().for_each(|z| *z /= n);
        }
        let (share, shape, lon) = shape_of(&y, speed, p.value);
        units.push(Unit {
            value: if osc {
                C64::new(p.value.re, p.value.im.abs())
            } else {
                p.value
            },
            weight,
            lon,
            share,
            shape,
            y,
            dx,
            residual: p.residual,
        });
        k += if osc && k + 1 < pairs.len() && pairs[k + 1].value == p.value.conj() {
            2
        } else {
            1
        };
    }
    let modes = classify(&units);
    Ok(ModeSet {
        modes,
        spectrum_12,
        a_flight: af,
        transform: t,
        heading_coupling,
    })
}

/// Labels in report order.
const KINDS: [ModeKind; 6] = [
    ModeKind::ShortPeriod,
    ModeKind::Phugoid,
    ModeKind::DutchRoll,
    ModeKind::RollSubsidence,
    ModeKind::Spiral,
    ModeKind::RollSpiral,
];

/// How well a unit's shape fits a label: the shares of the coordinates
/// that characterise it; a coordinate that two labels commonly share is
/// split between them (q and γ: short period / phugoid, which are then told
/// apart by α against V; r and μ: Dutch roll or roll / spiral).
fn fitness(u: &Unit, k: ModeKind) -> f64 {
    let s = &u.share;
    match k {
        ModeKind::ShortPeriod => s[Y_ALPHA] + 0.5 * (s[Y_Q] + s[Y_GAMMA]),
        ModeKind::Phugoid => s[Y_V] + 0.5 * (s[Y_Q] + s[Y_GAMMA]),
        ModeKind::DutchRoll => s[Y_BETA] + 0.5 * s[Y_R],
        ModeKind::RollSubsidence => s[Y_P] + 0.5 * s[Y_MU],
        ModeKind::Spiral => s[Y_CHI] + 0.5 * (s[Y_R] + s[Y_MU]),
        ModeKind::RollSpiral => 0.5 * (s[Y_P] + s[Y_MU] + s[Y_R] + s[Y_CHI]),
    }
}

/// Best-scoring assignment of units to labels (exhaustive backtracking).
struct Assign<'a> {
    units: &'a [Unit],
    /// Units per label (indices into `units`), same order as [`KINDS`].
    slots: [Vec<usize>; 6],
    best: Option<(f64, Vec<usize>)>,
    current: Vec<usize>,
}

impl Assign<'_> {
    fn admissible(&self, ui: usize, ki: usize) -> bool {
        let u = &self.units[ui];
        let pair = u.weight == 2;
        let slot = &self.slots[ki];
        let has_pair = slot.iter().any(|&j| self.units[j].weight == 2);
        let kind = KINDS[ki];
        let cap_ok = match kind {
            // One pair, or up to two reals (a pair split on the real axis).
            ModeKind::ShortPeriod | ModeKind::Phugoid | ModeKind::DutchRoll => {
                if pair {
                    slot.is_empty()
                } else {
                    !has_pair && slot.len() < 2
                }
            }
            ModeKind::RollSubsidence => !pair && slot.is_empty() && self.slots[5].is_empty(),
            ModeKind::Spiral => slot.is_empty() && self.slots[5].is_empty(),
            ModeKind::RollSpiral => {
                pair && slot.is_empty() && self.slots[3].is_empty() && self.slots[4].is_empty()
            }
        };
        if !cap_ok {
            return false;
        }
        // Speed order: short period faster than phugoid; spiral slower than
        // roll and Dutch roll.
        let sp = u.speed();
        let faster_than_all = |k: usize| self.slots[k].iter().all(|&j| sp > self.units[j].speed());
        let slower_than_all = |k: usize| self.slots[k].iter().all(|&j| sp < self.units[j].speed());
        match kind {
            ModeKind::ShortPeriod => faster_than_all(1),
            ModeKind::Phugoid => slower_than_all(0),
            ModeKind::DutchRoll => faster_than_all(4),
            ModeKind::RollSubsidence => faster_than_all(4),
            ModeKind::Spiral => slower_than_all(2) && slower_than_all(3),
            _ => true,
        }
    }

    fn search(&mut self, ui: usize, score: f64) {
        if ui == self.units.len() {
            let better = match &self.best {
                None => true,
                Some((b, _)) => score > *b + 1e-12,
            };
            if better {
                self.best = Some((score, self.current.clone()));
            }
            return;
        }
        for (ki, &kind) in KINDS.iter().enumerate() {
            if !self.admissible(ui, ki) {
                continue;
            }
            let u = &self.units[ui];
            let gain = fitness(u, kind) * u.weight as f64;
            self.slots[ki].push(ui);
            self.current.push(ki);
            self.search(ui + 1, score + gain);
            self.current.pop();
            self.slots[ki].pop();
        }
    }
}

/// Label every unit: the assignment maximising the total fitness, subject
/// to the label capacities and speed orders (see the module docs).
fn classify(units: &[Unit]) -> Vec<Mode> {
    let mut a = Assign {
        units,
        slots: Default::default(),
        best: None,
        current: Vec::new(),
    };
    if units.len() <= 12 {
        a.search(0, 0.0);
    }
    let labels: Vec<usize> = match a.best {
        Some((_, l)) => l,
        // Unusual dimension: each unit its best-fitting label.
        None => units
            .iter()
            .map(|u| {
                (0..KINDS.len())
                    .filter(|&k| u.weight == 2 || KINDS[k] != ModeKind::RollSpiral)
                    .max_by(|&i, &j| fitness(u, KINDS[i]).total_cmp(&fitness(u, KINDS[j])))
                    .unwrap_or(0)
            })
            .collect(),
    };
    let mut order: Vec<usize> = (0..units.len()).collect();
    order.sort_by(|&i, &j| {
        labels[i]
            .cmp(&labels[j])
            .then(units[j].speed().total_cmp(&units[i].speed()))
    });
    order
        .into_iter()
        .map(|i| Mode::new(KINDS[labels[i]], &units[i]))
        .collect()
}

impl ModeSet {
    /// The first mode of a kind.
    pub fn find(&self, kind: ModeKind) -> Option<&Mode> {
        self.modes.iter().find(|m| m.kind == kind)
    }

    /// The oscillatory Dutch roll, if identified.
    pub fn dutch_roll(&self) -> Option<&Mode> {
        self.modes
            .iter()
            .find(|m| m.kind == ModeKind::DutchRoll && m.oscillatory)
    }

    /// Every mode is stable (σ < 0).
    pub fn all_stable(&self) -> bool {
        self.modes.iter().all(|m| m.stable)
    }
}
