//! The airframe as data: a serde/TOML aircraft definition, the paper's
//! case-study UAV as the compiled-in default, and mass properties.
//!
//! # Frames and conventions
//! Body axes B are forward-right-down with origin at the reference point S,
//! the rearmost point of the fuselage (Pons & Cirak §2.3). Every position in
//! the file is in B, in metres, with the wings at zero morph.
//!
//! # Wings and the morph rotation order
//! The file describes the **right** wing; the left wing is its mirror image
//! in the x–z plane. Each wing rotates about its root hinge H (on the root
//! quarter-chord) through three angles, *sweep* Λ, *dihedral* Γ and
//! *incidence* i, applied as intrinsic rotations in the order
//! **Z (sweep) → X (dihedral) → Y (incidence)**:
//!
//! `R_bw = Rz(±Λ) · Rx(∓Γ) · Ry(i)` (upper signs right wing, lower left),
//!
//! so that for both wings positive sweep moves the tip aft, positive dihedral
//! moves the tip up and positive incidence moves the leading edge up; equal
//! values on both wings mean a symmetric shape. Incidence is applied last, so
//! it is always a twist about the wing's own (swept, raised) span axis. The
//! wing is a rectangular planform of constant chord whose quarter-chord line
//! runs along the wing-frame y axis; its mass is a solid elliptic cylinder
//! (semi-axes c/2 and t/2) centred at mid-chord and mid-span.
//!
//! # Stabilizers
//! Fixed lifting surfaces, each with an optional full-span trailing-edge
//! control (elevator or rudder). Each has a chord direction `chord_dir`
//! (leading edge side), a section normal `normal` (the side towards which the
//! surface's angle of attack is positive: down for a horizontal tail, right for
//! a vertical fin), and a span direction along which its quarter-chord line
//! runs from `root`. Mass is a thin rectangular plate centred at mid-chord.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::aero::FlapConfig;

pub mod exact;
pub mod geometry;

/// Errors reading or checking an aircraft definition.
#[derive(Debug, thiserror::Error)]
pub enum AircraftError {
    /// The file could not be read.
    #[error("cannot read aircraft file {path}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML did not parse or did not match the schema.
    #[error("aircraft file {path}: {message}")]
    Parse {
        /// The file (or `<built-in>`).
        path: String,
        /// What the TOML parser reported, with the field.
        message: String,
    },
    /// A value is out of its physical range.
    #[error("aircraft {path}: field `{field}`: {problem}")]
    Invalid {
        /// The file (or `<built-in>`).
        path: String,
        /// Dotted field name.
        field: String,
        /// The problem.
        problem: String,
    },
}

/// Which role a control surface plays (which command drives it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlRole {
    /// Driven by the elevator command (positive = trailing edge down).
    Elevator,
    /// Driven by the rudder command (positive = trailing edge towards the
    /// fin's normal, i.e. to the right for a fin with normal +y).
    Rudder,
}

/// A full-span plain trailing-edge control on a stabilizer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlSurfaceDef {
    /// Which command drives it.
    pub role: ControlRole,
    /// Flap geometry and deflection limit.
    #[serde(flatten)]
    pub flap: FlapConfig,
    /// Section data of the flapped surface under the `fused` profile
    /// (`physical` uses the thin-airfoil model, `paper` shifts the whole
    /// curve).
    #[serde(default)]
    pub section_data: FlapSectionData,
    /// XFOIL polars of the flapped section for `section_data = "fused"`, in
    /// the format `scripts/xfoil_sections.py` writes (a CSV; relative to
    /// the aircraft file's folder when read from a file). Default: the
    /// compiled-in NACA 0012 polars (cf/c 0.4, Re 2.5 × 10⁵, free
    /// transition, `src/aero/data/naca0012_flap40_re250k_xfoil.csv`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polars: Option<std::path::PathBuf>,
}

