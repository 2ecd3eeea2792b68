//! The flight model: blade-element loads on the multibody airframe and the
//! exact equations of motion with prescribed wing morphing — one pure
//! right-hand side that the integrators, the trim residual and the
//! linearization all call.
//!
//! # Equations of motion
//! Newton–Euler on the composite system about the body-fixed reference point
//! S (see `docs/multibody.md`; equivalent to the paper's Lagrange
//! form, Eq. 2). For every body i with centre `p_i(t)` (from S, in B), B-frame
//! derivatives `ṗ_i, p̈_i`, central inertia `J_i(t)` and relative angular
//! velocity `u_i` (non-zero only for the wings):
//!
//! ```text
//! a_i = v̇ + ω×v + ω̇×p_i + ω×(ω×p_i) + 2 ω×ṗ_i + p̈_i
//! Σ m_i a_i = F,   Σ [p_i × m_i a_i + J_i (ω̇ + u̇_i + ω×u_i) + Ω_i × J_i Ω_i] = M_S
//! ```
//!
//! with `Ω_i = ω + u_i`. The unknowns `(v̇, ω̇)` enter linearly; eliminating
//! `v̇` leaves `I_cm ω̇ = R₂ − c × R₁`, `v̇ = R₁/m + c × ω̇` with `c` the
//! instantaneous centre of mass and `I_cm` the instantaneous inertia about it.
//! Centre-of-mass shift, inertia change and the morph-induced inertial loads
//! (the paper's f₀: the `ṗ, p̈, u, u̇` terms) are all included, exactly.
//! Kinematics: `ṙ_n = C_nb v`, `q̇ = ½ q ⊗ (0, ω)`.
//!
//! # Aerodynamics (the paper's §2.4, Eq. 3)
//! Each lifting surface is split into equal strips along its quarter-chord
//! line (midpoint rule). A station at `r_k` moves at `v_k = v + ω×r_k + ṙ_k`,
//! where `ṙ_k = u × (r_k − H)` is the morphing-induced velocity on a wing. The
//! spanwise component is dropped; the in-plane components give the effective
//! angle of attack `φ = atan2(v·n, v·c)` and airspeed `V`. Lift, drag and
//! pitching moment per unit span are `ρV²b C_L`, `ρV²b C_D`, `ρV²b² C_M`
//! (b = semichord) from the full-range section table (±180°), with the
//! elevator and rudder through [`crate::aero::FlapModel`]. The fuselage gets
//! cylinder cross-flow drag at stations along its axis plus axial drag.
//! Limits: quasisteady (no dynamic stall, no wake, no downwash, no
//! interference, no propeller slipstream), as in the paper.
//!
//! # Sign conventions of the controls
//! Thrust ≥ 0 along the thrust axis. Elevator positive = trailing edge down
//! (nose-down moment). Rudder positive = trailing edge towards the fin normal
//! (+y, right), which yaws the nose right. Deflections are clamped at the
//! surface's `limit_rad` (a mechanical stop).

use nalgebra::{Matrix3, SVector, Vector3, Vector4};

use super::frames::{air_angles, dcm_from_quat, euler_321, quat_derivative, quat_from_euler};
use super::kinematics::{hinge_b, wing_kinematics, Side, WingKinematics, WingMorph};
use crate::aero::{
    atan2_odd, FlapAt, FlapModel, FusedAt, FusedFlapTable, SectionCoeffs, SectionTable, XfoilPolars,
};
use crate::aircraft::{
    v3, AeroProfile, Aircraft, AircraftError, BodyInertia, ControlRole, FlapSectionData,
};
use std::sync::Arc;

mod margin;
mod state;
mod strips;
mod surfaces;

pub use margin::*;
pub use state::*;
use strips::*;
use surfaces::*;

/// A model the guidance and the flight loop fly: borrowed for a run that
/// owns its model on the stack (missions, maps, tests), or shared by an
/// [`Arc`] for one that must own it (the SITL vehicle, which outlives the
/// function that built it).
#[derive(Debug, Clone)]
pub enum ModelRef<'m> {
    /// Borrowed for `'m`.
    Borrowed(&'m Model),
    /// Shared ownership.
    Shared(Arc<Model>),
}

