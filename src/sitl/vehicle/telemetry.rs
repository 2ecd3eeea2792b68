//! What the vehicle sends: HEARTBEAT, STATUSTEXT, the streamed messages,
//! the named values and the morph message, MESSAGE_INTERVAL answers.

use super::*;

impl Vehicle {
    /// HEARTBEAT (PX4 flavour, component 1).
    pub fn heartbeat(&self) -> MavMessage {
        let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if self.armed {
            base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        base |= MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
        // PX4's AUTO modes (LOITER, TAKEOFF, LAND) carry the AUTO flag.
        if matches!(self.mode, Mode::Hold | Mode::Takeoff | Mode::Land) {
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

    /// Drain queued STATUSTEXTs, in ASCII ([`ascii_text`]: MAVLink's
    /// `char` text, which pymavlink decodes as ASCII): a text longer than
    /// one message's 50 bytes goes whole, in MAVLink 2 chunks
    /// ([`statustext_chunks`]).
    pub fn drain_statustext(&mut self, out: &mut Vec<MavMessage>) {
        while let Some((severity, text)) = self.statustext.pop_front() {
            let text = ascii_text(&text);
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

    pub(super) fn autopilot_version(&self) -> MavMessage {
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

    pub(super) fn geo(&self, x: &StateVec) -> (i32, i32, i32, i32) {
        let (lat0, lon0, alt0) = HOME;
        let lat = lat0 + (x[POS] / EARTH_RADIUS).to_degrees();
        let lon = lon0 + (x[POS + 1] / (EARTH_RADIUS * lat0.to_radians().cos())).to_degrees();
        let alt = alt0 + START_HEIGHT - x[POS + 2];
        (
            (lat * 1e7).round() as i32,
            (lon * 1e7).round() as i32,
            (alt * 1e3).round() as i32,
            ((START_HEIGHT - x[POS + 2]) * 1e3).round() as i32,
        )
    }

    pub(super) fn named_value(&self, k: usize, ts: f64, x: &StateVec, u: &Inputs) -> MavMessage {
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
        let c_nb = dcm_from_quat(&x.fixed_rows::<4>(QUAT).into_owned());
        let v_n = c_nb * x.fixed_rows::<3>(VEL).into_owned();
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
                rollspeed: x[OMEGA] as f32,
                pitchspeed: x[OMEGA + 1] as f32,
                yawspeed: x[OMEGA + 2] as f32,
            }),
            ATTITUDE_QUATERNION_DATA::ID => {
                MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
                    time_boot_ms: ms,
                    q1: x[QUAT] as f32,
                    q2: x[QUAT + 1] as f32,
                    q3: x[QUAT + 2] as f32,
                    q4: x[QUAT + 3] as f32,
                    rollspeed: x[OMEGA] as f32,
                    pitchspeed: x[OMEGA + 1] as f32,
                    yawspeed: x[OMEGA + 2] as f32,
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
                    hdg: centidegrees(heading),
                })
            }
            LOCAL_POSITION_NED_DATA::ID => {
                MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                    time_boot_ms: ms,
                    x: x[POS] as f32,
                    y: x[POS + 1] as f32,
                    z: (x[POS + 2] - START_HEIGHT) as f32,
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
                heading: (centidegrees(heading) / 100) as i16,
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
                // The feedback is on but has no gains: it flies open loop.
                if self.feedback_open_loop.is_some() {
                    health.remove(S::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL);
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
                cog: centidegrees(v_n.y.atan2(v_n.x).to_degrees()),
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
                let mut ch = crate::guidance::actuator::to_channels(u);
                ch[0] /= thrust_max;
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
    pub(super) fn air_at(&self, ts: f64) -> crate::dynamics::AirMotion {
        self.flight
            .atmosphere()
            .map(|a| a.at(ts))
            .unwrap_or(crate::dynamics::AirMotion::STILL)
    }

    /// The turbulence's horizontal and vertical variances at the state's
    /// height, (m/s)²; zero without turbulence.
    pub(super) fn turbulence_variance(&self, x: &StateVec) -> (f64, f64) {
        let Some(i) = self
            .flight
            .atmosphere()
            .and_then(|a| a.settings().intensity())
        else {
            return (0.0, 0.0);
        };
        let sc = crate::atmosphere::dryden::scales((START_HEIGHT - x[POS + 2]).max(0.0), i);
        (sc.sigma[0].powi(2), sc.sigma[2].powi(2))
    }

    /// MESSAGE_INTERVAL for message `id` (a command parameter), as PX4
    /// answers it: the interval in µs of simulation time, -1 for a stream
    /// turned off, 0 for a message not streamed; `None` for a bad id.
    pub(super) fn message_interval(&self, id: f32) -> Option<MavMessage> {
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
}

/// A compass angle in MAVLink's centidegrees, 0..=35999 (`rem_euclid` of a
/// tiny negative angle is 360.0 itself: a heading of due north went out as
/// 36000).
pub(crate) fn centidegrees(deg: f64) -> u16 {
    if !deg.is_finite() {
        return 0;
    }
    ((deg * 100.0).round().rem_euclid(36000.0) as u32 % 36000) as u16
}

#[cfg(test)]
mod compass_tests {
    #[test]
    fn headings_stay_below_360_degrees() {
        use super::centidegrees;
        assert_eq!(centidegrees(-1e-13), 0);
        assert_eq!(centidegrees(360.0), 0);
        assert_eq!(centidegrees(359.996), 0);
        assert_eq!(centidegrees(359.99), 35999);
        assert_eq!(centidegrees(-90.0), 27000);
        assert_eq!(centidegrees(725.5), 550);
        assert_eq!(centidegrees(f64::NAN), 0);
    }
}