/// Where a flapped surface's section coefficients come from under the
/// `fused` aero profile.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlapSectionData {
    /// The fused table (XFOIL attached flow, plate post-stall:
    /// [`crate::aero::fused`]); needs polars for the flap's chord ratio
    /// (compiled in: NACA 0012, cf/c 0.4).
    #[default]
    Fused,
    /// The analytic thin-airfoil plain-flap model on the section table
    /// ([`crate::aero::flap`]), for any chord ratio.
    ThinAirfoil,
}

/// The fuselage: an isotropic solid cylinder along the body x axis from S
/// forward, with cylinder drag only (no lift).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FuselageDef {
    /// Length, m (S is its rear end; the nose is at x = length).
    pub length: f64,
    /// Radius, m.
    pub radius: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Cross-flow drag coefficient of the circular cylinder, on the
    /// projected area 2·r per unit length (subcritical cylinder ≈ 1.2).
    pub cd_crossflow: f64,
    /// Axial drag coefficient on the frontal area π r² (blunt-nosed body).
    pub cd_axial: f64,
    /// Axial drag coefficient on π r² of the `fused` profile: the body as
    /// drawn, a rounded nose and tail cone (default 0.08, Hoerner's
    /// streamline-body formula; see the default aircraft file).
    #[serde(default = "default_cd_axial_streamlined")]
    pub cd_axial_streamlined: f64,
    /// Number of cross-flow drag stations along the length.
    pub stations: usize,
}

/// A point mass used to balance the aircraft.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointMassDef {
    /// Mass, kg.
    pub mass: f64,
    /// Position in body axes, m.
    #[serde(deserialize_with = "crate::aircraft::exact::array")]
    pub position: [f64; 3],
}

/// Limits of the morph angles of a wing, rad (applied symmetrically to both
/// wings).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MorphLimits {
    /// Sweep range [min, max], rad.
    #[serde(deserialize_with = "crate::aircraft::exact::array")]
    pub sweep: [f64; 2],
    /// Dihedral range [min, max], rad.
    #[serde(deserialize_with = "crate::aircraft::exact::array")]
    pub dihedral: [f64; 2],
    /// Incidence range [min, max], rad.
    #[serde(deserialize_with = "crate::aircraft::exact::array")]
    pub incidence: [f64; 2],
}

/// The right wing (the left one is its mirror image).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WingDef {
    /// Root hinge H (on the root quarter-chord), body axes, m.
    #[serde(deserialize_with = "crate::aircraft::exact::array")]
    pub hinge: [f64; 3],
    /// Panel span from root to tip, m.
    pub span: f64,
    /// Chord, m (constant).
    pub chord: f64,
    /// Thickness-to-chord ratio, for the elliptic-section inertia.
    pub thickness_ratio: f64,
    /// Mass of one wing, kg.
    pub mass: f64,
    /// Section table name (see `aero::SectionTable::by_name`).
    pub airfoil: String,
    /// Number of blade-element stations per wing.
    pub stations: usize,
    /// Morph angle limits.
    pub limits: MorphLimits,
}

/// A fixed lifting surface (stabilizer).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilizerDef {
    /// Name used in outputs (e.g. `hs`, `vs`).
    pub name: String,
    /// Start of the quarter-chord line, body axes, m.
    #[serde(deserialize_with = "crate::aircraft::exact::array")]
    pub root: [f64; 3],
    /// Unit direction of the quarter-chord line from root to tip.
    #[serde(deserialize_with = "crate::aircraft::exact::array")]
    pub span_dir: [f64; 3],
    /// Unit chord direction, towards the leading edge.
    #[serde(
        default = "default_chord_dir",
        deserialize_with = "crate::aircraft::exact::array"
    )]
    pub chord_dir: [f64; 3],
    /// Unit section normal: positive angle of attack is flow towards it.
    #[serde(deserialize_with = "crate::aircraft::exact::array")]
    pub normal: [f64; 3],
    /// Span along `span_dir`, m.
    pub span: f64,
    /// Chord, m.
    pub chord: f64,
    /// Mass, kg (thin plate).
    pub mass: f64,
    /// Section table name.
    pub airfoil: String,
    /// Number of blade-element stations.
    pub stations: usize,
    /// Optional full-span control surface.
    #[serde(default)]
    pub control: Option<ControlSurfaceDef>,
}

