//! The SITL server: UDP links, pacing (real time, speed-up, lockstep), the
//! tlog, and one task per vehicle on a tokio runtime.
//!
//! Links follow PX4 SITL. Vehicle `k` (instance offset plus its index in the
//! process) has
//! - a ground-station link: local port 18570+k, sending to 127.0.0.1:14550;
//! - an API link: local port 14580+k, sending to 127.0.0.1:14540+k;
//! - any extra `--link LOCAL[:HOST:REMOTE]` links, both ports offset by k
//!   (LOCAL 0: any free port, for every vehicle; then a REMOTE is needed).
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
/// one in simulation time; `pacing::cadence`), and at least [`GUARD_MIN`] of wall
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
            ["0"] => Err(format!(
                "--link {s:?}: local port 0 (any free port) needs a remote, 0:HOST:REMOTE_PORT: nobody could find the port"
            )),
            [l] => Ok(Self {
                name: format!("link:{l}"),
                local_port: port(l)?,
                remote: None,
                offset_remote: true,
            }),
            [_, _, "0"] => Err(format!(
                "--link {s:?}: remote port 0: nothing can listen there; give the client's port"
            )),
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
    /// Stop when the process with this id exits, as `mission run --via
    /// spawn` asks of its vehicle (its own id): killed by its PID, the
    /// runner used to leave the vehicle running.
    pub exit_with: Option<u32>,
    /// Write the final statistics as JSON here.
    pub stats_json: Option<PathBuf>,
    /// Print the connection help and periodic status to stdout.
    pub verbose: bool,
    /// A first line printed (with `verbose`) once every socket is bound,
    /// before the connection help: a bind error comes alone, before it.
    pub banner: Option<String>,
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
            exit_with: None,
            stats_json: None,
            verbose: false,
            banner: None,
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

mod pacing;
mod runner;
mod stats;
mod tlog;

use pacing::{Pacer, Round};
use runner::*;
pub use stats::*;
pub use tlog::*;

async fn resolve(host: &str, port: u16) -> Result<SocketAddr, String> {
    tokio::net::lookup_host((host, port))
        .await
        .map_err(|e| format!("cannot resolve {host}:{port}: {e}"))?
        .next()
        .ok_or_else(|| format!("cannot resolve {host}:{port}"))
}

/// What a running server prints about one vehicle.
pub fn connection_help(cfg: &ServeConfig, k: usize, sysid: u8) -> String {
    let off = cfg.instance as usize + k;
    let mut s = format!("vehicle {} (system id {sysid}):", k + 1);
    for l in &cfg.links {
        // Port 0: any free port, for every vehicle.
        let local = match l.local_port {
            0 => "(any free port)".to_string(),
            p => (p as usize + off).to_string(),
        };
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

/// Whether process `pid` runs (Linux: `/proc/PID`, a zombie counts as
/// gone; elsewhere it is taken to run, so `exit_with` does nothing).
fn process_alive(pid: u32) -> bool {
    if !cfg!(target_os = "linux") {
        return true;
    }
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
        s.rsplit_once(')')
            .is_some_and(|(_, rest)| !rest.trim_start().starts_with('Z'))
    })
}

/// Run the server until Ctrl-C / SIGTERM (or `duration`); returns one
/// report per vehicle.
pub async fn serve(cfg: ServeConfig) -> Result<Vec<VehicleReport>, String> {
    let model = Model::new(&cfg.aircraft).map_err(|e| format!("aircraft: {e}"))?;
    // One model shared by every vehicle of this server.
    let model = Arc::new(model);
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
        let v = Vehicle::new(model.clone(), &cfg.aircraft, vcfg)?;
        let mut links = Vec::new();
        let (tx, rx) = mpsc::channel(RX_QUEUE);
        let flood = Arc::new(std::sync::atomic::AtomicU64::new(0));
        for (li, l) in cfg.links.iter().enumerate() {
            // Port 0 is any free port, for every vehicle (not offset).
            let port = match l.local_port {
                0 => 0,
                p => p as u32 + off,
            };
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
            seen: Vec::new(),
            start: Instant::now(),
            pacer: None,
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
        if let Some(b) = &cfg.banner {
            println!("{b}");
        }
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
    let exit_with = cfg.exit_with;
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
        let orphaned = async {
            if let Some(pid) = exit_with {
                while process_alive(pid) {
                    tokio::time::sleep(Duration::from_millis(250)).await;
                }
                return;
            }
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
            _ = orphaned => {}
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
    use super::{connection_help, ServeConfig};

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
        // Port 0: any free port, not offset by the instance.
        let e = ServeConfig {
            links: vec![super::LinkSpec::parse("0:127.0.0.1:15000").unwrap()],
            ..d
        };
        let h = connection_help(&e, 1, 2);
        assert!(
            h.contains("local UDP (any free port) -> 127.0.0.1:15001"),
            "{h}"
        );
    }

    /// A link on any free port that sends nowhere could not be found; nor
    /// could a client listening on port 0.
    #[test]
    fn a_free_port_link_needs_a_remote_and_a_remote_a_port() {
        let e = super::LinkSpec::parse("0").unwrap_err();
        assert!(e.contains("\"0\"") && e.contains("needs a remote"), "{e}");
        assert!(super::LinkSpec::parse("0:127.0.0.1:15000").is_ok());
        let e = super::LinkSpec::parse("14600:127.0.0.1:0").unwrap_err();
        assert!(e.contains("remote port 0"), "{e}");
        assert!(super::LinkSpec::parse("14600").is_ok());
    }
}