impl std::ops::Deref for ModelRef<'_> {
    type Target = Model;
    fn deref(&self) -> &Model {
        match self {
            ModelRef::Borrowed(m) => m,
            ModelRef::Shared(m) => m,
        }
    }
}

impl<'m> From<&'m Model> for ModelRef<'m> {
    fn from(m: &'m Model) -> Self {
        ModelRef::Borrowed(m)
    }
}

impl From<Arc<Model>> for ModelRef<'static> {
    fn from(m: Arc<Model>) -> Self {
        ModelRef::Shared(m)
    }
}

/// Receives the flow at every aerodynamic station (for diagnostics); the
/// unit type `()` ignores it and costs nothing.
pub trait StationSink {
    /// Station `k` of surface `surface` (0 left wing, 1 right wing, then the
    /// stabilizers in file order) sees effective angle of attack `alpha`
    /// (rad) at in-plane airspeed `speed` (m/s).
    fn station(&mut self, surface: usize, k: usize, alpha: f64, speed: f64);
}

impl StationSink for () {
    #[inline(always)]
    fn station(&mut self, _: usize, _: usize, _: f64, _: f64) {}
}

/// Flow at one station, as recorded by [`Model::station_flow`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationFlow {
    /// Surface index (0 left wing, 1 right wing, 2.. stabilizers).
    pub surface: usize,
    /// Station index from root (0) to tip (n − 1).
    pub station: usize,
    /// Effective angle of attack, rad.
    pub alpha: f64,
    /// In-plane airspeed, m/s.
    pub speed: f64,
}

impl StationSink for Vec<StationFlow> {
    fn station(&mut self, surface: usize, k: usize, alpha: f64, speed: f64) {
        self.push(StationFlow {
            surface,
            station: k,
            alpha,
            speed,
        });
    }
}

/// Total external load on the airframe, body axes, about S.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Loads {
    /// Force, N.
    pub force_b: Vector3<f64>,
    /// Moment about S, N m.
    pub moment_s_b: Vector3<f64>,
}

/// Which external loads act (all by default; tests switch them off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadSwitches {
    /// Aerodynamics (wings, stabilizers, fuselage).
    pub aero: bool,
    /// Gravity.
    pub gravity: bool,
    /// Thrust.
    pub thrust: bool,
}

impl Default for LoadSwitches {
    fn default() -> Self {
        Self {
            aero: true,
            gravity: true,
            thrust: true,
        }
    }
}

/// The compiled flight model of one aircraft: precomputed geometry, the
/// fixed-body mass aggregate and section tables. Immutable; cheap to share.
#[derive(Debug, Clone)]
pub struct Model {
    aircraft: Aircraft,
    /// Which loads act.
    pub switches: LoadSwitches,
    mass: f64,
    gravity: f64,
    fixed_mass: f64,
    fixed_first_moment: Vector3<f64>,
    fixed_inertia_s: Matrix3<f64>,
    wing_body: BodyInertia,
    hinges: [Vector3<f64>; 2],
    wing_station_r: Vec<f64>,
    wing_k_force: f64,
    wing_semichord: f64,
    /// Section moment length of the wings (see `strip_load_from_flow`).
    wing_moment_len: f64,
    wing_table: usize,
    surfaces: Vec<FixedSurface>,
    tables: Vec<SectionTable>,
    fus_stations_x: Vec<f64>,
    fus_k_cross: f64,
    fus_k_axial: f64,
    thrust_point: Vector3<f64>,
    thrust_axis: Vector3<f64>,
}

