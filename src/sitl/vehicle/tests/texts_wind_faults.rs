//! STATUSTEXT chunks, wind parameters, failure injection.

use super::*;

pub(super) fn text_of(m: &STATUSTEXT_DATA) -> String {
    let b: Vec<u8> = m.text.iter().copied().take_while(|&c| c != 0).collect();
    String::from_utf8(b).expect("UTF-8")
}

/// The vehicle's queued STATUSTEXTs as sent, and their texts joined (long
/// texts come in 50-byte chunks).
pub(super) fn drained_texts(v: &mut Vehicle) -> (Vec<MavMessage>, String) {
    let mut out = Vec::new();
    v.drain_statustext(&mut out);
    let texts = out
        .iter()
        .filter_map(|m| match m {
            MavMessage::STATUSTEXT(t) => Some(text_of(t)),
            _ => None,
        })
        .collect();
    (out, texts)
}

/// What the vehicle sends is ASCII: its symbols spelled out, anything else
/// `?`; through the vehicle, a refusal with ° and π in its text arrives in
/// ASCII.
#[test]
fn statustexts_are_ascii() {
    assert_eq!(
        ascii_text("α 0.10 rad ≤ 90° (π/2), Γ −0.3 → ok… ✓"),
        "alpha 0.10 rad <= 90 deg (pi/2), Gamma -0.3 -> ok... ?"
    );
    let mut v = vehicle(VehicleConfig::default());
    v.note(
        MavSeverity::MAV_SEVERITY_WARNING,
        "Refused: below 90° (π/2 rad)",
    );
    let (out, texts) = drained_texts(&mut v);
    assert_eq!(texts, "Refused: below 90 deg (pi/2 rad)");
    assert!(out.iter().all(|m| match m {
        MavMessage::STATUSTEXT(t) => t.text.iter().all(|b| b.is_ascii()),
        _ => true,
    }));
}

/// A STATUSTEXT longer than 50 bytes is sent whole: chunks of the same
/// non-zero id, chunk_seq from 0, the last shorter than 50 bytes (an empty
/// chunk after a full one), cut at character boundaries; joined they are
/// the text. A short text is one message with id 0.
#[test]
fn long_statustexts_are_chunked_whole() {
    let sev = MavSeverity::MAV_SEVERITY_WARNING;
    let short = statustext_chunks(sev, "Mode: OFFBOARD", 0);
    assert_eq!(short.len(), 1);
    assert_eq!((short[0].id, short[0].chunk_seq), (0, 0));
    assert_eq!(text_of(&short[0]), "Mode: OFFBOARD");
    for text in [
        "Offboard refused: no attitude setpoints (stream them first)".to_string(),
        "x".repeat(100),
        format!("{}° heading, α {}", "é".repeat(30), "β".repeat(40)),
    ] {
        let chunks = statustext_chunks(sev, &text, 7);
        assert!(chunks.len() >= 2, "{text}");
        let mut joined = String::new();
        for (i, c) in chunks.iter().enumerate() {
            assert_eq!((c.id, c.chunk_seq as usize), (7, i));
            joined += &text_of(c);
        }
        assert_eq!(joined, text);
        let last = chunks.last().map(text_of).unwrap_or_default();
        assert!(last.len() < STATUSTEXT_LEN, "the last chunk ends the text");
    }
    // Through the vehicle: a refusal comes out whole, with its own id.
    let mut v = vehicle(VehicleConfig::default());
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_DO_SET_MODE,
            [129.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_DENIED
    );
    let mut out = Vec::new();
    v.drain_statustext(&mut out);
    let texts: Vec<&STATUSTEXT_DATA> = out
        .iter()
        .filter_map(|m| match m {
            MavMessage::STATUSTEXT(t) => Some(t),
            _ => None,
        })
        .collect();
    let joined: String = texts.iter().map(|t| text_of(t)).collect();
    assert_eq!(
        joined,
        "Offboard refused: no attitude setpoints (stream them first)"
    );
    assert!(texts.iter().all(|t| t.id == texts[0].id && t.id != 0));
}

