//! Missions over the wire: fly a mission spec against a running SITL
//! vehicle by MAVLink (`morphwing mission run --via …`) and judge it with
//! the same criteria as the headless runner.
//!
//! The runner sets the vehicle up by parameters (Γ, constraint side, morph
//! DOF, guidance rate, tolerances), restarts it trimmed at the path's start
//! (MAV_CMD_MORPHWING_RESET), asks for the state telemetry at the guidance
//! rate, enters OFFBOARD and streams one SET_ATTITUDE_TARGET per guidance
//! tick (in `precomputed` mode the next tick's target, as the headless
//! runner's precomputed commands know it). On a lockstep vehicle each tick
//! is one MAV_CMD_MORPHWING_STEP, so the flight is the headless one; on a
//! real-time vehicle the setpoints keep wall-clock pace (`SIM_SPEEDUP`).
//!
//! The flown state is rebuilt from ATTITUDE_QUATERNION, LOCAL_POSITION_NED
//! and ACTUATOR_OUTPUT_STATUS at common time stamps, and the tip flow for
//! the reduced-frequency spectra is evaluated from it with the local model
//! (morph rates are not on the wire: wings are taken as momentarily still).

use std::collections::BTreeMap;
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use mavlink_core::MessageData;

use super::run::{departure, judge, MissionResult, MissionSample};
use super::spec::{FeedbackMode, GuidanceMode, MissionSpec};
use crate::aircraft::{AeroProfile, Aircraft};
use crate::dynamics::frames::{dcm_from_quat, quat_from_euler};
use crate::dynamics::{FlightSnapshot, Inputs, Model, StateVec, WingMorph};
use crate::guidance::ActuatorModel;
use crate::sim::tip_flow;
use crate::sitl::client::Client;
use crate::sitl::dialect::morphwing::*;
use crate::sitl::vehicle::{limit_name, START_HEIGHT};
use crate::trim::{ConstraintSide, MorphDof};

/// Where the vehicle is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Via {
    /// Listen here for the vehicle's frames (as MAVSDK's `udpin://`).
    Udpin(SocketAddr),
    /// Send to the vehicle's local port; it answers its peers.
    Udpout(SocketAddr),
    /// Start a lockstep vehicle (`morphwing serve --lockstep`) for the run.
    Spawn,
}

impl std::fmt::Display for Via {
    /// As given on the command line: `udpin:HOST:PORT`, `udpout:HOST:PORT`,
    /// `spawn`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Via::Udpin(a) => write!(f, "udpin:{a}"),
            Via::Udpout(a) => write!(f, "udpout:{a}"),
            Via::Spawn => write!(f, "spawn"),
        }
    }
}

impl Via {
    /// Parse `udpin:HOST:PORT`, `udpout:HOST:PORT` or `spawn`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let addr = |a: &str| {
            use std::net::ToSocketAddrs;
            a.to_socket_addrs()
                .map_err(|e| format!("--via {s:?}: {e}"))?
                .next()
                .ok_or_else(|| format!("--via {s:?}: no address"))
        };
        if s == "spawn" {
            Ok(Via::Spawn)
        } else if let Some(a) = s.strip_prefix("udpin:") {
            Ok(Via::Udpin(addr(a)?))
        } else if let Some(a) = s.strip_prefix("udpout:") {
            Ok(Via::Udpout(addr(a)?))
        } else {
            Err(format!(
                "--via {s:?}: expected udpin:HOST:PORT, udpout:HOST:PORT or spawn"
            ))
        }
    }
}

/// Options of a remote run.
#[derive(Debug, Clone)]
pub struct RemoteOptions {
    /// The vehicle.
    pub via: Via,
    /// The `morphwing` binary for [`Via::Spawn`].
    pub bin: PathBuf,
    /// How long to wait for any one answer.
    pub timeout: Duration,
}

