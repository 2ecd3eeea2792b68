//! A blocking MAVLink 2 client on a UDP socket, for a vehicle's link: the
//! one Rust client of the project, used by the remote mission runner
//! (`mission run --via`), the SITL server's tests and its benches.
//!
//! It speaks as system 255, component 190 (a companion computer's IDs, as
//! MAVSDK does) and listens to the autopilot component (1) of one system:
//! the first that talks, unless one is set ([`Client::set_sysid`]). The
//! vehicle's address is given (`udpout`) or learnt from its first frame
//! (`udpin`). Two ways to read:
//! - [`Client::recv`]: the next frame of the vehicle before a deadline (the
//!   runner's request/answer exchanges: [`Client::command`],
//!   [`Client::param_set`], …);
//! - [`Client::recv_datagram`]: every frame of one datagram with its arrival
//!   instant, waiting at most the read timeout (the tests' and benches'
//!   timing), optionally recording each datagram's size and frame count
//!   ([`Client::record_datagrams`]).
//!
//! A spawned vehicle process can be handed to the client
//! ([`Client::own_process`]): it is killed when the client drops.

use std::collections::VecDeque;
use std::net::{SocketAddr, UdpSocket};
use std::process::Child;
use std::time::{Duration, Instant};

use mavlink_core::MavHeader;

use crate::dynamics::frames::quat_from_euler;
use crate::sitl::dialect::morphwing::*;
use crate::sitl::params::{self, ParamKind};
use crate::sitl::wire::{self, RxStats};

/// A MAVLink client of one vehicle link.
pub struct Client {
    sock: UdpSocket,
    peer: Option<SocketAddr>,
    sysid: u8,
    seq: u8,
    /// What the received datagrams held (drops by reason included).
    pub rx: RxStats,
    inbox: VecDeque<(MavHeader, MavMessage)>,
    /// How long an answer ([`Client::wait_ack`], [`Client::param_wait`])
    /// may take.
    pub timeout: Duration,
    read_timeout: Duration,
    datagrams: Option<Vec<(usize, usize)>>,
    child: Option<Child>,
}