fn default_chord_dir() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}

/// Propulsion: thrust of commanded magnitude along a fixed axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrustDef {
    /// Point of action, body axes, m.
    #[serde(deserialize_with = "crate::aircraft::exact::array")]
    pub point: [f64; 3],
    /// Unit thrust direction, body axes.
    #[serde(deserialize_with = "crate::aircraft::exact::array")]
    pub axis: [f64; 3],
    /// Thrust range [min, max], N (the trim solver's bounds).
    #[serde(deserialize_with = "crate::aircraft::exact::array")]
    pub limits: [f64; 2],
}

/// A whole aircraft definition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aircraft {
    /// Human-readable name.
    pub name: String,
    /// Air density, kg/m³ (constant).
    pub air_density: f64,
    /// Gravitational acceleration, m/s².
    pub gravity: f64,
    /// Which modelling choices the aerodynamics make (default
    /// `physical`): see [`AeroProfile`].
    #[serde(default)]
    pub aero_profile: AeroProfile,
    /// Fuselage.
    pub fuselage: FuselageDef,
    /// Balancing point mass.
    pub balance_mass: PointMassDef,
    /// The right wing (mirrored for the left).
    pub wing: WingDef,
    /// Fixed lifting surfaces.
    pub stabilizers: Vec<StabilizerDef>,
    /// Propulsion.
    pub thrust: ThrustDef,
    /// Where the definition was read from (not part of it).
    #[serde(skip)]
    pub source: Source,
}

/// Where an aircraft definition was read from (its file, or `<built-in>`),
/// for the errors found after loading it (the model's fused tables). Not
/// part of the definition: neither read nor written, and any two compare
/// equal.
#[derive(Debug, Clone, Default)]
pub struct Source(pub Option<String>);

impl Source {
    /// The file's name, or `<built-in>` when none was given.
    pub fn name(&self) -> &str {
        self.0.as_deref().unwrap_or("<built-in>")
    }
}

impl PartialEq for Source {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The aerodynamic modelling choices, as a set.
///
/// - `physical` (default): the section moment ½ρV²c²·cm per unit span, the
///   plain-flap model of [`crate::aero::FlapModel`] (the deflection moves the
///   stall through its leading-edge part only), fuselage cross-flow *and*
///   axial drag.
/// - `paper`: Pons & Cirak's model as written: Eq. 3's moment ρV²b²·C_M with
///   b the semichord (half of the standard value), a control deflection as a
///   shift of the whole section curve by the flap's effective angle τ·δₑ,
///   stall included (§4: the tail keeps its lift up to the elevator limit),
///   and the fuselage's cross-section drag only (§2.4).
/// - `fused`: the data-fusion section model, staged beside `physical`
///   until the closed loop is re-validated on it (README "Aero profiles"):
///   standard moments; elevator and rudder from the fused XFOIL/plate
///   tables ([`crate::aero::fused`], unless a control says
///   `section_data = "thin_airfoil"`); the wings' NACA 0012 cm from XFOIL
///   in the attached range (table `naca0012_xfoil_cm`); the fuselage's
///   axial drag by `cd_axial_streamlined` (Hoerner's streamline body).
///
/// The mass, geometry, tables and everything else are the same: a user can
/// see which choice makes which difference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AeroProfile {
    /// Standard section moments, the plain-flap model, axial body drag.
    #[default]
    Physical,
    /// The paper's equations as written.
    Paper,
    /// The data-fusion section model (XFOIL attached flow).
    Fused,
}

impl AeroProfile {
    /// The profile's name as in the aircraft file.
    pub fn name(self) -> &'static str {
        match self {
            Self::Physical => "physical",
            Self::Paper => "paper",
            Self::Fused => "fused",
        }
    }
}

impl std::str::FromStr for AeroProfile {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "physical" => Ok(Self::Physical),
            "paper" => Ok(Self::Paper),
            "fused" => Ok(Self::Fused),
            other => Err(format!(
                "unknown aero profile `{other}`: expected `physical`, `paper` or `fused`"
            )),
        }
    }
}

