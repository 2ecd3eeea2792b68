//! What the vehicle receives: message dispatch, parameters, commands
//! (COMMAND_LONG/INT), failure injection and attitude targets.

use super::*;

/// The COMMAND_ACK of `command` to the sender `from`.
pub(crate) fn ack(command: MavCmd, result: MavResult, param2: i32, from: &MavHeader) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        progress: 0,
        result_param2: param2,
        target_system: from.system_id as u8,
        target_component: from.component_id,
    })
}

impl Vehicle {
    pub(super) fn addressed_to_me(&self, msg: &MavMessage) -> bool {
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
                out.push(ack(c.command, result, param2, &from));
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
                out.push(ack(c.command, result, param2, &from));
            }
            MavMessage::SET_ATTITUDE_TARGET(s) => self.attitude_target(s),
            // The mission protocol: the vehicle holds no mission (its
            // maneuvers are attitude targets and mission specs), and says
            // so, so that a ground station's download on connect (QGC,
            // MAVSDK's mission plugin) gets its answer instead of timing
            // out; an upload is refused.
            MavMessage::MISSION_REQUEST_LIST(r) => {
                out.push(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                    count: 0,
                    target_system: from.system_id as u8,
                    target_component: from.component_id,
                    mission_type: r.mission_type,
                    opaque_id: 0,
                }));
            }
            MavMessage::MISSION_COUNT(c) if c.count == 0 => {
                // An empty upload clears: there is nothing to clear.
                out.push(mission_ack(
                    &from,
                    c.mission_type,
                    MavMissionResult::MAV_MISSION_ACCEPTED,
                ));
            }
            MavMessage::MISSION_COUNT(c) => {
                self.note_once(
                    "Mission upload refused: morphwing flies attitude targets (OFFBOARD) and mission specs (`morphwing mission run`), not waypoint missions".to_string(),
                );
                out.push(mission_ack(
                    &from,
                    c.mission_type,
                    MavMissionResult::MAV_MISSION_UNSUPPORTED,
                ));
            }
            MavMessage::MISSION_CLEAR_ALL(c) => {
                out.push(mission_ack(
                    &from,
                    c.mission_type,
                    MavMissionResult::MAV_MISSION_ACCEPTED,
                ));
            }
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
                        let what = if r.param_index >= 0 {
                            format!("index {} (0..{})", r.param_index, self.params.len())
                        } else {
                            format!("{name:?}")
                        };
                        self.note(
                            MavSeverity::MAV_SEVERITY_WARNING,
                            format!("param read: no parameter {what}"),
                        );
                    }
                }
            }
            MavMessage::PARAM_SET(s) => {
                let name = s.param_id.to_str().unwrap_or("").to_string();
                let sent = match s.param_type {
                    MavParamType::MAV_PARAM_TYPE_REAL32 => params::WireType::Real32,
                    MavParamType::MAV_PARAM_TYPE_INT32 => params::WireType::Int32,
                    t => params::WireType::Other(t as u8),
                };
                match self.params.check(&name, s.param_value, sent) {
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

    pub(super) fn param_value(&self, i: usize) -> MavMessage {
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

    pub(super) fn apply_param(&mut self, i: usize, v: f64) -> Result<(), String> {
        let old = self.params.get(i);
        self.params.force(i, v);
        match i {
            idx::GAMMA | idx::CONSTR_SIDE | idx::MORPH_DOF => {
                let morph = Self::morph_of(&self.params);
                // HOLD's level flight must trim in the new setting too.
                let (u, a) = (
                    self.params.get(idx::AIRSPEED),
                    self.params.get(idx::HOLD_ALPHA),
                );
                let level = self.level_trim_at(u, a, &morph);
                if let Err(e) = level.and_then(|()| {
                    self.flight
                        .set_morph(morph)
                        .map_err(|e| format!("no trim with the new morph setting ({e})"))
                }) {
                    self.params.force(i, old);
                    return Err(format!("{}: {e}; kept {old}", params::DEFS[i].name));
                }
            }
            idx::AIRSPEED | idx::HOLD_ALPHA => {
                // A speed (or HOLD's α) with no level trim is refused: the
                // guidance would clamp it at the trim space's edge, where
                // HOLD cannot keep its height (seen: 12 m/s accepted, held
                // at 20.1 m/s sinking 0.65 m/s; the change to 30 m/s from
                // there zoomed and departed).
                let morph = self.flight.guidance().settings().morph;
                let (u, a) = (
                    self.params.get(idx::AIRSPEED),
                    self.params.get(idx::HOLD_ALPHA),
                );
                if let Err(e) = self.level_trim_at(u, a, &morph) {
                    self.params.force(i, old);
                    return Err(format!("{}: {e}; kept {old}", params::DEFS[i].name));
                }
            }
            idx::FB_GUST => {
                self.flight
                    .set_gust_feedforward(self.params.get(idx::FB_GUST) >= 0.5);
            }
            idx::FB_PROT_RATE => {
                self.flight
                    .set_protect_rate(Self::protect_rate(&self.params));
            }
            idx::MAX_RATE | idx::FB_ENABLE => {
                let g = Guidance::from_point(
                    self.model.clone(),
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

    /// Whether level flight at airspeed `u` and HOLD's α `a` trims in the
    /// morph setting `morph` (what HOLD flies): a speed or setting without
    /// one is refused where it is set.
    fn level_trim_at(&self, u: f64, a: f64, morph: &MorphConfig) -> Result<(), String> {
        let level = TrimTarget {
            speed: u,
            alpha: a,
            beta: 0.0,
            roll: 0.0,
        };
        let cold = crate::trim::ColdSettings::default();
        crate::trim::solve_cold(&self.model, &level, morph, &cold)
            .map(|_| ())
            .map_err(|e| format!("no level trim at {u:.1} m/s, α {a:.3} rad ({e})"))
    }

    pub(super) fn guidance_point(&self) -> crate::trim::TrimPoint {
        self.flight.guidance().command().point()
    }

    pub(super) fn run_command(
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
                // param7: altitude AMSL (NaN: MIS_TAKEOFF_ALT above home;
                // ±∞ is a value, outside the range, and refused).
                let h = if c.param7.is_nan() {
                    self.params.get(idx::TAKEOFF_ALT)
                } else {
                    c.param7 as f64 - HOME.2
                };
                self.start_takeoff(h)
            }
            MavCmd::MAV_CMD_DO_CHANGE_SPEED => {
                // param1, the speed type: 0 airspeed, 1 ground speed (taken
                // as the airspeed: there is no ground-speed loop), NaN the
                // default (airspeed); climb and descent speeds (2, 3) are
                // not ours. param2 −1: no change, −2: the default speed.
                let kind = c.param1;
                if !(kind.is_nan() || kind == 0.0 || kind == 1.0) {
                    self.note(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        format!("Speed type {kind} not supported: 0 (airspeed) or 1 (ground speed, flown as airspeed)"),
                    );
                    return (MAV_RESULT_UNSUPPORTED, 0);
                }
                if c.param2 == -1.0 {
                    return (MAV_RESULT_ACCEPTED, 0);
                }
                let u = if c.param2 == -2.0 {
                    params::DEFS[idx::AIRSPEED].default
                } else {
                    c.param2 as f64
                };
                let d = &params::DEFS[idx::AIRSPEED];
                if !u.is_finite() || u < d.min || u > d.max {
                    self.note(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        format!("Speed {u} m/s refused: airspeed in [{}, {}]", d.min, d.max),
                    );
                    return (MAV_RESULT_DENIED, 0);
                }
                if u == self.params.get(idx::AIRSPEED) {
                    return (MAV_RESULT_ACCEPTED, 0);
                }
                match self.apply_param(idx::AIRSPEED, u) {
                    Ok(()) => (MAV_RESULT_ACCEPTED, 0),
                    Err(why) => {
                        self.note(
                            MavSeverity::MAV_SEVERITY_WARNING,
                            format!("Speed {u} m/s refused: {why}"),
                        );
                        (MAV_RESULT_DENIED, 0)
                    }
                }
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
                // NaN: the start's value (MAVLink's "not given"); ±∞ is a
                // value, and the target's validation refuses it.
                let pick = |x: f32, d: f64| if x.is_nan() { d } else { x as f64 };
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
                        self.end_departure_run();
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
    pub(super) fn inject_failure(
        &mut self,
        unit: f32,
        kind: f32,
        instance: f32,
    ) -> (MavResult, i32) {
        use crate::guidance::actuator::{FailureKind, CHANNELS, CHANNEL_NAMES};
        use MavResult::*;
        if self.params.get(idx::FAILURE_EN) < 0.5 {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                "Failure injection refused: SYS_FAILURE_EN is 0",
            );
            return (MAV_RESULT_DENIED, 0);
        }
        // Unit, then type, then instance: an unknown unit or type is
        // UNSUPPORTED (whatever the number: 2.5 and NaN are no type
        // either), a unit without that instance DENIED.
        let whole = |x: f32| (x.is_finite() && x >= 0.0 && x.fract() == 0.0).then_some(x as u32);
        let Some(unit_n) = whole(unit).filter(|u| matches!(u, 101 | 102)) else {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                format!("Failure injection: unit {unit} not supported (101 motor, 102 servo)"),
            );
            return (MAV_RESULT_UNSUPPORTED, 0);
        };
        let failure = match whole(kind) {
            Some(0) => None,
            k => match k.and_then(FailureKind::from_mavlink) {
                Some(f) => Some(f),
                None => {
                    self.note(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        format!(
                            "Failure injection: type {kind} not supported (0 ok, 1 off, 2 stuck, 4 wrong = hard-over, 5 slow, 6 delayed)"
                        ),
                    );
                    return (MAV_RESULT_UNSUPPORTED, 0);
                }
            },
        };
        let channels: Vec<usize> = match (unit_n, whole(instance)) {
            (101, Some(0 | 1)) => vec![0],
            (102, Some(0)) => (0..CHANNELS).collect(),
            (102, Some(i)) if (1..=CHANNELS).contains(&(i as usize)) => vec![i as usize - 1],
            _ => {
                self.note(
                    MavSeverity::MAV_SEVERITY_WARNING,
                    format!(
                        "Failure injection refused: no instance {instance} (motor: 0 or 1; servo: 1-{CHANNELS}, 0 all)"
                    ),
                );
                return (MAV_RESULT_DENIED, 0);
            }
        };
        // Clearing all (instance 0) clears the channels that failed, each
        // with its text (it sent "recovered" for all nine); with none
        // failed it says so once.
        let channels: Vec<usize> = if failure.is_none() {
            let failed: Vec<usize> = channels
                .iter()
                .copied()
                .filter(|&c| self.flight.faults()[c].is_some())
                .collect();
            if failed.is_empty() {
                let what = match channels[..] {
                    [c] => format!("{} has no failure", CHANNEL_NAMES[c]),
                    _ => "no failures".into(),
                };
                self.note(
                    MavSeverity::MAV_SEVERITY_NOTICE,
                    format!("Failure: nothing to clear ({what})"),
                );
            }
            failed
        } else {
            channels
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
        // The reset ends in HOLD, which flies level flight at the target's
        // airspeed and MW_HOLD_ALPHA: that must trim too.
        let d = &params::DEFS[idx::AIRSPEED];
        if !(d.min..=d.max).contains(&target.speed) {
            return Err(format!(
                "airspeed {} m/s outside [{}, {}]",
                target.speed, d.min, d.max
            ));
        }
        let morph = Self::morph_of(&self.params);
        self.level_trim_at(target.speed, self.params.get(idx::HOLD_ALPHA), &morph)?;
        let g = Guidance::new(self.model.clone(), Self::settings(&self.params), target)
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

    pub(super) fn attitude_target(&mut self, s: &SET_ATTITUDE_TARGET_DATA) {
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
            // Bits 0-2 ignore the roll, pitch and yaw rates.
            let why = if s.type_mask.bits() & 7 == 7 {
                "Attitude target refused: its type_mask ignores the attitude and the body rates, nothing to fly; send an attitude (type_mask 7)".into()
            } else {
                "Body-rate targets refused: send an attitude (type_mask 7)".into()
            };
            reject(self, why);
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
}

/// MISSION_ACK to `to` for a mission of `kind`.
fn mission_ack(to: &MavHeader, kind: MavMissionType, result: MavMissionResult) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: to.system_id as u8,
        target_component: to.component_id,
        mavtype: result,
        mission_type: kind,
        opaque_id: 0,
    })
}
