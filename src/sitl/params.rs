//! The vehicle's parameters (MAVLink parameter protocol), PX4-style:
//! names of at most 16 characters, floats as IEEE single, integers in
//! PX4's bytewise encoding (the int32 bits carried in the float field).

/// A parameter's type on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    /// MAV_PARAM_TYPE_REAL32.
    Float,
    /// MAV_PARAM_TYPE_INT32, bytewise.
    Int,
}

/// One parameter's definition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamDef {
    /// Name (≤ 16 characters).
    pub name: &'static str,
    /// Wire type.
    pub kind: ParamKind,
    /// Default value.
    pub default: f64,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// Settable by PARAM_SET (read-only ones report the running setup).
    pub writable: bool,
    /// What it does.
    pub doc: &'static str,
}

/// Parameter index of each setting (the order of [`DEFS`]).
#[allow(missing_docs)]
pub mod idx {
    pub const GAMMA: usize = 0;
    pub const CONSTR_SIDE: usize = 1;
    pub const MORPH_DOF: usize = 2;
    pub const GUID_RATE: usize = 3;
    pub const AIRSPEED: usize = 4;
    pub const MAX_RATE: usize = 5;
    pub const HOLD_ALPHA: usize = 6;
    pub const OF_LOSS_T: usize = 7;
    pub const RTOL: usize = 8;
    pub const ATOL: usize = 9;
    pub const AUTO_RESET: usize = 10;
    pub const SPEEDUP: usize = 11;
    pub const LOCKSTEP: usize = 12;
    pub const SYS_ID: usize = 13;
    pub const FB_ENABLE: usize = 14;
    pub const TAKEOFF_ALT: usize = 15;
    pub const WIND_N: usize = 16;
    pub const WIND_E: usize = 17;
    pub const WIND_D: usize = 18;
    pub const TURB: usize = 19;
    pub const TURB_SIGMA: usize = 20;
    pub const TURB_SEED: usize = 21;
    pub const FAILURE_EN: usize = 22;
    pub const FB_GUST: usize = 23;
    pub const FB_PROT_RATE: usize = 24;
}

