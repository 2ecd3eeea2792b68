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
use std::sync::Arc;

use mavlink_core::{MavHeader, Message, MessageData};

use super::dialect::morphwing::*;
use super::params::{self, idx, ParamKind, Params};
use crate::aircraft::Aircraft;
use crate::dynamics::{
    frames::{dcm_from_quat, euler_321},
    FlightSnapshot, Inputs, Model, StateVec, OMEGA, POS, QUAT, VEL,
};
use crate::flight::{Command, Flight, FlightConfig, Frame};
use crate::guidance::feedback::FeedbackSettings;
use crate::guidance::{actuator::CHANNELS, ActuatorModel, Guidance, GuidanceSettings};
use crate::integrate::DopriSettings;
use crate::trim::{ConstraintSide, Limit, MorphConfig, MorphDof, NewtonSettings, TrimTarget};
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

/// Departures (and crashes) in a row, each within
/// [`modes::DEPARTURE_WINDOW`] of the last: how many, since when, the last
/// one, and when the vehicle last said it keeps departing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DepartureRun {
    count: u32,
    since: f64,
    last: f64,
    said: f64,
}

impl Default for DepartureRun {
    fn default() -> Self {
        Self {
            count: 0,
            since: f64::NEG_INFINITY,
            last: f64::NEG_INFINITY,
            said: f64::NEG_INFINITY,
        }
    }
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

/// The MORPHWING_LIMIT code of a limiting control (None: not clamped).
pub fn limit_code(limit: Option<Limit>) -> MorphwingLimit {
    match limit {
        None => MorphwingLimit::MORPHWING_LIMIT_NONE,
        Some(Limit::Thrust) => MorphwingLimit::MORPHWING_LIMIT_THRUST,
        Some(Limit::Elevator) => MorphwingLimit::MORPHWING_LIMIT_ELEVATOR,
        Some(Limit::Rudder) => MorphwingLimit::MORPHWING_LIMIT_RUDDER,
        Some(Limit::IncidenceSym) => MorphwingLimit::MORPHWING_LIMIT_INCIDENCE_SYM,
        Some(Limit::IncidenceAsym) => MorphwingLimit::MORPHWING_LIMIT_INCIDENCE_ASYM,
        Some(Limit::Dihedral) => MorphwingLimit::MORPHWING_LIMIT_DIHEDRAL,
        Some(Limit::Sweep) => MorphwingLimit::MORPHWING_LIMIT_SWEEP,
        Some(Limit::Fold) => MorphwingLimit::MORPHWING_LIMIT_BRANCH_FOLD,
    }
}

/// The limiting control's name of a MORPHWING_LIMIT code (a client's
/// decoding): None when not clamped, `other` for a code this vehicle does
/// not send.
pub fn limit_name(code: MorphwingLimit) -> Option<&'static str> {
    match code {
        MorphwingLimit::MORPHWING_LIMIT_NONE => None,
        c => Some(
            Limit::ALL
                .into_iter()
                .find(|l| limit_code(Some(*l)) == c)
                .map_or("other", Limit::name),
        ),
    }
}

/// A message with the simulation time it describes.
pub type Timed = (f64, MavMessage);

