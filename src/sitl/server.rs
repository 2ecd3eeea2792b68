//! The SITL server: UDP links, pacing (real time, speed-up, lockstep), the
//! tlog, and one task per vehicle on a tokio runtime.
//!
//! Links follow PX4 SITL. Vehicle `k` (instance offset plus its index in the
//! process) has
//! - a ground-station link: local port 18570+k, sending to 127.0.0.1:14550;
//! - an API link: local port 14580+k, sending to 127.0.0.1:14540+k;
//! - any extra `--link LOCAL[:HOST:REMOTE]` links, both ports offset by k.
//!
//! Each link sends every frame to its configured remote and to every peer
//! that has spoken to it in the last [`PEER_TIMEOUT`] (fan-out: several
//! clients on one link each get everything), so clients can come, go and
//! come back on a new port without a restart.

use std::collections::VecDeque;
use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use mavlink_core::MavHeader;
use serde::Serialize;
use tokio::net::UdpSocket;
use tokio::sync::{mpsc, watch};
use tokio::time::Instant;

use super::dialect::morphwing::*;
use super::timer::Sleeper;
use super::udp;
use super::vehicle::{Mode, Timed, Vehicle, VehicleConfig};
use super::wire::{self, Drop, RxStats, Signing};
use crate::aircraft::Aircraft;
use crate::dynamics::Model;

/// A peer that has been silent this long stops getting frames (the
/// configured remote always gets them).
pub const PEER_TIMEOUT: Duration = Duration::from_secs(10);
/// At most this many peers per link.
pub const MAX_PEERS: usize = 16;
/// Ticks run per scheduling round before yielding (a lagging vehicle does
/// not starve the others).
const MAX_TICKS_PER_ROUND: usize = 25;
/// The most simulation time a paced vehicle catches up after a stall
/// (its process descheduled, a VM pause), s. Lateness beyond it slips the
/// schedule instead: the simulation pauses with the stall, as Gazebo and
/// ArduPilot SITL do, rather than racing through seconds of flight without
/// the client's setpoints (at 50× a 40 ms stall would be 2 s of flight).
/// The bound is the larger of this and [`MAX_CATCHUP_WALL`] × speed-up: at
/// real time 0.2 s of wall clock, far above this machine's scheduling
/// hiccups, so real-time runs keep their wall-clock alignment; at 50× 25 ms
/// of wall clock, above the timer's 1-4 ms oversleeps.
pub const MAX_CATCHUP: f64 = 0.2;
/// See [`MAX_CATCHUP`], s of wall clock.
pub const MAX_CATCHUP_WALL: f64 = 0.025;
/// Handling a message that takes longer than this (s of wall clock: a
/// reset's or a parameter's re-trim) slips a paced schedule by its time.
pub const HANDLE_SLIP_MIN: f64 = 0.0005;
/// Stall guard (speed-up only, OFFBOARD): the simulation flies at most an
/// allowance past the simulation time of the last setpoint, then holds
/// (creeping on in real time) until the stream resumes; after
/// `COM_OF_LOSS_T` of wall clock without a setpoint the vehicle fails safe
/// (HOLD) and flies on at speed. The allowance is [`GUARD_FACTOR`] of the
/// stream's mean interval in either clock (K x the wall-clock one, or the
/// one in simulation time; [`cadence`]), and at least [`GUARD_MIN`] of wall
/// clock and [`GUARD_MIN_FLIGHT`] of flight. A client descheduled for g ms
/// would otherwise leave the vehicle flying K g ms on a stale target at
/// --speedup K (2.5 s of flight for a 50 ms stall at 50×), as if its pilot
/// had let go. It is counted in simulation time, not as wall-clock
/// lateness: a vehicle catching up after its own stall flies faster than
/// K, and must not outrun the stream either. Real time never holds.
/// 3: a client clocking its setpoints by telemetry may need telemetry up
/// to two of its intervals past where the vehicle met its last setpoint.
pub const GUARD_FACTOR: f64 = 3.0;
/// Smallest stream delay the stall guard acts on, s of wall clock.
pub const GUARD_MIN: f64 = 0.002;
/// Smallest flight the stall guard allows past the last setpoint, s of
/// simulation time: three intervals of the 20 Hz morph state. A client
/// that clocks its setpoints by the telemetry it receives (as
/// `morphwing_client.fly_profile` does) needs telemetry up to two of its
/// intervals past where the vehicle met its last setpoint before it sends
/// the next; one on sparser telemetry has a longer cadence, which the
/// allowance follows; should the pin still fall short, the creep (real
/// time) brings the telemetry rather than a deadlock.
pub const GUARD_MIN_FLIGHT: f64 = 0.15;
/// Received datagrams queued per vehicle before further ones are dropped
/// (flood protection).
const RX_QUEUE: usize = 4096;
/// Telemetry frames due at the same moment are packed into datagrams of at
/// most this many bytes (as PX4's UDP links do): one send per datagram
/// rather than per frame, and a receive buffer holds ~30× more messages.
/// Below the Ethernet MTU, so nothing is fragmented off loopback.
pub const MAX_DATAGRAM: usize = 1400;

/// One UDP link.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkSpec {
    /// Name in logs.
    pub name: String,
    /// Local port (before the instance offset).
    pub local_port: u16,
    /// Where to send unsolicited frames (port before the offset).
    pub remote: Option<(String, u16)>,
    /// Offset the remote port by the instance number too.
    pub offset_remote: bool,
}