/// All parameters.
pub const DEFS: [ParamDef; 25] = [
    ParamDef {
        name: "MW_GAMMA",
        kind: ParamKind::Float,
        default: 0.0,
        min: -1.5,
        max: 1.5,
        writable: true,
        doc: "Dihedral constraint angle Γ of the constrained wing, rad",
    },
    ParamDef {
        name: "MW_CONSTR_SIDE",
        kind: ParamKind::Int,
        default: 0.0,
        min: 0.0,
        max: 3.0,
        writable: true,
        doc: "Constrained wing: 0 inboard, 1 outboard, 2 always the left, 3 always the right",
    },
    ParamDef {
        name: "MW_MORPH_DOF",
        kind: ParamKind::Int,
        default: 0.0,
        min: 0.0,
        max: 1.0,
        writable: true,
        doc: "Active wing's morph DOF: 0 dihedral, 1 sweep",
    },
    ParamDef {
        name: "MW_GUID_RATE",
        kind: ParamKind::Float,
        default: 50.0,
        min: 5.0,
        max: 500.0,
        writable: true,
        doc: "Guidance (trim continuation) rate, Hz",
    },
    ParamDef {
        name: "MW_AIRSPEED",
        kind: ParamKind::Float,
        default: 25.0,
        min: 10.0,
        max: 50.0,
        writable: true,
        doc: "Guidance airspeed U_tg, m/s (also MAV_CMD_DO_CHANGE_SPEED)",
    },
    ParamDef {
        name: "MW_MAX_RATE",
        kind: ParamKind::Float,
        default: 1.0,
        min: 0.05,
        max: 10.0,
        writable: true,
        doc: "Largest slew rate of the trim target in (alpha, beta, roll), rad/s",
    },
    ParamDef {
        name: "MW_HOLD_ALPHA",
        kind: ParamKind::Float,
        default: 0.0,
        min: -0.3,
        max: 0.3,
        writable: true,
        doc: "Angle of attack of the HOLD (and failsafe) trim, rad",
    },
    ParamDef {
        name: "COM_OF_LOSS_T",
        kind: ParamKind::Float,
        default: 0.5,
        min: 0.05,
        max: 60.0,
        writable: true,
        doc: "Offboard setpoint loss timeout, s (wall-clock at any speed-up; simulation time in lockstep)",
    },
    ParamDef {
        name: "MW_RTOL",
        kind: ParamKind::Float,
        default: 1e-6,
        min: 1e-10,
        max: 1e-3,
        writable: true,
        doc: "Dormand-Prince relative tolerance (the flight error norm: each state vector against its magnitude)",
    },
    ParamDef {
        name: "MW_ATOL",
        kind: ParamKind::Float,
        default: 1e-8,
        min: 1e-12,
        max: 1e-3,
        writable: true,
        doc: "Dormand-Prince absolute tolerance",
    },
    ParamDef {
        name: "MW_AUTO_RESET",
        kind: ParamKind::Int,
        default: 1.0,
        min: 0.0,
        max: 1.0,
        writable: true,
        doc: "1: restart trimmed in level flight after a departure (otherwise hold the wreck)",
    },
    ParamDef {
        name: "SIM_SPEEDUP",
        kind: ParamKind::Float,
        default: 1.0,
        min: 0.0,
        max: 1e6,
        writable: false,
        doc: "Simulation speed-up factor (set by `serve --speedup`)",
    },
    ParamDef {
        name: "SIM_LOCKSTEP",
        kind: ParamKind::Int,
        default: 0.0,
        min: 0.0,
        max: 1.0,
        writable: false,
        doc: "1 when the simulation advances only on MAV_CMD_MORPHWING_STEP (`serve --lockstep`)",
    },
    ParamDef {
        name: "MAV_SYS_ID",
        kind: ParamKind::Int,
        default: 1.0,
        min: 1.0,
        max: 255.0,
        writable: false,
        doc: "MAVLink system id (set by `serve --sysid`)",
    },
    ParamDef {
        name: "MW_FB_ENABLE",
        kind: ParamKind::Int,
        default: 1.0,
        min: 0.0,
        max: 1.0,
        writable: true,
        doc: "1: LQR feedback around the trim (targets held; HOLD keeps wings level, heading and height); 0: the paper's open loop",
    },
    ParamDef {
        name: "MIS_TAKEOFF_ALT",
        kind: ParamKind::Float,
        default: 30.0,
        min: 5.0,
        max: 500.0,
        writable: true,
        doc: "Take-off altitude above home, m: TAKEOFF climbs to it, then HOLD (PX4's name)",
    },
    ParamDef {
        name: "SIM_WIND_N",
        kind: ParamKind::Float,
        default: 0.0,
        min: -50.0,
        max: 50.0,
        writable: true,
        doc: "Steady wind, north component of the air's velocity, m/s",
    },
    ParamDef {
        name: "SIM_WIND_E",
        kind: ParamKind::Float,
        default: 0.0,
        min: -50.0,
        max: 50.0,
        writable: true,
        doc: "Steady wind, east component, m/s",
    },
    ParamDef {
        name: "SIM_WIND_D",
        kind: ParamKind::Float,
        default: 0.0,
        min: -20.0,
        max: 20.0,
        writable: true,
        doc: "Steady wind, down component, m/s",
    },
    ParamDef {
        name: "SIM_TURB",
        kind: ParamKind::Int,
        default: 0.0,
        min: 0.0,
        max: 3.0,
        writable: true,
        doc: "Dryden turbulence (MIL-F-8785C): 0 off, 1 light, 2 moderate, 3 severe",
    },
    ParamDef {
        name: "SIM_TURB_SIGMA",
        kind: ParamKind::Float,
        default: 0.0,
        min: 0.0,
        max: 30.0,
        writable: true,
        doc: "Dryden turbulence by its vertical intensity σ_w, m/s (0: by SIM_TURB)",
    },
    ParamDef {
        name: "SIM_TURB_SEED",
        kind: ParamKind::Int,
        default: 0.0,
        min: 0.0,
        max: 2147483647.0,
        writable: true,
        doc: "Seed of the turbulence's noise (a seed flies the same turbulence)",
    },
    ParamDef {
        name: "SYS_FAILURE_EN",
        kind: ParamKind::Int,
        default: 1.0,
        min: 0.0,
        max: 1.0,
        writable: true,
        doc: "1: MAV_CMD_INJECT_FAILURE accepted (PX4's name; PX4 defaults to 0, a simulator to 1)",
    },
    ParamDef {
        name: "MW_FB_GUST",
        kind: ParamKind::Int,
        default: 1.0,
        min: 0.0,
        max: 1.0,
        writable: true,
        doc: "1: the feedback's gust feed-forward from air data (inputs shifted to cancel the gust met); 0: gusts left to the feedback alone",
    },
    ParamDef {
        name: "MW_FB_PROT_RATE",
        kind: ParamKind::Float,
        default: crate::guidance::feedback::DEFAULT_PROTECT_RATE,
        min: 0.0,
        max: 20.0,
        writable: true,
        doc: "How fast the stall protection may move the morph command beyond the loop's own motion, rad/s (0: unlimited)",
    },
];

