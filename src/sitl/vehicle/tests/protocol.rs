//! Messages, streams, intervals, parameters and lockstep reproducibility.

use super::*;

#[test]
fn heartbeat_is_px4_flavoured_with_the_armed_bit() {
    let v = vehicle(VehicleConfig::default());
    let MavMessage::HEARTBEAT(h) = v.heartbeat() else {
        panic!("not a heartbeat")
    };
    assert_eq!(h.autopilot, MavAutopilot::MAV_AUTOPILOT_PX4);
    assert_eq!(h.mavtype, MavType::MAV_TYPE_FIXED_WING);
    assert_eq!(h.custom_mode, 50593792, "AUTO.LOITER");
    assert!(h
        .base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
    assert!(h
        .base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED));
    assert_eq!(Mode::Offboard.custom_mode(), 393216);
}

#[test]
fn attitude_target_maps_back_to_the_trim_angles() {
    // The trim's attitude for (α, β, roll) on a path along north, then
    // rotated to an arbitrary path, maps back exactly.
    for &(a, b, r) in &[(0.1, 0.0, 0.0), (-0.2, 0.3, 0.0), (0.15, -0.25, 0.1)] {
        for &(chi, gam) in &[(0.0f64, 0.0f64), (1.2, 0.1), (-2.5, -0.2)] {
            let q_pb = quat_from_euler(r, a, -b);
            let c_np = crate::dynamics::frames::rot_z(chi) * crate::dynamics::frames::rot_y(gam);
            let c_nb = c_np * dcm_from_quat(&q_pb);
            let q = nalgebra::UnitQuaternion::from_rotation_matrix(
                &nalgebra::Rotation3::from_matrix_unchecked(c_nb),
            );
            let qv = [q.w, q.i, q.j, q.k];
            let path = c_np * Vector3::x();
            let (a2, b2, r2) = target_from_attitude(&qv, &path);
            assert!(
                (a - a2).abs() < 1e-9 && (b - b2).abs() < 1e-9 && (r - r2).abs() < 1e-9,
                "({a},{b},{r}) path ({chi},{gam}) -> ({a2},{b2},{r2})"
            );
        }
    }
}

#[test]
fn offboard_needs_setpoints_then_tracks_the_target_and_fails_safe() {
    let mut v = vehicle(VehicleConfig::default());
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_DO_SET_MODE,
            [129.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_DENIED
    );
    let q = q_of(0.1, 0.05);
    assert_eq!(offboard_at(&mut v, q), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(v.mode(), Mode::Offboard);
    run(&mut v, 4.0, Some(q));
    assert_eq!(v.stats().resets, 0, "no departure");
    let s = FlightSnapshot::of(v.state());
    let c = v.command();
    assert!(
        (c.requested.alpha - 0.1).abs() < 0.02,
        "target alpha {}",
        c.requested.alpha
    );
    assert!(
        (s.alpha - c.requested.alpha).abs() < 0.02,
        "alpha {} vs {}",
        s.alpha,
        c.requested.alpha
    );
    assert!(
        (s.beta - c.requested.beta).abs() < 0.02,
        "beta {} vs {}",
        s.beta,
        c.requested.beta
    );
    // Setpoints stop: HOLD after the timeout.
    run(&mut v, 1.0, None);
    assert_eq!(v.mode(), Mode::Hold);
    assert_eq!(v.stats().failsafes, 1);
}

#[test]
fn bad_setpoints_are_refused_and_change_nothing() {
    let mut v = vehicle(VehicleConfig::default());
    let before = v.trim_target();
    for q in [
        [f32::NAN, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0],
        [5.0, 0.0, 0.0, 0.0],
        [f32::INFINITY, 1.0, 0.0, 0.0],
    ] {
        setpoint(&mut v, q);
    }
    assert_eq!(v.stats().rejected_setpoints, 4);
    assert_eq!(v.stats().setpoints, 0);
    assert_eq!(v.trim_target(), before);
    run(&mut v, 0.5, None);
    assert!(v.state().iter().all(|x| x.is_finite()));
}

#[test]
fn messages_for_other_systems_are_ignored() {
    let mut v = vehicle(VehicleConfig::default());
    let mut out = Vec::new();
    v.handle(
        gcs(),
        &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            target_system: 7,
            ..Default::default()
        }),
        &mut out,
    );
    assert!(out.is_empty());
    assert_eq!(v.stats().wrong_target, 1);
}