impl LinkSpec {
    /// Parse `LOCAL` or `LOCAL:HOST:REMOTE`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let parts: Vec<&str> = s.split(':').collect();
        let port = |p: &str| {
            p.parse::<u16>()
                .map_err(|e| format!("--link {s:?}: bad port {p:?} ({e})"))
        };
        match parts.as_slice() {
            [l] => Ok(Self {
                name: format!("link:{l}"),
                local_port: port(l)?,
                remote: None,
                offset_remote: true,
            }),
            [l, h, r] => Ok(Self {
                name: format!("link:{l}"),
                local_port: port(l)?,
                remote: Some((h.to_string(), port(r)?)),
                offset_remote: true,
            }),
            _ => Err(format!(
                "--link {s:?}: expected LOCAL_PORT or LOCAL_PORT:HOST:REMOTE_PORT"
            )),
        }
    }
}

/// The server's setup.
#[derive(Debug, Clone)]
pub struct ServeConfig {
    /// The airframe.
    pub aircraft: Aircraft,
    /// First vehicle's setup (later vehicles get system ids +1, +2, …).
    pub vehicle: VehicleConfig,
    /// Number of vehicles in this process.
    pub vehicles: usize,
    /// Instance offset of the first vehicle (ports).
    pub instance: u16,
    /// Address to bind the local ports on.
    pub bind: String,
    /// Links (the defaults are [`ServeConfig::default_links`]).
    pub links: Vec<LinkSpec>,
    /// Record every frame (both directions) to this tlog.
    pub tlog: Option<PathBuf>,
    /// MAVLink 2 signing key.
    pub signing_key: Option<[u8; 32]>,
    /// Stop after this much wall-clock time.
    pub duration: Option<Duration>,
    /// Write the final statistics as JSON here.
    pub stats_json: Option<PathBuf>,
    /// Print the connection help and periodic status to stdout.
    pub verbose: bool,
}

impl Default for ServeConfig {
    /// What `morphwing serve` does with no options: the built-in aircraft,
    /// one vehicle in level trim at instance 0, PX4 SITL's two links on all
    /// interfaces (ground station 18570 → 127.0.0.1:14550, API 14580 →
    /// 127.0.0.1:14540), no tlog, no signing, until stopped, quiet.
    fn default() -> Self {
        Self {
            aircraft: Aircraft::default(),
            vehicle: VehicleConfig::default(),
            vehicles: 1,
            instance: 0,
            bind: "0.0.0.0".into(),
            links: Self::default_links(("127.0.0.1".into(), 14550), ("127.0.0.1".into(), 14540)),
            tlog: None,
            signing_key: None,
            duration: None,
            stats_json: None,
            verbose: false,
        }
    }
}

impl ServeConfig {
    /// PX4 SITL's links: GCS (18570 → 14550) and API (14580 → 14540).
    pub fn default_links(gcs: (String, u16), api: (String, u16)) -> Vec<LinkSpec> {
        vec![
            LinkSpec {
                name: "gcs".into(),
                local_port: 18570,
                remote: Some(gcs),
                offset_remote: false,
            },
            LinkSpec {
                name: "api".into(),
                local_port: 14580,
                remote: Some(api),
                offset_remote: true,
            },
        ]
    }
}

/// Final statistics of one vehicle.
#[derive(Debug, Clone, Serialize, Default)]
pub struct VehicleReport {
    /// System id.
    pub system_id: u8,
    /// Simulation time reached, s.
    pub sim_time: f64,
    /// Wall time run, s.
    pub wall_time: f64,
    /// Achieved speed-up (sim / wall).
    pub speedup: f64,
    /// Largest lateness of a guidance tick behind its wall-clock schedule, s.
    pub max_lag: f64,
    /// Stalls after which the schedule slipped ([`MAX_CATCHUP`]), and
    /// messages whose handling slipped it ([`HANDLE_SLIP_MIN`]).
    pub slips: u64,
    /// Simulation time the slips gave up, s.
    pub slipped: f64,
    /// Holds of the stall guard ([`GUARD_FACTOR`]).
    pub guard_holds: u64,
    /// Wall-clock time the stall guard held the simulation, s.
    pub guard_held: f64,
    /// Lateness of the guidance ticks behind their wall-clock schedule, s:
    /// (p50, p99, max, count) (real-time pacing).
    pub tick_lateness: (f64, f64, f64, usize),
    /// 95th percentile of the tick lateness, s.
    pub tick_lateness_p95: f64,
    /// Guidance ticks.
    pub ticks: u64,
    /// Frames sent (each counted once, however many peers got it).
    pub frames_sent: u64,
    /// Datagrams sent (telemetry frames due together share one; each
    /// counted once, however many peers got it).
    pub datagrams_sent: u64,
    /// Datagrams received.
    pub datagrams: u64,
    /// Frames decoded.
    pub frames_received: u64,
    /// MAVLink 1 frames among them.
    pub v1_frames: u64,
    /// Drops by reason.
    pub dropped: std::collections::BTreeMap<String, u64>,
    /// Datagrams dropped because the receive queue was full.
    pub flood_dropped: u64,
    /// Datagrams the kernel dropped because a socket's receive buffer was
    /// full (Linux: the sockets' `drops` in /proc/net/udp; 0 elsewhere).
    pub kernel_dropped: u64,
    /// Receive buffer of the vehicle's sockets, bytes (as SO_RCVBUF
    /// reports it; the smallest over its links).
    pub receive_buffer: usize,
    /// Messages addressed to another system or component.
    pub wrong_target: u64,
    /// Commands handled.
    pub commands: u64,
    /// Attitude setpoints accepted.
    pub setpoints: u64,
    /// Attitude setpoints refused.
    pub rejected_setpoints: u64,
    /// Failsafes.
    pub failsafes: u64,
    /// Restarts after departures and crashes.
    pub resets: u64,
    /// Restarts commanded by MAV_CMD_MORPHWING_RESET.
    pub commanded_resets: u64,
    /// Landings (LAND touchdowns within the landing limits).
    pub landings: u64,
    /// Crashes (any other ground contact).
    pub crashes: u64,
    /// Peers seen.
    pub peers: Vec<String>,
    /// Wall-clock time from a SET_ATTITUDE_TARGET arriving to the guidance
    /// tick that acts on it being computed, s: (p50, p99, max, count)
    /// (real-time pacing; includes the timer's 1 ms granularity).
    pub setpoint_latency: (f64, f64, f64, usize),
    /// Time from a SET_ATTITUDE_TARGET arriving to the moment of the flight
    /// from which the commands it produced fly (the tick's start, in
    /// simulation time mapped to wall seconds), s: (p50, p99, max, count).
    pub setpoint_effect_latency: (f64, f64, f64, usize),
}