/// Find a parameter by name.
pub fn find(name: &str) -> Option<usize> {
    DEFS.iter().position(|d| d.name == name)
}

/// Encode a value for the wire.
pub fn encode(kind: ParamKind, v: f64) -> f32 {
    match kind {
        ParamKind::Float => v as f32,
        ParamKind::Int => f32::from_bits((v.round() as i32) as u32),
    }
}

/// Decode a wire value.
pub fn decode(kind: ParamKind, v: f32) -> f64 {
    match kind {
        ParamKind::Float => v as f64,
        ParamKind::Int => (v.to_bits() as i32) as f64,
    }
}

/// The type a PARAM_SET says its value has (its `param_type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WireType {
    /// MAV_PARAM_TYPE_REAL32: the float field is the number (what
    /// pymavlink's `param_set_send` sends unless told otherwise).
    Real32,
    /// MAV_PARAM_TYPE_INT32: the float field carries the int32's bits
    /// (PX4's bytewise encoding, what QGroundControl, MAVSDK and MAVProxy
    /// send for an INT32 parameter).
    Int32,
    /// Any other MAV_PARAM_TYPE (its number); the vehicle has none.
    Other(u8),
}

impl std::fmt::Display for WireType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WireType::Real32 => f.write_str("REAL32"),
            WireType::Int32 => f.write_str("INT32"),
            WireType::Other(t) => write!(f, "MAV_PARAM_TYPE {t}"),
        }
    }
}

impl std::fmt::Display for ParamKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ParamKind::Float => "REAL32",
            ParamKind::Int => "INT32",
        })
    }
}

/// The largest magnitude up to which a REAL32 holds every integer, 2^24.
const REAL32_EXACT: f64 = 16_777_216.0;

/// A refused value as a person reads it: whole numbers as integers, else
/// at the wire's single precision
/// when it came from there (0.3, not 0.30000001192092896), large and tiny
/// magnitudes with an exponent (3.4e38, not 39 digits).
fn show(v: &f64) -> String {
    let a = v.abs();
    if v.fract() == 0.0 && a < 1e15 {
        return format!("{v:.0}");
    }
    let exp = a.is_finite() && a != 0.0 && !(1e-4..1e7).contains(&a);
    let single = *v as f32;
    match (single as f64 == *v, exp) {
        (true, true) => format!("{single:e}"),
        (true, false) => format!("{single}"),
        (false, true) => format!("{v:e}"),
        (false, false) => format!("{v}"),
    }
}