fn default_cd_axial_streamlined() -> f64 {
    0.08
}

/// Largest mass of any one body of an aircraft definition, kg (a
/// generous bound: 1e30 kg made every trim fail to converge).
pub const MAX_MASS: f64 = 1e4;

/// Most blade-element stations of one surface.
pub const MAX_STATIONS: usize = 1000;

/// Largest wing thickness-to-chord ratio.
pub const MAX_THICKNESS_RATIO: f64 = 0.5;

/// The case-study UAV of Pons & Cirak Table 1, as TOML (compiled in).
pub const DEFAULT_AIRCRAFT_TOML: &str = include_str!("default_aircraft.toml");

/// Mass properties of the whole aircraft in one morph configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Total mass, kg.
    pub mass: f64,
    /// Centre of mass in body axes, m.
    pub cg_b: Vector3<f64>,
    /// Inertia tensor about the centre of mass, body axes, kg m².
    pub inertia_cg_b: Matrix3<f64>,
}

/// Central inertia and placement of one rigid body of the airframe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyInertia {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass, body axes (for a wing: in the wing frame, from H).
    pub cg: Vector3<f64>,
    /// Central inertia (for a wing: in the wing frame), kg m².
    pub inertia: Matrix3<f64>,
}

pub(crate) fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl Default for Aircraft {
    fn default() -> Self {
        // The built-in definition is checked by a unit test; failing here
        // would be a build defect, not user input.
        Self::from_toml_str(DEFAULT_AIRCRAFT_TOML, "<built-in>")
            .expect("built-in aircraft definition is valid")
    }
}

impl Aircraft {
    /// The deflection limit (±, rad) of the control surface with this role
    /// Wingspan at zero morph, tip to tip, m (`2·(hinge y + panel span)`).
    pub fn wingspan(&self) -> f64 {
        2.0 * (self.wing.hinge[1].abs() + self.wing.span)
    }

    /// (0 when the airframe has none).
    pub fn surface_limit(&self, role: ControlRole) -> f64 {
        self.stabilizers
            .iter()
            .filter_map(|s| s.control.as_ref())
            .find(|c| c.role == role)
            .map(|c| c.flap.limit_rad)
            .unwrap_or(0.0)
    }

    /// Parse and validate a TOML definition; `path` names it in errors.
    /// File names in it (a control's `polars`) are taken as given (relative
    /// to the working directory).
    pub fn from_toml_str(text: &str, path: &str) -> Result<Self, AircraftError> {
        Self::from_toml_str_in(text, path, None)
    }

    fn from_toml_str_in(
        text: &str,
        path: &str,
        folder: Option<&Path>,
    ) -> Result<Self, AircraftError> {
        let mut ac: Aircraft = toml::from_str(text).map_err(|e| AircraftError::Parse {
            path: path.to_string(),
            message: e.to_string(),
        })?;
        if let Some(dir) = folder {
            for s in &mut ac.stabilizers {
                if let Some(p) = s.control.as_mut().and_then(|c| c.polars.as_mut()) {
                    if p.is_relative() {
                        *p = dir.join(&*p);
                    }
                }
            }
        }
        ac.validate(path)?;
        ac.source = Source(Some(path.to_string()));
        Ok(ac)
    }