/// Shared tlog writer: 8-byte big-endian µs since the Unix epoch, then the
/// raw frame (the format MAVProxy writes and `mavlogdump.py` reads).
#[derive(Debug, Clone)]
pub struct Tlog {
    w: Arc<Mutex<std::io::BufWriter<std::fs::File>>>,
}

impl Tlog {
    /// Create (truncate) the file.
    pub fn create(path: &std::path::Path) -> std::io::Result<Self> {
        let f = std::fs::File::create(path)?;
        Ok(Self {
            w: Arc::new(Mutex::new(std::io::BufWriter::new(f))),
        })
    }

    fn write(&self, frame: &[u8]) {
        let us = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_micros() as u64)
            .unwrap_or(0);
        if let Ok(mut w) = self.w.lock() {
            let _ = w.write_all(&us.to_be_bytes());
            let _ = w.write_all(frame);
        }
    }

    /// Flush to disk.
    pub fn flush(&self) {
        if let Ok(mut w) = self.w.lock() {
            let _ = w.flush();
        }
    }
}

struct Link {
    name: String,
    sock: Arc<UdpSocket>,
    /// The socket's inode, its key in the kernel's drop counts.
    inode: Option<u64>,
    remote: Option<SocketAddr>,
    peers: Vec<(SocketAddr, Instant)>,
}

struct Runner {
    v: Vehicle,
    links: Vec<Link>,
    signing: Option<Signing>,
    tlog: Option<Tlog>,
    seq: u8,
    rx: RxStats,
    flood: Arc<std::sync::atomic::AtomicU64>,
    sent: u64,
    datagrams_sent: u64,
    queue: VecDeque<(f64, Vec<u8>)>,
    max_lag: f64,
    slips: u64,
    slipped: f64,
    guard_holds: u64,
    guard_held: f64,
    /// Arrival of the last SET_ATTITUDE_TARGET, the simulation time it met,
    /// and the running mean of the stream's wall-clock interval (stall
    /// guard).
    last_setpoint: Option<Instant>,
    last_setpoint_sim: f64,
    setpoint_interval: f64,
    /// The stream's interval in simulation time (a client that clocks its
    /// setpoints by the telemetry's time).
    setpoint_interval_sim: f64,
    seen: Vec<String>,
    /// The wall-clock instant of simulation time 0 and the speed-up (paced
    /// runs only; the pacing schedule, moved by `delay_schedule`): maps the
    /// arrival of a datagram to the simulation time it stands for.
    clock: Option<(Instant, f64)>,
    /// Arrival of the oldest setpoint not yet acted on.
    pending_setpoint: Option<Instant>,
    /// Arrival-to-tick latencies, s.
    latencies: Histogram,
    /// Arrival-to-effect latencies, s.
    effect_latencies: Histogram,
    /// Tick lateness, s.
    lateness: Histogram,
    /// Kernel drops on the links' sockets (as last read).
    kernel_dropped: u64,
}

/// Age of the kernel's drop counts the vehicles use (they are in
/// SYS_STATUS, sent at 2 Hz by default; one reading serves the process).
const KERNEL_DROPS_AGE: Duration = Duration::from_millis(250);

impl Runner {
    /// The kernel's drop counts of the links' sockets, from a reading at
    /// most `max_age` old.
    fn refresh_kernel_drops(&mut self, max_age: Duration) {
        let n: u64 = self
            .links
            .iter()
            .filter_map(|l| udp::kernel_drops_of(l.inode?, max_age))
            .sum();
        // Monotonic even if a table could not be read this time.
        self.kernel_dropped = self.kernel_dropped.max(n);
    }

    fn frame(&mut self, msg: &MavMessage) -> Vec<u8> {
        let mut h: MavHeader = self.v.mav_header();
        h.sequence = self.seq;
        self.seq = self.seq.wrapping_add(1);
        wire::encode(h, msg, self.signing.as_ref())
    }

    /// Count a frame going out and record it in the tlog.
    fn record(&mut self, frame: &[u8]) {
        self.sent += 1;
        if let Some(t) = &self.tlog {
            t.write(frame);
        }
    }

    /// Delay the pacing schedule by `secs` of wall clock (a slip or a
    /// stall-guard hold): the simulation time of every later instant drops
    /// by `secs` × speed-up.
    fn delay_schedule(&mut self, secs: f64) {
        if let Some((w0, _)) = &mut self.clock {
            *w0 += Duration::from_secs_f64(secs.max(0.0));
        }
    }

    async fn send_raw(&mut self, frame: &[u8]) {
        self.record(frame);
        self.send_datagram(frame).await;
    }

    /// One datagram to every link's remote and live peers.
    async fn send_datagram(&mut self, data: &[u8]) {
        self.datagrams_sent += 1;
        let now = Instant::now();
        for l in &mut self.links {
            l.peers
                .retain(|(_, seen)| now.duration_since(*seen) < PEER_TIMEOUT);
            if let Some(r) = l.remote {
                let _ = l.sock.send_to(data, r).await;
            }
            for (p, _) in &l.peers {
                if Some(*p) != l.remote {
                    let _ = l.sock.send_to(data, *p).await;
                }
            }
        }
    }