/// Why a PARAM_SET was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No such parameter.
    #[error("unknown parameter {0:?}")]
    Unknown(String),
    /// Read-only.
    #[error("parameter {0} is read-only (set it on the command line)")]
    ReadOnly(&'static str),
    /// Sent with a type that is not the parameter's.
    #[error("parameter {name} is {kind}; the PARAM_SET sent {sent} (nothing changed)")]
    TypeMismatch {
        /// Name.
        name: &'static str,
        /// The parameter's type.
        kind: ParamKind,
        /// The type the PARAM_SET said.
        sent: WireType,
    },
    /// A REAL32 value for an integer parameter that is not an integer, or
    /// beyond the integers a REAL32 holds exactly.
    #[error("parameter {name} is an integer (INT32): value {} sent as REAL32 is not one, or not exactly (beyond ±16777216: send INT32)", show(.value))]
    NotInteger {
        /// Name.
        name: &'static str,
        /// Refused value.
        value: f64,
    },
    /// Not finite or out of range.
    #[error("parameter {name}: value {} outside [{min}, {max}]", show(.value))]
    OutOfRange {
        /// Name.
        name: &'static str,
        /// Refused value.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
}

/// The current values.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    values: [f64; DEFS.len()],
}

impl Default for Params {
    fn default() -> Self {
        Self {
            values: std::array::from_fn(|i| DEFS[i].default),
        }
    }
}

impl Params {
    /// The value at index `i`.
    pub fn get(&self, i: usize) -> f64 {
        self.values.get(i).copied().unwrap_or(f64::NAN)
    }

    /// Set without checks (the vehicle's own settings).
    pub fn force(&mut self, i: usize, v: f64) {
        if let Some(x) = self.values.get_mut(i) {
            *x = v;
        }
    }