impl Model {
    /// Compile an aircraft definition into a model.
    pub fn new(aircraft: &Aircraft) -> Result<Self, AircraftError> {
        let ac = aircraft.clone();
        let mut tables: Vec<SectionTable> = Vec::new();
        let table_index = |tables: &mut Vec<SectionTable>,
                           name: &str,
                           field: &str|
         -> Result<usize, AircraftError> {
            if let Some(i) = tables.iter().position(|t| t.name() == name) {
                return Ok(i);
            }
            let t = SectionTable::by_name(name).map_err(|e| AircraftError::Invalid {
                path: ac.source.name().to_string(),
                field: field.into(),
                problem: e.to_string(),
            })?;
            tables.push(t);
            Ok(tables.len() - 1)
        };
        let rho = ac.air_density;
        let w = &ac.wing;
        // The fused profile's wing: the default NACA 0012 with XFOIL's cm.
        let wing_airfoil = match (ac.aero_profile, w.airfoil.as_str()) {
            (AeroProfile::Fused, "naca0012") => "naca0012_xfoil_cm",
            (_, name) => name,
        };
        let wing_table = table_index(&mut tables, wing_airfoil, "wing.airfoil")?;
        let ds_w = w.span / w.stations as f64;
        let wing_station_r = (0..w.stations).map(|k| (k as f64 + 0.5) * ds_w).collect();
        // Section moment per unit span = k_force·moment_len·V²·cm.
        let moment_factor = match ac.aero_profile {
            AeroProfile::Physical | AeroProfile::Fused => 2.0,
            AeroProfile::Paper => 1.0,
        };
        let mut surfaces = Vec::new();
        let mut fused = FusedCache::default();
        for (i, s) in ac.stabilizers.iter().enumerate() {
            let table = table_index(
                &mut tables,
                &s.airfoil,
                &format!("stabilizers[{i}].airfoil"),
            )?;
            let ds = s.span / s.stations as f64;
            let root = v3(s.root);
            let sd = v3(s.span_dir);
            let c = v3(s.chord_dir);
            let n = v3(s.normal);
            surfaces.push(FixedSurface {
                name: s.name.clone(),
                centre_b: root + 0.5 * s.span * sd,
                span_dir_b: sd,
                // From the centre outwards, so mirror-image stations are exact
                // mirror images.
                station_t: (0..s.stations)
                    .map(|k| {
                        let n = s.stations;
                        let inner = k.min(n - 1 - k) as f64;
                        let o = 0.5 - (inner + 0.5) / n as f64;
                        let o = if k < n - 1 - k { -o } else { o };
                        o * s.span
                    })
                    .collect(),
                k_force: rho * 0.5 * s.chord * ds,
                semichord: 0.5 * s.chord,
                moment_len: moment_factor * 0.5 * s.chord,
                chord_b: c,
                normal_b: n,
                moment_axis_b: n.cross(&c),
                table,
                flap: match s.control.as_ref() {
                    None => None,
                    Some(cs) => {
                        let analytic = FlapModel::new(&cs.flap);
                        let model = match (ac.aero_profile, cs.section_data) {
                            (AeroProfile::Paper, _) => {
                                SurfaceFlap::Analytic(FlapModel::whole_curve_shift(&cs.flap))
                            }
                            (AeroProfile::Physical, _)
                            | (AeroProfile::Fused, FlapSectionData::ThinAirfoil) => {
                                SurfaceFlap::Analytic(analytic)
                            }
                            (AeroProfile::Fused, FlapSectionData::Fused) => {
                                SurfaceFlap::Fused(fused_flap(
                                    &mut fused,
                                    &tables[table],
                                    ac.source.name(),
                                    &s.airfoil,
                                    &analytic,
                                    cs.polars.as_deref(),
                                    &if cs.polars.is_some() {
                                        format!("stabilizers[{i}].control.polars")
                                    } else {
                                        format!("stabilizers[{i}].control.section_data")
                                    },
                                )?)
                            }
                        };
                        Some((cs.role, model, cs.flap.limit_rad))
                    }
                },
            });
        }
        let fixed = ac.fixed_bodies();
        let fixed_mass: f64 = fixed.iter().map(|b| b.mass).sum();
        let fixed_first_moment: Vector3<f64> = fixed.iter().map(|b| b.mass * b.cg).sum();
        let mut fixed_inertia_s = Matrix3::zeros();
        for b in &fixed {
            fixed_inertia_s += b.inertia
                + b.mass * (Matrix3::identity() * b.cg.norm_squared() - b.cg * b.cg.transpose());
        }
        let f = &ac.fuselage;
        let dx = f.length / f.stations as f64;
        Ok(Self {
            switches: LoadSwitches::default(),
            mass: fixed_mass + 2.0 * w.mass,

            gravity: ac.gravity,
            fixed_mass,
            fixed_first_moment,
            fixed_inertia_s,
            wing_body: ac.wing_body(),
            hinges: [hinge_b(&ac, Side::Left), hinge_b(&ac, Side::Right)],
            wing_station_r,
            wing_k_force: rho * 0.5 * w.chord * ds_w,
            wing_semichord: 0.5 * w.chord,
            wing_table,
            surfaces,
            tables,
            fus_stations_x: (0..f.stations).map(|k| (k as f64 + 0.5) * dx).collect(),
            fus_k_cross: 0.5 * rho * f.cd_crossflow * 2.0 * f.radius * dx,
            // The paper computes the fuselage's cross-section drag only.
            fus_k_axial: match ac.aero_profile {
                AeroProfile::Physical => {
                    0.5 * rho * f.cd_axial * std::f64::consts::PI * f.radius * f.radius
                }
                AeroProfile::Fused => {
                    0.5 * rho * f.cd_axial_streamlined * std::f64::consts::PI * f.radius * f.radius
                }
                AeroProfile::Paper => 0.0,
            },
            wing_moment_len: moment_factor * 0.5 * w.chord,
            thrust_point: v3(ac.thrust.point),
            thrust_axis: v3(ac.thrust.axis),
            aircraft: ac,
        })
    }

