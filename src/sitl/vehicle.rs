//! One SITL vehicle as a pure state machine: MAVLink messages in, MAVLink
//! messages out, the simulation advanced one guidance tick at a time. No
//! sockets and no clock here (the server in [`super::server`] owns those),
//! so every behaviour is testable and a lockstep run is bit-for-bit
//! reproducible.
//!
//! - Flight: the full nonlinear model (Dormand–Prince) driven by the onboard
//!   QNPAS guidance through the actuator model, exactly as the headless
//!   mission runner flies it.
//! - Modes (PX4 encoding): HOLD (`AUTO.LOITER`, level trim at
//!   `MW_HOLD_ALPHA`, zero β and roll) and OFFBOARD (attitude targets from
//!   SET_ATTITUDE_TARGET). HOLD is also the failsafe: OFFBOARD without a
//!   setpoint for `COM_OF_LOSS_T` falls back to it.
//! - Telemetry: every streamed message at its own interval, sampled at its
//!   exact simulation time from the integrator's dense output.

use std::collections::VecDeque;

use mavlink_core::{MavHeader, Message, MessageData};

use super::dialect::morphwing::*;
use super::params::{self, idx, ParamKind, Params};
use crate::aircraft::Aircraft;
use crate::dynamics::{
    frames::{dcm_from_quat, euler_321},
    FlightSnapshot, Inputs, Model, StateVec,
};
use crate::flight::{Command, Flight, FlightConfig, Frame};
use crate::guidance::feedback::FeedbackSettings;
use crate::guidance::{actuator::CHANNELS, ActuatorModel, Guidance, GuidanceSettings};
use crate::integrate::DopriSettings;
use crate::trim::{ConstraintSide, MorphConfig, MorphDof, NewtonSettings, TrimTarget};
use nalgebra::{Matrix3, Vector3};

/// PX4 main mode AUTO.
pub const PX4_MAIN_AUTO: u32 = 4;
/// PX4 main mode OFFBOARD.
pub const PX4_MAIN_OFFBOARD: u32 = 6;
/// PX4 AUTO sub mode LOITER (MAVSDK's HOLD).
pub const PX4_SUB_LOITER: u32 = 3;
/// PX4 AUTO sub mode TAKEOFF.
pub const PX4_SUB_TAKEOFF: u32 = 2;
/// PX4 AUTO sub mode LAND.
pub const PX4_SUB_LAND: u32 = 6;
/// The force-disarm magic of MAV_CMD_COMPONENT_ARM_DISARM param 2.
pub const FORCE_DISARM: f32 = 21196.0;

/// HOLD's height loop (with feedback): the climb rate it commands closes the
/// height error in this time, s.
pub const HOLD_HEIGHT_TIME: f64 = 10.0;
/// HOLD's largest commanded climb or sink rate, m/s.
pub const HOLD_CLIMB_RATE: f64 = 1.5;
/// The path angle HOLD, TAKEOFF and LAND command changes at most this
/// fast, rad/s (2.9°/s), from the flown path angle at entry: a step of the
/// path frame is a step of the attitude error, and a 3° one at once
/// (TAKEOFF's 1.5 m/s) drives the symmetric incidence to its authority and
/// the wing to stall. (After the multiaxis scroll, 0.02 rad/s let HOLD sink
/// 13 m while it levelled the path, and a level frame at entry turned the
/// heading by 3.5°; 0.05 rad/s: 5.4 m and 1.2°.)
pub const CLIMB_ANGLE_RATE: f64 = 0.05;
/// HOLD never holds lower than this above home, m (it climbs to it).
pub const HOLD_MIN_HEIGHT: f64 = 10.0;
/// LAND's glide: sink rate above the flare, m/s.
pub const LAND_SINK_RATE: f64 = 2.0;
/// LAND's flare: below `LAND_SINK_RATE · LAND_FLARE_TIME` (5 m) the sink
/// rate commanded is the height over this time, s (an exponential flare)…
pub const LAND_FLARE_TIME: f64 = 2.5;
/// …but never less than this, m/s, so that the flare ends on the ground.
pub const LAND_TOUCHDOWN_SINK: f64 = 0.3;
/// A touchdown in LAND is a landing when the sink rate is at most this,
/// m/s, and the attitude within [`LAND_MAX_ATTITUDE`]; any other ground
/// contact is a crash.
pub const LAND_MAX_SINK: f64 = 1.5;
/// Largest |roll| and |pitch| of a landing, rad (15°).
pub const LAND_MAX_ATTITUDE: f64 = 15.0 * std::f64::consts::PI / 180.0;
/// TAKEOFF from the ground is a hand launch at this height above home, m,
/// trimmed at the airspeed.
pub const LAUNCH_HEIGHT: f64 = 3.0;
/// TAKEOFF is complete (and HOLD takes over) within this of its altitude, m.
pub const TAKEOFF_DONE: f64 = 1.0;

/// The smallest roll of an attitude target that is a turn, rad (0.5°):
/// below it the target is wings level.
pub const TURN_ROLL_MIN: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// Home: PX4 SITL's default location (Zürich), m above MSL.
pub const HOME: (f64, f64, f64) = (47.397742, 8.545594, 488.0);
/// Initial height above home, m.
pub const START_HEIGHT: f64 = 100.0;
const EARTH_RADIUS: f64 = 6_378_137.0;

/// Flight mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// AUTO.LOITER: level trim.
    Hold,
    /// OFFBOARD: attitude targets from the client.
    Offboard,
    /// AUTO.TAKEOFF: climb to `MIS_TAKEOFF_ALT` wings level, then HOLD.
    Takeoff,
    /// AUTO.LAND: glide, flare, touch down, disarm.
    Land,
}

impl Mode {
    /// PX4 `custom_mode` of HEARTBEAT.
    pub fn custom_mode(self) -> u32 {
        match self {
            Mode::Hold => (PX4_MAIN_AUTO << 16) | (PX4_SUB_LOITER << 24),
            Mode::Offboard => PX4_MAIN_OFFBOARD << 16,
            Mode::Takeoff => (PX4_MAIN_AUTO << 16) | (PX4_SUB_TAKEOFF << 24),
            Mode::Land => (PX4_MAIN_AUTO << 16) | (PX4_SUB_LAND << 24),
        }
    }

    /// Name as MAVSDK and QGroundControl show it.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Hold => "HOLD",
            Mode::Offboard => "OFFBOARD",
            Mode::Takeoff => "TAKEOFF",
            Mode::Land => "LAND",
        }
    }
}

/// How a vehicle is set up (from the command line).
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleConfig {
    /// MAVLink system id.
    pub system_id: u8,
    /// Initial trim target (airspeed, α, β, roll).
    pub initial: TrimTarget,
    /// Morph configuration.
    pub morph: MorphConfig,
    /// Speed-up factor (1 = real time); scales the offboard-loss timeout so
    /// that it stays the same in wall-clock time.
    pub speedup: f64,
    /// Lockstep: time advances only on MAV_CMD_MORPHWING_STEP.
    pub lockstep: bool,
}

impl Default for VehicleConfig {
    fn default() -> Self {
        Self {
            system_id: 1,
            initial: TrimTarget {
                speed: 25.0,
                alpha: 0.0,
                beta: 0.0,
                roll: 0.0,
            },
            morph: MorphConfig::default(),
            speedup: 1.0,
            lockstep: false,
        }
    }
}

/// Guidance health (the dialect's MORPHWING_GUIDANCE_HEALTH).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Health {
    /// Last solve converged.
    Ok,
    /// Last solve failed; the last good command is held.
    SolveFailed,
    /// Last target refused.
    TargetRejected,
    /// Departed and was reset.
    Diverged,
}

/// Counters a test or the operator can read.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct VehicleStats {
    /// Guidance ticks run.
    pub ticks: u64,
    /// Attitude setpoints accepted.
    pub setpoints: u64,
    /// Attitude setpoints refused (NaN, absurd quaternion, body rates).
    pub rejected_setpoints: u64,
    /// Commands received.
    pub commands: u64,
    /// Messages ignored because they were addressed to another system or
    /// component.
    pub wrong_target: u64,
    /// Restarts after a departure or a diverged integration.
    pub resets: u64,
    /// Restarts commanded by MAV_CMD_MORPHWING_RESET.
    pub commanded_resets: u64,
    /// Failsafes (offboard setpoint loss).
    pub failsafes: u64,
    /// Landings (touchdowns in LAND within the landing limits).
    pub landings: u64,
    /// Crashes (any other ground contact).
    pub crashes: u64,
    /// Telemetry messages produced.
    pub telemetry: u64,
}

/// A streamed message.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Stream {
    id: u32,
    default_interval: f64,
    /// Interval, s (0: off).
    interval: f64,
    /// Next due simulation time.
    next: f64,
}

/// The default telemetry table: (message id, rate Hz).
pub const DEFAULT_STREAMS: [(u32, f64); 14] = [
    (ATTITUDE_DATA::ID, 50.0),
    (ATTITUDE_QUATERNION_DATA::ID, 50.0),
    (GLOBAL_POSITION_INT_DATA::ID, 10.0),
    (LOCAL_POSITION_NED_DATA::ID, 10.0),
    (VFR_HUD_DATA::ID, 10.0),
    (SYS_STATUS_DATA::ID, 2.0),
    (EXTENDED_SYS_STATE_DATA::ID, 2.0),
    (GPS_RAW_INT_DATA::ID, 5.0),
    (HOME_POSITION_DATA::ID, 0.5),
    (MORPHWING_MORPH_STATE_DATA::ID, 20.0),
    (ACTUATOR_OUTPUT_STATUS_DATA::ID, 10.0),
    (NAMED_VALUE_FLOAT_DATA::ID, 2.0),
    (ATTITUDE_TARGET_DATA::ID, 10.0),
    (WIND_COV_DATA::ID, 1.0),
];

/// Highest stream rate, Hz.
pub const MAX_RATE_HZ: f64 = 1000.0;

/// The names of the NAMED_VALUE_FLOAT mirror, in order.
pub const NAMED_VALUES: [&str; 9] = [
    "alpha",
    "beta",
    "tgt_alpha",
    "tgt_beta",
    "dihed_L",
    "dihed_R",
    "elevator",
    "rudder",
    "clamped",
];

