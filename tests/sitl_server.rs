//! The SITL server's pacing and packing, end to end over loopback UDP:
//! telemetry packed into datagrams of whole frames, and at speed-up the
//! stall guard (the simulation holds while the OFFBOARD setpoint stream is
//! late, and fails safe after `COM_OF_LOSS_T` of wall clock) — which real
//! time never does.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use morphwing::sitl::dialect::morphwing::*;
use morphwing::sitl::server::{serve, LinkSpec, ServeConfig, VehicleReport, MAX_DATAGRAM};
use morphwing::sitl::vehicle::VehicleConfig;

/// A UDP port for the server to bind, free now, below Linux's ephemeral
/// range (32768–60999): a port asked of the OS (bind to 0) and released
/// was handed to a parallel test's client socket before the server bound
/// it ("Address already in use"); the OS never hands out these.
fn free_port() -> u16 {
    static NEXT: std::sync::atomic::AtomicU16 = std::sync::atomic::AtomicU16::new(0);
    let base = 21_000 + (std::process::id() % 400) as u16 * 25;
    for _ in 0..100 {
        let p = base + NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed) % 25;
        if UdpSocket::bind(("127.0.0.1", p)).is_ok() {
            return p;
        }
    }
    panic!("no free UDP port in {base}..{}", base + 25)
}

/// One vehicle paced at `speedup` for `secs` of wall clock, its one link
/// sending to the returned client socket.
fn start(speedup: f64, secs: f64) -> (Client, std::thread::JoinHandle<Vec<VehicleReport>>) {
    let sock = UdpSocket::bind("127.0.0.1:0").expect("bind client");
    let port = sock.local_addr().expect("addr").port();
    let local = free_port();
    let cfg = ServeConfig {
        vehicle: VehicleConfig {
            speedup,
            ..VehicleConfig::default()
        },
        bind: "127.0.0.1".into(),
        links: vec![LinkSpec {
            name: "test".into(),
            local_port: local,
            remote: Some(("127.0.0.1".into(), port)),
            offset_remote: false,
        }],
        duration: Some(Duration::from_secs_f64(secs)),
        ..ServeConfig::default()
    };
    let server = std::thread::spawn(move || {
        tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()
            .expect("tokio runtime")
            .block_on(serve(cfg))
            .expect("server")
    });
    let mut c = Client::to_port(sock, local, Duration::from_millis(5));
    c.record_datagrams();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(10) {
        if c.recv_datagram()
            .iter()
            .any(|(_, m)| matches!(m, MavMessage::HEARTBEAT(_)))
        {
            break;
        }
    }
    (c, server)
}

use morphwing::sitl::client::Client;

/// DO_SET_MODE OFFBOARD (PX4 custom main mode 6).
fn offboard(c: &mut Client) {
    c.command_long(MavCmd::MAV_CMD_DO_SET_MODE, 129.0, 6.0, 0.0);
}

#[test]
fn telemetry_is_packed_in_datagrams_of_whole_frames() {
    let (mut c, server) = start(20.0, 1.5);
    let t0 = Instant::now();
    let mut frames = 0usize;
    while t0.elapsed() < Duration::from_secs(3) {
        frames += c.recv_datagram().len();
    }
    let r = server.join().expect("server thread");
    assert_eq!(c.rx.dropped_total(), 0, "every frame decodes: {:?}", c.rx);
    assert!(
        c.datagrams()
            .iter()
            .all(|&(n, k)| n <= MAX_DATAGRAM && k >= 1),
        "datagrams over {MAX_DATAGRAM} bytes or without a frame"
    );
    let multi = c.datagrams().iter().filter(|d| d.1 >= 5).count();
    assert!(multi > 10, "frames due together share datagrams: {multi}");
    // Nothing lost on loopback, and fewer sends than frames.
    let sent = r[0].frames_sent as usize;
    assert!(
        frames + frames / 50 >= sent,
        "{frames} of {sent} frames arrived"
    );
    assert!(
        r[0].datagrams_sent * 3 < r[0].frames_sent,
        "{:?}",
        r[0].datagrams_sent
    );
}

/// Streams setpoints every ms for 0.3 s (OFFBOARD after 20), then stops:
/// returns the wall instant of the last setpoint, the (arrival, sim time)
/// of every ATTITUDE, the arrival of the failsafe STATUSTEXT and whether
/// OFFBOARD was accepted.
#[allow(clippy::type_complexity)]
fn stream_then_stop(
    c: &mut Client,
    listen: f64,
) -> (Instant, Vec<(Instant, f64)>, Option<Instant>, bool) {
    let mut att = Vec::new();
    let mut failsafe = None;
    let mut accepted = false;
    let mut collect = |c: &mut Client, att: &mut Vec<(Instant, f64)>| {
        for (at, m) in c.recv_datagram() {
            match m {
                MavMessage::ATTITUDE(a) => att.push((at, a.time_boot_ms as f64 * 1e-3)),
                MavMessage::STATUSTEXT(s) => {
                    let text: Vec<u8> = s.text.iter().copied().take_while(|&b| b != 0).collect();
                    if String::from_utf8_lossy(&text).contains("Failsafe") && failsafe.is_none() {
                        failsafe = Some(at);
                    }
                }
                MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_DO_SET_MODE => {
                    accepted |= a.result == MavResult::MAV_RESULT_ACCEPTED;
                }
                _ => {}
            }
        }
    };
    let t0 = Instant::now();
    let mut n = 0;
    let mut last = t0;
    while t0.elapsed() < Duration::from_millis(300) {
        if last.elapsed() >= Duration::from_millis(1) || n == 0 {
            c.setpoint(0.05);
            last = Instant::now();
            n += 1;
            if n == 20 {
                offboard(c);
            }
        }
        collect(c, &mut att);
    }
    while last.elapsed() < Duration::from_secs_f64(listen) {
        collect(c, &mut att);
    }
    (last, att, failsafe, accepted)
}

