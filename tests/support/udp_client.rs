//! A minimal MAVLink client on a blocking loopback UDP socket, for the
//! SITL server's tests (`tests/sitl_server.rs`) and its bench
//! (`benches/sitl.rs`, which includes this file by `#[path]`).

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use mavlink_core::MavHeader;
use morphwing::dynamics::frames::quat_from_euler;
use morphwing::sitl::dialect::morphwing::*;
use morphwing::sitl::wire::{self, RxStats};

/// Talks to one vehicle's link as system 255, component 190.
pub struct Client {
    pub sock: UdpSocket,
    pub vehicle: SocketAddr,
    seq: u8,
    /// What the received datagrams held (drops by reason included).
    pub rx: RxStats,
    /// Size and frame count of every datagram received.
    pub datagrams: Vec<(usize, usize)>,
}

impl Client {
    /// `sock` receives the vehicle's link; frames go to its `vehicle_port`
    /// on loopback; `recv` waits at most `read_timeout`.
    pub fn new(sock: UdpSocket, vehicle_port: u16, read_timeout: Duration) -> Self {
        sock.set_read_timeout(Some(read_timeout)).ok();
        Self {
            sock,
            vehicle: ([127, 0, 0, 1], vehicle_port).into(),
            seq: 0,
            rx: RxStats::default(),
            datagrams: Vec::new(),
        }
    }

    pub fn send(&mut self, m: &MavMessage) {
        let h = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        let _ = self.sock.send_to(&wire::encode(h, m, None), self.vehicle);
    }

    /// One datagram's frames with its arrival instant (none on timeout).
    pub fn recv(&mut self) -> Vec<(Instant, MavMessage)> {
        let mut buf = [0u8; 65536];
        match self.sock.recv_from(&mut buf) {
            Ok((n, _)) => {
                let now = Instant::now();
                let frames = wire::parse_datagram(&buf[..n], None, &mut self.rx).frames;
                self.datagrams.push((n, frames.len()));
                frames.into_iter().map(|f| (now, f.msg)).collect()
            }
            Err(_) => vec![],
        }
    }

    /// COMMAND_LONG to component 1 of system 1.
    pub fn command(&mut self, command: MavCmd, p1: f32, p2: f32, p3: f32) {
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p1,
            param2: p2,
            param3: p3,
            command,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }));
    }

    /// SET_ATTITUDE_TARGET: pitch `alpha` (level path, no roll or yaw).
    pub fn setpoint(&mut self, alpha: f64) {
        let q = quat_from_euler(0.0, alpha, 0.0);
        self.send(&MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
            q: [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32],
            type_mask: AttitudeTargetTypemask::from_bits_truncate(7),
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }));
    }
}