    async fn send(&mut self, msg: &MavMessage) {
        let f = self.frame(msg);
        self.send_raw(&f).await;
    }

    async fn send_all(&mut self, msgs: Vec<MavMessage>) {
        for m in msgs {
            self.send(&m).await;
        }
    }

    async fn flush_statustext(&mut self) {
        let mut out = Vec::new();
        self.v.drain_statustext(&mut out);
        self.send_all(out).await;
    }

    fn queue_timed(&mut self, timed: Vec<Timed>) {
        for (t, m) in timed {
            let f = self.frame(&m);
            self.queue.push_back((t, f));
        }
    }

    /// Send every queued frame due by simulation time `t`, packed into
    /// datagrams of at most [`MAX_DATAGRAM`] bytes (whole frames only).
    async fn release(&mut self, t: f64) {
        let mut buf: Vec<u8> = Vec::new();
        while self.queue.front().is_some_and(|(ts, _)| *ts <= t) {
            let Some((_, f)) = self.queue.pop_front() else {
                break;
            };
            self.record(&f);
            if !buf.is_empty() && buf.len() + f.len() > MAX_DATAGRAM {
                self.send_datagram(&buf).await;
                buf.clear();
            }
            buf.extend_from_slice(&f);
        }
        if !buf.is_empty() {
            self.send_datagram(&buf).await;
        }
    }

    fn link_errors(&self) -> u64 {
        self.rx.dropped_total()
            + self.flood.load(std::sync::atomic::Ordering::Relaxed)
            + self.kernel_dropped
    }

    async fn on_datagram(&mut self, link: usize, from: SocketAddr, data: &[u8]) {
        if let Some((wall0, speedup)) = self.clock {
            let sched = Instant::now()
                .saturating_duration_since(wall0)
                .as_secs_f64()
                * speedup;
            self.v.set_receive_time(sched);
        }
        let parsed = wire::parse_datagram(data, self.signing.as_ref(), &mut self.rx);
        if parsed.frames.is_empty() && parsed.unknown_commands.is_empty() {
            return;
        }
        if let Some(l) = self.links.get_mut(link) {
            let now = Instant::now();
            match l.peers.iter_mut().find(|(p, _)| *p == from) {
                Some(p) => p.1 = now,
                None => {
                    if l.peers.len() >= MAX_PEERS {
                        l.peers.sort_by_key(|p| p.1);
                        l.peers.remove(0);
                    }
                    l.peers.push((from, now));
                    let s = format!("{}:{from}", l.name);
                    tracing::info!(sysid = self.v.system_id(), "new peer {s}");
                    if !self.seen.contains(&s) && self.seen.len() < 256 {
                        self.seen.push(s);
                    }
                }
            }
        }
        for f in parsed.frames {
            if let Some(t) = &self.tlog {
                t.write(&f.raw);
            }
            // The lockstep step is run here: it owns the telemetry queue.
            if let MavMessage::COMMAND_LONG(c) = &f.msg {
                if c.command == MavCmd::MAV_CMD_MORPHWING_STEP
                    && (c.target_system == 0 || c.target_system == self.v.system_id())
                {
                    let result = match self.v.step_request(c) {
                        Ok(n) => {
                            for _ in 0..n {
                                let mut timed = Vec::new();
                                self.v.tick(&mut timed);
                                self.queue_timed(timed);
                                self.flush_statustext().await;
                            }
                            let t = self.v.time();
                            self.release(t).await;
                            MavResult::MAV_RESULT_ACCEPTED
                        }
                        Err(e) => {
                            self.v.note(MavSeverity::MAV_SEVERITY_WARNING, e);
                            self.flush_statustext().await;
                            MavResult::MAV_RESULT_DENIED
                        }
                    };
                    let ack = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                        command: c.command,
                        result,
                        progress: 0,
                        result_param2: 0,
                        target_system: f.header.system_id as u8,
                        target_component: f.header.component_id,
                    });
                    self.send(&ack).await;
                    continue;
                }
            }
            if matches!(f.msg, MavMessage::SET_ATTITUDE_TARGET(_)) {
                let now = Instant::now();
                if self.pending_setpoint.is_none() {
                    self.pending_setpoint = Some(now);
                }
                if let Some(last) = self.last_setpoint {
                    let gap = now.duration_since(last).as_secs_f64();
                    self.setpoint_interval = cadence(self.setpoint_interval, gap);
                    let gap_sim = self.v.time() - self.last_setpoint_sim;
                    self.setpoint_interval_sim = cadence(self.setpoint_interval_sim, gap_sim);
                }
                self.last_setpoint = Some(now);
                self.last_setpoint_sim = self.v.time();
            }
            let mut out = Vec::new();
            self.v.set_link_errors(self.link_errors());
            let began = Instant::now();
            self.v.handle(f.header, &f.msg, &mut out);
            // A command that re-trims (MORPHWING_RESET, a parameter that
            // moves the trim) can take milliseconds of wall clock, tens of
            // ticks at --speedup 50: the schedule waits for it, as it slips
            // on a stall (MAX_CATCHUP), rather than flying that time on
            // before the commands queued behind it (the OFFBOARD a mission
            // runner sends with its reset) are read.
            let took = began.elapsed().as_secs_f64();
            if let (true, Some((_, speedup))) = (took > HANDLE_SLIP_MIN, self.clock) {
                self.delay_schedule(took);
                self.slips += 1;
                self.slipped += took * speedup;
            }
            self.send_all(out).await;
            self.flush_statustext().await;
        }
        for c in parsed.unknown_commands {
            if c.target_system != 0 && c.target_system != self.v.system_id() {
                continue;
            }
            let mut h = self.v.mav_header();
            h.sequence = self.seq;
            self.seq = self.seq.wrapping_add(1);
            let ack = wire::encode_unknown_command_ack(
                h,
                c.command,
                MavResult::MAV_RESULT_UNSUPPORTED as u8,
                c.header.system_id as u8,
                c.header.component_id,
                self.signing.as_ref(),
            );
            self.send_raw(&ack).await;
            self.v.note_once(format!(
                "Command {} not supported by morphwing (not in its dialect)",
                c.command
            ));
            self.flush_statustext().await;
        }
    }

    fn report(&self, wall: f64) -> VehicleReport {
        let s = self.v.stats();
        VehicleReport {
            system_id: self.v.system_id(),
            sim_time: self.v.time(),
            wall_time: wall,
            speedup: if wall > 0.0 {
                self.v.time() / wall
            } else {
                0.0
            },
            max_lag: self.max_lag,
            slips: self.slips,
            slipped: self.slipped,
            guard_holds: self.guard_holds,
            guard_held: self.guard_held,
            ticks: s.ticks,
            frames_sent: self.sent,
            datagrams_sent: self.datagrams_sent,
            datagrams: self.rx.datagrams,
            frames_received: self.rx.frames,
            v1_frames: self.rx.v1_frames,
            dropped: Drop::ALL
                .iter()
                .map(|d| (d.name().to_string(), self.rx.dropped(*d)))
                .collect(),
            flood_dropped: self.flood.load(std::sync::atomic::Ordering::Relaxed),
            kernel_dropped: self.kernel_dropped,
            receive_buffer: self
                .links
                .iter()
                .filter_map(|l| udp::receive_buffer(&*l.sock))
                .min()
                .unwrap_or(0),
            wrong_target: s.wrong_target,
            commands: s.commands,
            setpoints: s.setpoints,
            rejected_setpoints: s.rejected_setpoints,
            failsafes: s.failsafes,
            resets: s.resets,
            commanded_resets: s.commanded_resets,
            landings: s.landings,
            crashes: s.crashes,
            peers: self.seen.clone(),
            tick_lateness: percentiles(&self.lateness),
            tick_lateness_p95: self.lateness.percentile(0.95),
            setpoint_latency: percentiles(&self.latencies),
            setpoint_effect_latency: percentiles(&self.effect_latencies),
        }
    }
}