/// One vehicle.
pub struct Vehicle {
    model: Arc<Model>,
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
    /// Why the feedback flies open loop (its design failed), as last said:
    /// said again only when the reason changes, and gains that come back
    /// are said once. `None` while it has gains.
    feedback_open_loop: Option<std::mem::Discriminant<crate::guidance::feedback::DesignError>>,
    /// The run of departures and crashes, each within
    /// [`modes::DEPARTURE_WINDOW`] of the last ([`Vehicle::count_departure`]).
    departures: DepartureRun,
    /// The last departure or crash has not been restarted from
    /// (`MW_AUTO_RESET` 0, or the reset failed): the state still departs,
    /// tick after tick, and that is the same departure.
    still_departed: bool,
    /// The failure texts said during the run of departures: a restart
    /// into the same failure does not say them again (a new one is said).
    run_texts: Vec<String>,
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

/// `text` in ASCII for a STATUSTEXT: the symbols the vehicle's texts use
/// spelled out (° → " deg", π → "pi", α → "alpha", ≤ → "<=", − → "-", …),
/// any other non-ASCII character as `?`. MAVLink defines the text as
/// `char[50]` and pymavlink decodes it as ASCII: UTF-8 bytes came out as
/// replacement characters (`below 90�� (��/2 rad)`).
pub fn ascii_text(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if c.is_ascii() {
            out.push(c);
            continue;
        }
        out.push_str(match c {
            '°' => " deg",
            'π' => "pi",
            'α' => "alpha",
            'β' => "beta",
            'γ' => "gamma",
            'Γ' => "Gamma",
            'δ' => "delta",
            'θ' => "theta",
            'φ' => "phi",
            'ψ' => "psi",
            'χ' => "chi",
            'ω' => "omega",
            'σ' => "sigma",
            'τ' => "tau",
            'μ' | 'µ' => "u",
            '≤' => "<=",
            '≥' => ">=",
            '≠' => "!=",
            '≈' => "~",
            '±' => "+-",
            '×' => "x",
            '·' => "*",
            '−' | '–' | '—' => "-",
            '→' => "->",
            '←' => "<-",
            '∞' => "inf",
            '…' => "...",
            '‘' | '’' => "'",
            '“' | '”' => "\"",
            '²' => "^2",
            '³' => "^3",
            '⁻' => "^-",
            '¹' => "^1",
            _ => "?",
        });
    }
    out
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
    pub fn new(model: Arc<Model>, aircraft: &Aircraft, cfg: VehicleConfig) -> Result<Self, String> {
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
        let guidance = Guidance::new(model.clone(), settings, &cfg.initial)
            .map_err(|e| format!("initial trim at {:?}: {e}", cfg.initial))?;
        let mut flight = Flight::new(model.clone(), guidance, Self::flight_config(&params), 0.0);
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
        let weight = model.mass() * aircraft.gravity;
        let mut v = Self {
            model,
            hi,
            weight,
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
            feedback_open_loop: None,
            departures: DepartureRun::default(),
            still_departed: false,
            run_texts: Vec::new(),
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
            ..crate::mission::run::loop_defaults(Self::feedback_on(p))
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

    /// `MW_FB_PROT_RATE` as a rate (0 is unlimited).
    fn protect_rate(p: &Params) -> f64 {
        let r = p.get(idx::FB_PROT_RATE);
        if r > 0.0 {
            r
        } else {
            f64::INFINITY
        }
    }

    fn flight_config(p: &Params) -> FlightConfig {
        let dt = 1.0 / p.get(idx::GUID_RATE);
        FlightConfig {
            dt,
            dopri: Self::dopri_settings(p),
            actuator: ActuatorModel::Perfect,
            feedback: Self::feedback_on(p).then(|| FeedbackSettings {
                gust_feedforward: p.get(idx::FB_GUST) >= 0.5,
                protect_rate: Self::protect_rate(p),
                ..FeedbackSettings::default()
            }),
        }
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
            held_sweep: 0.0,
            held: Default::default(),
        }
    }

    fn dopri_settings(p: &Params) -> DopriSettings {
        DopriSettings {
            rtol: p.get(idx::RTOL),
            atol: p.get(idx::ATOL),
            h_max: 1.0 / p.get(idx::GUID_RATE),
            max_steps: 5000,
            blocks: Some(&crate::dynamics::FLIGHT_ERROR_BLOCKS),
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

    /// The simulation time the wall clock stands for now (real-time and
    /// speed-up pacing; never set in lockstep): incoming setpoints are
    /// stamped with the later of it and the simulation time.
    pub fn set_receive_time(&mut self, t: f64) {
        self.rx_time = if t.is_finite() { t } else { self.flight.time() };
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

mod commands;
pub(crate) use commands::ack;
mod modes;
mod telemetry;
mod tick;

#[cfg(test)]
mod tests;