#[test]
fn message_intervals_set_the_sample_rate_in_simulation_time() {
    let mut v = vehicle(VehicleConfig::default());
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [30.0, 4000.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [9999.0, 4000.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
    let mut out = Vec::new();
    let n = (2.0 / v.dt()).round() as usize;
    for _ in 0..n {
        v.tick(&mut out);
    }
    let att: Vec<f64> = out
        .iter()
        .filter(|(_, m)| matches!(m, MavMessage::ATTITUDE(_)))
        .map(|(t, _)| *t)
        .collect();
    // 250 Hz over 2 s.
    assert!(
        (att.len() as i64 - 500).abs() <= 1,
        "{} ATTITUDE",
        att.len()
    );
    for w in att.windows(2) {
        assert!((w[1] - w[0] - 0.004).abs() < 1e-9);
    }
}

/// MAV_CMD_GET_MESSAGE_INTERVAL answers with MESSAGE_INTERVAL: every
/// default stream at its table rate, -1 once turned off, the default again
/// after 0, 0 for a message not streamed, and a refusal for a bad id.
#[test]
fn get_message_interval_reports_every_stream() {
    let mut v = vehicle(VehicleConfig::default());
    let get = |v: &mut Vehicle, id: f32| -> (MavResult, Option<i32>) {
        let mut out = Vec::new();
        #[allow(deprecated)]
        let command = MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL;
        v.handle(
            gcs(),
            &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: id,
                command,
                target_system: 1,
                ..COMMAND_LONG_DATA::DEFAULT
            }),
            &mut out,
        );
        let ack = out.iter().find_map(|m| match m {
            MavMessage::COMMAND_ACK(a) => Some(a.result),
            _ => None,
        });
        let iv = out.iter().find_map(|m| match m {
            MavMessage::MESSAGE_INTERVAL(i) if i.message_id as f32 == id => Some(i.interval_us),
            _ => None,
        });
        (ack.expect("acknowledged"), iv)
    };
    for (id, hz) in DEFAULT_STREAMS {
        let (r, iv) = get(&mut v, id as f32);
        assert_eq!(r, MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(iv, Some((1e6 / hz).round() as i32), "message {id}");
    }
    assert_eq!(get(&mut v, 0.0).1, Some(1_000_000));
    assert_eq!(get(&mut v, 147.0).1, Some(0));
    let set = |v: &mut Vehicle, us: f32| {
        cmd(
            v,
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [30.0, us, 0.0, 0.0, 0.0, 0.0, 0.0],
        )
    };
    assert_eq!(set(&mut v, -1.0), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(get(&mut v, 30.0).1, Some(-1));
    assert_eq!(set(&mut v, 4000.0), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(get(&mut v, 30.0).1, Some(4000));
    assert_eq!(set(&mut v, 0.0), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(get(&mut v, 30.0).1, Some(20_000));
    for bad in [f32::NAN, -1.0, 1e9] {
        assert_eq!(get(&mut v, bad), (MavResult::MAV_RESULT_DENIED, None));
    }
    // The current form: REQUEST_MESSAGE(MESSAGE_INTERVAL, id).
    let mut out = Vec::new();
    v.handle(
        gcs(),
        &MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: MESSAGE_INTERVAL_DATA::ID as f32,
            param2: 25000.0,
            command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
            target_system: 1,
            ..COMMAND_LONG_DATA::DEFAULT
        }),
        &mut out,
    );
    assert!(out.iter().any(|m| matches!(m,
        MavMessage::MESSAGE_INTERVAL(i) if i.message_id == 25000 && i.interval_us == 50_000)));
    assert!(out.iter().any(|m| matches!(m,
        MavMessage::COMMAND_ACK(a) if a.result == MavResult::MAV_RESULT_ACCEPTED)));
}

#[test]
fn parameters_round_trip_and_refuse_bad_values() {
    let mut v = vehicle(VehicleConfig::default());
    let mut out = Vec::new();
    v.handle(
        gcs(),
        &MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: params::encode(ParamKind::Int, 1.0),
            target_system: 1,
            target_component: 1,
            param_id: "MW_CONSTR_SIDE".into(),
            param_type: MavParamType::MAV_PARAM_TYPE_INT32,
        }),
        &mut out,
    );
    let MavMessage::PARAM_VALUE(p) = &out[0] else {
        panic!("PARAM_VALUE expected")
    };
    assert_eq!(p.param_value.to_bits(), 1);
    assert_eq!(v.command().controls.config.side, ConstraintSide::Outboard);
    out.clear();
    v.handle(
        gcs(),
        &MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: f32::NAN,
            target_system: 1,
            target_component: 1,
            param_id: "MW_AIRSPEED".into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }),
        &mut out,
    );
    let MavMessage::PARAM_VALUE(p) = &out[0] else {
        panic!("PARAM_VALUE expected")
    };
    assert_eq!(p.param_value, 25.0, "unchanged");
}

#[test]
fn lockstep_runs_are_bit_for_bit_reproducible() {
    let fly = || {
        let mut v = vehicle(VehicleConfig {
            lockstep: true,
            ..VehicleConfig::default()
        });
        let q = q_of(0.08, -0.1);
        offboard_at(&mut v, q);
        run(&mut v, 2.0, Some(q));
        *v.state()
    };
    assert_eq!(fly(), fly());
}