/// The guidance's limiting-control names and their MORPHWING_LIMIT codes
/// (one table for the vehicle's encoding and the clients' decoding).
pub const LIMITS: [(&str, MorphwingLimit); 8] = [
    ("thrust", MorphwingLimit::MORPHWING_LIMIT_THRUST),
    ("elevator", MorphwingLimit::MORPHWING_LIMIT_ELEVATOR),
    ("rudder", MorphwingLimit::MORPHWING_LIMIT_RUDDER),
    (
        "incidence_sym",
        MorphwingLimit::MORPHWING_LIMIT_INCIDENCE_SYM,
    ),
    (
        "incidence_asym",
        MorphwingLimit::MORPHWING_LIMIT_INCIDENCE_ASYM,
    ),
    ("dihedral", MorphwingLimit::MORPHWING_LIMIT_DIHEDRAL),
    ("sweep", MorphwingLimit::MORPHWING_LIMIT_SWEEP),
    (
        crate::guidance::FOLD,
        MorphwingLimit::MORPHWING_LIMIT_BRANCH_FOLD,
    ),
];

/// The MORPHWING_LIMIT code of a limiting control (None: not clamped).
pub fn limit_code(name: Option<&str>) -> MorphwingLimit {
    match name {
        None => MorphwingLimit::MORPHWING_LIMIT_NONE,
        Some(n) => LIMITS
            .iter()
            .find(|(k, _)| *k == n)
            .map(|(_, c)| *c)
            .unwrap_or(MorphwingLimit::MORPHWING_LIMIT_OTHER),
    }
}

/// The limiting control of a MORPHWING_LIMIT code.
pub fn limit_name(code: MorphwingLimit) -> Option<&'static str> {
    match code {
        MorphwingLimit::MORPHWING_LIMIT_NONE => None,
        MorphwingLimit::MORPHWING_LIMIT_OTHER => Some("other"),
        c => LIMITS.iter().find(|(_, k)| *k == c).map(|(n, _)| *n),
    }
}

/// A message with the simulation time it describes.
pub type Timed = (f64, MavMessage);

/// One vehicle.
pub struct Vehicle {
    model: &'static Model,
    hi: [f64; CHANNELS],
    cfg: VehicleConfig,
    params: Params,
    /// Guidance, feedback, actuators and integrator: the one flight loop.
    flight: Flight<'static>,
    /// What HOLD holds (with feedback): the heading (rad from north) and
    /// the down position (m) taken when HOLD was entered.
    hold_ref: (f64, f64),
    /// On the ground after a landing (the flight at rest).
    landed: bool,
    /// The last touchdown: (sink rate m/s, ground speed m/s, time s).
    touchdown: Option<(f64, f64, f64)>,
    /// TAKEOFF's altitude above home, m.
    takeoff_height: f64,
    /// The path angle HOLD, TAKEOFF and LAND command now (slew-limited to
    /// `CLIMB_ANGLE_RATE`), rad.
    climb_angle: f64,
    armed: bool,
    mode: Mode,
    /// Latest accepted setpoint: unit quaternion and its arrival time.
    setpoint: Option<([f64; 4], f64)>,
    /// The flight path the attitude targets are relative to (unit, NED):
    /// follows the flown path outside OFFBOARD, frozen while in it.
    path_ref: Vector3<f64>,
    health: Health,
    streams: Vec<Stream>,
    stats: VehicleStats,
    statustext: VecDeque<(MavSeverity, String)>,
    last_rejection_note: f64,
    /// Refusals of what clients ask for routinely (an unsupported command
    /// or message), worded once each ([`Vehicle::note_once`]).
    noted_once: std::collections::HashSet<String>,
    /// Last STATUSTEXT about a failed gain design (one a second at most).
    last_feedback_note: f64,
    /// The `id` of the last chunked STATUSTEXT.
    next_text_id: u16,
    /// Simulation time the wall clock stands for when a message arrives
    /// (ahead of `t` while the simulation lags its schedule); setpoints are
    /// stamped with it so that a lag cannot trip the failsafe early.
    rx_time: f64,
    weight: f64,
    link_errors: u64,
}

impl std::fmt::Debug for Vehicle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Vehicle")
            .field("system_id", &self.cfg.system_id)
            .field("t", &self.flight.time())
            .field("mode", &self.mode)
            .field("armed", &self.armed)
            .finish_non_exhaustive()
    }
}

/// Bytes of text in one STATUSTEXT.
pub const STATUSTEXT_LEN: usize = 50;

/// `text` as STATUSTEXT messages: one with `id` 0 when it fits in 50
/// bytes; otherwise chunks of at most 50 bytes (cut at character
/// boundaries) with the same non-zero `id` and `chunk_seq` 0, 1, …, the
/// last one shorter than 50 bytes (an empty one follows a full last chunk),
/// so that its NUL ends the text, as MAVLink 2 defines the reassembly
/// (MAVSDK reassembles, tested; pymavlink shows the chunks).
/// At most 256 chunks (12 800 bytes); the rest is cut.
pub fn statustext_chunks(severity: MavSeverity, text: &str, id: u16) -> Vec<STATUSTEXT_DATA> {
    let make = |t: &str, seq: usize| STATUSTEXT_DATA {
        severity,
        text: t.into(),
        id,
        chunk_seq: seq as u8,
    };
    if text.len() <= STATUSTEXT_LEN || id == 0 {
        let mut cut = text.len().min(STATUSTEXT_LEN);
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        return vec![make(&text[..cut], 0)];
    }
    let mut out = Vec::new();
    let mut rest = text;
    let mut last = 0;
    while !rest.is_empty() && out.len() < 256 {
        let mut cut = rest.len().min(STATUSTEXT_LEN);
        while !rest.is_char_boundary(cut) {
            cut -= 1;
        }
        out.push(make(&rest[..cut], out.len()));
        last = cut;
        rest = &rest[cut..];
    }
    if out.len() < 256 && last == STATUSTEXT_LEN {
        out.push(make("", out.len()));
    }
    out
}

fn angle_wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut x = a % tau;
    if x > std::f64::consts::PI {
        x -= tau;
    } else if x < -std::f64::consts::PI {
        x += tau;
    }
    x
}

/// The (α, β, roll) target that an attitude quaternion (body → NED,
/// `w, x, y, z`) means relative to a flight path of unit direction
/// `path_n` (NED): the 3-2-1 Euler angles of the attitude in the path
/// frame, with α = pitch, β = −yaw, roll = roll (the inverse of the trim's
/// attitude, SPEC §1).
pub fn target_from_attitude(q: &[f64; 4], path_n: &Vector3<f64>) -> (f64, f64, f64) {
    let c_nb = dcm_from_quat(&nalgebra::Vector4::new(q[0], q[1], q[2], q[3]));
    let chi = path_n.y.atan2(path_n.x);
    let gam = (-path_n.z).clamp(-1.0, 1.0).asin();
    // Path frame → NED: yaw χ, then pitch γ.
    let c_np = crate::dynamics::frames::rot_z(chi) * crate::dynamics::frames::rot_y(gam);
    let c_pb: Matrix3<f64> = c_np.transpose() * c_nb;
    let (roll, pitch, yaw) = euler_321(&c_pb);
    (pitch, -angle_wrap(yaw), roll)
}

impl Vehicle {
    /// Build a vehicle trimmed at `cfg.initial`.
    pub fn new(
        model: &'static Model,
        aircraft: &Aircraft,
        cfg: VehicleConfig,
    ) -> Result<Self, String> {
        let (_, hi) = crate::flight::channel_limits(aircraft);
        let mut params = Params::default();
        params.force(idx::GAMMA, cfg.morph.gamma);
        params.force(
            idx::CONSTR_SIDE,
            match cfg.morph.side {
                ConstraintSide::Inboard => 0.0,
                ConstraintSide::Outboard => 1.0,
                ConstraintSide::Left => 2.0,
                ConstraintSide::Right => 3.0,
            },
        );
        params.force(
            idx::MORPH_DOF,
            match cfg.morph.dof {
                MorphDof::Dihedral => 0.0,
                MorphDof::Sweep => 1.0,
            },
        );
        params.force(idx::AIRSPEED, cfg.initial.speed);
        params.force(idx::HOLD_ALPHA, cfg.initial.alpha);
        params.force(idx::SPEEDUP, cfg.speedup);
        params.force(idx::LOCKSTEP, if cfg.lockstep { 1.0 } else { 0.0 });
        params.force(idx::SYS_ID, cfg.system_id as f64);
        let settings = Self::settings(&params);
        let guidance = Guidance::new(model, settings, &cfg.initial)
            .map_err(|e| format!("initial trim at {:?}: {e}", cfg.initial))?;
        let mut flight = Flight::new(model, guidance, Self::flight_config(&params), 0.0);
        flight.start_in_wind(&Self::wind_of(&params));
        let streams = DEFAULT_STREAMS
            .iter()
            .map(|&(id, hz)| Stream {
                id,
                default_interval: 1.0 / hz,
                interval: 1.0 / hz,
                next: 0.0,
            })
            .collect();
        let mut v = Self {
            model,
            hi,
            weight: model.mass() * aircraft.gravity,
            cfg,
            params,
            flight,
            hold_ref: (0.0, 0.0),
            landed: false,
            touchdown: None,
            takeoff_height: 0.0,
            climb_angle: 0.0,
            armed: true,
            mode: Mode::Hold,
            setpoint: None,
            path_ref: Vector3::x(),
            health: Health::Ok,
            streams,
            stats: VehicleStats::default(),
            statustext: VecDeque::new(),
            last_rejection_note: f64::NEG_INFINITY,
            noted_once: Default::default(),
            last_feedback_note: f64::NEG_INFINITY,
            next_text_id: 0,
            rx_time: 0.0,
            link_errors: 0,
        };
        v.enter_hold();
        Ok(v)
    }

    fn settings(p: &Params) -> GuidanceSettings {
        GuidanceSettings {
            morph: Self::morph_of(p),
            newton: NewtonSettings::default(),
            max_rate: p.get(idx::MAX_RATE),
            edge_margin: if Self::feedback_on(p) {
                crate::mission::run::EDGE_MARGIN
            } else {
                0.0
            },
            edge_probe: if Self::feedback_on(p) {
                crate::mission::run::EDGE_PROBE
            } else {
                0.0
            },
            slide: Self::feedback_on(p),
            ..GuidanceSettings::default()
        }
    }

    /// The air of the `SIM_WIND_*` and `SIM_TURB*` parameters (the ground
    /// plane is home: the turbulence sees the height above it).
    fn wind_of(p: &Params) -> crate::atmosphere::WindSettings {
        use crate::atmosphere::{Severity, WindSettings};
        let sigma = p.get(idx::TURB_SIGMA);
        WindSettings {
            mean: [p.get(idx::WIND_N), p.get(idx::WIND_E), p.get(idx::WIND_D)],
            gust: None,
            turbulence: if sigma > 0.0 {
                None
            } else {
                match p.get(idx::TURB).round() as i64 {
                    1 => Some(Severity::Light),
                    2 => Some(Severity::Moderate),
                    3 => Some(Severity::Severe),
                    _ => None,
                }
            },
            sigma: (sigma > 0.0).then_some(sigma),
            seed: p.get(idx::TURB_SEED).max(0.0) as u64,
            height: START_HEIGHT,
        }
    }