    /// Validate a client's new value, sent as `sent`; returns the index
    /// and the value. An INT32 parameter takes INT32 (bytewise, PX4's
    /// encoding) or REAL32 holding a whole number (ArduPilot's way, and
    /// pymavlink's `param_set_send` default); a REAL32 parameter takes
    /// REAL32 only, as PX4 refuses a mismatched type.
    pub fn check(&self, name: &str, wire: f32, sent: WireType) -> Result<(usize, f64), ParamError> {
        let i = find(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        let d = &DEFS[i];
        if !d.writable {
            return Err(ParamError::ReadOnly(d.name));
        }
        let v = match (d.kind, sent) {
            (ParamKind::Float, WireType::Real32) | (ParamKind::Int, WireType::Int32) => {
                decode(d.kind, wire)
            }
            (ParamKind::Int, WireType::Real32) => {
                let v = wire as f64;
                // Past 2^24 a single holds only some integers: 16777217
                // arrives as 16777216, so the number sent may not be the
                // one meant.
                // (Out of range is said as such.)
                let in_range = (d.min..=d.max).contains(&v);
                if v.is_finite() && (v.fract() != 0.0 || (in_range && v.abs() > REAL32_EXACT)) {
                    return Err(ParamError::NotInteger {
                        name: d.name,
                        value: v,
                    });
                }
                v
            }
            (kind, sent) => {
                return Err(ParamError::TypeMismatch {
                    name: d.name,
                    kind,
                    sent,
                })
            }
        };
        if !v.is_finite() || v < d.min || v > d.max {
            return Err(ParamError::OutOfRange {
                name: d.name,
                value: v,
                min: d.min,
                max: d.max,
            });
        }
        Ok((i, v))
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        DEFS.len()
    }

    /// Never empty.
    pub fn is_empty(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_fit_the_wire_and_are_unique() {
        for (i, d) in DEFS.iter().enumerate() {
            assert!(d.name.len() <= 16, "{}", d.name);
            assert!(d.default >= d.min && d.default <= d.max, "{}", d.name);
            assert_eq!(find(d.name), Some(i));
        }
    }

    #[test]
    fn integers_use_bytewise_encoding() {
        let w = encode(ParamKind::Int, 1.0);
        assert_eq!(w.to_bits(), 1);
        assert_eq!(decode(ParamKind::Int, w), 1.0);
        assert_eq!(decode(ParamKind::Int, encode(ParamKind::Int, -3.0)), -3.0);
    }

    #[test]
    fn bad_values_are_refused_with_the_reason() {
        let p = Params::default();
        assert!(matches!(
            p.check("MW_GAMMA", f32::NAN, WireType::Real32),
            Err(ParamError::OutOfRange { .. })
        ));
        assert!(matches!(
            p.check("MW_GAMMA", 9.0, WireType::Real32),
            Err(ParamError::OutOfRange { .. })
        ));
        assert!(matches!(
            p.check("NOPE", 0.0, WireType::Real32),
            Err(ParamError::Unknown(_))
        ));
        assert!(matches!(
            p.check("MAV_SYS_ID", encode(ParamKind::Int, 3.0), WireType::Int32),
            Err(ParamError::ReadOnly(_))
        ));
        assert_eq!(
            p.check("MW_GAMMA", 0.3, WireType::Real32).map(|x| x.0),
            Ok(idx::GAMMA)
        );
    }

    /// The PARAM_SET's type decides how its value is read: an integer
    /// parameter takes its bytewise INT32 or a whole REAL32 number (what
    /// pymavlink sends by default: 3.0 is seed 3, not the float's bits
    /// 1077936128), a fractional or NaN REAL32 is refused; a float
    /// parameter refuses INT32 and every other type, naming both types.
    #[test]
    fn the_wire_type_decides_how_the_value_is_read() {
        let p = Params::default();
        let seed = find("SIM_TURB_SEED").unwrap();
        assert_eq!(
            p.check("SIM_TURB_SEED", 3.0, WireType::Real32),
            Ok((seed, 3.0))
        );
        assert_eq!(
            p.check(
                "SIM_TURB_SEED",
                encode(ParamKind::Int, 3.0),
                WireType::Int32
            ),
            Ok((seed, 3.0))
        );
        assert!(matches!(
            p.check("SIM_TURB_SEED", f32::NAN, WireType::Real32),
            Err(ParamError::OutOfRange { .. })
        ));
        let e = p.check("SIM_TURB_SEED", 2.5, WireType::Real32).unwrap_err();
        assert!(matches!(e, ParamError::NotInteger { .. }), "{e}");
        assert!(e.to_string().contains("2.5"), "{e}");
        let on = find("MW_FB_GUST").unwrap();
        assert_eq!(p.check("MW_FB_GUST", 1.0, WireType::Real32), Ok((on, 1.0)));
        let e = p
            .check("SIM_WIND_E", encode(ParamKind::Int, 6.0), WireType::Int32)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter SIM_WIND_E is REAL32; the PARAM_SET sent INT32 (nothing changed)"
        );
        assert!(matches!(
            p.check("MW_GAMMA", 0.3, WireType::Other(1)),
            Err(ParamError::TypeMismatch { .. })
        ));
        // REAL32 integers past 2^24 are not exact: refused.
        let e = p
            .check("SIM_TURB_SEED", 16_777_218.0, WireType::Real32)
            .unwrap_err();
        assert!(matches!(e, ParamError::NotInteger { .. }), "{e}");
        assert!(e.to_string().contains("16777218"), "{e}");
        // Large refused values are written with an exponent, whole ones
        // as integers.
        let e = p
            .check("SIM_TURB", 30_000_000.0, WireType::Real32)
            .unwrap_err();
        assert!(e.to_string().contains("value 30000000 outside"), "{e}");
        let e = p.check("SIM_WIND_E", 3.4e38, WireType::Real32).unwrap_err();
        assert!(e.to_string().contains("value 3.4"), "{e}");
        assert!(e.to_string().contains("e38"), "{e}");
    }
}