/// (p50, p99, max, count) of a sample.
/// Durations (s) in fixed memory, for the exit percentiles of a flight of
/// any length: log-spaced bins, 50 a decade (4.7 % wide) from 1 µs to
/// 10⁴ s, plus a zero bin; the count and the maximum are exact, a
/// percentile is its bin's geometric centre (within 2.4 % of the value).
/// (Every sample was kept before: 1.5 MB an hour of flight at 50 Hz.)
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    bins: Vec<u64>,
    count: u64,
    max: f64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self {
            bins: vec![0; 1 + Self::DECADES * Self::PER_DECADE + 1],
            count: 0,
            max: 0.0,
        }
    }
}

impl Histogram {
    const PER_DECADE: usize = 50;
    const DECADES: usize = 10;
    const LOW: f64 = 1e-6;

    /// Add one duration, s (negative and NaN count as 0).
    pub fn record(&mut self, x: f64) {
        let x = if x.is_finite() { x.max(0.0) } else { 0.0 };
        let i = if x < Self::LOW {
            0
        } else {
            let k = ((x / Self::LOW).log10() * Self::PER_DECADE as f64).floor() as usize;
            1 + k.min(Self::DECADES * Self::PER_DECADE)
        };
        self.bins[i] += 1;
        self.count += 1;
        self.max = self.max.max(x);
    }

    /// Samples recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The `p` quantile (0–1), s; 0 when empty.
    pub fn percentile(&self, p: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((self.count - 1) as f64 * p.clamp(0.0, 1.0)).round() as u64;
        let mut seen = 0;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += n;
            if seen > rank {
                if i == 0 {
                    return 0.0;
                }
                let lo = Self::LOW * 10f64.powf((i - 1) as f64 / Self::PER_DECADE as f64);
                let centre = lo * 10f64.powf(0.5 / Self::PER_DECADE as f64);
                return centre.min(self.max);
            }
        }
        self.max
    }
}

fn percentiles(h: &Histogram) -> (f64, f64, f64, usize) {
    (
        h.percentile(0.5),
        h.percentile(0.99),
        h.max,
        h.count() as usize,
    )
}

async fn resolve(host: &str, port: u16) -> Result<SocketAddr, String> {
    tokio::net::lookup_host((host, port))
        .await
        .map_err(|e| format!("cannot resolve {host}:{port}: {e}"))?
        .next()
        .ok_or_else(|| format!("cannot resolve {host}:{port}"))
}

/// The running mean of a setpoint stream's interval after a new `gap`
/// (either clock): a stall, a gap far beyond the mean, moves it by at most
/// 10 %, so the stall guard's allowance does not balloon just after a
/// stall, when the next one is most likely (this VM's pauses come in
/// clusters); a real change of cadence is learnt within a few dozen
/// setpoints. The first gap (`mean` 0) seeds it.
fn cadence(mean: f64, gap: f64) -> f64 {
    let gap = gap.clamp(0.0, 1.0);
    if mean > 0.0 {
        0.9 * mean + 0.1 * gap.min(2.0 * mean)
    } else {
        gap.max(1e-4)
    }
}