    fn feedback_on(p: &Params) -> bool {
        p.get(idx::FB_ENABLE) >= 0.5
    }

    fn flight_config(p: &Params) -> FlightConfig {
        let dt = 1.0 / p.get(idx::GUID_RATE);
        FlightConfig {
            dt,
            dopri: Self::dopri_settings(p),
            actuator: ActuatorModel::Perfect,
            feedback: Self::feedback_on(p).then(FeedbackSettings::default),
        }
    }

    /// Enter HOLD's reference: the heading of the flown path and the
    /// present height are what HOLD keeps (with feedback).
    fn enter_hold(&mut self) {
        let p = self.flight_path();
        let chi = if p.x.hypot(p.y) > 1e-6 {
            p.y.atan2(p.x)
        } else {
            0.0
        };
        // The path angle starts from the flown one (slewed from there).
        self.climb_angle = (-p.z).clamp(-0.5, 0.5).asin();
        // Never lower than HOLD_MIN_HEIGHT above home.
        let z = self.flight.state()[crate::dynamics::POS + 2];
        self.hold_ref = (chi, z.min(START_HEIGHT - HOLD_MIN_HEIGHT));
        self.flight.reset_integrator();
        self.flight.reset_turn();
    }

    /// Height of the centre of gravity above home (the ground plane), m.
    pub fn height(&self) -> f64 {
        START_HEIGHT - self.flight.state()[crate::dynamics::POS + 2]
    }

    /// On the ground after a landing.
    pub fn landed(&self) -> bool {
        self.landed
    }

    /// The last touchdown: (sink rate m/s, ground speed m/s, time s).
    pub fn touchdown(&self) -> Option<(f64, f64, f64)> {
        self.touchdown
    }

    /// The MAVLink landed state.
    pub fn landed_state(&self) -> MavLandedState {
        if self.landed {
            MavLandedState::MAV_LANDED_STATE_ON_GROUND
        } else {
            match self.mode {
                Mode::Land => MavLandedState::MAV_LANDED_STATE_LANDING,
                Mode::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
                _ => MavLandedState::MAV_LANDED_STATE_IN_AIR,
            }
        }
    }