    /// Read, parse and validate a TOML file; a control's `polars` file is
    /// relative to the file's folder.
    pub fn from_file(path: &Path) -> Result<Self, AircraftError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| AircraftError::Io {
            path: p.clone(),
            source,
        })?;
        Self::from_toml_str_in(&text, &p, path.parent())
    }

    /// The definition as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    fn validate(&self, path: &str) -> Result<(), AircraftError> {
        let bad = |field: &str, problem: String| AircraftError::Invalid {
            path: path.to_string(),
            field: field.to_string(),
            problem,
        };
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(field, format!("must be a positive number, got {v}")))
            }
        };
        let unit = |field: &str, v: [f64; 3]| {
            let n = v3(v).norm();
            if (n - 1.0).abs() < 1e-6 {
                Ok(())
            } else {
                Err(bad(field, format!("must be a unit vector, has norm {n}")))
            }
        };
        positive("air_density", self.air_density)?;
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return Err(bad("gravity", format!("must be ≥ 0, got {}", self.gravity)));
        }
        positive("fuselage.length", self.fuselage.length)?;
        positive("fuselage.radius", self.fuselage.radius)?;
        // A mass in (0, MAX_MASS] kg (`zero`: 0 allowed too).
        let mass = |field: &str, v: f64, zero: bool| {
            let lo_ok = if zero { v >= 0.0 } else { v > 0.0 };
            if v.is_finite() && lo_ok && v <= MAX_MASS {
                Ok(())
            } else {
                let lo = if zero { "[0" } else { "(0" };
                Err(bad(
                    field,
                    format!("must be a mass in {lo}, {MAX_MASS:e}] kg, got {v:?}"),
                ))
            }
        };
        // Blade-element stations per surface: the loads cost grows with
        // them (1e8 hung the model's set-up).
        let stations = |field: &str, n: usize| {
            if (1..=MAX_STATIONS).contains(&n) {
                Ok(())
            } else {
                Err(bad(
                    field,
                    format!("must be 1 to {MAX_STATIONS} stations, got {n}"),
                ))
            }
        };
        mass("fuselage.mass", self.fuselage.mass, false)?;
        stations("fuselage.stations", self.fuselage.stations)?;
        mass("balance_mass.mass", self.balance_mass.mass, true)?;
        let w = &self.wing;
        positive("wing.span", w.span)?;
        positive("wing.chord", w.chord)?;
        if !(w.thickness_ratio > 0.0 && w.thickness_ratio <= MAX_THICKNESS_RATIO) {
            return Err(bad(
                "wing.thickness_ratio",
                format!(
                    "must be in (0, {MAX_THICKNESS_RATIO}], got {}",
                    w.thickness_ratio
                ),
            ));
        }
        mass("wing.mass", w.mass, false)?;
        stations("wing.stations", w.stations)?;
        for (name, r) in [
            ("wing.limits.sweep", w.limits.sweep),
            ("wing.limits.dihedral", w.limits.dihedral),
            ("wing.limits.incidence", w.limits.incidence),
        ] {
            if !(r[0] < r[1] && r[0].is_finite() && r[1].is_finite()) {
                return Err(bad(name, format!("needs min < max, got {r:?}")));
            }
        }
        crate::aero::SectionTable::by_name(&w.airfoil)
            .map_err(|e| bad("wing.airfoil", e.to_string()))?;
        for (k, s) in self.stabilizers.iter().enumerate() {
            let f = |x: &str| format!("stabilizers[{k}].{x}");
            positive(&f("span"), s.span)?;
            positive(&f("chord"), s.chord)?;
            mass(&f("mass"), s.mass, true)?;
            unit(&f("span_dir"), s.span_dir)?;
            unit(&f("chord_dir"), s.chord_dir)?;
            unit(&f("normal"), s.normal)?;
            let d = v3(s.span_dir).dot(&v3(s.chord_dir)).abs()
                + v3(s.span_dir).dot(&v3(s.normal)).abs()
                + v3(s.chord_dir).dot(&v3(s.normal)).abs();
            if d > 1e-6 {
                return Err(bad(
                    &f("normal"),
                    "span_dir, chord_dir and normal must be mutually perpendicular".into(),
                ));
            }
            stations(&f("stations"), s.stations)?;
            crate::aero::SectionTable::by_name(&s.airfoil)
                .map_err(|e| bad(&f("airfoil"), e.to_string()))?;
            if let Some(c) = &s.control {
                if !(c.flap.chord_ratio > 0.0 && c.flap.chord_ratio < 1.0) {
                    return Err(bad(&f("control.chord_ratio"), "must be in (0, 1)".into()));
                }
                // The flap model's range (FlapConfig::validate; it clamps
                // past it, and a surface would fly past its own limit).
                if !(c.flap.limit_rad > 0.0 && c.flap.limit_rad <= 1.0) {
                    return Err(bad(
                        &f("control.limit_rad"),
                        format!(
                            "must be in (0, 1] rad (the flap model's range), got {}",
                            c.flap.limit_rad
                        ),
                    ));
                }
                if let Some(file) = &c.polars {
                    if c.section_data != FlapSectionData::Fused {
                        return Err(bad(
                            &f("control.polars"),
                            "polars are read with section_data = \"fused\" only".into(),
                        ));
                    }
                    crate::aero::XfoilPolars::from_file(file)
                        .map_err(|e| bad(&f("control.polars"), e.to_string()))?;
                }
            }
        }
        unit("thrust.axis", self.thrust.axis)?;
        let [t0, t1] = self.thrust.limits;
        if !(t0.is_finite() && t1.is_finite() && t0 <= t1) {
            return Err(bad("thrust.limits", "needs min ≤ max".into()));
        }
        Ok(())
    }

    /// Central inertia of one wing in its own frame (from H).
    pub fn wing_body(&self) -> BodyInertia {
        let w = &self.wing;
        let a = 0.5 * w.chord;
        let b = 0.5 * w.chord * w.thickness_ratio;
        let l = w.span;
        let m = w.mass;
        // Solid elliptic cylinder, axis along wing-frame y.
        let i_span = m * (a * a + b * b) / 4.0;
        let i_x = m * (b * b / 4.0 + l * l / 12.0);
        let i_z = m * (a * a / 4.0 + l * l / 12.0);
        BodyInertia {
            mass: m,
            // Mid-chord (quarter chord aft of the hinge line), mid-span.
            cg: Vector3::new(-0.25 * w.chord, 0.5 * l, 0.0),
            inertia: Matrix3::from_diagonal(&Vector3::new(i_x, i_span, i_z)),
        }
    }

    /// The bodies fixed to the fuselage (fuselage, balance mass,
    /// stabilizers), each with its centre and central inertia in B.
    pub fn fixed_bodies(&self) -> Vec<BodyInertia> {
        let f = &self.fuselage;
        let (m, r, l) = (f.mass, f.radius, f.length);
        let mut out = vec![
            BodyInertia {
                mass: m,
                cg: Vector3::new(0.5 * l, 0.0, 0.0),
                inertia: Matrix3::from_diagonal(&Vector3::new(
                    0.5 * m * r * r,
                    m * (3.0 * r * r + l * l) / 12.0,
                    m * (3.0 * r * r + l * l) / 12.0,
                )),
            },
            BodyInertia {
                mass: self.balance_mass.mass,
                cg: v3(self.balance_mass.position),
                inertia: Matrix3::zeros(),
            },
        ];
        for s in &self.stabilizers {
            let sd = v3(s.span_dir);
            let cd = v3(s.chord_dir);
            let nd = v3(s.normal);
            let cg = v3(s.root) + 0.5 * s.span * sd - 0.25 * s.chord * cd;
            let (b, c, m) = (s.span, s.chord, s.mass);
            // Thin plate: principal axes span, chord, normal.
            let inertia = (m * c * c / 12.0) * sd * sd.transpose()
                + (m * b * b / 12.0) * cd * cd.transpose()
                + (m * (b * b + c * c) / 12.0) * nd * nd.transpose();
            out.push(BodyInertia {
                mass: m,
                cg,
                inertia,
            });
        }
        out
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.fixed_bodies().iter().map(|b| b.mass).sum::<f64>() + 2.0 * self.wing.mass
    }

    /// Mass properties with both wings at the given morph angles
    /// `[sweep, dihedral, incidence]` (left, right). Computed directly from
    /// the bodies; the dynamics uses its own aggregation, so this doubles as
    /// an independent check of it.
    pub fn mass_properties(&self, left: [f64; 3], right: [f64; 3]) -> MassProperties {
        let mut bodies = self.fixed_bodies();
        let wb = self.wing_body();
        for (side, ang) in [(geometry::Side::Left, left), (geometry::Side::Right, right)] {
            let r = geometry::wing_rotation(side, ang);
            let h = geometry::hinge_b(self, side);
            let cg_w = side.mirror(wb.cg);
            bodies.push(BodyInertia {
                mass: wb.mass,
                cg: h + r * cg_w,
                inertia: r * wb.inertia * r.transpose(),
            });
        }
        let mass: f64 = bodies.iter().map(|b| b.mass).sum();
        let cg = bodies.iter().map(|b| b.mass * b.cg).sum::<Vector3<f64>>() / mass;
        let mut inertia = Matrix3::zeros();
        for b in &bodies {
            let d = b.cg - cg;
            inertia +=
                b.inertia + b.mass * (Matrix3::identity() * d.norm_squared() - d * d.transpose());
        }
        MassProperties {
            mass,
            cg_b: cg,
            inertia_cg_b: inertia,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_parses_and_weighs_eight_kilograms() {
        let ac = Aircraft::default();
        assert!((ac.total_mass() - 8.0).abs() < 1e-12, "{}", ac.total_mass());
        let mp = ac.mass_properties([0.0; 3], [0.0; 3]);
        assert!((mp.mass - 8.0).abs() < 1e-12);
        // Symmetric aircraft: CG on the plane of symmetry, no Ixy/Iyz.
        assert!(mp.cg_b.y.abs() < 1e-12);
        assert!(mp.inertia_cg_b[(0, 1)].abs() < 1e-12 && mp.inertia_cg_b[(1, 2)].abs() < 1e-12);
        // Inertia positive definite and satisfies the triangle inequality.
        let e = mp.inertia_cg_b.symmetric_eigenvalues();
        for i in 0..3 {
            assert!(e[i] > 0.0);
            assert!(e[i] <= e[(i + 1) % 3] + e[(i + 2) % 3] + 1e-12);
        }
    }

    #[test]
    fn round_trips_through_toml() {
        let ac = Aircraft::default();
        let back = Aircraft::from_toml_str(&ac.to_toml(), "rt").unwrap();
        assert_eq!(ac, back);
    }

    #[test]
    fn unknown_field_is_an_error_naming_it() {
        let text = DEFAULT_AIRCRAFT_TOML.replace("air_density", "air_densty");
        let e = Aircraft::from_toml_str(&text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml") && e.contains("air_densty"), "{e}");
    }

    #[test]
    fn invalid_value_names_the_field() {
        let text = DEFAULT_AIRCRAFT_TOML.replacen("chord = 0.15", "chord = -0.15", 1);
        let e = Aircraft::from_toml_str(&text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("wing.chord"), "{e}");
    }

    #[test]
    fn sweeping_both_wings_moves_the_cg_aft_and_keeps_symmetry() {
        let ac = Aircraft::default();
        let a = ac.mass_properties([0.0; 3], [0.0; 3]);
        let b = ac.mass_properties([0.5, 0.0, 0.0], [0.5, 0.0, 0.0]);
        assert!(b.cg_b.x < a.cg_b.x - 0.01);
        assert!(b.cg_b.y.abs() < 1e-12);
        // One wing raised: CG moves up (negative z) and, as that wing tip
        // swings inboard, towards the other side.
        let c = ac.mass_properties([0.0; 3], [0.0, 0.5, 0.0]);
        assert!(c.cg_b.z < -0.01 && c.cg_b.y < 0.0);
    }

    /// The balance mass is placed for a static margin of about 10 % of the
    /// wing chord (README, "The airframe"); moving it must move the margin.
    #[test]
    fn default_static_margin_is_about_ten_percent() {
        let ac = Aircraft::default();
        let sm = crate::dynamics::Model::new(&ac)
            .unwrap()
            .static_margin(25.0);
        assert!(
            (sm.margin - 0.10).abs() < 0.005,
            "static margin {}",
            sm.margin
        );
        let mut fwd = ac.clone();
        fwd.balance_mass.position[0] += 0.1;
        let sm2 = crate::dynamics::Model::new(&fwd)
            .unwrap()
            .static_margin(25.0);
        let expect = sm.margin + 0.1 * fwd.balance_mass.mass / 8.0 / ac.wing.chord;
        assert!((sm2.margin - expect).abs() < 1e-9);
    }
}