async fn run_vehicle(
    mut r: Runner,
    mut rx: mpsc::Receiver<(usize, SocketAddr, Vec<u8>)>,
    mut shutdown: watch::Receiver<bool>,
) -> VehicleReport {
    let speedup = r.v.config().speedup;
    let lockstep = r.v.config().lockstep;
    let start = Instant::now();
    if !lockstep {
        r.clock = Some((start, speedup));
    }
    // The wall-clock instant of simulation time 0 (later after each slip or
    // hold: `Runner::delay_schedule`).
    let epoch = |r: &Runner| r.clock.map_or(start, |(w0, _)| w0);
    let wall_of = |w0: Instant, t: f64| w0 + Duration::from_secs_f64((t / speedup).max(0.0));
    let sim_at = |w0: Instant, w: Instant| w.saturating_duration_since(w0).as_secs_f64() * speedup;
    let mut next_hb = start;
    // At speed-up a tick is 20 ms / K of wall clock: wake with sub-ms
    // precision (`timer`), not on tokio's 1 ms wheel.
    let sleeper = Sleeper::new(!lockstep && speedup > 1.0);
    // While the stall guard holds: since when, and when it gives up (wall
    // clock).
    let mut held: Option<(Instant, Instant)> = None;
    loop {
        let now = Instant::now();
        if now >= next_hb {
            let hb = r.v.heartbeat();
            r.send(&hb).await;
            next_hb += Duration::from_secs(1);
            if next_hb < now {
                next_hb = now + Duration::from_secs(1);
            }
        }
        if !lockstep {
            // Apply everything that arrived before this tick is computed:
            // a setpoint that came in just before the tick time must not
            // wait for the next one.
            while let Ok((l, from, d)) = rx.try_recv() {
                r.on_datagram(l, from, &d).await;
            }
            let now = Instant::now();
            let mut target = sim_at(epoch(&r), now);
            // Stall guard: hold while the setpoint stream is late. Lateness
            // is counted in simulation time flown since the last setpoint
            // (K x the wall-clock allowance): a vehicle catching up after
            // its own stall flies faster than K, and must not outrun the
            // stream either.
            let was_held = held.take().map(|(since, _)| since);
            if speedup > 1.0 && r.v.mode() == Mode::Offboard {
                if let Some(last) = r.last_setpoint {
                    let wait = (GUARD_FACTOR * r.setpoint_interval).max(GUARD_MIN);
                    let until = last + Duration::from_secs_f64(r.v.offboard_loss_time().max(wait));
                    // The allowance is the stream's cadence in either clock
                    // (a wall-clocked client, as MAVSDK's 20 Hz, or one
                    // counting simulation time from the telemetry), and at
                    // least GUARD_MIN_FLIGHT.
                    let allow = (wait * speedup)
                        .max(GUARD_FACTOR * r.setpoint_interval_sim)
                        .max(GUARD_MIN_FLIGHT);
                    let pin = r.last_setpoint_sim + allow;
                    if now >= until {
                        // COM_OF_LOSS_T of wall clock without a setpoint.
                        r.v.offboard_failsafe();
                        r.flush_statustext().await;
                    } else if target > pin {
                        let since = was_held.unwrap_or_else(|| {
                            r.guard_holds += 1;
                            tracing::debug!(
                                sim = r.v.time(),
                                last_setpoint_sim = r.last_setpoint_sim,
                                allow,
                                "stall guard holds"
                            );
                            now
                        });
                        held = Some((since, until));
                        // Held, the simulation creeps on in real time (as
                        // the same stall would fly at --speedup 1): a client
                        // that waits for telemetry beyond the pin before it
                        // sends gets it, rather than a deadlock until the
                        // failsafe. The schedule moves so that `now` maps to
                        // the crept pin.
                        let pin = pin + now.saturating_duration_since(since).as_secs_f64();
                        if target > pin {
                            let hold = (target - pin) / speedup;
                            r.delay_schedule(hold);
                            r.guard_held += hold;
                            target = pin;
                        }
                    }
                }
            }
            let behind = target - r.v.time();
            let catchup = MAX_CATCHUP.max(MAX_CATCHUP_WALL * speedup);
            if behind > catchup {
                let slip = behind - catchup;
                r.delay_schedule(slip / speedup);
                r.slips += 1;
                tracing::debug!(sim = r.v.time(), slip, "schedule slips");
                r.slipped += slip;
                target -= slip;
            }
            let mut n = 0;
            r.refresh_kernel_drops(KERNEL_DROPS_AGE);
            while r.v.time() <= target && n < MAX_TICKS_PER_ROUND {
                let late = (target - r.v.time()) / speedup;
                r.max_lag = r.max_lag.max(late);
                r.lateness.record(late);
                if let Some(a) = r.pending_setpoint.take() {
                    r.latencies.record(a.elapsed().as_secs_f64());
                    r.effect_latencies
                        .record(((r.v.time() - sim_at(epoch(&r), a)) / speedup).max(0.0));
                }
                let mut timed = Vec::new();
                r.v.set_link_errors(r.link_errors());
                r.v.tick(&mut timed);
                r.queue_timed(timed);
                r.flush_statustext().await;
                n += 1;
            }
            r.release(target).await;
            if n == MAX_TICKS_PER_ROUND {
                tokio::task::yield_now().await;
                // Handle input before catching up further.
                while let Ok((l, from, d)) = rx.try_recv() {
                    r.on_datagram(l, from, &d).await;
                }
                continue;
            }
        }
        let mut wake = next_hb;
        if !lockstep {
            wake = wake.min(wall_of(epoch(&r), r.v.time()));
            if let Some((_, until)) = held {
                // Held: poll each ms (a setpoint wakes it at once).
                wake = wake
                    .max(Instant::now() + Duration::from_millis(1))
                    .min(until)
                    .min(next_hb);
            }
            if let Some((t, _)) = r.queue.front() {
                wake = wake.min(wall_of(epoch(&r), *t));
            }
        }
        tokio::select! {
            _ = sleeper.sleep_until(wake) => {}
            m = rx.recv() => match m {
                Some((l, from, d)) => r.on_datagram(l, from, &d).await,
                None => break,
            },
            _ = shutdown.changed() => break,
        }
        if *shutdown.borrow() {
            break;
        }
    }
    r.refresh_kernel_drops(Duration::ZERO);
    r.report(start.elapsed().as_secs_f64())
}