    /// Enter LAND (with feedback: the glide is a tilted path frame).
    fn start_land(&mut self) -> (MavResult, i32) {
        if self.landed {
            return (MavResult::MAV_RESULT_ACCEPTED, 0);
        }
        if self.flight.feedback().is_none() {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                "Land refused: needs the feedback (MW_FB_ENABLE 1)",
            );
            return (MavResult::MAV_RESULT_DENIED, 0);
        }
        if self.mode != Mode::Land {
            self.mode = Mode::Land;
            self.enter_hold();
            self.note(
                MavSeverity::MAV_SEVERITY_INFO,
                format!(
                    "Landing: glide at {LAND_SINK_RATE} m/s, flare below {:.0} m",
                    LAND_SINK_RATE * LAND_FLARE_TIME
                ),
            );
        }
        (MavResult::MAV_RESULT_ACCEPTED, 0)
    }

    /// Enter TAKEOFF to `height` above home: a climb when airborne, a hand
    /// launch (trimmed at `LAUNCH_HEIGHT`) from the ground.
    fn start_takeoff(&mut self, height: f64) -> (MavResult, i32) {
        let d = &params::DEFS[idx::TAKEOFF_ALT];
        if !(height.is_finite() && height >= d.min && height <= d.max) {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                format!(
                    "Takeoff refused: altitude {height:.1} m above home outside {}..{} m",
                    d.min, d.max
                ),
            );
            return (MavResult::MAV_RESULT_DENIED, 0);
        }
        if self.flight.feedback().is_none() {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                "Takeoff refused: needs the feedback (MW_FB_ENABLE 1)",
            );
            return (MavResult::MAV_RESULT_DENIED, 0);
        }
        if !self.armed {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                "Takeoff refused: disarmed (arm first)",
            );
            return (MavResult::MAV_RESULT_DENIED, 0);
        }
        if self.landed {
            let x = *self.flight.state();
            let c_nb = dcm_from_quat(&x.fixed_rows::<4>(3).into_owned());
            let fwd = c_nb * Vector3::x();
            let heading = fwd.y.atan2(fwd.x);
            let level = TrimTarget {
                speed: self.params.get(idx::AIRSPEED),
                alpha: self.params.get(idx::HOLD_ALPHA),
                beta: 0.0,
                roll: 0.0,
            };
            let g = match Guidance::new(self.model, Self::settings(&self.params), &level) {
                Ok(g) => g,
                Err(e) => {
                    self.note(
                        MavSeverity::MAV_SEVERITY_CRITICAL,
                        format!("Takeoff refused: no trim to launch into: {e}"),
                    );
                    return (MavResult::MAV_RESULT_FAILED, 0);
                }
            };
            let t = self.flight.time();
            self.flight.restart(g, t);
            let mut pos = x.fixed_rows::<3>(crate::dynamics::POS).into_owned();
            pos.z = START_HEIGHT - LAUNCH_HEIGHT;
            self.flight.place(pos, heading);
            self.landed = false;
            self.note(
                MavSeverity::MAV_SEVERITY_INFO,
                format!("Launched at {LAUNCH_HEIGHT} m, climbing to {height:.0} m"),
            );
        } else {
            self.note(
                MavSeverity::MAV_SEVERITY_INFO,
                format!("Takeoff: climbing to {height:.0} m, then HOLD"),
            );
        }
        self.takeoff_height = height;
        self.mode = Mode::Takeoff;
        self.setpoint = None;
        self.enter_hold();
        (MavResult::MAV_RESULT_ACCEPTED, 0)
    }

    /// The climb rate (m/s) HOLD, TAKEOFF and LAND command at height `h`.
    fn climb_command(&self, h: f64) -> f64 {
        match self.mode {
            Mode::Land => -(h / LAND_FLARE_TIME).clamp(LAND_TOUCHDOWN_SINK, LAND_SINK_RATE),
            Mode::Takeoff => ((self.takeoff_height - h) / HOLD_HEIGHT_TIME)
                .clamp(-HOLD_CLIMB_RATE, HOLD_CLIMB_RATE),
            _ => ((-self.hold_ref.1 + START_HEIGHT - h) / HOLD_HEIGHT_TIME)
                .clamp(-HOLD_CLIMB_RATE, HOLD_CLIMB_RATE),
        }
    }

    /// Ground contact at the end of a tick: a landing (LAND, gentle, level)
    /// or a crash.
    fn ground_contact(&mut self, t: f64) {
        let x = *self.flight.state();
        let c_nb = dcm_from_quat(&x.fixed_rows::<4>(3).into_owned());
        let v_n = c_nb * x.fixed_rows::<3>(crate::dynamics::VEL).into_owned();
        let (sink, ground) = (v_n.z, v_n.x.hypot(v_n.y));
        let (roll, pitch, yaw) = euler_321(&c_nb);
        self.touchdown = Some((sink, ground, t));
        let gentle = sink <= LAND_MAX_SINK
            && roll.abs() <= LAND_MAX_ATTITUDE
            && pitch.abs() <= LAND_MAX_ATTITUDE;
        if self.mode == Mode::Land && gentle {
            self.stats.landings += 1;
            self.landed = true;
            self.armed = false;
            self.setpoint = None;
            // At rest where it touched down, level at its heading.
            let mut rest = crate::dynamics::State::from_vec(&x);
            rest.pos_n.z = START_HEIGHT;
            rest.quat = crate::dynamics::frames::quat_from_euler(0.0, 0.0, yaw);
            rest.v_b = Vector3::zeros();
            rest.w_b = Vector3::zeros();
            self.flight.rest(rest.to_vec(), 0.0);
            self.note(
                MavSeverity::MAV_SEVERITY_INFO,
                format!("Landed at {sink:.2} m/s sink, {ground:.1} m/s; disarmed"),
            );
            return;
        }
        self.stats.crashes += 1;
        self.note(
            MavSeverity::MAV_SEVERITY_CRITICAL,
            format!(
                "Crashed in {} at {sink:.1} m/s sink, roll {:.0}, pitch {:.0} deg",
                self.mode.name(),
                roll.to_degrees(),
                pitch.to_degrees()
            ),
        );
        self.restart_after("crash");
    }

    /// Restart in level trim and HOLD after a departure or a crash (when
    /// `MW_AUTO_RESET` is on); the health shows it.
    fn restart_after(&mut self, what: &str) {
        let speed = self.params.get(idx::AIRSPEED);
        self.stats.resets += 1;
        if self.params.get(idx::AUTO_RESET) >= 0.5 {
            let level = TrimTarget {
                speed,
                alpha: self.params.get(idx::HOLD_ALPHA),
                beta: 0.0,
                roll: 0.0,
            };
            if let Err(e) = self.reset_to(&level) {
                self.note(
                    MavSeverity::MAV_SEVERITY_EMERGENCY,
                    format!("Reset failed: {e}"),
                );
            } else {
                self.note(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    format!("Restarted in level trim after the {what}, HOLD"),
                );
            }
        }
        self.health = Health::Diverged;
    }

    /// What HOLD holds: (heading rad from north, height above home m). The
    /// heading includes what a turn still in progress at HOLD entry turned
    /// while its bank was taken out.
    pub fn hold_reference(&self) -> (f64, f64) {
        (
            angle_wrap(self.hold_ref.0 + self.flight.turn_heading()),
            -self.hold_ref.1 + START_HEIGHT,
        )
    }

    fn morph_of(p: &Params) -> MorphConfig {
        MorphConfig {
            gamma: p.get(idx::GAMMA),
            side: match p.get(idx::CONSTR_SIDE).round() as i64 {
                1 => ConstraintSide::Outboard,
                2 => ConstraintSide::Left,
                3 => ConstraintSide::Right,
                _ => ConstraintSide::Inboard,
            },
            dof: if p.get(idx::MORPH_DOF) >= 0.5 {
                MorphDof::Sweep
            } else {
                MorphDof::Dihedral
            },
        }
    }

    fn dopri_settings(p: &Params) -> DopriSettings {
        DopriSettings {
            rtol: p.get(idx::RTOL),
            atol: p.get(idx::ATOL),
            h_max: 1.0 / p.get(idx::GUID_RATE),
            max_steps: 5000,
            ..DopriSettings::default()
        }
    }

    /// Guidance tick length, s.
    pub fn dt(&self) -> f64 {
        1.0 / self.params.get(idx::GUID_RATE)
    }

    /// Simulation time, s.
    pub fn time(&self) -> f64 {
        self.flight.time()
    }

    /// System id.
    pub fn system_id(&self) -> u8 {
        self.cfg.system_id
    }

    /// Config.
    pub fn config(&self) -> &VehicleConfig {
        &self.cfg
    }

    /// Mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Armed.
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// State vector.
    pub fn state(&self) -> &StateVec {
        self.flight.state()
    }

    /// The flight loop (guidance, feedback, actuators, integrator).
    pub fn flight(&self) -> &Flight<'static> {
        &self.flight
    }

    /// Counters.
    pub fn stats(&self) -> &VehicleStats {
        &self.stats
    }

    /// Parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The guidance's current command.
    pub fn command(&self) -> &crate::guidance::GuidanceCommand {
        self.flight.guidance().command()
    }

    /// Guidance health.
    pub fn health(&self) -> Health {
        self.health
    }

    /// Offboard-loss timeout in simulation seconds.
    pub fn offboard_timeout(&self) -> f64 {
        let t = self.params.get(idx::OF_LOSS_T);
        if self.cfg.lockstep {
            t
        } else {
            t * self.cfg.speedup.max(1e-9)
        }
    }

    /// The offboard-loss failsafe: OFFBOARD → HOLD, counted and announced
    /// (no-op outside OFFBOARD). `tick` calls it after `COM_OF_LOSS_T`
    /// without setpoints; the server calls it when the speed-up stall guard
    /// has held the simulation for `COM_OF_LOSS_T` of wall clock.
    pub fn offboard_failsafe(&mut self) {
        if self.mode != Mode::Offboard {
            return;
        }
        self.mode = Mode::Hold;
        self.enter_hold();
        self.stats.failsafes += 1;
        self.note(
            MavSeverity::MAV_SEVERITY_CRITICAL,
            format!(
                "Failsafe: no offboard setpoint for {:.2} s, HOLD",
                self.params.get(idx::OF_LOSS_T)
            ),
        );
    }

    /// `COM_OF_LOSS_T`, s (of wall clock when paced with a speed-up).
    pub fn offboard_loss_time(&self) -> f64 {
        self.params.get(idx::OF_LOSS_T)
    }

    /// Queue a STATUSTEXT.
    pub fn note(&mut self, severity: MavSeverity, text: impl Into<String>) {
        let text = text.into();
        tracing::info!(sysid = self.cfg.system_id, "{text}");
        if self.statustext.len() < 64 {
            self.statustext.push_back((severity, text));
        }
    }

    /// A refusal of something clients ask for routinely (MAVSDK and
    /// QGroundControl probe for commands and messages at connect): an INFO
    /// STATUSTEXT the first time each text comes up (at most 64 of them),
    /// so the answer is explained without a flood.
    pub fn note_once(&mut self, text: String) {
        if self.noted_once.len() < 64 && self.noted_once.insert(text.clone()) {
            self.note(MavSeverity::MAV_SEVERITY_INFO, text);
        }
    }

    /// HEARTBEAT (PX4 flavour, component 1).
    pub fn heartbeat(&self) -> MavMessage {
        let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if self.armed {
            base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        base |= MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
        if self.mode == Mode::Hold {
            base |=
                MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED | MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED;
        } else {
            base |= MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED;
        }
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.mode.custom_mode(),
            mavtype: MavType::MAV_TYPE_FIXED_WING,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: base,
            system_status: if self.health == Health::Diverged {
                MavState::MAV_STATE_CRITICAL
            } else if self.landed {
                MavState::MAV_STATE_STANDBY
            } else {
                MavState::MAV_STATE_ACTIVE
            },
            mavlink_version: 3,
        })
    }

    /// Drain queued STATUSTEXTs.
    /// Drain queued STATUSTEXTs: a text longer than one message's 50 bytes
    /// goes whole, in MAVLink 2 chunks ([`statustext_chunks`]).
    pub fn drain_statustext(&mut self, out: &mut Vec<MavMessage>) {
        while let Some((severity, text)) = self.statustext.pop_front() {
            let id = if text.len() > STATUSTEXT_LEN {
                self.next_text_id = self.next_text_id.wrapping_add(1).max(1);
                self.next_text_id
            } else {
                0
            };
            out.extend(
                statustext_chunks(severity, &text, id)
                    .into_iter()
                    .map(MavMessage::STATUSTEXT),
            );
        }
    }

    fn addressed_to_me(&self, msg: &MavMessage) -> bool {
        let sys_ok = msg
            .target_system_id()
            .is_none_or(|s| s == 0 || s == self.cfg.system_id);
        let comp_ok = msg.target_component_id().is_none_or(|c| c == 0 || c == 1);
        sys_ok && comp_ok
    }

    /// Handle one received message; immediate answers go to `out`.
    pub fn handle(&mut self, from: MavHeader, msg: &MavMessage, out: &mut Vec<MavMessage>) {
        if !self.addressed_to_me(msg) {
            self.stats.wrong_target += 1;
            return;
        }
        match msg {
            MavMessage::COMMAND_LONG(c) => {
                self.stats.commands += 1;
                let (result, param2) = self.run_command(c, out);
                out.push(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command: c.command,
                    result,
                    progress: 0,
                    result_param2: param2,
                    target_system: from.system_id as u8,
                    target_component: from.component_id,
                }));
            }
            MavMessage::COMMAND_INT(c) => {
                self.stats.commands += 1;
                let long = COMMAND_LONG_DATA {
                    param1: c.param1,
                    param2: c.param2,
                    param3: c.param3,
                    param4: c.param4,
                    param5: c.x as f32,
                    param6: c.y as f32,
                    param7: c.z,
                    command: c.command,
                    target_system: c.target_system,
                    target_component: c.target_component,
                    confirmation: 0,
                };
                let (result, param2) = self.run_command(&long, out);
                out.push(MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command: c.command,
                    result,
                    progress: 0,
                    result_param2: param2,
                    target_system: from.system_id as u8,
                    target_component: from.component_id,
                }));
            }
            MavMessage::SET_ATTITUDE_TARGET(s) => self.attitude_target(s),
            MavMessage::PARAM_REQUEST_LIST(_) => {
                for i in 0..self.params.len() {
                    out.push(self.param_value(i));
                }
            }
            MavMessage::PARAM_REQUEST_READ(r) => {
                let i = if r.param_index >= 0 {
                    Some(r.param_index as usize).filter(|i| *i < self.params.len())
                } else {
                    r.param_id.to_str().ok().and_then(params::find)
                };
                match i {
                    Some(i) => out.push(self.param_value(i)),
                    None => {
                        let name = r.param_id.to_str().unwrap_or("?").to_string();
                        self.note(
                            MavSeverity::MAV_SEVERITY_WARNING,
                            format!("param read: no {name} (index {})", r.param_index),
                        );
                    }
                }
            }
            MavMessage::PARAM_SET(s) => {
                let name = s.param_id.to_str().unwrap_or("").to_string();
                match self.params.check(&name, s.param_value) {
                    Ok((i, v)) => {
                        if let Err(e) = self.apply_param(i, v) {
                            self.note(MavSeverity::MAV_SEVERITY_WARNING, e);
                        }
                        out.push(self.param_value(i));
                    }
                    Err(e) => {
                        self.note(MavSeverity::MAV_SEVERITY_WARNING, e.to_string());
                        // Answer with the unchanged value, as PX4 does.
                        if let Some(i) = params::find(&name) {
                            out.push(self.param_value(i));
                        }
                    }
                }
            }
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => {
                // MAVFTP is not implemented: NAK every request at once
                // (opcode 129 with the request's opcode; error FileNotFound
                // for an open, UnknownCommand otherwise), so that MAVProxy
                // and QGroundControl fall back to the parameter protocol.
                let req = f.payload[3];
                let seq = u16::from_le_bytes([f.payload[0], f.payload[1]]).wrapping_add(1);
                let mut payload = [0u8; 251];
                payload[..2].copy_from_slice(&seq.to_le_bytes());
                payload[2] = f.payload[2];
                payload[3] = 129;
                payload[4] = 1;
                payload[5] = req;
                payload[12] = if req == 4 || req == 14 { 10 } else { 7 };
                out.push(MavMessage::FILE_TRANSFER_PROTOCOL(
                    FILE_TRANSFER_PROTOCOL_DATA {
                        target_network: 0,
                        target_system: from.system_id as u8,
                        target_component: from.component_id,
                        payload,
                    },
                ));
            }
            #[allow(deprecated)]
            MavMessage::PING(p) if p.target_system == 0 => {
                out.push(MavMessage::PING(PING_DATA {
                    time_usec: p.time_usec,
                    seq: p.seq,
                    target_system: from.system_id as u8,
                    target_component: from.component_id,
                }));
            }
            MavMessage::TIMESYNC(ts) if ts.tc1 == 0 => {
                out.push(MavMessage::TIMESYNC(TIMESYNC_DATA {
                    tc1: (self.flight.time() * 1e9) as i64,
                    ts1: ts.ts1,
                    target_system: from.system_id as u8,
                    target_component: from.component_id,
                }));
            }
            // GCS heartbeats and everything else: nothing to answer.
            _ => {}
        }
    }

    fn param_value(&self, i: usize) -> MavMessage {
        let d = &params::DEFS[i.min(params::DEFS.len() - 1)];
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: params::encode(d.kind, self.params.get(i)),
            param_count: self.params.len() as u16,
            param_index: i as u16,
            param_id: d.name.into(),
            param_type: match d.kind {
                ParamKind::Float => MavParamType::MAV_PARAM_TYPE_REAL32,
                ParamKind::Int => MavParamType::MAV_PARAM_TYPE_INT32,
            },
        })
    }

    fn apply_param(&mut self, i: usize, v: f64) -> Result<(), String> {
        let old = self.params.get(i);
        self.params.force(i, v);
        match i {
            idx::GAMMA | idx::CONSTR_SIDE | idx::MORPH_DOF => {
                let morph = Self::morph_of(&self.params);
                if let Err(e) = self.flight.set_morph(morph) {
                    self.params.force(i, old);
                    return Err(format!(
                        "{}: no trim with the new morph setting ({e}); kept {old}",
                        params::DEFS[i].name
                    ));
                }
            }
            idx::MAX_RATE | idx::FB_ENABLE => {
                let g = Guidance::from_point(
                    self.model,
                    Self::settings(&self.params),
                    self.guidance_point(),
                );
                self.flight.set_guidance(g);
                self.flight
                    .set_feedback(Self::flight_config(&self.params).feedback);
                if i == idx::FB_ENABLE && self.mode == Mode::Hold {
                    self.enter_hold();
                }
            }
            idx::GUID_RATE => {
                self.flight.set_dt(self.dt());
                self.flight.set_dopri(Self::dopri_settings(&self.params));
            }
            idx::RTOL | idx::ATOL => {
                self.flight.set_dopri(Self::dopri_settings(&self.params));
            }
            idx::WIND_N
            | idx::WIND_E
            | idx::WIND_D
            | idx::TURB
            | idx::TURB_SIGMA
            | idx::TURB_SEED => {
                let w = Self::wind_of(&self.params);
                if let Err((f, why)) = w.validate() {
                    self.params.force(i, old);
                    return Err(format!("{}: {f} {why}; kept {old}", params::DEFS[i].name));
                }
                self.flight.set_wind(&w);
            }
            _ => {}
        }
        Ok(())
    }

    fn guidance_point(&self) -> crate::trim::TrimPoint {
        self.flight.guidance().command().point()
    }

    fn run_command(
        &mut self,
        c: &COMMAND_LONG_DATA,
        out: &mut Vec<MavMessage>,
    ) -> (MavResult, i32) {
        use MavResult::*;
        let finite_or = |x: f32, d: f32| if x.is_finite() { x } else { d };
        match c.command {
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                let arm = finite_or(c.param1, 0.0) >= 0.5;
                if arm {
                    if !self.armed {
                        self.note(MavSeverity::MAV_SEVERITY_INFO, "Armed: thrust restored");
                    }
                    self.armed = true;
                    (MAV_RESULT_ACCEPTED, 0)
                } else if self.landed || !self.armed {
                    self.armed = false;
                    (MAV_RESULT_ACCEPTED, 0)
                } else if c.param2 == FORCE_DISARM {
                    self.armed = false;
                    self.note(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        "Force-disarmed in flight: thrust cut",
                    );
                    (MAV_RESULT_ACCEPTED, 0)
                } else {
                    self.note(
                        MavSeverity::MAV_SEVERITY_CRITICAL,
                        "Disarm refused: in flight (force with param2 21196)",
                    );
                    (MAV_RESULT_DENIED, 0)
                }
            }
            MavCmd::MAV_CMD_DO_SET_MODE => {
                let base = finite_or(c.param1, 0.0) as u32;
                if base & 1 == 0 {
                    self.note(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        "Set mode: only PX4 custom modes (param1 with flag 1)",
                    );
                    return (MAV_RESULT_UNSUPPORTED, 0);
                }
                let main = finite_or(c.param2, 0.0) as u32;
                let sub = finite_or(c.param3, 0.0) as u32;
                match (main, sub) {
                    (PX4_MAIN_OFFBOARD, _) if self.landed => {
                        self.note(
                            MavSeverity::MAV_SEVERITY_WARNING,
                            "Offboard refused: on the ground (take off first)",
                        );
                        (MAV_RESULT_DENIED, 0)
                    }
                    (PX4_MAIN_AUTO, PX4_SUB_LAND) => self.start_land(),
                    (PX4_MAIN_AUTO, PX4_SUB_TAKEOFF) => {
                        self.start_takeoff(self.params.get(idx::TAKEOFF_ALT))
                    }
                    (PX4_MAIN_OFFBOARD, _) => {
                        let fresh = self.setpoint.is_some_and(|(_, ts)| {
                            self.flight.time() - ts <= self.offboard_timeout()
                        });
                        if !fresh {
                            self.note(
                                MavSeverity::MAV_SEVERITY_CRITICAL,
                                "Offboard refused: no attitude setpoints (stream them first)",
                            );
                            return (MAV_RESULT_DENIED, 0);
                        }
                        if self.mode != Mode::Offboard {
                            self.path_ref = self.flight_path();
                            self.flight.reset_integrator();
                            self.flight.reset_turn();
                            self.note(MavSeverity::MAV_SEVERITY_INFO, "Mode: OFFBOARD");
                        }
                        self.mode = Mode::Offboard;
                        (MAV_RESULT_ACCEPTED, 0)
                    }
                    (PX4_MAIN_AUTO, PX4_SUB_LOITER) => {
                        if self.mode != Mode::Hold {
                            self.mode = Mode::Hold;
                            self.enter_hold();
                            self.note(
                                MavSeverity::MAV_SEVERITY_INFO,
                                if self.flight.feedback().is_some() {
                                    "Mode: HOLD (wings level, heading and height held)"
                                } else {
                                    "Mode: HOLD (open-loop level trim)"
                                },
                            );
                        }
                        (MAV_RESULT_ACCEPTED, 0)
                    }
                    _ => {
                        self.note(
                            MavSeverity::MAV_SEVERITY_WARNING,
                            format!(
                                "Mode {main}/{sub} not available: use OFFBOARD (6), HOLD (4/3), TAKEOFF (4/2) or LAND (4/6)"
                            ),
                        );
                        (MAV_RESULT_DENIED, 0)
                    }
                }
            }
            MavCmd::MAV_CMD_NAV_LAND => self.start_land(),
            MavCmd::MAV_CMD_NAV_TAKEOFF => {
                // param7: altitude AMSL (NaN: MIS_TAKEOFF_ALT above home).
                let h = if c.param7.is_finite() {
                    c.param7 as f64 - HOME.2
                } else {
                    self.params.get(idx::TAKEOFF_ALT)
                };
                self.start_takeoff(h)
            }
            MavCmd::MAV_CMD_DO_CHANGE_SPEED => {
                let u = c.param2 as f64;
                if c.param2 == -1.0 || c.param2 == -2.0 {
                    return (MAV_RESULT_ACCEPTED, 0);
                }
                let d = &params::DEFS[idx::AIRSPEED];
                if !u.is_finite() || u < d.min || u > d.max {
                    self.note(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        format!("Speed {u} m/s refused: airspeed in [{}, {}]", d.min, d.max),
                    );
                    return (MAV_RESULT_DENIED, 0);
                }
                self.params.force(idx::AIRSPEED, u);
                (MAV_RESULT_ACCEPTED, 0)
            }
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                let id = c.param1;
                let us = c.param2;
                if !id.is_finite() || id < 0.0 || !us.is_finite() {
                    self.note(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        format!("SET_MESSAGE_INTERVAL refused: message id {id} and interval {us} us must be numbers, the id >= 0"),
                    );
                    return (MAV_RESULT_DENIED, 0);
                }
                let id = id as u32;
                if id == HEARTBEAT_DATA::ID {
                    // Heartbeats keep wall-clock pace at 1 Hz.
                    return (MAV_RESULT_ACCEPTED, 0);
                }
                let t = self.flight.time();
                let Some(s) = self.streams.iter_mut().find(|s| s.id == id) else {
                    self.note_once(format!(
                        "SET_MESSAGE_INTERVAL: message {id} is not streamed by morphwing"
                    ));
                    return (MAV_RESULT_UNSUPPORTED, 0);
                };
                s.interval = if us < 0.0 {
                    0.0
                } else if us == 0.0 {
                    s.default_interval
                } else {
                    (us as f64 * 1e-6).max(1.0 / MAX_RATE_HZ)
                };
                s.next = t;
                (MAV_RESULT_ACCEPTED, 0)
            }
            // Deprecated in common.xml for REQUEST_MESSAGE(MESSAGE_INTERVAL,
            // id) (below), still answered by PX4 and sent by older clients.
            #[allow(deprecated)]
            MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL => match self.message_interval(c.param1) {
                Some(m) => {
                    out.push(m);
                    (MAV_RESULT_ACCEPTED, 0)
                }
                None => {
                    self.note_once(format!(
                        "GET_MESSAGE_INTERVAL refused: message id {} is not a message id",
                        c.param1
                    ));
                    (MAV_RESULT_DENIED, 0)
                }
            },
            MavCmd::MAV_CMD_REQUEST_MESSAGE => {
                let id = c.param1;
                if !id.is_finite() || id < 0.0 {
                    self.note_once(format!(
                        "REQUEST_MESSAGE refused: message id {id} is not a message id"
                    ));
                    return (MAV_RESULT_DENIED, 0);
                }
                if id as u32 == MESSAGE_INTERVAL_DATA::ID {
                    // param2: the message whose interval is asked for.
                    return match self.message_interval(c.param2) {
                        Some(m) => {
                            out.push(m);
                            (MAV_RESULT_ACCEPTED, 0)
                        }
                        None => {
                            self.note_once(format!(
                                "REQUEST_MESSAGE refused: MESSAGE_INTERVAL of {}, not a message id",
                                c.param2
                            ));
                            (MAV_RESULT_DENIED, 0)
                        }
                    };
                }
                let t = self.flight.time();
                match self.message(id as u32, t, self.flight.state(), &self.flight.inputs_at(t)) {
                    Some(m) => {
                        out.push(m);
                        (MAV_RESULT_ACCEPTED, 0)
                    }
                    None => {
                        self.note_once(format!(
                            "REQUEST_MESSAGE: message {} is not sent by morphwing",
                            id as u32
                        ));
                        (MAV_RESULT_UNSUPPORTED, 0)
                    }
                }
            }
            #[allow(deprecated)]
            MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
                out.push(self.autopilot_version());
                (MAV_RESULT_ACCEPTED, 0)
            }
            MavCmd::MAV_CMD_MORPHWING_STEP => {
                // Executed by the server (it owns the outgoing queue); the
                // vehicle only validates it.
                (MAV_RESULT_DENIED, 0)
            }
            MavCmd::MAV_CMD_MORPHWING_RESET => {
                let pick = |x: f32, d: f64| if x.is_finite() { x as f64 } else { d };
                let target = TrimTarget {
                    speed: pick(c.param1, self.cfg.initial.speed),
                    alpha: pick(c.param2, self.cfg.initial.alpha),
                    beta: pick(c.param3, self.cfg.initial.beta),
                    roll: pick(c.param4, self.cfg.initial.roll),
                };
                match self.reset_to(&target) {
                    // The reset's time in result_param2 (ms, as time_boot_ms):
                    // a paced client tells the flight before it from the
                    // one after by it.
                    Ok(()) => {
                        self.stats.commanded_resets += 1;
                        (
                            MAV_RESULT_ACCEPTED,
                            (self.flight.time() * 1e3).round() as i32,
                        )
                    }
                    Err(e) => {
                        self.note(
                            MavSeverity::MAV_SEVERITY_WARNING,
                            format!("Reset refused: {e}"),
                        );
                        (MAV_RESULT_FAILED, 0)
                    }
                }
            }
            MavCmd::MAV_CMD_INJECT_FAILURE => self.inject_failure(c.param1, c.param2, c.param3),
            other => {
                tracing::debug!("unsupported command {other:?}");
                self.note_once(format!(
                    "Command {} ({}) not supported by morphwing",
                    other as u32,
                    format!("{other:?}").trim_start_matches("MAV_CMD_")
                ));
                (MAV_RESULT_UNSUPPORTED, 0)
            }
        }
    }

    /// MAV_CMD_INJECT_FAILURE as PX4 defines it: `unit` 101 (motor: the
    /// thrust) or 102 (servo: every actuator channel, `instance` the
    /// 1-based channel of the ACTUATOR_OUTPUT_STATUS mirror, 0 all),
    /// `kind` a FAILURE_TYPE (0 OK clears).
    fn inject_failure(&mut self, unit: f32, kind: f32, instance: f32) -> (MavResult, i32) {
        use crate::guidance::actuator::{FailureKind, CHANNELS};
        use MavResult::*;
        if self.params.get(idx::FAILURE_EN) < 0.5 {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                "Failure injection refused: SYS_FAILURE_EN is 0",
            );
            return (MAV_RESULT_DENIED, 0);
        }
        let as_int = |x: f32| (x.is_finite() && x >= 0.0 && x.fract() == 0.0).then_some(x as u32);
        let (Some(unit), Some(kind), Some(instance)) =
            (as_int(unit), as_int(kind), as_int(instance))
        else {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                format!("Failure injection refused: unit {unit}, type {kind}, instance {instance} must be whole numbers"),
            );
            return (MAV_RESULT_DENIED, 0);
        };
        let channels: Vec<usize> = match (unit, instance) {
            (101, 0 | 1) => vec![0],
            (102, 0) => (0..CHANNELS).collect(),
            (102, i) if (i as usize) <= CHANNELS => vec![i as usize - 1],
            (101 | 102, i) => {
                self.note(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    format!(
                        "Failure injection refused: no instance {i} (motor: 1; servo: 1-{CHANNELS}, 0 all)"
                    ),
                );
                return (MAV_RESULT_DENIED, 0);
            }
            (u, _) => {
                self.note(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    format!("Failure injection: unit {u} not supported (101 motor, 102 servo)"),
                );
                return (MAV_RESULT_UNSUPPORTED, 0);
            }
        };
        let failure = match kind {
            0 => None,
            k => match FailureKind::from_mavlink(k) {
                Some(f) => Some(f),
                None => {
                    self.note(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        format!(
                            "Failure injection: type {k} not supported (0 ok, 1 off, 2 stuck, 4 wrong = hard-over, 5 slow, 6 delayed)"
                        ),
                    );
                    return (MAV_RESULT_UNSUPPORTED, 0);
                }
            },
        };
        for ch in channels {
            let text = match failure {
                Some(f) => self.flight.fail(ch, f),
                None => self.flight.clear_fault(ch),
            };
            let severity = if failure.is_some() {
                MavSeverity::MAV_SEVERITY_CRITICAL
            } else {
                MavSeverity::MAV_SEVERITY_NOTICE
            };
            self.note(severity, format!("Failure: {text}"));
        }
        (MAV_RESULT_ACCEPTED, 0)
    }

    /// Failed actuator channels, bit i for channel i + 1.
    pub fn failed_channels(&self) -> u16 {
        self.flight
            .faults()
            .iter()
            .enumerate()
            .filter(|(_, f)| f.is_some())
            .fold(0u16, |m, (i, _)| m | (1 << i))
    }

    /// Whether a command is the lockstep step (run by the server), and its
    /// number of ticks; `Err` with the refusal reason.
    pub fn step_request(&self, c: &COMMAND_LONG_DATA) -> Result<u64, String> {
        if !self.cfg.lockstep {
            return Err("MORPHWING_STEP refused: not in lockstep (serve --lockstep)".into());
        }
        let s = c.param1 as f64;
        if !(0.0..=3600.0).contains(&s) {
            return Err(format!("MORPHWING_STEP refused: {s} s not in [0, 3600]"));
        }
        Ok((s / self.dt()).round() as u64)
    }

    /// Restart trimmed at `target` (time and position restart too).
    pub fn reset_to(&mut self, target: &TrimTarget) -> Result<(), String> {
        let g = Guidance::new(self.model, Self::settings(&self.params), target)
            .map_err(|e| e.to_string())?;
        let t = self.flight.time();
        self.flight.restart(g, t);
        self.landed = false;
        self.mode = Mode::Hold;
        self.setpoint = None;
        self.enter_hold();
        self.params.force(idx::AIRSPEED, target.speed);
        Ok(())
    }

    fn attitude_target(&mut self, s: &SET_ATTITUDE_TARGET_DATA) {
        let ignore_attitude = s
            .type_mask
            .contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE);
        let reject = |v: &mut Self, why: String| {
            v.stats.rejected_setpoints += 1;
            v.health = Health::TargetRejected;
            // One STATUSTEXT per second of simulation at most.
            if v.flight.time() - v.last_rejection_note >= 1.0 {
                v.last_rejection_note = v.flight.time();
                v.note(MavSeverity::MAV_SEVERITY_WARNING, why);
            }
        };
        if ignore_attitude {
            reject(
                self,
                "Body-rate targets refused: send an attitude (type_mask 7)".into(),
            );
            return;
        }
        let q = [s.q[0] as f64, s.q[1] as f64, s.q[2] as f64, s.q[3] as f64];
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !n.is_finite() || !(0.9..=1.1).contains(&n) {
            reject(
                self,
                format!("Attitude target refused: |q| = {n:.3} not a unit quaternion"),
            );
            return;
        }
        let q = q.map(|x| x / n);
        self.setpoint = Some((q, self.flight.time().max(self.rx_time)));
        self.stats.setpoints += 1;
        if self.health == Health::TargetRejected {
            self.health = Health::Ok;
        }
    }

    /// Unit direction of the flown path (NED).
    pub fn flight_path(&self) -> Vector3<f64> {
        let x = &self.flight.air_state();
        let v_n =
            dcm_from_quat(&x.fixed_rows::<4>(3).into_owned()) * x.fixed_rows::<3>(7).into_owned();
        let n = v_n.norm();
        if n > 1e-6 && n.is_finite() {
            v_n / n
        } else {
            Vector3::x()
        }
    }

    /// The path the attitude targets are relative to now: the path at
    /// OFFBOARD entry, turned by the coordinated turns flown since.
    pub fn reference_path(&self) -> Vector3<f64> {
        crate::dynamics::frames::rot_z(self.flight.turn_heading()) * self.path_ref
    }

    /// The trim target the guidance flies now.
    ///
    /// OFFBOARD: the attitude's 3-2-1 angles relative to the reference path
    /// ([`Self::reference_path`]). Wings level (|roll| below
    /// [`TURN_ROLL_MIN`]) is the NPAS target: pitch → α, heading → β = −(yaw
    /// relative to the path). A roll is a coordinated level turn at that
    /// bank with zero aerodynamic sideslip
    /// ([`TrimTarget::coordinated_turn`]); its yaw is ignored (the heading changes all
    /// the turn long, as in a fixed-wing autopilot's attitude mode).
    pub fn trim_target(&self) -> TrimTarget {
        let speed = self.params.get(idx::AIRSPEED);
        match (self.mode, self.setpoint) {
            (Mode::Offboard, Some((q, _))) => {
                let (a, b, r) = target_from_attitude(&q, &self.reference_path());
                // The guidance clamps to the trim space; keep the angles in
                // its domain (|angle| < 90°) first.
                let lim = 1.5;
                let (a, b, r) = (a.clamp(-lim, lim), b.clamp(-lim, lim), r.clamp(-lim, lim));
                if r.abs() >= TURN_ROLL_MIN {
                    TrimTarget::coordinated_turn(speed, a, r)
                } else {
                    TrimTarget {
                        speed,
                        alpha: a,
                        beta: b,
                        roll: 0.0,
                    }
                }
            }
            _ => TrimTarget {
                speed,
                alpha: self.params.get(idx::HOLD_ALPHA),
                beta: 0.0,
                roll: 0.0,
            },
        }
    }

    /// The simulation time of the next stream sample after `t`, if any
    /// stream is on.
    fn due_times(&mut self, t0: f64, t1: f64) -> Vec<(f64, usize)> {
        let mut due = Vec::new();
        for (i, s) in self.streams.iter_mut().enumerate() {
            if s.interval <= 0.0 {
                continue;
            }
            if s.next < t0 {
                // Catch up without a burst (after a rate change or reset).
                s.next = t0;
            }
            while s.next <= t1 {
                if s.next > t0 || (t0 == 0.0 && s.next == 0.0) {
                    due.push((s.next, i));
                }
                s.next += s.interval;
            }
        }
        due.sort_by(|a, b| a.0.total_cmp(&b.0));
        due
    }

    /// Advance one guidance tick; telemetry sampled inside it goes to `out`
    /// with its simulation time; immediate messages (STATUSTEXT) with the
    /// tick's start time.
    pub fn tick(&mut self, out: &mut Vec<Timed>) {
        if self.landed {
            self.tick_on_ground(out);
            return;
        }
        let dt = self.dt();
        let t0 = self.flight.time();
        let t1 = t0 + dt;
        // Failsafe: OFFBOARD without setpoints.
        if self.mode == Mode::Offboard {
            let last = self.setpoint.map(|(_, ts)| ts).unwrap_or(f64::NEG_INFINITY);
            if t0 - last > self.offboard_timeout() {
                self.offboard_failsafe();
            }
        }
        if self.mode != Mode::Offboard {
            self.path_ref = self.flight_path();
        }
        let target = self.trim_target();
        let closed = self.flight.feedback().is_some();
        // The frame the target is relative to. HOLD with feedback keeps the
        // heading it was entered with (wings level) and its height by an
        // outer loop on the inner attitude loop: the path frame is tilted to
        // the climb angle that closes the height error in HOLD_HEIGHT_TIME
        // (at most HOLD_CLIMB_RATE); TAKEOFF climbs the same way to its
        // altitude, LAND tilts it to the glide and the flare
        // (`climb_command`); without feedback HOLD trims level flight along
        // whatever path is flown.
        let origin = Vector3::zeros();
        let frame = match self.mode {
            Mode::Hold | Mode::Takeoff | Mode::Land if closed => {
                let climb = self.climb_command(self.height());
                let want = (climb / target.speed.max(1.0)).clamp(-0.5, 0.5).asin();
                let step = CLIMB_ANGLE_RATE * dt;
                self.climb_angle += (want - self.climb_angle).clamp(-step, step);
                let gamma = self.climb_angle;
                let chi = self.hold_ref.0;
                let dir = Vector3::new(
                    gamma.cos() * chi.cos(),
                    gamma.cos() * chi.sin(),
                    -gamma.sin(),
                );
                Frame::of_path(&dir, origin)
            }
            _ => Frame::of_path(&self.path_ref, origin),
        };
        let due = self.due_times(t0, t1);
        let mut times: Vec<f64> = due.iter().map(|d| d.0).collect();
        times.dedup();
        let mut samples: Vec<(f64, StateVec, Inputs)> = Vec::with_capacity(times.len());
        let tick = self.flight.tick(
            Command::Track(&target),
            &frame,
            self.armed,
            &times,
            |ts, xs, u| samples.push((ts, *xs, *u)),
        );
        match &tick.rejected {
            None => {
                if self.health != Health::TargetRejected || self.mode != Mode::Offboard {
                    self.health = if tick.command.healthy {
                        Health::Ok
                    } else {
                        Health::SolveFailed
                    };
                }
            }
            Some(e) => {
                self.health = Health::TargetRejected;
                tracing::debug!("guidance refused {target:?}: {e}");
            }
        }
        if let Some(fb) = &tick.feedback {
            if fb.design_failed && t0 - self.last_feedback_note >= 1.0 {
                self.last_feedback_note = t0;
                let why = self
                    .flight
                    .feedback()
                    .and_then(|f| f.last_error())
                    .map(|e| e.to_string())
                    .unwrap_or_default();
                self.note(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    format!(
                        "Feedback gains failed at a {:.3} b {:.3}: {why}; open loop",
                        tick.command.commanded.alpha, tick.command.commanded.beta
                    ),
                );
            }
        }
        self.stats.ticks += 1;
        for (ts, i) in due {
            let Some((_, xs, u)) = samples.iter().find(|s| s.0 == ts) else {
                continue;
            };
            let (xs, u) = (*xs, *u);
            self.emit(i, ts, &xs, &u, out);
        }
        // Departure or divergence: report and restart.
        if let Some(why) = tick.departure {
            self.note(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                format!("Departed at t={t1:.1}s: {why}"),
            );
            self.restart_after("departure");
        } else if self.height() <= 0.0 {
            self.ground_contact(t1);
        } else if self.mode == Mode::Takeoff
            && (self.height() - self.takeoff_height).abs() <= TAKEOFF_DONE
        {
            self.mode = Mode::Hold;
            self.enter_hold();
            self.hold_ref.1 = START_HEIGHT - self.takeoff_height;
            self.note(
                MavSeverity::MAV_SEVERITY_INFO,
                format!("Takeoff complete at {:.1} m: HOLD", self.height()),
            );
        }
    }

    /// A tick on the ground: time runs, the telemetry samples the vehicle at
    /// rest, nothing is integrated.
    fn tick_on_ground(&mut self, out: &mut Vec<Timed>) {
        let dt = self.dt();
        let t0 = self.flight.time();
        let x = *self.flight.state();
        let u = *self.flight.commanded();
        for (ts, i) in self.due_times(t0, t0 + dt) {
            self.emit(i, ts, &x, &u, out);
        }
        self.flight.rest(x, dt);
        self.stats.ticks += 1;
    }

    /// Stream `i`'s message(s) at time `ts` of state `x` and inputs `u`.
    fn emit(&mut self, i: usize, ts: f64, x: &StateVec, u: &Inputs, out: &mut Vec<Timed>) {
        let id = self.streams[i].id;
        if id == NAMED_VALUE_FLOAT_DATA::ID {
            for k in 0..NAMED_VALUES.len() {
                out.push((ts, self.named_value(k, ts, x, u)));
            }
            self.stats.telemetry += NAMED_VALUES.len() as u64;
        } else if let Some(m) = self.message(id, ts, x, u) {
            out.push((ts, m));
            self.stats.telemetry += 1;
        }
    }

    fn autopilot_version(&self) -> MavMessage {
        let v = env!("CARGO_PKG_VERSION");
        let mut parts = v.split('.').map(|p| p.parse::<u32>().unwrap_or(0));
        let (ma, mi, pa) = (
            parts.next().unwrap_or(0),
            parts.next().unwrap_or(0),
            parts.next().unwrap_or(0),
        );
        MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
            capabilities: MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
            uid: 0x4d57_0000_0000_0000 | self.cfg.system_id as u64,
            flight_sw_version: (ma << 24) | (mi << 16) | (pa << 8) | 0xff,
            middleware_sw_version: 0,
            os_sw_version: 0,
            board_version: 0,
            vendor_id: 0,
            product_id: 0,
            flight_custom_version: *b"morphwng",
            middleware_custom_version: [0; 8],
            os_custom_version: [0; 8],
            uid2: [0; 18],
        })
    }

    fn geo(&self, x: &StateVec) -> (i32, i32, i32, i32) {
        let (lat0, lon0, alt0) = HOME;
        let lat = lat0 + (x[0] / EARTH_RADIUS).to_degrees();
        let lon = lon0 + (x[1] / (EARTH_RADIUS * lat0.to_radians().cos())).to_degrees();
        let alt = alt0 + START_HEIGHT - x[2];
        (
            (lat * 1e7).round() as i32,
            (lon * 1e7).round() as i32,
            (alt * 1e3).round() as i32,
            ((START_HEIGHT - x[2]) * 1e3).round() as i32,
        )
    }

    fn named_value(&self, k: usize, ts: f64, x: &StateVec, u: &Inputs) -> MavMessage {
        let s = FlightSnapshot::of(&self.flight.mean_air().air_relative(x));
        let c = self.flight.guidance().command();
        let v = match k {
            0 => s.alpha,
            1 => s.beta,
            2 => c.requested.alpha,
            3 => c.requested.beta,
            4 => u.left.angles[1],
            5 => u.right.angles[1],
            6 => u.elevator,
            7 => u.rudder,
            _ => {
                if c.clamped {
                    1.0
                } else {
                    0.0
                }
            }
        };
        MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
            time_boot_ms: (ts * 1e3).round() as u32,
            value: v as f32,
            name: NAMED_VALUES[k.min(NAMED_VALUES.len() - 1)].into(),
        })
    }

    /// The morph-state message at time `ts`.
    pub fn morph_state(&self, ts: f64, x: &StateVec, u: &Inputs) -> MORPHWING_MORPH_STATE_DATA {
        // The guidance's air data: relative to the steady wind.
        let s = FlightSnapshot::of(&self.flight.mean_air().air_relative(x));
        let c = self.flight.guidance().command();
        let cu = *self.flight.commanded();
        let (l, r) = (u.left.angles, u.right.angles);
        let (cl, cr) = (cu.left.angles, cu.right.angles);
        let morph = c.controls.config;
        let fb = self.flight.last_feedback().copied().unwrap_or(
            crate::guidance::feedback::FeedbackOutput {
                controls: c.controls,
                delta: [0.0; crate::guidance::feedback::N_INPUTS],
                saturated: false,
                active: self.flight.feedback().is_some(),
                design_failed: false,
            },
        );
        MORPHWING_MORPH_STATE_DATA {
            time_boot_ms: (ts * 1e3).round() as u32,
            sweep_left: l[0] as f32,
            sweep_right: r[0] as f32,
            dihedral_left: l[1] as f32,
            dihedral_right: r[1] as f32,
            incidence_left: l[2] as f32,
            incidence_right: r[2] as f32,
            sweep_left_cmd: cl[0] as f32,
            sweep_right_cmd: cr[0] as f32,
            dihedral_left_cmd: cl[1] as f32,
            dihedral_right_cmd: cr[1] as f32,
            incidence_left_cmd: cl[2] as f32,
            incidence_right_cmd: cr[2] as f32,
            elevator: u.elevator as f32,
            rudder: u.rudder as f32,
            thrust: u.thrust as f32,
            elevator_cmd: cu.elevator as f32,
            rudder_cmd: cu.rudder as f32,
            thrust_cmd: if self.armed { cu.thrust as f32 } else { 0.0 },
            target_alpha: c.requested.alpha as f32,
            target_beta: c.requested.beta as f32,
            target_roll: c.requested.roll as f32,
            target_airspeed: c.requested.speed as f32,
            trim_alpha: c.commanded.alpha as f32,
            trim_beta: c.commanded.beta as f32,
            alpha: s.alpha as f32,
            beta: s.beta as f32,
            airspeed: s.airspeed as f32,
            gamma: morph.gamma as f32,
            guidance_failures: c.failures.min(u32::MAX as u64) as u32,
            clamped: c.clamped as u8,
            limiting_control: limit_code(c.limiting_control),
            constraint_side: match morph.side {
                ConstraintSide::Inboard => {
                    MorphwingConstraintSide::MORPHWING_CONSTRAINT_SIDE_INBOARD
                }
                ConstraintSide::Outboard => {
                    MorphwingConstraintSide::MORPHWING_CONSTRAINT_SIDE_OUTBOARD
                }
                ConstraintSide::Left => MorphwingConstraintSide::MORPHWING_CONSTRAINT_SIDE_LEFT,
                ConstraintSide::Right => MorphwingConstraintSide::MORPHWING_CONSTRAINT_SIDE_RIGHT,
            },
            failed_channels: self.failed_channels(),
            morph_dof: match morph.dof {
                MorphDof::Dihedral => MorphwingMorphDof::MORPHWING_MORPH_DOF_DIHEDRAL,
                MorphDof::Sweep => MorphwingMorphDof::MORPHWING_MORPH_DOF_SWEEP,
            },
            active_wing: match c.controls.active {
                crate::dynamics::Side::Left => 0,
                crate::dynamics::Side::Right => 1,
            },
            guidance_health: match self.health {
                Health::Ok => MorphwingGuidanceHealth::MORPHWING_GUIDANCE_HEALTH_OK,
                Health::SolveFailed => {
                    MorphwingGuidanceHealth::MORPHWING_GUIDANCE_HEALTH_SOLVE_FAILED
                }
                Health::TargetRejected => {
                    MorphwingGuidanceHealth::MORPHWING_GUIDANCE_HEALTH_TARGET_REJECTED
                }
                Health::Diverged => MorphwingGuidanceHealth::MORPHWING_GUIDANCE_HEALTH_DIVERGED,
            },
            fb_thrust: fb.delta[0] as f32,
            fb_elevator: fb.delta[1] as f32,
            fb_rudder: fb.delta[2] as f32,
            fb_incidence_sym: fb.delta[3] as f32,
            fb_incidence_asym: fb.delta[4] as f32,
            fb_morph: fb.delta[5] as f32,
            feedback: if self.flight.feedback().is_none() {
                MorphwingFeedback::MORPHWING_FEEDBACK_OFF
            } else if !fb.active {
                MorphwingFeedback::MORPHWING_FEEDBACK_OPEN_LOOP
            } else if fb.saturated {
                MorphwingFeedback::MORPHWING_FEEDBACK_SATURATED
            } else {
                MorphwingFeedback::MORPHWING_FEEDBACK_ACTIVE
            },
        }
    }

    /// Any streamable message, at time `ts` for state `x` and inputs `u`.
    pub fn message(&self, id: u32, ts: f64, x: &StateVec, u: &Inputs) -> Option<MavMessage> {
        let ms = (ts * 1e3).round() as u32;
        let us = (ts * 1e6).round() as u64;
        let c_nb = dcm_from_quat(&x.fixed_rows::<4>(3).into_owned());
        let v_n = c_nb * x.fixed_rows::<3>(7).into_owned();
        let (roll, pitch, yaw) = euler_321(&c_nb);
        let (lat, lon, alt, rel) = self.geo(x);
        let heading = yaw.to_degrees().rem_euclid(360.0);
        let thrust_max = self.hi[0].max(1e-9);
        Some(match id {
            ATTITUDE_DATA::ID => MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: ms,
                roll: roll as f32,
                pitch: pitch as f32,
                yaw: yaw as f32,
                rollspeed: x[10] as f32,
                pitchspeed: x[11] as f32,
                yawspeed: x[12] as f32,
            }),
            ATTITUDE_QUATERNION_DATA::ID => {
                MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
                    time_boot_ms: ms,
                    q1: x[3] as f32,
                    q2: x[4] as f32,
                    q3: x[5] as f32,
                    q4: x[6] as f32,
                    rollspeed: x[10] as f32,
                    pitchspeed: x[11] as f32,
                    yawspeed: x[12] as f32,
                    repr_offset_q: [0.0; 4],
                })
            }
            GLOBAL_POSITION_INT_DATA::ID => {
                MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                    time_boot_ms: ms,
                    lat,
                    lon,
                    alt,
                    relative_alt: rel,
                    vx: (v_n.x * 100.0) as i16,
                    vy: (v_n.y * 100.0) as i16,
                    vz: (v_n.z * 100.0) as i16,
                    hdg: (heading * 100.0) as u16,
                })
            }
            LOCAL_POSITION_NED_DATA::ID => {
                MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                    time_boot_ms: ms,
                    x: x[0] as f32,
                    y: x[1] as f32,
                    z: (x[2] - START_HEIGHT) as f32,
                    vx: v_n.x as f32,
                    vy: v_n.y as f32,
                    vz: v_n.z as f32,
                })
            }
            VFR_HUD_DATA::ID => MavMessage::VFR_HUD(VFR_HUD_DATA {
                // What a pitot sees: relative to all of the air's motion.
                airspeed: (v_n - self.air_at(ts).wind_n).norm() as f32,
                groundspeed: (v_n.x.hypot(v_n.y)) as f32,
                alt: (alt as f64 * 1e-3) as f32,
                climb: (-v_n.z) as f32,
                heading: heading as i16,
                throttle: ((u.thrust / thrust_max).clamp(0.0, 1.0) * 100.0) as u16,
            }),
            SYS_STATUS_DATA::ID => {
                use MavSysStatusSensor as S;
                let present = S::MAV_SYS_STATUS_SENSOR_3D_GYRO
                    | S::MAV_SYS_STATUS_SENSOR_3D_ACCEL
                    | S::MAV_SYS_STATUS_SENSOR_3D_MAG
                    | S::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                    | S::MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
                    | S::MAV_SYS_STATUS_SENSOR_GPS
                    | S::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
                    | S::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                    | S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
                    | S::MAV_SYS_STATUS_AHRS
                    | S::MAV_SYS_STATUS_SENSOR_BATTERY
                    | S::MAV_SYS_STATUS_PREARM_CHECK;
                let mut health = present;
                if self.health != Health::Ok {
                    health.remove(S::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION);
                }
                if self.failed_channels() != 0 {
                    health.remove(S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS);
                }
                MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                    onboard_control_sensors_present: present,
                    onboard_control_sensors_enabled: present,
                    onboard_control_sensors_health: health,
                    load: 0,
                    voltage_battery: 16_800,
                    current_battery: -1,
                    drop_rate_comm: 0,
                    errors_comm: self.link_errors.min(u16::MAX as u64) as u16,
                    errors_count1: self.stats.rejected_setpoints.min(u16::MAX as u64) as u16,
                    errors_count2: self.stats.wrong_target.min(u16::MAX as u64) as u16,
                    errors_count3: 0,
                    errors_count4: 0,
                    battery_remaining: 100,
                    onboard_control_sensors_present_extended: MavSysStatusSensorExtended::empty(),
                    onboard_control_sensors_enabled_extended: MavSysStatusSensorExtended::empty(),
                    onboard_control_sensors_health_extended: MavSysStatusSensorExtended::empty(),
                })
            }
            EXTENDED_SYS_STATE_DATA::ID => {
                MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
                    vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
                    landed_state: self.landed_state(),
                })
            }
            GPS_RAW_INT_DATA::ID => MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                time_usec: us,
                lat,
                lon,
                alt,
                eph: 50,
                epv: 80,
                vel: (v_n.x.hypot(v_n.y) * 100.0) as u16,
                cog: (v_n.y.atan2(v_n.x).to_degrees().rem_euclid(360.0) * 100.0) as u16,
                fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
                satellites_visible: 16,
                alt_ellipsoid: alt,
                h_acc: 500,
                v_acc: 800,
                vel_acc: 100,
                hdg_acc: 0,
                yaw: 0,
            }),
            HOME_POSITION_DATA::ID => MavMessage::HOME_POSITION(HOME_POSITION_DATA {
                latitude: (HOME.0 * 1e7) as i32,
                longitude: (HOME.1 * 1e7) as i32,
                altitude: (HOME.2 * 1e3) as i32,
                x: 0.0,
                y: 0.0,
                z: START_HEIGHT as f32,
                q: [1.0, 0.0, 0.0, 0.0],
                approach_x: 0.0,
                approach_y: 0.0,
                approach_z: 0.0,
                time_usec: us,
            }),
            MORPHWING_MORPH_STATE_DATA::ID => {
                MavMessage::MORPHWING_MORPH_STATE(self.morph_state(ts, x, u))
            }
            ACTUATOR_OUTPUT_STATUS_DATA::ID => {
                let mut a = [0f32; 32];
                let ch = [
                    u.thrust / thrust_max,
                    u.elevator,
                    u.rudder,
                    u.left.angles[0],
                    u.left.angles[1],
                    u.left.angles[2],
                    u.right.angles[0],
                    u.right.angles[1],
                    u.right.angles[2],
                ];
                for (d, s) in a.iter_mut().zip(ch) {
                    *d = s as f32;
                }
                MavMessage::ACTUATOR_OUTPUT_STATUS(ACTUATOR_OUTPUT_STATUS_DATA {
                    time_usec: us,
                    active: ch.len() as u32,
                    actuator: a,
                })
            }
            ATTITUDE_TARGET_DATA::ID => {
                let c = self.flight.guidance().command();
                let q = crate::dynamics::frames::quat_from_euler(
                    c.commanded.roll,
                    c.commanded.alpha,
                    -c.commanded.beta,
                );
                MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
                    time_boot_ms: ms,
                    q: [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32],
                    body_roll_rate: 0.0,
                    body_pitch_rate: 0.0,
                    body_yaw_rate: 0.0,
                    thrust: ((c.controls.thrust / thrust_max).clamp(0.0, 1.0)) as f32,
                    type_mask: AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                        | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                        | AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE,
                })
            }
            AUTOPILOT_VERSION_DATA::ID => self.autopilot_version(),
            HEARTBEAT_DATA::ID => self.heartbeat(),
            NAMED_VALUE_FLOAT_DATA::ID => self.named_value(0, ts, x, u),
            WIND_COV_DATA::ID => {
                // The true wind at the vehicle (steady + gust + turbulence);
                // the variances are the turbulence model's σ_u², σ_w².
                let w = self.air_at(ts).wind_n;
                let (vh, vv) = self.turbulence_variance(x);
                MavMessage::WIND_COV(WIND_COV_DATA {
                    time_usec: us,
                    wind_x: w.x as f32,
                    wind_y: w.y as f32,
                    wind_z: w.z as f32,
                    var_horiz: vh as f32,
                    var_vert: vv as f32,
                    wind_alt: (alt as f64 * 1e-3) as f32,
                    horiz_accuracy: 0.0,
                    vert_accuracy: 0.0,
                })
            }
            _ => return None,
        })
    }

    /// The air's motion at time `ts` of the last tick.
    fn air_at(&self, ts: f64) -> crate::dynamics::AirMotion {
        self.flight
            .atmosphere()
            .map(|a| a.at(ts))
            .unwrap_or(crate::dynamics::AirMotion::STILL)
    }

    /// The turbulence's horizontal and vertical variances at the state's
    /// height, (m/s)²; zero without turbulence.
    fn turbulence_variance(&self, x: &StateVec) -> (f64, f64) {
        let Some(i) = self
            .flight
            .atmosphere()
            .and_then(|a| a.settings().intensity())
        else {
            return (0.0, 0.0);
        };
        let sc = crate::atmosphere::dryden::scales((START_HEIGHT - x[2]).max(0.0), i);
        (sc.sigma[0].powi(2), sc.sigma[2].powi(2))
    }

    /// The simulation time the wall clock stands for now (real-time and
    /// speed-up pacing; never set in lockstep): incoming setpoints are
    /// stamped with the later of it and the simulation time.
    pub fn set_receive_time(&mut self, t: f64) {
        self.rx_time = if t.is_finite() { t } else { self.flight.time() };
    }

    /// MESSAGE_INTERVAL for message `id` (a command parameter), as PX4
    /// answers it: the interval in µs of simulation time, -1 for a stream
    /// turned off, 0 for a message not streamed; `None` for a bad id.
    fn message_interval(&self, id: f32) -> Option<MavMessage> {
        if !id.is_finite() || id < 0.0 || id > u16::MAX as f32 {
            return None;
        }
        let id = id as u32;
        let interval_us = if id == HEARTBEAT_DATA::ID {
            1_000_000
        } else {
            match self.streams.iter().find(|s| s.id == id) {
                Some(s) if s.interval > 0.0 => (s.interval * 1e6).round() as i32,
                Some(_) => -1,
                None => 0,
            }
        };
        Some(MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
            interval_us,
            message_id: id as u16,
        }))
    }

    /// Frames dropped on the links so far (reported in SYS_STATUS
    /// `errors_comm`).
    pub fn set_link_errors(&mut self, n: u64) {
        self.link_errors = n;
    }

    /// The vehicle's weight, N.
    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// MAVLink header of the vehicle's frames (sequence set by the sender).
    pub fn mav_header(&self) -> MavHeader {
        MavHeader {
            system_id: self.cfg.system_id as u32,
            component_id: 1,
            sequence: 0,
        }
    }
}

#[cfg(test)]
mod tests;
