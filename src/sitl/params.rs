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

/// Why a PARAM_SET was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No such parameter.
    #[error("unknown parameter {0:?}")]
    Unknown(String),
    /// Read-only.
    #[error("parameter {0} is read-only (set it on the command line)")]
    ReadOnly(&'static str),
    /// Not finite or out of range.
    #[error("parameter {name}: value {value} outside [{min}, {max}]")]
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

    /// Validate a client's new value; returns the index and the value.
    pub fn check(&self, name: &str, wire: f32) -> Result<(usize, f64), ParamError> {
        let i = find(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        let d = &DEFS[i];
        if !d.writable {
            return Err(ParamError::ReadOnly(d.name));
        }
        let v = decode(d.kind, wire);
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
            p.check("MW_GAMMA", f32::NAN),
            Err(ParamError::OutOfRange { .. })
        ));
        assert!(matches!(
            p.check("MW_GAMMA", 9.0),
            Err(ParamError::OutOfRange { .. })
        ));
        assert!(matches!(p.check("NOPE", 0.0), Err(ParamError::Unknown(_))));
        assert!(matches!(
            p.check("MAV_SYS_ID", encode(ParamKind::Int, 3.0)),
            Err(ParamError::ReadOnly(_))
        ));
        assert_eq!(p.check("MW_GAMMA", 0.3).map(|x| x.0), Ok(idx::GAMMA));
    }
}