/// What a running server prints about one vehicle.
pub fn connection_help(cfg: &ServeConfig, k: usize, sysid: u8) -> String {
    let off = cfg.instance as usize + k;
    let mut s = format!("vehicle {} (system id {sysid}):", k + 1);
    for l in &cfg.links {
        let local = l.local_port as usize + off;
        match &l.remote {
            Some((h, p)) => {
                let p = if l.offset_remote {
                    *p as usize + off
                } else {
                    *p as usize
                };
                s += &format!("\n  {:<4} link: local UDP {local} -> {h}:{p}", l.name);
                // A client on that host listens on the remote port.
                s += &match l.name.as_str() {
                    "gcs" => format!(
                        "\n         connect: pymavlink mavutil.mavlink_connection(\"udpin:0.0.0.0:{p}\"), \
                         mavproxy.py --master=udpin:0.0.0.0:{p}{}",
                        if p == 14550 { ", QGroundControl (its default)" } else { "" }
                    ),
                    _ => format!(
                        "\n         connect: MAVSDK await sdk.add_any_connection(\"udpin://0.0.0.0:{p}\"), \
                         pymavlink mavutil.mavlink_connection(\"udpin:0.0.0.0:{p}\")"
                    ),
                };
            }
            None => {
                s += &format!(
                    "\n  {:<4} link: local UDP {local} (serves whoever sends to it)",
                    l.name
                )
            }
        }
    }
    s
}

/// Run the server until Ctrl-C / SIGTERM (or `duration`); returns one
/// report per vehicle.
pub async fn serve(cfg: ServeConfig) -> Result<Vec<VehicleReport>, String> {
    let model = Model::new(&cfg.aircraft).map_err(|e| format!("aircraft: {e}"))?;
    // One model shared by every vehicle for the life of the process.
    let model: &'static Model = Box::leak(Box::new(model));
    let tlog = match &cfg.tlog {
        Some(p) => Some(Tlog::create(p).map_err(|e| format!("tlog {}: {e}", p.display()))?),
        None => None,
    };
    let (stop_tx, stop_rx) = watch::channel(false);
    let mut runners = Vec::new();
    for k in 0..cfg.vehicles.max(1) {
        let off = cfg.instance as u32 + k as u32;
        let sysid = cfg.vehicle.system_id as u32 + k as u32;
        if sysid > 255 {
            return Err(format!("system id {sysid} > 255 (vehicle {})", k + 1));
        }
        let vcfg = VehicleConfig {
            system_id: sysid as u8,
            ..cfg.vehicle.clone()
        };
        let v = Vehicle::new(model, &cfg.aircraft, vcfg)?;
        let mut links = Vec::new();
        let (tx, rx) = mpsc::channel(RX_QUEUE);
        let flood = Arc::new(std::sync::atomic::AtomicU64::new(0));
        for (li, l) in cfg.links.iter().enumerate() {
            let port = l.local_port as u32 + off;
            let port =
                u16::try_from(port).map_err(|_| format!("{}: port {port} > 65535", l.name))?;
            let local = resolve(&cfg.bind, port).await?;
            let sock = UdpSocket::bind(local)
                .await
                .map_err(|e| format!("{} link: cannot bind UDP {local}: {e}", l.name))?;
            let granted = udp::enlarge_receive_buffer(&sock, udp::RECEIVE_BUFFER);
            tracing::debug!(link = %l.name, %local, ?granted, "receive buffer");
            let sock = Arc::new(sock);
            let remote = match &l.remote {
                Some((h, p)) => {
                    let p = if l.offset_remote {
                        *p as u32 + off
                    } else {
                        *p as u32
                    };
                    let p =
                        u16::try_from(p).map_err(|_| format!("{}: port {p} > 65535", l.name))?;
                    Some(resolve(h, p).await?)
                }
                None => None,
            };
            let (s2, tx2, fl2, mut stop2) =
                (sock.clone(), tx.clone(), flood.clone(), stop_rx.clone());
            tokio::spawn(async move {
                let mut buf = vec![0u8; 65536];
                loop {
                    tokio::select! {
                        r = s2.recv_from(&mut buf) => match r {
                            Ok((n, from)) => {
                                if tx2.try_send((li, from, buf[..n].to_vec())).is_err() {
                                    fl2.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                                }
                            }
                            // ICMP errors from earlier sends (no one
                            // listening) surface here: ignore them.
                            Err(_) => tokio::time::sleep(Duration::from_millis(1)).await,
                        },
                        _ = stop2.changed() => break,
                    }
                }
            });
            links.push(Link {
                name: l.name.clone(),
                inode: udp::socket_inode(&*sock),
                sock,
                remote,
                peers: Vec::new(),
            });
        }
        drop(tx);
        let runner = Runner {
            v,
            links,
            signing: cfg.signing_key.map(|key| Signing::new(key, k as u8)),
            tlog: tlog.clone(),
            seq: 0,
            rx: RxStats::default(),
            flood,
            sent: 0,
            datagrams_sent: 0,
            queue: VecDeque::new(),
            max_lag: 0.0,
            slips: 0,
            slipped: 0.0,
            guard_holds: 0,
            guard_held: 0.0,
            last_setpoint: None,
            last_setpoint_sim: 0.0,
            setpoint_interval: 0.0,
            setpoint_interval_sim: 0.0,
            seen: Vec::new(),
            clock: None,
            pending_setpoint: None,
            latencies: Histogram::default(),
            effect_latencies: Histogram::default(),
            lateness: Histogram::default(),
            kernel_dropped: 0,
        };
        runners.push((runner, rx));
    }
    // Every vehicle is built (trimmed, sockets bound) before any flies, so
    // that building the later ones does not delay the first ones' ticks;
    // how to connect is printed only once every socket is bound.
    if cfg.verbose {
        for (k, (r, _)) in runners.iter().enumerate() {
            println!("{}", connection_help(&cfg, k, r.v.system_id()));
        }
        println!("Ctrl-C stops (tlog flushed).");
    }
    let mut handles = Vec::new();
    for (runner, rx) in runners {
        handles.push(tokio::spawn(run_vehicle(runner, rx, stop_rx.clone())));
    }
    // Stop on Ctrl-C, SIGTERM or the duration.
    let duration = cfg.duration;
    let flusher = tlog.clone();
    tokio::spawn(async move {
        let dur = async {
            match duration {
                Some(d) => tokio::time::sleep(d).await,
                None => std::future::pending::<()>().await,
            }
        };
        let term = async {
            #[cfg(unix)]
            {
                match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                    Ok(mut s) => {
                        s.recv().await;
                    }
                    Err(_) => std::future::pending::<()>().await,
                }
            }
            #[cfg(not(unix))]
            std::future::pending::<()>().await
        };
        let flush = async {
            loop {
                tokio::time::sleep(Duration::from_secs(1)).await;
                if let Some(t) = &flusher {
                    t.flush();
                }
            }
        };
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = term => {}
            _ = dur => {}
            _ = flush => {}
        }
        let _ = stop_tx.send(true);
    });
    let mut reports = Vec::new();
    for h in handles {
        match h.await {
            Ok(r) => reports.push(r),
            Err(e) => return Err(format!("vehicle task failed: {e}")),
        }
    }
    if let Some(t) = &tlog {
        t.flush();
    }
    if let Some(p) = &cfg.stats_json {
        let s = serde_json::to_string_pretty(&reports).map_err(|e| e.to_string())?;
        std::fs::write(p, s).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(reports)
}

