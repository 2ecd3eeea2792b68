//! The state vector and its named parts, the inputs, the air's motion, and
//! the quantities a state reports.

use super::*;

/// Number of states: position (3), quaternion (4), velocity (3), rates (3).
pub const N_STATES: usize = 13;
/// The state vector the integrators advance:
/// `[x_n, y_n, z_n, q_w, q_x, q_y, q_z, u, v, w, p, q, r]`
/// (NED position of S, body → NED quaternion, body velocity of S, body rates).
pub type StateVec = SVector<f64, N_STATES>;

/// Index of the NED position in the state vector.
pub const POS: usize = 0;
/// Index of the quaternion.
pub const QUAT: usize = 3;
/// Index of the body velocity.
pub const VEL: usize = 7;
/// Index of the body angular velocity.
pub const OMEGA: usize = 10;

/// The length (m) over which a body rate's error is weighed against the
/// velocity's in the flight error norm ([`FLIGHT_ERROR_BLOCKS`]): a rate
/// error δω moves a point this far from S by δω·l, compared with the
/// tolerance on the velocity of S. The aircraft's half-span is 0.8 m.
pub const RATE_REFERENCE_LENGTH: f64 = 1.0;

/// The error norm of flights (missions, `serve`, `sim`): the state as four
/// vectors, each component scaled by its vector's magnitude (position,
/// quaternion, velocity), the rates by the larger of their own magnitude
/// and the speed over [`RATE_REFERENCE_LENGTH`]. Hairer's component-wise
/// scale (`atol + rtol·|xᵢ|`) holds a small component of a large vector
/// (the quaternion's x, y, z near level flight, the body rates of a hold)
/// to `atol` (1e-8) alone, 100× tighter than the vector it belongs to, and
/// depends on the frames' orientation; in an excited flight those
/// components set the step (README, "What it costs").
pub const FLIGHT_ERROR_BLOCKS: [crate::integrate::ErrorBlock; 4] = [
    crate::integrate::ErrorBlock {
        start: POS,
        len: 3,
        floor: None,
    },
    crate::integrate::ErrorBlock {
        start: QUAT,
        len: 4,
        floor: None,
    },
    crate::integrate::ErrorBlock {
        start: VEL,
        len: 3,
        floor: None,
    },
    crate::integrate::ErrorBlock {
        start: OMEGA,
        len: 3,
        floor: Some((2, 1.0 / RATE_REFERENCE_LENGTH)),
    },
];

/// Commanded (prescribed) inputs at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Inputs {
    /// Thrust, N.
    pub thrust: f64,
    /// Elevator deflection, rad (positive trailing edge down).
    pub elevator: f64,
    /// Rudder deflection, rad (positive trailing edge right).
    pub rudder: f64,
    /// Left wing morph.
    pub left: WingMorph,
    /// Right wing morph.
    pub right: WingMorph,
}

/// The motion of the air mass the aircraft flies through (wind, gusts,
/// turbulence), as the aerodynamics sees it; the inertial and gravity loads
/// do not. Every station moves through the air at
/// `v + ω×r + ṙ − (C_bn·wind_n + ω_g×r)`: a uniform air velocity plus a
/// rotational field whose gradient over the airframe is that of a rigid
/// rotation at `rot_b` (the MIL-F-8785C convention: the air-relative body
/// rates are `ω − ω_g`). [`AirMotion::STILL`] gives, bit for bit, the
/// still-air model.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AirMotion {
    /// Velocity of the air at S, NED, m/s (the direction it blows towards).
    pub wind_n: Vector3<f64>,
    /// Rotational turbulence `(p_g, q_g, r_g)`, body axes, rad/s.
    pub rot_b: Vector3<f64>,
}

impl AirMotion {
    /// Still air.
    pub const STILL: AirMotion = AirMotion {
        wind_n: Vector3::new(0.0, 0.0, 0.0),
        rot_b: Vector3::new(0.0, 0.0, 0.0),
    };

    /// No air motion at all (the still-air fast path).
    #[inline]
    pub fn is_still(&self) -> bool {
        self.wind_n == Vector3::zeros() && self.rot_b == Vector3::zeros()
    }

    /// `a + s·(b − a)` component by component.
    pub fn lerp(a: &AirMotion, b: &AirMotion, s: f64) -> AirMotion {
        AirMotion {
            wind_n: a.wind_n + (b.wind_n - a.wind_n) * s,
            rot_b: a.rot_b + (b.rot_b - a.rot_b) * s,
        }
    }