    /// The aircraft definition.
    pub fn aircraft(&self) -> &Aircraft {
        &self.aircraft
    }

    /// Per surface (order of [`Self::surface_names`]), the shift of the
    /// stall-relevant angle under the deflections of `u`: an elevator or
    /// rudder moves the angle at which its surface stalls
    /// ([`FlapModel::stall_shift`]); 0 for the wings and plain surfaces. The
    /// stall-relevant (leading-edge-equivalent) angle of a station is its
    /// effective angle of attack plus this.
    pub fn stall_angle_shifts(&self, u: &Inputs) -> Vec<f64> {
        let mut v = vec![0.0; 2];
        v.extend(self.surfaces.iter().map(|s| match &s.flap {
            Some((role, flap, _)) => flap.stall_shift(match role {
                ControlRole::Elevator => u.elevator,
                ControlRole::Rudder => u.rudder,
            }),
            None => 0.0,
        }));
        v
    }

    /// Total mass, kg.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// The gravity that acts, m/s² (0 with gravity switched off).
    pub fn gravity(&self) -> f64 {
        if self.switches.gravity {
            self.gravity
        } else {
            0.0
        }
    }

    /// Names of the lifting surfaces in station-sink order.
    pub fn surface_names(&self) -> Vec<String> {
        let mut v = vec!["left_wing".to_string(), "right_wing".to_string()];
        v.extend(self.surfaces.iter().map(|s| s.name.clone()));
        v
    }

    /// Semichord of each lifting surface, same order, m.
    pub fn surface_semichords(&self) -> Vec<f64> {
        let mut v = vec![self.wing_semichord; 2];
        v.extend(self.surfaces.iter().map(|s| s.semichord));
        v
    }

    /// Number of stations of each lifting surface, same order.
    pub fn surface_station_counts(&self) -> Vec<usize> {
        let mut v = vec![self.wing_station_r.len(); 2];
        v.extend(self.surfaces.iter().map(|s| s.station_t.len()));
        v
    }

    /// Kinematics of both wings `[left, right]`.
    #[inline]
    pub fn wing_kinematics(&self, u: &Inputs) -> [WingKinematics; 2] {
        [
            wing_kinematics(Side::Left, &u.left, self.hinges[0], &self.wing_body),
            wing_kinematics(Side::Right, &u.right, self.hinges[1], &self.wing_body),
        ]
    }

    /// The right-hand side `ẋ = f(x, u)` in still air.
    #[inline]
    pub fn rhs(&self, x: &StateVec, u: &Inputs) -> StateVec {
        self.rhs_in(x, u, &AirMotion::STILL, &mut ())
    }

    /// The right-hand side in moving air `air` (wind, gusts, turbulence).
    #[inline]
    pub fn rhs_air(&self, x: &StateVec, u: &Inputs, air: &AirMotion) -> StateVec {
        self.rhs_in(x, u, air, &mut ())
    }