#[cfg(test)]
mod tests {
    use super::{cadence, connection_help, Histogram, ServeConfig};

    /// The histogram's percentiles are within its bin width of the exact
    /// ones over six decades of durations; count and max are exact; its
    /// memory does not grow with the samples.
    #[test]
    fn histogram_percentiles_match_the_sorted_samples() {
        let mut h = Histogram::default();
        let mut v = Vec::new();
        let mut x: u64 = 12345;
        for _ in 0..200_000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (x >> 11) as f64 / (1u64 << 53) as f64;
            let d = 1e-6 * 10f64.powf(6.0 * u);
            h.record(d);
            v.push(d);
        }
        let bins = h.bins.len();
        h.record(f64::NAN);
        h.record(-1.0);
        v.push(0.0);
        v.push(0.0);
        v.sort_by(|a, b| a.total_cmp(b));
        for p in [0.0, 0.01, 0.5, 0.95, 0.99, 1.0] {
            let exact = v[((v.len() - 1) as f64 * p).round() as usize];
            let got = h.percentile(p);
            assert!(
                (got - exact).abs() <= 0.03 * exact,
                "p{p}: {got} vs {exact}"
            );
        }
        assert_eq!(h.count(), 200_002);
        assert_eq!(h.max, v[v.len() - 1]);
        assert_eq!(h.bins.len(), bins);
        assert_eq!(Histogram::default().percentile(0.5), 0.0);
    }

    /// The connection strings follow the links: the instance offsets the
    /// API port, `--gcs` moves the ground-station one (QGroundControl is
    /// named only on its default port).
    #[test]
    fn connection_help_names_the_ports_the_links_send_to() {
        let cfg = ServeConfig {
            vehicles: 2,
            instance: 3,
            links: ServeConfig::default_links(
                ("127.0.0.1".into(), 18591),
                ("127.0.0.1".into(), 14540),
            ),
            verbose: true,
            ..ServeConfig::default()
        };
        let h = connection_help(&cfg, 1, 2);
        assert!(h.contains("vehicle 2 (system id 2)"), "{h}");
        assert!(h.contains("local UDP 14584 -> 127.0.0.1:14544"), "{h}");
        assert!(
            h.contains("sdk.add_any_connection(\"udpin://0.0.0.0:14544\")"),
            "{h}"
        );
        assert!(h.contains("udpin:0.0.0.0:18591"), "{h}");
        assert!(!h.contains("14550") && !h.contains("QGroundControl"), "{h}");
        let d = ServeConfig {
            instance: 0,
            links: ServeConfig::default_links(
                ("127.0.0.1".into(), 14550),
                ("127.0.0.1".into(), 14540),
            ),
            ..cfg
        };
        let h = connection_help(&d, 0, 1);
        assert!(
            h.contains("udpin://0.0.0.0:14540") && h.contains("QGroundControl"),
            "{h}"
        );
    }

    #[test]
    fn a_stall_moves_the_stream_cadence_by_at_most_ten_percent() {
        let mut m = cadence(0.0, 0.001);
        assert_eq!(m, 0.001, "the first gap seeds the mean");
        for _ in 0..50 {
            m = cadence(m, 0.001);
        }
        let stalled = cadence(m, 0.050);
        assert!(stalled <= 1.1 * m + 1e-12, "{m} -> {stalled}");
        assert!(stalled > m);
    }

    #[test]
    fn a_new_cadence_is_learnt_within_a_few_dozen_setpoints() {
        // A 1 kHz stream (a script at 20 Hz of flight, 50x) becomes MAVSDK's
        // 20 Hz of wall clock, and back.
        let mut m: f64 = 0.001;
        let mut n = 0;
        while (m - 0.05).abs() > 0.005 {
            m = cadence(m, 0.05);
            n += 1;
            assert!(n < 80, "not learnt after {n} setpoints: {m}");
        }
        for _ in 0..60 {
            m = cadence(m, 0.001);
        }
        assert!((m - 0.001).abs() < 0.0002, "{m}");
    }
}