pub(super) fn param_set(v: &mut Vehicle, name: &str, kind: ParamKind, value: f64) -> f64 {
    let mut out = Vec::new();
    v.handle(
        gcs(),
        &MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: params::encode(kind, value),
            target_system: 1,
            target_component: 1,
            param_id: name.into(),
            param_type: match kind {
                ParamKind::Float => MavParamType::MAV_PARAM_TYPE_REAL32,
                ParamKind::Int => MavParamType::MAV_PARAM_TYPE_INT32,
            },
        }),
        &mut out,
    );
    match out.first() {
        Some(MavMessage::PARAM_VALUE(p)) => params::decode(kind, p.param_value),
        other => panic!("PARAM_VALUE expected, got {other:?}"),
    }
}

/// `SIM_WIND_*` set in flight: WIND_COV reports the wind at the vehicle,
/// VFR_HUD's airspeed and ground speed part by it, HOLD flies on through
/// the air; a NaN or out-of-range wind is refused with the value unchanged.
#[test]
fn sim_wind_parameters_move_the_air_and_the_telemetry_shows_it() {
    let mut v = vehicle(VehicleConfig::default());
    assert_eq!(param_set(&mut v, "SIM_WIND_E", ParamKind::Float, 6.0), 6.0);
    assert_eq!(
        param_set(&mut v, "SIM_WIND_N", ParamKind::Float, f64::NAN),
        0.0
    );
    assert_eq!(param_set(&mut v, "SIM_WIND_N", ParamKind::Float, 80.0), 0.0);
    run(&mut v, 20.0, None);
    assert_eq!(v.stats().resets, 0);
    let (x, u, t) = (*v.state(), *v.flight().commanded(), v.time());
    let Some(MavMessage::WIND_COV(w)) = v.message(WIND_COV_DATA::ID, t, &x, &u) else {
        panic!("WIND_COV expected")
    };
    assert!(
        (w.wind_x - 0.0).abs() < 1e-6 && (w.wind_y - 6.0).abs() < 1e-6,
        "{w:?}"
    );
    assert_eq!((w.var_horiz, w.var_vert), (0.0, 0.0));
    let Some(MavMessage::VFR_HUD(h)) = v.message(VFR_HUD_DATA::ID, t, &x, &u) else {
        panic!("VFR_HUD expected")
    };
    // HOLD flies north through the air at 25 m/s: across a 6 m/s east
    // wind the ground speed is √(25² + 6²).
    assert!((h.airspeed - 25.0).abs() < 0.3, "airspeed {}", h.airspeed);
    let g = (25.0f32 * 25.0 + 36.0).sqrt();
    assert!(
        (h.groundspeed - g).abs() < 0.3,
        "ground speed {} vs {g}",
        h.groundspeed
    );
    // Turbulence on: the reported wind moves, with the model's variances.
    assert_eq!(param_set(&mut v, "SIM_TURB", ParamKind::Int, 2.0), 2.0);
    assert_eq!(param_set(&mut v, "SIM_TURB", ParamKind::Int, 7.0), 2.0);
    let mut ys = Vec::new();
    let mut out = Vec::new();
    for _ in 0..(30.0 / v.dt()) as usize {
        v.tick(&mut out);
        out.clear();
        let (x, u, t) = (*v.state(), *v.flight().commanded(), v.time());
        if let Some(MavMessage::WIND_COV(w)) = v.message(WIND_COV_DATA::ID, t, &x, &u) {
            assert!(w.var_vert > 0.5 && w.var_horiz > w.var_vert, "{w:?}");
            ys.push(w.wind_z as f64);
        }
    }
    assert_eq!(v.stats().resets, 0, "departed in moderate turbulence");
    let mean = ys.iter().sum::<f64>() / ys.len() as f64;
    let sd = (ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / ys.len() as f64).sqrt();
    assert!(sd > 0.3, "vertical turbulence sd {sd} m/s");
    // The gust feed-forward is a parameter, on by default: off and on
    // again in flight, the loop kept (no reset); out of range refused.
    let on = |v: &Vehicle| v.flight().config().feedback.map(|f| f.gust_feedforward);
    assert_eq!(on(&v), Some(true));
    assert_eq!(param_set(&mut v, "MW_FB_GUST", ParamKind::Int, 0.0), 0.0);
    assert_eq!(on(&v), Some(false));
    assert_eq!(param_set(&mut v, "MW_FB_GUST", ParamKind::Int, 2.0), 0.0);
    for _ in 0..(2.0 / v.dt()) as usize {
        v.tick(&mut out);
        out.clear();
    }
    assert_eq!(param_set(&mut v, "MW_FB_GUST", ParamKind::Int, 1.0), 1.0);
    assert_eq!(on(&v), Some(true));
    // So is the protection's rate limit: 2 rad/s by default, 0 is
    // unlimited, NaN and negative refused with the value kept.
    let rate = |v: &Vehicle| v.flight().config().feedback.map(|f| f.protect_rate);
    assert_eq!(rate(&v), Some(2.0));
    assert_eq!(
        param_set(&mut v, "MW_FB_PROT_RATE", ParamKind::Float, 0.0),
        0.0
    );
    assert_eq!(rate(&v), Some(f64::INFINITY));
    for bad in [f64::NAN, -1.0] {
        assert_eq!(
            param_set(&mut v, "MW_FB_PROT_RATE", ParamKind::Float, bad),
            0.0
        );
    }
    assert_eq!(
        param_set(&mut v, "MW_FB_PROT_RATE", ParamKind::Float, 3.0),
        3.0
    );
    assert_eq!(rate(&v), Some(3.0));
    assert_eq!(v.stats().resets, 0);
}