    /// The right-hand side in still air, reporting the flow at every
    /// station to `sink`.
    pub fn rhs_with<S: StationSink>(&self, x: &StateVec, u: &Inputs, sink: &mut S) -> StateVec {
        self.rhs_in(x, u, &AirMotion::STILL, sink)
    }

    /// The right-hand side in air `air`, reporting the flow at every
    /// station to `sink`.
    pub fn rhs_in<S: StationSink>(
        &self,
        x: &StateVec,
        u: &Inputs,
        air: &AirMotion,
        sink: &mut S,
    ) -> StateVec {
        let q = x.fixed_rows::<4>(QUAT).into_owned();
        let v = x.fixed_rows::<3>(VEL).into_owned();
        let w = x.fixed_rows::<3>(OMEGA).into_owned();
        let c_nb = dcm_from_quat(&q);
        let wings = self.wing_kinematics(u);
        let (vdot, wdot) = self.accelerations(&c_nb, &v, &w, u, air, &wings, sink);
        let mut dx = StateVec::zeros();
        dx.fixed_rows_mut::<3>(POS).copy_from(&(c_nb * v));
        dx.fixed_rows_mut::<4>(QUAT)
            .copy_from(&quat_derivative(&q, &w));
        dx.fixed_rows_mut::<3>(VEL).copy_from(&vdot);
        dx.fixed_rows_mut::<3>(OMEGA).copy_from(&wdot);
        dx
    }

