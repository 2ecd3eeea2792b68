//! Soak benchmark (a bench binary, not a timed test): does the SITL
//! vehicle's memory stay flat however long it flies?
//!
//! Starts `morphwing serve` (the release binary Cargo built for this bench)
//! with one vehicle at a speed-up, on a link to this process, and flies it
//! in OFFBOARD with a client streaming SET_ATTITUDE_TARGET at 50 Hz of wall
//! clock (a slow pitch sweep) while the default telemetry streams back.
//! Every wall second it reads the server process's resident set
//! (`VmRSS` in `/proc/PID/status`) against the simulated time (ATTITUDE's
//! `time_boot_ms`), then fits the growth per simulated hour after the
//! first simulated minute (warm-up: allocator pools, the trim cache).
//!
//! ```text
//! cargo bench --bench soak                         # 1 h simulated at 60x (~60 s)
//! cargo bench --bench soak -- --hours 2 --speedup 100 --json out/soak.json
//! ```
//! Without `--bench` (as `cargo test --all-targets` runs it): 2 simulated
//! minutes at 50x, to check that the bench runs. Linux only (it reads
//! `/proc`); elsewhere it says so and exits.
//!
//! Target (issue "one concern per file … flat memory"): growth ≤ 0.5 MB
//! per simulated hour after the first minute.

use std::net::UdpSocket;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use morphwing::sitl::dialect::morphwing::*;

use morphwing::sitl::client::Client;

/// Resident set of process `pid`, kB (`None` off Linux or once it exited).
fn rss_kb(pid: u32) -> Option<f64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// A free UDP port on loopback (bound and released).
fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map(|a| a.port())
        .unwrap_or(24580)
}

/// Least-squares slope of `y` over `x`.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    if sxx > 0.0 {
        sxy / sxx
    } else {
        f64::NAN
    }
}

fn arg<T: std::str::FromStr>(args: &[String], name: &str) -> Option<T> {
    args.windows(2)
        .find(|w| w[0] == name)
        .and_then(|w| w[1].parse().ok())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bench = args.iter().any(|a| a == "--bench");
    let hours: f64 = arg(&args, "--hours").unwrap_or(if bench { 1.0 } else { 2.0 / 60.0 });
    let speedup: f64 = arg(&args, "--speedup").unwrap_or(if bench { 60.0 } else { 50.0 });
    let json: Option<String> = arg(&args, "--json");
    if rss_kb(std::process::id()).is_none() {
        println!("soak: needs /proc (Linux); skipped");
        return;
    }
    let sim_s = hours * 3600.0;
    let wall = sim_s / speedup;
    let sock = UdpSocket::bind("127.0.0.1:0").expect("bind client");
    let client_port = sock.local_addr().expect("addr").port();
    let vehicle_port = free_port();
    let child = Command::new(env!("CARGO_BIN_EXE_morphwing"))
        .args([
            "serve",
            "--no-default-links",
            "--link",
            &format!("{vehicle_port}:127.0.0.1:{client_port}"),
            "--speedup",
            &speedup.to_string(),
            "--duration",
            &(wall + 5.0).to_string(),
            "-q",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start morphwing serve");
    let pid = child.id();
    let mut c = Client::to_port(sock, vehicle_port, Duration::from_millis(5));
    // The server is killed when the client drops.
    c.own_process(child);
    let t0 = Instant::now();
    let mut heard = false;
    while !heard && t0.elapsed() < Duration::from_secs(10) {
        heard = c
            .recv_datagram()
            .iter()
            .any(|(_, m)| matches!(m, MavMessage::HEARTBEAT(_)));
    }
    assert!(heard, "no HEARTBEAT from the vehicle within 10 s");
    c.setpoint(0.0);
    c.command_long(MavCmd::MAV_CMD_DO_SET_MODE, 129.0, 6.0, 0.0);
    println!(
        "soak: {:.2} h simulated at {speedup}x ({wall:.0} s of wall clock), OFFBOARD setpoints at 50 Hz wall, default telemetry",
        hours
    );
    let (mut t_sim, mut samples) = (0.0f64, Vec::<(f64, f64)>::new());
    let (mut frames, mut next_send, mut next_sample) = (0u64, Instant::now(), Instant::now());
    let start = Instant::now();
    while t_sim < sim_s && start.elapsed().as_secs_f64() < wall * 1.5 + 10.0 {
        let now = Instant::now();
        if now >= next_send {
            // A slow pitch sweep inside the trim space: ±0.05 rad over 60 s.
            let alpha = 0.05 * (t_sim * std::f64::consts::TAU / 60.0).sin();
            c.setpoint(alpha);
            next_send += Duration::from_millis(20);
        }
        for (_, m) in c.recv_datagram() {
            frames += 1;
            if let MavMessage::ATTITUDE(a) = m {
                t_sim = t_sim.max(a.time_boot_ms as f64 / 1e3);
            }
        }
        if now >= next_sample {
            match rss_kb(pid) {
                Some(r) => samples.push((t_sim, r)),
                None => break,
            }
            next_sample += Duration::from_secs(1);
        }
    }
    let warm: Vec<&(f64, f64)> = samples.iter().filter(|(t, _)| *t >= 60.0).collect();
    let (x, y): (Vec<f64>, Vec<f64>) = warm.iter().map(|(t, r)| (t / 3600.0, *r / 1e3)).unzip();
    let growth = if x.len() >= 3 {
        slope(&x, &y)
    } else {
        f64::NAN
    };
    let first = samples.first().map_or(f64::NAN, |s| s.1);
    let last = samples.last().map_or(f64::NAN, |s| s.1);
    println!(
        "  simulated {:.0} s in {:.1} s wall; {frames} frames received; RSS {:.0} kB at start, {:.0} kB at the end ({} samples)",
        t_sim,
        start.elapsed().as_secs_f64(),
        first,
        last,
        samples.len()
    );
    println!(
        "  RSS growth after the first simulated minute: {growth:+.3} MB per simulated hour (target <= 0.5)"
    );
    if bench {
        for (t, r) in samples.iter().step_by((samples.len() / 10).max(1)) {
            println!("    t_sim {t:>7.0} s  RSS {r:>7.0} kB");
        }
    } else {
        assert!(t_sim > 30.0, "the vehicle flew {t_sim} s of the soak");
    }
    if let Some(p) = json {
        let j = serde_json::json!({
            "hours": hours, "speedup": speedup, "simulated_s": t_sim,
            "rss_kb_start": first, "rss_kb_end": last,
            "growth_mb_per_simulated_hour": growth,
            "samples": samples.iter().map(|(t, r)| serde_json::json!([t, r])).collect::<Vec<_>>(),
        });
        if let Err(e) = std::fs::write(&p, serde_json::to_string_pretty(&j).unwrap_or_default()) {
            eprintln!("cannot write {p}: {e}");
        }
    }
}