/// Connect to the vehicle of `opts`; a spawned one flies `profile`.
fn connect(opts: &RemoteOptions, profile: AeroProfile) -> Result<Client, String> {
    let bind = |a: SocketAddr| UdpSocket::bind(a).map_err(|e| format!("cannot bind UDP {a}: {e}"));
    let (sock, peer, child) = match &opts.via {
        Via::Udpin(a) => (bind(*a)?, None, None),
        Via::Udpout(a) => (bind(SocketAddr::from(([0, 0, 0, 0], 0)))?, Some(*a), None),
        Via::Spawn => {
            // Our socket first, then a vehicle that binds any free port and
            // sends to ours: no port is chosen here and released for the
            // vehicle to bind later, which a parallel process could take in
            // between.
            let sock = UdpSocket::bind("127.0.0.1:0")
                .map_err(|e| format!("cannot bind UDP 127.0.0.1:0: {e}"))?;
            let port = sock.local_addr().map_err(|e| e.to_string())?.port();
            let child = std::process::Command::new(&opts.bin)
                .args([
                    "serve",
                    "--lockstep",
                    "--quiet",
                    "--exit-with",
                    &std::process::id().to_string(),
                    "--no-default-links",
                    "--bind",
                    "127.0.0.1",
                    "--link",
                    &format!("0:127.0.0.1:{port}"),
                    "--aero-profile",
                    profile.name(),
                ])
                .stdin(std::process::Stdio::null())
                .spawn()
                .map_err(|e| format!("cannot start {}: {e}", opts.bin.display()))?;
            (sock, None, Some(child))
        }
    };
    let mut c = Client::new(sock, peer, opts.timeout);
    if let Some(child) = child {
        c.own_process(child);
    }
    // Announce ourselves (udpout) and wait for the autopilot's heartbeat.
    let deadline = Instant::now() + opts.timeout.max(Duration::from_secs(5));
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    });
    loop {
        if c.peer().is_some() {
            let _ = c.send(&hb);
        }
        let step = (Instant::now() + Duration::from_millis(200)).min(deadline);
        while let Some((h, m)) = c.recv(step) {
            if matches!(m, MavMessage::HEARTBEAT(_)) {
                c.set_sysid(h.system_id as u8);
                return Ok(c);
            }
        }
        if Instant::now() >= deadline {
            return Err(format!(
                "no vehicle heartbeat via {} within {:?}",
                opts.via,
                opts.timeout.max(Duration::from_secs(5))
            ));
        }
    }
}

#[derive(Default, Clone)]
struct Row {
    q: Option<[f64; 4]>,
    w: Option<[f64; 3]>,
    pos: Option<[f64; 3]>,
    v_n: Option<[f64; 3]>,
    act: Option<[f64; 9]>,
    clamped: bool,
    limiting: Option<&'static str>,
    failures: u64,
}

/// The vehicle's time of a telemetry message, ms since boot.
fn time_of(m: &MavMessage) -> Option<u32> {
    match m {
        MavMessage::ATTITUDE_QUATERNION(a) => Some(a.time_boot_ms),
        MavMessage::LOCAL_POSITION_NED(l) => Some(l.time_boot_ms),
        MavMessage::MORPHWING_MORPH_STATE(s) => Some(s.time_boot_ms),
        MavMessage::ATTITUDE(a) => Some(a.time_boot_ms),
        MavMessage::ACTUATOR_OUTPUT_STATUS(a) => Some((a.time_usec / 1000) as u32),
        _ => None,
    }
}