    /// Body-frame accelerations `(v̇, ω̇)` from the Newton–Euler balance.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn accelerations<S: StationSink>(
        &self,
        c_nb: &Matrix3<f64>,
        v: &Vector3<f64>,
        w: &Vector3<f64>,
        u: &Inputs,
        air: &AirMotion,
        wings: &[WingKinematics; 2],
        sink: &mut S,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let loads = self.loads_with(c_nb, v, w, u, air, wings, sink);
        let m = self.mass;
        let mw = self.wing_body.mass;
        let wxv = w.cross(v);
        let sf = self.fixed_first_moment;
        // Each wing on its own, then the pair, then the fixed bodies: exact
        // lateral cancellation for mirror-image wing motion.
        let wing_terms = |k: &WingKinematics| {
            let p = k.cg_b;
            let i_w =
                k.inertia_b + mw * (Matrix3::identity() * p.norm_squared() - p * p.transpose());
            let b = wxv + w.cross(&w.cross(&p)) + 2.0 * w.cross(&k.cg_dot_b) + k.cg_ddot_b;
            let om = w + k.u_b;
            let mom = p.cross(&(mw * b))
                + k.inertia_b * (k.u_dot_b + w.cross(&k.u_b))
                + om.cross(&(k.inertia_b * om));
            (mw * p, i_w, mw * b, mom)
        };
        let (fl, il, bl, ml) = wing_terms(&wings[0]);
        let (fr, ir, br, mr) = wing_terms(&wings[1]);
        let first = sf + (fl + fr);
        let i_s = self.fixed_inertia_s + (il + ir);
        let sum_mb = self.fixed_mass * wxv + w.cross(&w.cross(&sf)) + (bl + br);
        let sum_mom = sf.cross(&wxv) + w.cross(&(self.fixed_inertia_s * w)) + (ml + mr);
        let c = first / m;
        let r1 = loads.force_b - sum_mb;
        let r2 = loads.moment_s_b - sum_mom;
        let i_cm = i_s - m * (Matrix3::identity() * c.norm_squared() - c * c.transpose());
        let rhs2 = r2 - c.cross(&r1);
        // I_cm is symmetric positive definite for any physical mass layout.
        let wdot = match i_cm.try_inverse() {
            Some(inv) => inv * rhs2,
            None => Vector3::repeat(f64::NAN),
        };
        let vdot = r1 / m + c.cross(&wdot);
        (vdot, wdot)
    }

    /// External loads (aerodynamic, gravity, thrust) at a state, still air.
    pub fn loads(&self, x: &StateVec, u: &Inputs) -> Loads {
        self.loads_air(x, u, &AirMotion::STILL)
    }

    /// External loads at a state in air `air`.
    pub fn loads_air(&self, x: &StateVec, u: &Inputs, air: &AirMotion) -> Loads {
        let q = x.fixed_rows::<4>(QUAT).into_owned();
        let v = x.fixed_rows::<3>(VEL).into_owned();
        let w = x.fixed_rows::<3>(OMEGA).into_owned();
        let wings = self.wing_kinematics(u);
        self.loads_with(&dcm_from_quat(&q), &v, &w, u, air, &wings, &mut ())
    }

    /// The flow at every aerodynamic station.
    pub fn station_flow(&self, x: &StateVec, u: &Inputs) -> Vec<StationFlow> {
        let mut rec = Vec::with_capacity(64);
        self.rhs_with(x, u, &mut rec);
        rec
    }

    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn loads_with<S: StationSink>(
        &self,
        c_nb: &Matrix3<f64>,
        v_in: &Vector3<f64>,
        w_in: &Vector3<f64>,
        u: &Inputs,
        air: &AirMotion,
        wings: &[WingKinematics; 2],
        sink: &mut S,
    ) -> Loads {
        let mut f = Vector3::zeros();
        let mut mo = Vector3::zeros();
        if self.switches.gravity {
            let g_b = c_nb.transpose() * Vector3::new(0.0, 0.0, self.gravity);
            let mw = self.wing_body.mass;
            let first = self.fixed_first_moment + mw * (wings[0].cg_b + wings[1].cg_b);
            f += self.mass * g_b;
            mo += first.cross(&g_b);
        }
        if self.switches.thrust {
            let t = u.thrust * self.thrust_axis;
            f += t;
            mo += self.thrust_point.cross(&t);
        }
        if !self.switches.aero {
            return Loads {
                force_b: f,
                moment_s_b: mo,
            };
        }
        // The aerodynamics sees the motion relative to the air: a uniform
        // wind shifts every station's velocity, rotational turbulence acts
        // as a rigid rotation of the air over the airframe.
        let (v_air, w_air);
        let (v, w) = if air.is_still() {
            (v_in, w_in)
        } else {
            v_air = v_in - c_nb.transpose() * air.wind_n;
            w_air = w_in - air.rot_b;
            (&v_air, &w_air)
        };
        // Fuselage: cross-flow drag per station, axial drag at the nose.
        for &xk in &self.fus_stations_x {
            let r = Vector3::new(xk, 0.0, 0.0);
            let vk = v + w.cross(&r);
            let vp = Vector3::new(0.0, vk.y, vk.z);
            let fk = -self.fus_k_cross * vp.norm() * vp;
            f += fk;
            mo += r.cross(&fk);
        }
        f.x -= self.fus_k_axial * v.x.abs() * v.x;
        // Wings, with morphing-induced station velocities. Each wing is
        // summed on its own and the two are added last, so that mirror-image
        // wings in mirror-image flow cancel exactly in the lateral axes.
        //
        // Along a straight strip line every station velocity is affine in the
        // station coordinate: at r = H + s·ŝ, v_k = (v + ω×H) + s·(ω×ŝ + u×ŝ),
        // so its chordwise and normal components are two scalars each, and
        // the strip forces f = f_c·ĉ + f_n·n̂ sum to
        //   F = (Σ f_c) ĉ + (Σ f_n) n̂,
        //   M = H × F + ŝ × ((Σ s f_c) ĉ + (Σ s f_n) n̂) + (Σ m) (n̂ × ĉ).
        let wt = &self.tables[self.wing_table];
        let mut per_wing = [(Vector3::zeros(), Vector3::zeros()); 2];
        for (si, k) in wings.iter().enumerate() {
            let (c, n) = (&k.chord_b, &k.normal_b);
            let base = v + w.cross(&k.hinge_b);
            let slope = w.cross(&k.span_b) + k.u_b.cross(&k.span_b);
            let (bc, bn) = (base.dot(c), base.dot(n));
            let (sc, sn) = (slope.dot(c), slope.dot(n));
            let mut acc = StripSums::default();
            // In chunks: first the flow angles of a chunk of strips (no
            // dependencies between them: the divisions, square roots and
            // polynomials overlap), then their table lookups and loads.
            const CHUNK: usize = 8;
            for (ci, chunk) in self.wing_station_r.chunks(CHUNK).enumerate() {
                let mut flow = [(0.0, 0.0, 0.0, 0.0, 0.0); CHUNK];
                for (fl, &s) in flow.iter_mut().zip(chunk) {
                    *fl = strip_flow(bc + s * sc, bn + s * sn);
                }
                for (jj, (fl, &s)) in flow.iter().zip(chunk).enumerate() {
                    let st = strip_load_from_flow(
                        *fl,
                        self.wing_k_force,
                        self.wing_moment_len,
                        |a| wt.coeffs(a),
                        |a, sp| sink.station(si, ci * CHUNK + jj, a, sp),
                    );
                    acc.add(s, &st);
                }
            }
            per_wing[si] = acc.loads(&k.hinge_b, &k.span_b, c, n, &n.cross(c));
        }
        f += per_wing[0].0 + per_wing[1].0;
        mo += per_wing[0].1 + per_wing[1].1;
        // Stabilizers: stations summed in pairs from both ends, so a surface
        // symmetric about the x–z plane contributes no lateral rounding.
        for (i, s) in self.surfaces.iter().enumerate() {
            let t = &self.tables[s.table];
            let flap = s.flap.as_ref().map(|(role, flap, lim)| {
                flap.at(match role {
                    ControlRole::Elevator => u.elevator,
                    ControlRole::Rudder => u.rudder,
                }
                .clamp(-lim, *lim))
            });
            let (c, n) = (&s.chord_b, &s.normal_b);
            let base = v + w.cross(&s.centre_b);
            let slope = w.cross(&s.span_dir_b);
            let (bc, bn) = (base.dot(c), base.dot(n));
            let (sc, sn) = (slope.dot(c), slope.dot(n));
            let acc = match &flap {
                Some(SurfaceFlapAt::Analytic(fa)) => {
                    surface_strips(s, 2 + i, bc, bn, sc, sn, |a| fa.coeffs(t, a), sink)
                }
                Some(SurfaceFlapAt::Fused(fu)) => {
                    surface_strips(s, 2 + i, bc, bn, sc, sn, |a| fu.coeffs(a), sink)
                }
                None => surface_strips(s, 2 + i, bc, bn, sc, sn, |a| t.coeffs(a), sink),
            };
            let (fs, ms) = acc.loads(&s.centre_b, &s.span_dir_b, c, n, &s.moment_axis_b);
            f += fs;
            mo += ms;
        }
        Loads {
            force_b: f,
            moment_s_b: mo,
        }
    }

    /// Total linear momentum (NED), angular momentum about the system centre
    /// of mass (NED) and the centre-of-mass position (NED) — the invariants of
    /// force-free motion.
    pub fn momentum(&self, x: &StateVec, u: &Inputs) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let s = State::from_vec(x);
        let c_nb = dcm_from_quat(&s.quat);
        let (v, w) = (s.v_b, s.w_b);
        let wings = self.wing_kinematics(u);
        let mw = self.wing_body.mass;
        let sf = self.fixed_first_moment;
        let mut first = sf;
        let mut p = self.fixed_mass * v + w.cross(&sf);
        let mut h_s = sf.cross(&v) + self.fixed_inertia_s * w;
        for k in &wings {
            let vel = v + w.cross(&k.cg_b) + k.cg_dot_b;
            first += mw * k.cg_b;
            p += mw * vel;
            h_s += mw * k.cg_b.cross(&vel) + k.inertia_b * (w + k.u_b);
        }
        let c = first / self.mass;
        let h_cm = h_s - c.cross(&p);
        (c_nb * p, c_nb * h_cm, s.pos_n + c_nb * c)
    }

    /// Instantaneous centre of mass in body axes for the given morph.
    pub fn cg_b(&self, u: &Inputs) -> Vector3<f64> {
        let wings = self.wing_kinematics(u);
        (self.fixed_first_moment + self.wing_body.mass * (wings[0].cg_b + wings[1].cg_b))
            / self.mass
    }
}