/// Simulation time advanced between `a` and `b` seconds of wall clock
/// after `t`.
fn advanced(att: &[(Instant, f64)], t: Instant, a: f64, b: f64) -> f64 {
    let w = |s: f64| t + Duration::from_secs_f64(s);
    let inside: Vec<f64> = att
        .iter()
        .filter(|(at, _)| *at >= w(a) && *at <= w(b))
        .map(|(_, s)| *s)
        .collect();
    match (inside.first(), inside.last()) {
        (Some(x), Some(y)) => y - x,
        _ => 0.0,
    }
}

#[test]
fn at_speedup_the_stall_guard_holds_then_fails_safe() {
    let k = 50.0;
    let (mut c, server) = start(k, 2.5);
    let (last, att, failsafe, accepted) = stream_then_stop(&mut c, 1.6);
    let r = server.join().expect("server thread");
    assert!(accepted, "OFFBOARD accepted");
    // Held: without the guard this window is 0.35 s x 50 = 17.5 s of flight;
    // held, the simulation creeps on in real time (0.35 s).
    let held = advanced(&att, last, 0.05, 0.4);
    assert!(
        (0.2..0.5).contains(&held),
        "simulation advanced {held} s while the stream was late"
    );
    // Failsafe after COM_OF_LOSS_T = 0.5 s of wall clock.
    let fs = failsafe.expect("a failsafe STATUSTEXT");
    let dt = fs.duration_since(last).as_secs_f64();
    assert!(
        (0.45..0.8).contains(&dt),
        "failsafe {dt} s after the last setpoint"
    );
    // Then it flies on at speed (HOLD): ≥ 20x over the next 0.5 s.
    let on = advanced(&att, fs, 0.1, 0.6);
    assert!(
        on > 0.5 * 20.0,
        "after the failsafe: {on} s of flight in 0.5 s"
    );
    assert_eq!(r[0].failsafes, 1);
    assert!(
        r[0].guard_holds >= 1 && r[0].guard_held > 0.2,
        "{:?}",
        (r[0].guard_holds, r[0].guard_held)
    );
}

#[test]
fn in_real_time_the_simulation_never_holds() {
    let (mut c, server) = start(1.0, 1.6);
    let (last, att, failsafe, accepted) = stream_then_stop(&mut c, 1.0);
    let r = server.join().expect("server thread");
    assert!(accepted, "OFFBOARD accepted");
    let flown = advanced(&att, last, 0.05, 0.4);
    assert!(
        flown > 0.3,
        "real time flew {flown} s in 0.35 s of wall clock"
    );
    let dt = failsafe
        .expect("a failsafe")
        .duration_since(last)
        .as_secs_f64();
    assert!(
        (0.45..0.8).contains(&dt),
        "failsafe {dt} s after the last setpoint"
    );
    assert_eq!(r[0].guard_holds, 0);
}

/// `serve --exit-with PID` (what `mission run --via spawn` starts its
/// vehicle with, its own id) runs while that process does and stops, with
/// status 0, when it is gone: killed by its PID, the runner used to leave
/// its vehicle running for ever.
#[cfg(target_os = "linux")]
#[test]
fn a_vehicle_with_exit_with_stops_when_that_process_is_gone() {
    use std::process::{Command, Stdio};
    let mut watched = Command::new("sleep").arg("1.5").spawn().expect("sleep");
    let mut vehicle = Command::new(env!("CARGO_BIN_EXE_morphwing"))
        .args(["serve", "--lockstep", "--quiet", "--exit-with"])
        .arg(watched.id().to_string())
        .args([
            "--no-default-links",
            "--bind",
            "127.0.0.1",
            "--link",
            "0:127.0.0.1:9",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .expect("serve");
    std::thread::sleep(Duration::from_millis(700));
    let early = vehicle.try_wait().expect("try_wait");
    let _ = watched.wait();
    let t0 = Instant::now();
    let mut status = None;
    while status.is_none() && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(50));
        status = vehicle.try_wait().expect("try_wait");
    }
    if status.is_none() {
        let _ = vehicle.kill();
    }
    assert_eq!(early, None, "the vehicle stopped while the process ran");
    assert!(
        status.is_some_and(|s| s.success()),
        "the vehicle after its process: {status:?}"
    );
    eprintln!("the vehicle stopped {:?} after its process", t0.elapsed());
}