fn collect(rows: &mut BTreeMap<u32, Row>, m: &MavMessage) {
    let Some(ms) = time_of(m) else { return };
    match m {
        MavMessage::ATTITUDE_QUATERNION(a) => {
            let r = rows.entry(ms).or_default();
            r.q = Some([a.q1 as f64, a.q2 as f64, a.q3 as f64, a.q4 as f64]);
            r.w = Some([a.rollspeed as f64, a.pitchspeed as f64, a.yawspeed as f64]);
        }
        MavMessage::LOCAL_POSITION_NED(l) => {
            let r = rows.entry(ms).or_default();
            r.pos = Some([l.x as f64, l.y as f64, l.z as f64 + START_HEIGHT]);
            r.v_n = Some([l.vx as f64, l.vy as f64, l.vz as f64]);
        }
        MavMessage::ACTUATOR_OUTPUT_STATUS(a) => {
            let r = rows.entry(ms).or_default();
            r.act = Some(std::array::from_fn(|i| a.actuator[i] as f64));
        }
        MavMessage::MORPHWING_MORPH_STATE(s) => {
            let r = rows.entry(ms).or_default();
            r.clamped = s.clamped != 0;
            r.limiting = limit_name(s.limiting_control);
            r.failures = s.guidance_failures as u64;
        }
        _ => {}
    }
}

/// Fly `spec` against a vehicle over MAVLink and judge it.
pub fn run_mission_remote(spec: &MissionSpec, opts: &RemoteOptions) -> MissionResult {
    let t = std::time::Instant::now();
    let fail = |e: String| MissionResult::failed(spec, e, 0.0);
    let mut r = match fly(spec, opts) {
        Ok(r) => r,
        Err(e) => fail(format!("over MAVLink ({}): {e}", opts.via)),
    };
    r.wall_s = t.elapsed().as_secs_f64();
    r
}

/// The actuator model as a spec writes it.
fn actuator_name(a: &ActuatorModel) -> String {
    match a {
        ActuatorModel::Perfect => "perfect".into(),
        ActuatorModel::RateLimited {
            bandwidth_hz,
            surface_rate,
            morph_rate,
            thrust_rate,
        } => format!(
            "rate_limited (bandwidth_hz {bandwidth_hz}, surface_rate {surface_rate}, morph_rate {morph_rate}, thrust_rate {thrust_rate})"
        ),
    }
}

/// Why `spec` cannot be flown over MAVLink, if it cannot (what the SITL
/// vehicle does not do: an actuator model, scripted faults, wind); the
/// CLI refuses such specs as bad input before flying any.
pub fn remote_refusal(spec: &MissionSpec) -> Option<String> {
    if spec.run.actuator != ActuatorModel::Perfect {
        return Some(format!(
            "actuator model {}: the SITL vehicle's actuators are perfect; run this spec headless",
            actuator_name(&spec.run.actuator)
        ));
    }
    if !spec.faults.is_empty() {
        return Some(
            "[[fault]]: inject failures over MAVLink with MAV_CMD_INJECT_FAILURE on a `serve` vehicle; run this spec headless".into(),
        );
    }
    if spec.vehicle.roll != 0.0 {
        // Sampled at the guidance rate over the whole run.
        let n = (spec.run.duration * spec.run.guidance_rate_hz).ceil() as usize;
        let dt = 1.0 / spec.run.guidance_rate_hz;
        if (0..=n).any(|k| spec.path.at(k as f64 * dt).1 != 0.0) {
            return Some(format!(
                "a sideslip in a turn ([vehicle] roll {}): over MAVLink a banked attitude target is a coordinated turn, its yaw ignored (as PX4's fixed-wing attitude mode), so β cannot be sent; run this spec headless",
                spec.vehicle.roll
            ));
        }
    }
    if spec.wind.is_some_and(|w| !w.is_still()) {
        return Some(
            "[wind]: the lockstep flight over MAVLink is still air for now (set SIM_WIND_*/SIM_TURB* on a `serve` vehicle by PARAM_SET instead); run this spec headless".into(),
        );
    }
    None
}