/// MORPHWING_RESET: a NaN parameter keeps the start's value (MAVLink's
/// "not given"); ±∞ is a value, refused with the vehicle as it was (it
/// used to be taken as NaN and reset to level trim).
#[test]
fn a_reset_to_infinity_is_refused_and_nan_keeps_the_start() {
    let mut v = vehicle(VehicleConfig::default());
    let nan = f32::NAN;
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_MORPHWING_RESET,
            [nan, 0.05, nan, nan, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let resets = v.stats().commanded_resets;
    for p in [
        [f32::INFINITY, nan, nan, nan, 0.0, 0.0, 0.0],
        [nan, f32::NEG_INFINITY, nan, nan, 0.0, 0.0, 0.0],
        [nan, nan, f32::INFINITY, nan, 0.0, 0.0, 0.0],
        [nan, nan, nan, f32::NEG_INFINITY, 0.0, 0.0, 0.0],
    ] {
        let r = cmd(&mut v, MavCmd::MAV_CMD_MORPHWING_RESET, p);
        assert!(r != MavResult::MAV_RESULT_ACCEPTED, "reset {p:?} accepted");
    }
    assert_eq!(v.stats().commanded_resets, resets, "nothing reset");
}

/// DO_CHANGE_SPEED to a speed with no level trim is DENIED with the reason
/// and the speed kept (it was accepted: 12 m/s was held at the trim
/// space's edge, 20.1 m/s, sinking, and the change to 30 m/s from there
/// zoomed and departed); climb and descent speed types are UNSUPPORTED;
/// −2 returns to the default speed.
#[test]
fn a_speed_without_a_level_trim_is_denied_and_the_speed_kept() {
    let mut v = vehicle(VehicleConfig::default());
    let nan = f32::NAN;
    let speed = |v: &Vehicle| v.params().get(idx::AIRSPEED);
    let change = |v: &mut Vehicle, kind: f32, u: f32| {
        cmd(
            v,
            MavCmd::MAV_CMD_DO_CHANGE_SPEED,
            [kind, u, -1.0, nan, nan, nan, nan],
        )
    };
    for u in [12.0, 15.0] {
        assert_eq!(change(&mut v, 0.0, u), MavResult::MAV_RESULT_DENIED, "{u}");
        assert_eq!(speed(&v), 25.0);
    }
    let (_, texts) = super::texts_wind_faults::drained_texts(&mut v);
    assert!(
        texts.contains("Speed 12 m/s refused") && texts.contains("no level trim"),
        "{texts}"
    );
    assert_eq!(change(&mut v, 2.0, 30.0), MavResult::MAV_RESULT_UNSUPPORTED);
    assert_eq!(change(&mut v, 3.0, 30.0), MavResult::MAV_RESULT_UNSUPPORTED);
    assert_eq!(speed(&v), 25.0);
    // Airspeed and ground speed (flown as airspeed) are taken, and the
    // vehicle goes there; −2 is the default again.
    assert_eq!(change(&mut v, 1.0, 30.0), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(speed(&v), 30.0);
    run(&mut v, 8.0, None);
    let airspeed = v.state().fixed_rows::<3>(crate::dynamics::VEL).norm();
    assert!((airspeed - 30.0).abs() < 0.5, "{airspeed}");
    assert_eq!(change(&mut v, 0.0, -2.0), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(speed(&v), 25.0);
    // A reset ends in HOLD's level flight at its airspeed: one without a
    // level trim there is refused too, the vehicle as it was.
    let before = *v.state();
    assert_ne!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_MORPHWING_RESET,
            [15.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!((speed(&v), *v.state()), (25.0, before));
    // MW_AIRSPEED by PARAM_SET is checked the same way.
    let mut out = Vec::new();
    v.handle(
        gcs(),
        &MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 12.0,
            target_system: 1,
            target_component: 1,
            param_id: "MW_AIRSPEED".into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }),
        &mut out,
    );
    let value = out.iter().find_map(|m| match m {
        MavMessage::PARAM_VALUE(p) => Some(p.param_value),
        _ => None,
    });
    assert_eq!(value, Some(25.0));
}

/// The mission protocol is answered: no mission on board (MISSION_COUNT
/// 0, as a ground station's download on connect expects), an upload
/// refused (MISSION_ACK UNSUPPORTED), a clear accepted.
#[test]
fn a_mission_download_gets_an_empty_mission_and_an_upload_is_refused() {
    let mut v = vehicle(VehicleConfig::default());
    let mut out = Vec::new();
    let t = MavMissionType::MAV_MISSION_TYPE_MISSION;
    v.handle(
        gcs(),
        &MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: t,
        }),
        &mut out,
    );
    assert!(
        matches!(&out[..], [MavMessage::MISSION_COUNT(c)] if c.count == 0 && c.mission_type == t && u32::from(c.target_system) == gcs().system_id),
        "{out:?}"
    );
    out.clear();
    v.handle(
        gcs(),
        &MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 3,
            target_system: 1,
            target_component: 1,
            mission_type: t,
            opaque_id: 0,
        }),
        &mut out,
    );
    assert!(
        matches!(&out[..], [MavMessage::MISSION_ACK(a)] if a.mavtype == MavMissionResult::MAV_MISSION_UNSUPPORTED),
        "{out:?}"
    );
    out.clear();
    v.handle(
        gcs(),
        &MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: t,
        }),
        &mut out,
    );
    assert!(
        matches!(&out[..], [MavMessage::MISSION_ACK(a)] if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED),
        "{out:?}"
    );
}