pub(super) fn inject(v: &mut Vehicle, unit: f32, kind: f32, instance: f32) -> MavResult {
    cmd(
        v,
        MavCmd::MAV_CMD_INJECT_FAILURE,
        [unit, kind, instance, 0.0, 0.0, 0.0, 0.0],
    )
}

/// MAV_CMD_INJECT_FAILURE with what PX4 would refuse: a disabled
/// injection, an unknown unit or type, a channel that does not exist.
/// Nothing changes.
#[test]
fn bad_failure_injections_are_refused_and_change_nothing() {
    let mut v = vehicle(VehicleConfig::default());
    assert_eq!(
        inject(&mut v, 105.0, 2.0, 1.0),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
    assert_eq!(
        inject(&mut v, 102.0, 3.0, 1.0),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
    assert_eq!(
        inject(&mut v, 102.0, 2.0, 12.0),
        MavResult::MAV_RESULT_DENIED
    );
    // A type that is no number or no whole number is no type: UNSUPPORTED,
    // as any other unknown type; an instance that is not there, DENIED,
    // with the instances that are.
    for kind in [f32::NAN, 2.5] {
        assert_eq!(
            inject(&mut v, 102.0, kind, 1.0),
            MavResult::MAV_RESULT_UNSUPPORTED,
            "type {kind}"
        );
    }
    assert_eq!(
        inject(&mut v, 101.0, 2.0, 2.0),
        MavResult::MAV_RESULT_DENIED
    );
    assert_eq!(
        inject(&mut v, 102.0, 2.0, -1.0),
        MavResult::MAV_RESULT_DENIED
    );
    let (_, texts) = drained_texts(&mut v);
    assert!(
        texts.contains("no instance -1 (motor: 0 or 1; servo: 1-9, 0 all)"),
        "{texts}"
    );
    assert!(texts.contains("type 2.5 not supported"), "{texts}");
    assert_eq!(
        param_set(&mut v, "SYS_FAILURE_EN", ParamKind::Int, 0.0),
        0.0
    );
    assert_eq!(
        inject(&mut v, 102.0, 2.0, 8.0),
        MavResult::MAV_RESULT_DENIED
    );
    assert_eq!(v.failed_channels(), 0);
    let before = v.command().controls;
    run(&mut v, 1.0, None);
    assert_eq!(v.command().controls.config, before.config);
}

/// The case: a stuck dihedral on the actively morphing wing during
/// an OFFBOARD hold of a yawed attitude at Γ 0.3. The guidance makes the
/// other wing the active one (the failed wing held where it stuck), the
/// hold continues: the vehicle stays in controlled flight, and the target
/// is held within 1° or clamped at the reduced space's edge with the
/// reason. Clearing the failure returns to the healthy configuration.
#[test]
fn a_stuck_active_wing_dihedral_reconfigures_and_the_hold_continues() {
    let cfg = VehicleConfig {
        morph: MorphConfig {
            gamma: 0.3,
            side: ConstraintSide::Inboard,
            dof: MorphDof::Dihedral,
            held_sweep: 0.0,
            held: Default::default(),
        },
        ..VehicleConfig::default()
    };
    let mut v = vehicle(cfg);
    let q = q_euler(0.0, 0.1, 0.08);
    offboard_at(&mut v, q);
    run(&mut v, 15.0, Some(q));
    let c = v.command();
    let active = c.controls.config.active_wing(c.commanded.beta);
    let (ch, instance) = match active {
        crate::dynamics::Side::Left => (4usize, 5.0f32),
        crate::dynamics::Side::Right => (7, 8.0),
    };
    assert_eq!(
        inject(&mut v, 102.0, 2.0, instance),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(v.failed_channels(), 1 << ch);
    let cfg = v.command().controls.config;
    assert!(
        matches!(cfg.side, ConstraintSide::Left | ConstraintSide::Right),
        "{cfg:?}"
    );
    assert_ne!(cfg.active_wing(0.1), active, "the other wing morphs");
    let mut out = Vec::new();
    let (mut worst_pitch, mut worst_yaw) = (0.0f64, 0.0f64);
    let (pitch0, yaw0) = (0.1, 0.08);
    for k in 0..(30.0 / v.dt()) as usize {
        if k % 2 == 0 {
            setpoint(&mut v, q);
        }
        v.tick(&mut out);
        out.clear();
        if k as f64 * v.dt() > 20.0 {
            let (_, p, y) = euler_of(&v);
            worst_pitch = worst_pitch.max((p - pitch0).abs());
            worst_yaw = worst_yaw.max(angle_diff(y, yaw0));
        }
    }
    assert_eq!(v.stats().resets, 0, "departed after the failure");
    let c = v.command();
    assert!(
        (worst_pitch.to_degrees() < 1.0 && worst_yaw.to_degrees() < 1.0)
            || (c.clamped && c.limiting_control.is_some()),
        "neither held (pitch {:.2}°, yaw {:.2}°) nor clamped with a reason",
        worst_pitch.to_degrees(),
        worst_yaw.to_degrees()
    );
    // The stuck wing did not move.
    let flown = v.flight().inputs_at(v.time());
    let stuck = if ch == 4 {
        flown.left.angles[1]
    } else {
        flown.right.angles[1]
    };
    let value = v.flight().faults()[ch].as_ref().map(|f| f.value);
    assert!(
        value.is_some_and(|x| (stuck - x).abs() < 1e-9),
        "{stuck} vs {value:?}"
    );
    // A new guidance (a parameter that rebuilds it) keeps the failure's
    // configuration.
    assert_eq!(param_set(&mut v, "MW_MAX_RATE", ParamKind::Float, 0.5), 0.5);
    run(&mut v, 0.2, Some(q));
    assert_eq!(
        v.flight().guidance().settings().morph,
        cfg,
        "reconfiguration lost"
    );
    assert_eq!(v.command().controls.config, cfg, "reconfiguration lost");
    // Cleared: back to the inboard constraint.
    assert_eq!(
        inject(&mut v, 102.0, 0.0, instance),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(v.failed_channels(), 0);
    assert_eq!(v.command().controls.config.side, ConstraintSide::Inboard);
    run(&mut v, 5.0, Some(q));
    assert_eq!(v.stats().resets, 0);
}

/// All STATUSTEXT of the vehicle's pending output, joined per message id.
fn texts(v: &mut Vehicle) -> String {
    let mut out = Vec::new();
    v.drain_statustext(&mut out);
    out.iter()
        .filter_map(|m| match m {
            MavMessage::STATUSTEXT(t) => Some(text_of(t)),
            _ => None,
        })
        .collect()
}

/// Sweep DOF: a stuck sweep on the constrained wing waits (the vehicle
/// says so; the configuration is kept), and when the yaw target changes
/// sign, the guidance making that wing the active one, the flight
/// reconfigures at once to the other wing's dihedral (a CRITICAL
/// STATUSTEXT names it) and the new yaw is held.
#[test]
fn a_stuck_sweep_on_the_constrained_wing_reconfigures_when_it_would_morph() {
    let cfg = VehicleConfig {
        morph: MorphConfig {
            gamma: 0.3,
            side: ConstraintSide::Inboard,
            dof: MorphDof::Sweep,
            held_sweep: 0.0,
            held: Default::default(),
        },
        ..VehicleConfig::default()
    };
    let mut v = vehicle(cfg);
    let q = q_euler(0.0, 0.05, 0.06);
    offboard_at(&mut v, q);
    run(&mut v, 10.0, Some(q));
    let c = v.command();
    let active = c.controls.config.active_wing(c.commanded.beta);
    // The constrained wing's sweep: channel 4 (left) or 7 (right).
    let (ch, instance) = match active {
        crate::dynamics::Side::Left => (6usize, 7.0f32),
        crate::dynamics::Side::Right => (3, 4.0),
    };
    texts(&mut v);
    assert_eq!(
        inject(&mut v, 102.0, 2.0, instance),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(v.failed_channels(), 1 << ch);
    let said = texts(&mut v);
    assert!(said.contains("when that wing would morph"), "{said}");
    assert_eq!(v.command().controls.config.dof, MorphDof::Sweep);
    run(&mut v, 5.0, Some(q));
    assert_eq!(v.command().controls.config.dof, MorphDof::Sweep);
    // The other yaw: the failed wing would be the active one.
    let q2 = q_euler(0.0, 0.05, -0.06);
    run(&mut v, 20.0, Some(q2));
    let said = texts(&mut v);
    assert!(said.contains("morphs in dihedral"), "{said}");
    let cfg = v.command().controls.config;
    assert_eq!(cfg.dof, MorphDof::Dihedral, "{cfg:?}");
    assert!(matches!(
        cfg.side,
        ConstraintSide::Left | ConstraintSide::Right
    ));
    assert_eq!(v.stats().resets, 0, "departed");
    let (_, p, y) = euler_of(&v);
    assert!(
        (p - 0.05).abs().to_degrees() < 1.0 && angle_diff(y, -0.06).to_degrees() < 1.0,
        "pitch {p}, yaw {y}"
    );
}

/// The engine off in HOLD (the default mode, which holds height by tilting
/// the path frame): the thrust is held at 0 in the trim, whose slot solves
/// for the path angle; the vehicle says so and glides in controlled flight
/// at its airspeed and α, losing height at the glide's rate, the height
/// loop's frame level (the path angle is the trim's now; tilted, it had
/// reached 0.06 rad in 20 s against a climb the engine cannot give).
#[test]
fn the_engine_off_in_hold_glides_in_controlled_flight() {
    let mut v = vehicle(VehicleConfig::default());
    run(&mut v, 2.0, None);
    let z0 = v.flight().state()[2];
    // MOTOR (101) OFF (1), instance 1.
    assert_eq!(
        inject(&mut v, 101.0, 1.0, 1.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let text = texts(&mut v);
    assert!(
        text.contains("thrust off") && text.contains("thrust held at 0.0 N"),
        "{text}"
    );
    // From 100 m at the glide's 3.6 m/s: 20 s, well above the ground.
    run(&mut v, 20.0, None);
    let after = texts(&mut v);
    assert_eq!(v.stats().resets, 0, "departed after the failure: {after}");
    let s = crate::dynamics::FlightSnapshot::of(v.flight().state());
    let sink = (v.flight().state()[2] - z0) / 20.0;
    assert!(v.climb_angle.abs() < 1e-9, "frame tilted {}", v.climb_angle);
    // The held trim's glide at HOLD's α 0: γ −0.145 rad, 3.6 m/s at 25 m/s.
    assert!((3.0..4.0).contains(&sink), "sinks at {sink:.2} m/s");
    assert!((s.airspeed - 25.0).abs() < 0.5, "airspeed {}", s.airspeed);
    assert!(s.alpha.abs() < 0.01, "alpha {}", s.alpha);
}

/// Clearing every channel (type 0, instance 0) reports the channels that
/// had failed, not all nine, and once "nothing to clear" with none; a slow
/// channel's text does not claim reduced gains (those are for off and
/// stuck channels).
#[test]
fn clearing_all_failures_names_only_the_failed_channels() {
    let mut v = vehicle(VehicleConfig::default());
    drained_texts(&mut v);
    assert_eq!(
        inject(&mut v, 102.0, 5.0, 7.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let (_, texts) = drained_texts(&mut v);
    assert!(texts.contains("right_sweep slow"), "{texts}");
    assert!(!texts.contains("gains designed without"), "{texts}");
    assert_eq!(
        inject(&mut v, 102.0, 0.0, 0.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let (msgs, texts) = drained_texts(&mut v);
    assert_eq!(texts.matches("recovered").count(), 1, "{texts}");
    assert!(texts.contains("right_sweep recovered"), "{texts}");
    assert!(!msgs.is_empty());
    assert_eq!(
        inject(&mut v, 102.0, 0.0, 0.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let (_, texts) = drained_texts(&mut v);
    assert!(
        texts.contains("nothing to clear") && !texts.contains("recovered"),
        "{texts}"
    );
}

/// The elevator off in level HOLD (it trails from the trim's 0.124 rad to
/// 0, where no trim exists): the held trim follows it as far as trims go
/// (0.048 rad), says where it stopped, and the vehicle flies on. Flown
/// through instead (the trim's elevator kept), it dived at 15° and
/// crashed 12 s later.
#[test]
fn the_elevator_off_in_hold_is_followed_by_the_trim_and_flown_on() {
    let mut v = vehicle(VehicleConfig::default());
    drained_texts(&mut v);
    let h0 = v.height();
    assert_eq!(
        inject(&mut v, 102.0, 1.0, 2.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let mut texts = String::new();
    for _ in 0..30 {
        run(&mut v, 1.0, None);
        texts += &drained_texts(&mut v).1;
        assert!(
            (v.height() - h0).abs() < 15.0 && !texts.contains("Crashed"),
            "at {:.1} m: {texts}",
            v.height()
        );
    }
    assert!(texts.contains("no trim further on"), "{texts}");
    let el = v.command().controls.elevator;
    assert!(el > 0.02 && el < 0.1, "the trim's elevator {el}");
    let (roll, pitch, _) = euler_of(&v);
    assert!(roll.abs() < 0.1 && pitch.abs() < 0.1, "{roll} {pitch}");
}

use crate::sitl::vehicle::modes::{DEPARTURE_LOOP, DEPARTURE_WINDOW};

fn count(texts: &str, what: &str) -> usize {
    texts.matches(what).count()
}

/// A hard-over elevator departs within seconds of every restart: the
/// vehicle words the first departures, then says once that it keeps
/// departing and goes quiet (it restarted 16 times in 20 s with three
/// texts each); the health is DIVERGED (HEARTBEAT CRITICAL) after each;
/// cleared, it flies again and says so.
#[test]
fn a_departure_loop_is_said_once_and_shown_in_the_health() {
    let mut v = vehicle(VehicleConfig::default());
    assert_eq!(
        inject(&mut v, 102.0, 4.0, 2.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    drained_texts(&mut v);
    // Until the loop is said, and right after a departure: DIVERGED.
    assert!(super::ground::run_until(&mut v, 120.0, |v| v.departing_repeatedly()));
    assert_eq!(v.health(), Health::Diverged);
    match v.message(
        HEARTBEAT_DATA::ID,
        v.time(),
        v.flight.state(),
        v.flight.commanded(),
    ) {
        Some(MavMessage::HEARTBEAT(h)) => {
            assert_eq!(h.system_status, MavState::MAV_STATE_CRITICAL)
        }
        m => panic!("{m:?}"),
    }
    run(&mut v, 40.0, None);
    let (_, texts) = drained_texts(&mut v);
    let resets = v.stats().resets;
    assert!(
        resets >= 2 * DEPARTURE_LOOP as u64,
        "{resets} restarts: {texts}"
    );
    // Said at the third departure, and again 30 s later.
    assert_eq!(count(&texts, "Departing repeatedly"), 2, "{texts}");
    assert!(
        count(&texts, "Departed at") < DEPARTURE_LOOP as usize,
        "{texts}"
    );
    assert!(
        count(&texts, "Restarted in level trim") < DEPARTURE_LOOP as usize,
        "{texts}"
    );
    assert!(
        count(&texts, "Failure:") < DEPARTURE_LOOP as usize,
        "{texts}"
    );
    assert!(
        texts.contains("clear it (MAV_CMD_INJECT_FAILURE type 0)"),
        "{texts}"
    );
    // Restarted, the hard-over is still flown through, not held in the
    // trim where the restart found it.
    assert!(!texts.contains("not its"), "{texts}");
    // Cleared: flies again, said once, healthy once the window has passed.
    assert_eq!(
        inject(&mut v, 102.0, 0.0, 2.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let before = v.stats().resets;
    run(&mut v, 2.0 * DEPARTURE_WINDOW, None);
    let (_, texts) = drained_texts(&mut v);
    assert!(v.stats().resets <= before + 1, "{texts}");
    assert_eq!(count(&texts, "Flying again:"), 1, "{texts}");
    assert_eq!(v.health(), Health::Ok, "{texts}");
}

/// With every servo stuck the feedback has no input left and flies open
/// loop: said once, with that reason (it was "non-finite linearization",
/// said every second, for ever), and the rate-control health bit cleared.
#[test]
fn a_feedback_without_gains_is_said_once_and_clears_rate_control_health() {
    let rate_ok = |v: &Vehicle| match v.message(
        SYS_STATUS_DATA::ID,
        v.time(),
        v.flight.state(),
        v.flight.commanded(),
    ) {
        Some(MavMessage::SYS_STATUS(s)) => s
            .onboard_control_sensors_health
            .contains(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL),
        m => panic!("{m:?}"),
    };
    let mut v = vehicle(VehicleConfig::default());
    assert!(rate_ok(&v));
    assert_eq!(
        inject(&mut v, 102.0, 2.0, 0.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    run(&mut v, 10.0, None);
    let (_, texts) = drained_texts(&mut v);
    assert_eq!(count(&texts, "Feedback gains failed"), 1, "{texts}");
    assert!(!texts.contains("non-finite"), "{texts}");
    assert!(texts.contains("no control left to feed back"), "{texts}");
    assert!(!rate_ok(&v));
}

/// With MW_AUTO_RESET 0 a departure is not restarted from: the state
/// stays departed tick after tick, and that is one departure, said once,
/// not on every tick (a tumbling aircraft comes in and out of the
/// departure bounds, each a departure of its own); turned on again, the
/// vehicle restarts at the next departure and says so.
#[test]
fn without_auto_reset_a_departure_is_said_once() {
    let mut v = vehicle(VehicleConfig::default());
    assert!(v.apply_param(params::idx::AUTO_RESET, 0.0).is_ok());
    assert_eq!(
        inject(&mut v, 102.0, 4.0, 2.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    drained_texts(&mut v);
    assert!(super::ground::run_until(&mut v, 60.0, |v| v.still_departed));
    let t0 = v.time();
    let mut ticks_departed = 0;
    while v.time() < t0 + 10.0 {
        let dt = v.dt();
        run(&mut v, dt, None);
        ticks_departed += v.still_departed as usize;
    }
    let (_, texts) = drained_texts(&mut v);
    let said = count(&texts, "Departed at") + count(&texts, "Crashed in");
    assert!(
        ticks_departed > 10 * said,
        "{ticks_departed} ticks departed: {texts}"
    );
    assert!(said <= DEPARTURE_LOOP as usize, "{texts}");
    assert_eq!(v.stats().resets, 0);
    assert!(v.apply_param(params::idx::AUTO_RESET, 1.0).is_ok());
    assert!(super::ground::run_until(&mut v, 60.0, |v| v.stats().resets > 0));
}

/// A target with its attitude ignored is refused, worded by what it asks:
/// body rates (type_mask 128), or nothing at all (135, 255: the rates
/// ignored too).
#[test]
fn an_attitude_ignored_target_is_refused_for_what_it_asks() {
    for (mask, words) in [
        (128u8, "Body-rate targets refused"),
        (
            135,
            "ignores the attitude and the body rates, nothing to fly",
        ),
        (
            255,
            "ignores the attitude and the body rates, nothing to fly",
        ),
    ] {
        let mut v = vehicle(VehicleConfig::default());
        let mut out = Vec::new();
        v.handle(
            gcs(),
            &MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
                q: [1.0, 0.0, 0.0, 0.0],
                type_mask: AttitudeTargetTypemask::from_bits_truncate(mask),
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }),
            &mut out,
        );
        let (_, text) = drained_texts(&mut v);
        assert!(text.contains(words), "type_mask {mask}: {text:?}");
        assert_eq!(v.stats().rejected_setpoints, 1, "type_mask {mask}");
    }
}