fn fly(spec: &MissionSpec, opts: &RemoteOptions) -> Result<MissionResult, String> {
    if let Some(why) = remote_refusal(spec) {
        return Err(why);
    }
    let mut ac = match spec.aircraft_path() {
        Some(p) => Aircraft::from_file(&p).map_err(|e| e.to_string())?,
        None => Aircraft::default(),
    };
    if let Some(p) = spec.vehicle.aero_profile {
        ac.aero_profile = p;
    }
    let model = Model::new(&ac).map_err(|e| e.to_string())?;
    let weight = model.mass() * ac.gravity;
    let thrust_max = ac.thrust.limits[1];
    let mut c = connect(opts, ac.aero_profile)?;
    let lockstep = c.param_get("SIM_LOCKSTEP")? >= 0.5;
    let speedup = c.param_get("SIM_SPEEDUP")?.max(1e-6);
    let v = &spec.vehicle;
    let dt = 1.0 / spec.run.guidance_rate_hz;
    c.param_set("MW_AUTO_RESET", 0.0)?;
    c.param_set("MW_GUID_RATE", spec.run.guidance_rate_hz)?;
    c.param_set("MW_RTOL", spec.run.rtol)?;
    c.param_set("MW_ATOL", spec.run.atol)?;
    c.param_set(
        "MW_FB_ENABLE",
        match spec.run.feedback() {
            FeedbackMode::Lqr => 1.0,
            FeedbackMode::None => 0.0,
        },
    )?;
    c.param_set("MW_GAMMA", v.gamma)?;
    c.param_set(
        "MW_CONSTR_SIDE",
        if v.constraint == ConstraintSide::Outboard {
            1.0
        } else {
            0.0
        },
    )?;
    c.param_set(
        "MW_MORPH_DOF",
        if v.morph == MorphDof::Sweep { 1.0 } else { 0.0 },
    )?;
    let us = (dt * 1e6) as f32;
    for id in [
        ATTITUDE_QUATERNION_DATA::ID,
        LOCAL_POSITION_NED_DATA::ID,
        ACTUATOR_OUTPUT_STATUS_DATA::ID,
        MORPHWING_MORPH_STATE_DATA::ID,
    ] {
        let r = c.command(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [id as f32, us, 0.0, 0.0, 0.0, 0.0, 0.0],
            &mut |_| {},
        )?;
        if r != MavResult::MAV_RESULT_ACCEPTED {
            return Err(format!("SET_MESSAGE_INTERVAL {id}: {r:?}"));
        }
    }
    let lookahead = match spec.run.mode {
        GuidanceMode::Precomputed => 1.0,
        GuidanceMode::Guidance => 0.0,
    };
    let setpoint = |t: f64| {
        let (a, b) = spec.path.at(t);
        let q = quat_from_euler(v.roll, a, -b);
        MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
            time_boot_ms: 0,
            q: [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32],
            body_roll_rate: 0.0,
            body_pitch_rate: 0.0,
            body_yaw_rate: 0.0,
            thrust: 0.5,
            target_system: 0,
            target_component: 0,
            type_mask: AttitudeTargetTypemask::from_bits_truncate(7),
            thrust_body: [0.0; 3],
        })
    };
    let mut rows: BTreeMap<u32, Row> = BTreeMap::new();
    let mut sp0 = setpoint(lookahead * dt);
    if let MavMessage::SET_ATTITUDE_TARGET(s) = &mut sp0 {
        s.target_system = c.sysid();
        s.target_component = 1;
    }
    // The reset to the path's start, the first setpoint and OFFBOARD in one
    // burst: the vehicle applies them in order before its next tick, so a
    // paced one (which flies on between round trips: tens of ms of flight
    // each at --speedup 50) does not fly HOLD away from the start first.
    let (a0, b0) = spec.path.at(0.0);
    c.send_command(
        MavCmd::MAV_CMD_MORPHWING_RESET,
        [
            v.speed as f32,
            a0 as f32,
            b0 as f32,
            v.roll as f32,
            0.0,
            0.0,
            0.0,
        ],
    )?;
    c.send(&sp0)?;
    c.send_command(
        MavCmd::MAV_CMD_DO_SET_MODE,
        [129.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )?;
    let reset = c.wait_ack_data(MavCmd::MAV_CMD_MORPHWING_RESET, &mut |_| {})?;
    if reset.result != MavResult::MAV_RESULT_ACCEPTED {
        return Err(format!(
            "MORPHWING_RESET to the path start: {:?}",
            reset.result
        ));
    }
    let r = c.wait_ack(MavCmd::MAV_CMD_DO_SET_MODE, &mut |_| {})?;
    if r != MavResult::MAV_RESULT_ACCEPTED {
        return Err(format!("DO_SET_MODE OFFBOARD: {r:?}"));
    }
    let mut t_start = 0;
    if lockstep {
        // The reset time: the vehicle's clock now (it has not stepped).
        let mut at = None;
        let r = c.command(
            MavCmd::MAV_CMD_REQUEST_MESSAGE,
            [
                MORPHWING_MORPH_STATE_DATA::ID as f32,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            &mut |m| {
                if let MavMessage::MORPHWING_MORPH_STATE(s) = m {
                    at = Some(s.time_boot_ms);
                }
            },
        )?;
        if r != MavResult::MAV_RESULT_ACCEPTED {
            return Err(format!("REQUEST_MESSAGE MORPHWING_MORPH_STATE: {r:?}"));
        }
        let deadline = Instant::now() + c.timeout;
        while at.is_none() {
            match c.recv(deadline) {
                Some((_, MavMessage::MORPHWING_MORPH_STATE(s))) => at = Some(s.time_boot_ms),
                Some(_) => {}
                None => return Err("no MORPHWING_MORPH_STATE after the reset".into()),
            }
        }
        t_start = at.unwrap_or(0);
    }
    let n = (spec.run.duration / dt).round() as usize;
    let send_at = |c: &mut Client, k: usize| -> Result<(), String> {
        let mut sp = setpoint((k as f64 + lookahead) * dt);
        if let MavMessage::SET_ATTITUDE_TARGET(s) = &mut sp {
            s.target_system = c.sysid();
            s.target_component = 1;
        }
        c.send(&sp)
    };
    if lockstep {
        // Nothing moves between commands: the path starts at the reset.
        for k in 0..n {
            send_at(&mut c, k)?;
            let r = c.command(
                MavCmd::MAV_CMD_MORPHWING_STEP,
                [dt as f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                &mut |m| collect(&mut rows, m),
            )?;
            if r != MavResult::MAV_RESULT_ACCEPTED {
                return Err(format!("MORPHWING_STEP: {r:?}"));
            }
        }
    } else {
        // A paced vehicle flies on between round trips (tens of ms of
        // flight each at --speedup 50): the setpoints are clocked by the
        // vehicle's time in its telemetry, as ArduPilot's autotest keeps
        // time, not by the wall clock.
        // The path starts at the reset, whose time the ACK carries
        // (result_param2, ms): telemetry stamped at or before it, still
        // queued at the reset, is the flight before it.
        t_start = u32::try_from(reset.result_param2).unwrap_or(0);
        let wall_limit =
            Instant::now() + Duration::from_secs_f64(spec.run.duration / speedup) + c.timeout * 2;
        let mut sent = 1; // sp0: the first tick's setpoint
        loop {
            let Some((_, m)) = c.recv(wall_limit) else {
                return Err(format!(
                    "telemetry stopped at {:.2} s of the {:.1} s flight",
                    rows.keys()
                        .next_back()
                        .map_or(0.0, |ms| ms.saturating_sub(t_start) as f64 * 1e-3),
                    spec.run.duration
                ));
            };
            let Some(ms) = time_of(&m) else { continue };
            if ms <= t_start {
                continue;
            }
            collect(&mut rows, &m);
            let t = ms.saturating_sub(t_start) as f64 * 1e-3;
            if t > spec.run.duration + dt {
                break;
            }
            // The tick the vehicle is at: its setpoint and every one missed.
            let k = ((t / dt).round() as usize).min(n);
            if k >= sent && sent < n {
                send_at(&mut c, k)?;
                sent = k + 1;
            }
        }
    }
    // Back to HOLD, restore the reset behaviour.
    let _ = c.command(
        MavCmd::MAV_CMD_DO_SET_MODE,
        [129.0, 4.0, 3.0, 0.0, 0.0, 0.0, 0.0],
        &mut |m| collect(&mut rows, m),
    );
    let _ = c.param_set("MW_AUTO_RESET", 1.0);
    // Rebuild the flown samples.
    let surfaces = model.surface_names();
    let mut samples = Vec::new();
    let mut failures = 0;
    let mut error = None;
    for (ms, r) in &rows {
        if *ms < t_start {
            continue;
        }
        let (Some(q), Some(w), Some(pos), Some(v_n), Some(a)) = (r.q, r.w, r.pos, r.v_n, r.act)
        else {
            continue;
        };
        let t = (*ms - t_start) as f64 * 1e-3;
        if t > spec.run.duration + 1e-9 {
            break;
        }
        let qv = nalgebra::Vector4::new(q[0], q[1], q[2], q[3]);
        let qv = qv / qv.norm();
        let v_b = dcm_from_quat(&qv).transpose() * nalgebra::Vector3::from(v_n);
        let mut x = StateVec::zeros();
        x.fixed_rows_mut::<3>(0)
            .copy_from(&nalgebra::Vector3::from(pos));
        x.fixed_rows_mut::<4>(3).copy_from(&qv);
        x.fixed_rows_mut::<3>(7).copy_from(&v_b);
        x.fixed_rows_mut::<3>(10)
            .copy_from(&nalgebra::Vector3::from(w));
        let u = Inputs {
            thrust: a[0] * thrust_max,
            elevator: a[1],
            rudder: a[2],
            left: WingMorph::fixed([a[3], a[4], a[5]]),
            right: WingMorph::fixed([a[6], a[7], a[8]]),
        };
        let s = FlightSnapshot::of(&x);
        let (ta, tb) = spec.path.at(t);
        failures = r.failures;
        samples.push(MissionSample {
            t,
            target: (ta, tb, v.roll),
            response: (s.alpha, s.beta, s.euler.0),
            airspeed: s.airspeed,
            x,
            u,
            tips: tip_flow(&model, &x, &u),
            clamped: r.clamped,
            limiting: r.limiting,
        });
        let why = departure(&x, v.speed);
        if let Some(why) = why {
            error = Some(format!(
                "departed from controlled flight at t = {t:.2} s ({why})"
            ));
            break;
        }
    }
    let expected = n + 1;
    if error.is_none() && samples.len() + 2 < expected {
        error = Some(format!(
            "telemetry incomplete: {} of {expected} samples (lost datagrams?)",
            samples.len()
        ));
    }
    Ok(judge(
        spec, samples, surfaces, error, weight, &model, dt, failures,
    ))
}

#[cfg(test)]
mod refusal_tests {
    use super::remote_refusal;
    use crate::mission::MissionSpec;

    fn example(name: &str) -> MissionSpec {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("mission_specs/examples")
            .join(name);
        match MissionSpec::from_file(&p) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        }
    }

    /// What the SITL vehicle cannot fly over the wire is refused before
    /// the flight, with the reason; what it can is not.
    #[test]
    fn specs_the_wire_cannot_carry_are_refused_with_the_reason() {
        for (file, words) in [
            ("turn_bank30_step.toml", "a sideslip in a turn"),
            ("hold_turbulence_moderate.toml", "[wind]"),
            ("stuck_dihedral.toml", "[[fault]]"),
            (
                "step_beta_rate_limited.toml",
                "actuator model rate_limited (bandwidth_hz",
            ),
        ] {
            let why = remote_refusal(&example(file));
            assert!(
                why.as_deref().is_some_and(|w| w.contains(words)),
                "{file}: {why:?}"
            );
        }
        for file in ["hold_trim.toml", "waypoints.toml"] {
            assert_eq!(remote_refusal(&example(file)), None, "{file}");
        }
        // A turn without sideslip flies over the wire.
        let mut turn = example("turn_bank30_step.toml");
        turn.path = crate::guidance::TargetPath::Hold {
            alpha: 0.05,
            beta: 0.0,
        };
        assert_eq!(remote_refusal(&turn), None);
    }
}