impl Drop for Client {
    fn drop(&mut self) {
        if let Some(c) = &mut self.child {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Client {
    /// A client on `sock` for the vehicle at `peer` (None: the first
    /// sender's address); answers within `timeout`.
    pub fn new(sock: UdpSocket, peer: Option<SocketAddr>, timeout: Duration) -> Self {
        Self {
            sock,
            peer,
            sysid: 0,
            seq: 0,
            rx: RxStats::default(),
            inbox: VecDeque::new(),
            timeout,
            read_timeout: timeout,
            datagrams: None,
            child: None,
        }
    }

    /// A client of the vehicle (system 1) whose link listens on loopback
    /// port `vehicle_port`; [`Client::recv_datagram`] waits at most
    /// `read_timeout`, answers 5 s.
    pub fn to_port(sock: UdpSocket, vehicle_port: u16, read_timeout: Duration) -> Self {
        let mut c = Self::new(
            sock,
            Some(SocketAddr::from(([127, 0, 0, 1], vehicle_port))),
            Duration::from_secs(5),
        );
        c.sysid = 1;
        c.read_timeout = read_timeout;
        c
    }

    /// Kill `child` (the vehicle process this client talks to) when the
    /// client drops.
    pub fn own_process(&mut self, child: Child) {
        self.child = Some(child);
    }

    /// Record each received datagram's size and frame count from now on.
    pub fn record_datagrams(&mut self) {
        self.datagrams.get_or_insert_with(Vec::new);
    }

    /// The datagrams recorded since [`Client::record_datagrams`]: (bytes,
    /// frames) each.
    pub fn datagrams(&self) -> &[(usize, usize)] {
        self.datagrams.as_deref().unwrap_or(&[])
    }

    /// The vehicle's address, once known.
    pub fn peer(&self) -> Option<SocketAddr> {
        self.peer
    }

    /// The system listened to (0: the first that talks).
    pub fn sysid(&self) -> u8 {
        self.sysid
    }

    /// Listen to system `id` only; frames already queued are dropped.
    pub fn set_sysid(&mut self, id: u8) {
        self.sysid = id;
        self.inbox.clear();
    }

    /// Send one frame to the vehicle.
    pub fn send(&mut self, msg: &MavMessage) -> Result<(), String> {
        let h = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        let f = wire::encode(h, msg, None);
        let Some(p) = self.peer else {
            return Err("no vehicle address yet".into());
        };
        self.sock
            .send_to(&f, p)
            .map(|_| ())
            .map_err(|e| format!("send to {p}: {e}"))
    }

    /// The frames of one datagram with its arrival instant (none after the
    /// read timeout), from any system and component.
    pub fn recv_datagram(&mut self) -> Vec<(Instant, MavMessage)> {
        let mut buf = [0u8; 65536];
        let _ = self.sock.set_read_timeout(Some(self.read_timeout));
        match self.sock.recv_from(&mut buf) {
            Ok((n, from)) => {
                let now = Instant::now();
                if self.peer.is_none() {
                    self.peer = Some(from);
                }
                let frames = wire::parse_datagram(&buf[..n], None, &mut self.rx).frames;
                if let Some(d) = &mut self.datagrams {
                    d.push((n, frames.len()));
                }
                frames.into_iter().map(|f| (now, f.msg)).collect()
            }
            Err(_) => vec![],
        }
    }

    /// The vehicle autopilot's next frame, or None at the deadline.
    pub fn recv(&mut self, deadline: Instant) -> Option<(MavHeader, MavMessage)> {
        let mut buf = [0u8; 2048];
        loop {
            if let Some(m) = self.inbox.pop_front() {
                return Some(m);
            }
            let now = Instant::now();
            if now >= deadline {
                return None;
            }
            let _ = self
                .sock
                .set_read_timeout(Some((deadline - now).max(Duration::from_millis(1))));
            let Ok((n, from)) = self.sock.recv_from(&mut buf) else {
                continue;
            };
            let parsed = wire::parse_datagram(&buf[..n], None, &mut self.rx);
            for f in parsed.frames {
                if f.header.component_id != 1 {
                    continue;
                }
                if self.peer.is_none() {
                    self.peer = Some(from);
                }
                if self.sysid == 0 {
                    self.sysid = f.header.system_id as u8;
                }
                if f.header.system_id as u8 == self.sysid {
                    self.inbox.push_back((f.header, f.msg));
                }
            }
        }
    }

    /// COMMAND_LONG `command` with `p` and its COMMAND_ACK's result; the
    /// other messages meanwhile go to `on_msg`.
    pub fn command(
        &mut self,
        command: MavCmd,
        p: [f32; 7],
        on_msg: &mut dyn FnMut(&MavMessage),
    ) -> Result<MavResult, String> {
        self.send_command(command, p)?;
        self.wait_ack(command, on_msg)
    }

    /// Send a COMMAND_LONG without waiting for its answer.
    pub fn send_command(&mut self, command: MavCmd, p: [f32; 7]) -> Result<(), String> {
        let msg = command_long(self.sysid, 1, command, p);
        self.send(&msg)
    }

    /// [`Client::send_command`] with the first three parameters, the send
    /// error ignored (a test's or bench's fire-and-forget command).
    pub fn command_long(&mut self, command: MavCmd, p1: f32, p2: f32, p3: f32) {
        let _ = self.send_command(command, [p1, p2, p3, 0.0, 0.0, 0.0, 0.0]);
    }

    /// SET_ATTITUDE_TARGET of pitch `alpha` (level path, no roll or yaw;
    /// attitude only, type_mask 7), the send error ignored.
    pub fn setpoint(&mut self, alpha: f64) {
        let q = quat_from_euler(0.0, alpha, 0.0);
        let _ = self.send(&MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
            q: [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32],
            type_mask: AttitudeTargetTypemask::from_bits_truncate(7),
            target_system: self.sysid.max(1),
            target_component: 1,
            ..Default::default()
        }));
    }

    /// Wait for the COMMAND_ACK of `command`, passing the other messages on.
    pub fn wait_ack(
        &mut self,
        command: MavCmd,
        on_msg: &mut dyn FnMut(&MavMessage),
    ) -> Result<MavResult, String> {
        self.wait_ack_data(command, on_msg).map(|a| a.result)
    }

    /// [`Client::wait_ack`], the whole COMMAND_ACK.
    pub fn wait_ack_data(
        &mut self,
        command: MavCmd,
        on_msg: &mut dyn FnMut(&MavMessage),
    ) -> Result<COMMAND_ACK_DATA, String> {
        let deadline = Instant::now() + self.timeout;
        while let Some((_, m)) = self.recv(deadline) {
            if let MavMessage::COMMAND_ACK(a) = &m {
                if a.command == command {
                    return Ok(a.clone());
                }
            }
            on_msg(&m);
        }
        Err(format!(
            "no COMMAND_ACK for {command:?} within {:?}",
            self.timeout
        ))
    }

    /// PARAM_SET `name` = `v`, checked against the PARAM_VALUE answer.
    pub fn param_set(&mut self, name: &str, v: f64) -> Result<(), String> {
        let i = params::find(name).ok_or_else(|| format!("unknown parameter {name}"))?;
        let kind = params::DEFS[i].kind;
        self.send(&MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: params::encode(kind, v),
            target_system: self.sysid,
            target_component: 1,
            param_id: name.into(),
            param_type: match kind {
                ParamKind::Float => MavParamType::MAV_PARAM_TYPE_REAL32,
                ParamKind::Int => MavParamType::MAV_PARAM_TYPE_INT32,
            },
        }))?;
        let got = self.param_wait(name)?;
        let want = params::decode(kind, params::encode(kind, v));
        if (got - want).abs() > 1e-6 * want.abs().max(1.0) {
            return Err(format!("vehicle refused {name} = {v} (kept {got})"));
        }
        Ok(())
    }

    /// PARAM_REQUEST_READ `name` and its value.
    pub fn param_get(&mut self, name: &str) -> Result<f64, String> {
        self.send(&MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: self.sysid,
            target_component: 1,
            param_id: name.into(),
        }))?;
        self.param_wait(name)
    }

    /// The next PARAM_VALUE of `name`.
    pub fn param_wait(&mut self, name: &str) -> Result<f64, String> {
        let deadline = Instant::now() + self.timeout;
        while let Some((_, m)) = self.recv(deadline) {
            if let MavMessage::PARAM_VALUE(p) = &m {
                if p.param_id.to_str().ok() == Some(name) {
                    let kind = match p.param_type {
                        MavParamType::MAV_PARAM_TYPE_INT32 => ParamKind::Int,
                        _ => ParamKind::Float,
                    };
                    return Ok(params::decode(kind, p.param_value));
                }
            }
        }
        Err(format!(
            "no PARAM_VALUE for {name} within {:?}",
            self.timeout
        ))
    }
}

/// A COMMAND_LONG of `command` with parameters `p` (param1–7) to the
/// component `(target_system, target_component)`, first transmission.
pub fn command_long(
    target_system: u8,
    target_component: u8,
    command: MavCmd,
    p: [f32; 7],
) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        param5: p[4],
        param6: p[5],
        param7: p[6],
        command,
        target_system,
        target_component,
        confirmation: 0,
    })
}