    /// The body velocity of S relative to this air, from the inertial body
    /// velocity `v_b` at attitude `q` (body → NED quaternion).
    pub fn air_velocity_b(&self, q: &Vector4<f64>, v_b: &Vector3<f64>) -> Vector3<f64> {
        if self.wind_n == Vector3::zeros() {
            return *v_b;
        }
        v_b - dcm_from_quat(q).transpose() * self.wind_n
    }

    /// The state `x` with its body velocity replaced by the velocity
    /// relative to this air (what air data sees: α, β and airspeed of
    /// [`FlightSnapshot::of`] are then air-relative).
    pub fn air_relative(&self, x: &StateVec) -> StateVec {
        if self.wind_n == Vector3::zeros() {
            return *x;
        }
        let q = x.fixed_rows::<4>(QUAT).into_owned();
        let v = x.fixed_rows::<3>(VEL).into_owned();
        let mut y = *x;
        y.fixed_rows_mut::<3>(VEL)
            .copy_from(&self.air_velocity_b(&q, &v));
        y
    }
}

/// A state in named form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Position of S in NED, m.
    pub pos_n: Vector3<f64>,
    /// Body → NED quaternion `(w, x, y, z)`.
    pub quat: Vector4<f64>,
    /// Velocity of S in body axes, m/s.
    pub v_b: Vector3<f64>,
    /// Angular velocity in body axes, rad/s.
    pub w_b: Vector3<f64>,
}

impl State {
    /// Pack into a state vector.
    pub fn to_vec(&self) -> StateVec {
        let mut x = StateVec::zeros();
        x.fixed_rows_mut::<3>(POS).copy_from(&self.pos_n);
        x.fixed_rows_mut::<4>(QUAT).copy_from(&self.quat);
        x.fixed_rows_mut::<3>(VEL).copy_from(&self.v_b);
        x.fixed_rows_mut::<3>(OMEGA).copy_from(&self.w_b);
        x
    }

    /// Unpack a state vector.
    pub fn from_vec(x: &StateVec) -> Self {
        Self {
            pos_n: x.fixed_rows::<3>(POS).into_owned(),
            quat: x.fixed_rows::<4>(QUAT).into_owned(),
            v_b: x.fixed_rows::<3>(VEL).into_owned(),
            w_b: x.fixed_rows::<3>(OMEGA).into_owned(),
        }
    }

    /// Straight flight along north at airspeed `speed` with the fuselage at
    /// 3-2-1 Euler angles (yaw −β, pitch α + γ_path, roll), flight-path angle
    /// `path` (climb positive) and body rates `w_b`. With zero roll and path,
    /// the body-axis α and β equal `alpha` and `beta` exactly (SPEC §1).
    pub fn flight(
        speed: f64,
        alpha: f64,
        beta: f64,
        roll: f64,
        path: f64,
        w_b: Vector3<f64>,
    ) -> Self {
        let quat = quat_from_euler(roll, alpha + path, -beta);
        let v_n = speed * Vector3::new(path.cos(), 0.0, -path.sin());
        // Rotate the path velocity back through the pitch offset.
        let c_nb = dcm_from_quat(&quat);
        let v_b = c_nb.transpose() * v_n;
        Self {
            pos_n: Vector3::zeros(),
            quat,
            v_b,
            w_b,
        }
    }

    /// Angle of attack, sideslip and airspeed of S (still air).
    pub fn air_angles(&self) -> (f64, f64, f64) {
        air_angles(&self.v_b)
    }

    /// 3-2-1 Euler angles (roll, pitch, yaw).
    pub fn euler(&self) -> (f64, f64, f64) {
        euler_321(&dcm_from_quat(&self.quat))
    }
}

/// Report quantities derived from a state (for CSV output and telemetry).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSnapshot {
    /// Angle of attack, rad.
    pub alpha: f64,
    /// Sideslip, rad.
    pub beta: f64,
    /// Airspeed, m/s.
    pub airspeed: f64,
    /// Roll, pitch, yaw (3-2-1), rad.
    pub euler: (f64, f64, f64),
}

impl FlightSnapshot {
    /// Derive from a state vector.
    pub fn of(x: &StateVec) -> Self {
        let s = State::from_vec(x);
        let (alpha, beta, airspeed) = s.air_angles();
        Self {
            alpha,
            beta,
            airspeed,
            euler: s.euler(),
        }
    }
}

/// Re-normalise the quaternion of a state in place (after an integrator step).
#[inline]
pub fn normalize_quat(x: &mut StateVec) {
    let n = x.fixed_rows::<4>(QUAT).norm();
    if n > 0.0 && n.is_finite() {
        x.fixed_rows_mut::<4>(QUAT).unscale_mut(n);
    }
}
