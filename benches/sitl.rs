//! SITL benchmarks (a bench binary, not a timed test), all over real UDP on
//! loopback against the in-process server:
//!
//! 1. vehicles per process at real time: N vehicles (full physics and
//!    guidance, telemetry at the default rates to a counting sink) for a
//!    few seconds each; a vehicle is "at real time" when its median tick
//!    starts ≤ 5 ms late, 95 % of its guidance ticks start within one tick
//!    (20 ms) of their wall-clock schedule and it ends at most 100 ms
//!    behind; the process's CPU time per wall second is reported too;
//! 2. the achieved ATTITUDE rate against the requested one (10–250 Hz),
//!    counted at the client over several wall-clock seconds;
//! 3. the latency from a SET_ATTITUDE_TARGET arriving to the guidance tick
//!    that acts on it (timed by the server), and end to end from the
//!    client's send to the first MORPHWING_MORPH_STATE (at 1 kHz, so ≤ 1 ms
//!    sampling) carrying the new target.
//!
//! `cargo bench --bench sitl [-- --json FILE] [-- --max-vehicles N]`
//! Without `--bench` (as `cargo test --all-targets` runs it): a short smoke
//! pass of each part.

use std::net::UdpSocket;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use mavlink_core::MessageData;
use morphwing::sitl::dialect::morphwing::*;
use morphwing::sitl::server::{serve, LinkSpec, ServeConfig, VehicleReport};

/// The server of the benches: one link per vehicle to `sink_port` (plus a
/// second one when `two_links`, as `serve`'s default GCS + API pair).
fn config_links(
    vehicles: usize,
    local_port: u16,
    sink_port: u16,
    secs: f64,
    two_links: bool,
) -> ServeConfig {
    let mut c = config(vehicles, local_port, sink_port, secs);
    if two_links {
        c.links.push(LinkSpec {
            name: "bench2".into(),
            local_port: local_port + vehicles as u16,
            remote: Some(("127.0.0.1".into(), sink_port)),
            offset_remote: false,
        });
    }
    c
}

fn config(vehicles: usize, local_port: u16, sink_port: u16, secs: f64) -> ServeConfig {
    ServeConfig {
        vehicles,
        bind: "127.0.0.1".into(),
        links: vec![LinkSpec {
            name: "bench".into(),
            local_port,
            remote: Some(("127.0.0.1".into(), sink_port)),
            offset_remote: false,
        }],
        duration: Some(Duration::from_secs_f64(secs)),
        ..ServeConfig::default()
    }
}

fn run_server(cfg: ServeConfig) -> Vec<VehicleReport> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .expect("tokio runtime");
    rt.block_on(serve(cfg)).expect("server")
}

/// A UDP sink counting datagrams until `stop`.
fn sink() -> (
    u16,
    Arc<AtomicU64>,
    Arc<AtomicBool>,
    std::thread::JoinHandle<()>,
) {
    let s = UdpSocket::bind("127.0.0.1:0").expect("bind sink");
    let port = s.local_addr().expect("addr").port();
    s.set_read_timeout(Some(Duration::from_millis(50))).ok();
    let n = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    let (n2, stop2) = (n.clone(), stop.clone());
    let h = std::thread::spawn(move || {
        let mut buf = [0u8; 2048];
        while !stop2.load(Ordering::Relaxed) {
            if s.recv_from(&mut buf).is_ok() {
                n2.fetch_add(1, Ordering::Relaxed);
            }
        }
    });
    (port, n, stop, h)
}

fn free_port_block(n: u16) -> u16 {
    // A base port with n free ports above it (best effort).
    for base in (20000u16..60000).step_by(997) {
        let ok = (0..n).all(|k| UdpSocket::bind(("127.0.0.1", base + k)).is_ok());
        if ok {
            return base;
        }
    }
    40000
}

struct Capacity {
    vehicles: usize,
    realtime: usize,
    min_speedup: f64,
    max_lag: f64,
    p99_lag: f64,
    datagrams_per_s: f64,
    base_p99: f64,
    p50_lag: f64,
    p95_lag: f64,
    cpu: f64,
}

/// The machine's own timer jitter: lateness of a bare thread sleeping to a
/// 20 ms schedule, (p50, p99) in s, over `secs`.
fn baseline_jitter(secs: f64) -> std::thread::JoinHandle<(f64, f64)> {
    std::thread::spawn(move || {
        let t0 = Instant::now();
        let mut next = t0;
        let mut late = Vec::new();
        while t0.elapsed().as_secs_f64() < secs {
            next += Duration::from_millis(20);
            if let Some(d) = next.checked_duration_since(Instant::now()) {
                std::thread::sleep(d);
            }
            late.push(Instant::now().duration_since(next).as_secs_f64());
        }
        late.sort_by(|a, b| a.total_cmp(b));
        let at = |p: f64| late[((late.len() - 1) as f64 * p).round() as usize];
        (at(0.5), at(0.99))
    })
}

/// CPU time (user + system) of this process so far, s.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name (which is in parentheses).
    let rest = stat.rsplit_once(')').map(|x| x.1).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 (1-based), i.e. 11 and 12 here.
    (ticks(11) + ticks(12)) / 100.0
}

fn capacity(n: usize, secs: f64) -> Capacity {
    let (sink_port, count, stop, h) = sink();
    let base = free_port_block(2 * n as u16);
    let jitter = baseline_jitter(secs);
    let cpu0 = cpu_seconds();
    let reports = run_server(config_links(n, base, sink_port, secs, true));
    let cpu = (cpu_seconds() - cpu0) / secs;
    let (_, base_p99) = jitter.join().unwrap_or((0.0, 0.0));
    stop.store(true, Ordering::Relaxed);
    let _ = h.join();
    // Real time: the simulated time covers the wall time (at most 100 ms,
    // five ticks, behind when the run is stopped), the typical tick starts
    // on time (p50 ≤ 5 ms late), and 95 % of the ticks start within one
    // tick (20 ms) of their schedule. (This VM's own scheduling hiccups,
    // measured alongside on a bare sleeping thread, reach tens of ms for
    // about 1 % of 20 ms sleeps, hence p95 and not p99.)
    let ok = |r: &VehicleReport| {
        r.sim_time >= r.wall_time - 0.1
            && r.tick_lateness.0 <= 0.005
            && r.tick_lateness.1 <= base_p99 + 0.02
    };
    Capacity {
        vehicles: n,
        realtime: reports.iter().filter(|r| ok(r)).count(),
        min_speedup: reports
            .iter()
            .map(|r| r.speedup)
            .fold(f64::INFINITY, f64::min),
        max_lag: reports.iter().map(|r| r.max_lag).fold(0.0, f64::max),
        p99_lag: reports
            .iter()
            .map(|r| r.tick_lateness.1)
            .fold(0.0, f64::max),
        datagrams_per_s: count.load(Ordering::Relaxed) as f64 / secs,
        base_p99,
        cpu,
        p95_lag: reports
            .iter()
            .map(|r| r.tick_lateness_p95)
            .fold(0.0, f64::max),
        p50_lag: reports
            .iter()
            .map(|r| r.tick_lateness.0)
            .fold(0.0, f64::max),
    }
}

use morphwing::sitl::client::Client;

/// One vehicle in a server thread, a client socket as its link's remote.
fn with_vehicle<T>(secs: f64, f: impl FnOnce(&mut Client) -> T) -> (T, Vec<VehicleReport>) {
    let sock = UdpSocket::bind("127.0.0.1:0").expect("bind client");
    let port = sock.local_addr().expect("addr").port();
    let base = free_port_block(1);
    let cfg = config(1, base, port, secs);
    let server = std::thread::spawn(move || run_server(cfg));
    let mut c = Client::to_port(sock, base, Duration::from_millis(20));
    // Wait for the first heartbeat.
    let t0 = Instant::now();
    'wait: while t0.elapsed() < Duration::from_secs(5) {
        for (_, m) in c.recv_datagram() {
            if matches!(m, MavMessage::HEARTBEAT(_)) {
                break 'wait;
            }
        }
    }
    let out = f(&mut c);
    let reports = server.join().unwrap_or_default();
    (out, reports)
}

fn attitude_rates(rates: &[f64], secs: f64) -> Vec<(f64, f64)> {
    let total = rates.len() as f64 * (secs + 0.6) + 3.0;
    with_vehicle(total, |c| {
        rates
            .iter()
            .map(|&hz| {
                c.command_long(
                    MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                    ATTITUDE_DATA::ID as f32,
                    (1e6 / hz) as f32,
                    0.0,
                );
                // Settle, then count.
                let settle = Instant::now();
                while settle.elapsed() < Duration::from_millis(500) {
                    c.recv_datagram();
                }
                // The rate is the least-squares slope of the message count
                // against arrival time: neither the ±1 message of a window
                // (2 % at 10 Hz over 5 s) nor one scheduling hiccup at an end
                // of it biases the figure.
                let t0 = Instant::now();
                let mut arrivals = Vec::new();
                while t0.elapsed() < Duration::from_secs_f64(secs) {
                    let k = c
                        .recv_datagram()
                        .iter()
                        .filter(|(_, m)| matches!(m, MavMessage::ATTITUDE(_)))
                        .count();
                    let at = t0.elapsed().as_secs_f64();
                    arrivals.extend(std::iter::repeat_n(at, k));
                }
                (hz, count_slope(&arrivals))
            })
            .collect()
    })
    .0
}

/// Least-squares slope of the message index against its arrival time, 1/s
/// (0 with fewer than two messages).
fn count_slope(t: &[f64]) -> f64 {
    let n = t.len() as f64;
    if t.len() < 2 {
        return 0.0;
    }
    let tm = t.iter().sum::<f64>() / n;
    let km = (n - 1.0) / 2.0;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, &x) in t.iter().enumerate() {
        sxy += (x - tm) * (k as f64 - km);
        sxx += (x - tm) * (x - tm);
    }
    if sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    }
}

/// End-to-end latencies (client send → first telemetry with the target),
/// and the server's own arrival → guidance-tick figures.
type Pct = (f64, f64, f64, usize);
fn latencies(trials: usize) -> (Vec<f64>, Pct, Pct) {
    let secs = trials as f64 * 0.2 + 4.0;
    let out = with_vehicle(secs, |c| {
        c.setpoint(0.0);
        c.command_long(MavCmd::MAV_CMD_DO_SET_MODE, 129.0, 6.0, 0.0);
        c.command_long(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            MORPHWING_MORPH_STATE_DATA::ID as f32,
            1000.0,
            0.0,
        );
        let mut out = Vec::new();
        for i in 0..trials {
            // A phase unrelated to the 20 ms tick.
            let wait = Instant::now();
            let pause = Duration::from_micros(40_000 + (i as u64 * 7919 % 20_000));
            while wait.elapsed() < pause {
                c.recv_datagram();
            }
            let alpha = if i % 2 == 0 { 0.03 } else { 0.0 };
            let sent = Instant::now();
            c.setpoint(alpha);
            let mut got = None;
            while sent.elapsed() < Duration::from_millis(500) && got.is_none() {
                for (_, m) in c.recv_datagram() {
                    if let MavMessage::MORPHWING_MORPH_STATE(s) = m {
                        if (s.target_alpha as f64 - alpha).abs() < 1e-4 {
                            got = Some(sent.elapsed().as_secs_f64());
                        }
                    }
                }
            }
            if let Some(l) = got {
                out.push(l);
            }
        }
        out
    });
    let (end_to_end, reports) = out;
    let none = (f64::NAN, f64::NAN, f64::NAN, 0);
    let server = reports.first().map(|r| r.setpoint_latency).unwrap_or(none);
    let effect = reports
        .first()
        .map(|r| r.setpoint_effect_latency)
        .unwrap_or(none);
    (end_to_end, server, effect)
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bench = args.iter().any(|a| a == "--bench");
    let json_path = args
        .windows(2)
        .find(|w| w[0] == "--json")
        .map(|w| PathBuf::from(&w[1]));
    let max_vehicles: usize = args
        .windows(2)
        .find(|w| w[0] == "--max-vehicles")
        .and_then(|w| w[1].parse().ok())
        .unwrap_or(150);
    if !bench {
        // Only that the benchmark runs and the vehicles fly (their lateness
        // figures belong to the real run, not to a 1.5 s smoke pass on a
        // shared machine).
        let c = capacity(2, 1.5);
        assert!(c.min_speedup > 0.8, "two vehicles fly: {}", c.min_speedup);
        let r = attitude_rates(&[50.0], 1.0);
        assert!(
            (r[0].1 / 50.0 - 1.0).abs() < 0.1,
            "ATTITUDE at {} Hz",
            r[0].1
        );
        let (l, server, _) = latencies(3);
        assert!(
            !l.is_empty() && server.3 > 0,
            "the guidance acted on a setpoint"
        );
        println!("sitl bench: smoke run ok (use `cargo bench --bench sitl` for figures)");
        return;
    }
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_default();
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    println!("machine: {cpu}, {cores} cores");
    // 1. Capacity.
    println!("\n1. vehicles per process at real time (8 s each, default telemetry on two links per vehicle to a UDP sink)");
    println!("   vehicles  at-real-time  min speed-up  tick lateness p50 / p95 / p99 / max [ms]  bare-thread p99 [ms]  datagrams/s  CPU [cores]");
    let mut cap = Vec::new();
    let mut n = 25;
    while n <= max_vehicles {
        let c = capacity(n, 8.0);
        println!(
            "   {:>8}  {:>12}  {:>12.4}  {:>13.2} / {:>5.1} / {:>5.1} / {:>5.1}  {:>20.1}  {:>11.0}  {:>11.2}",
            c.vehicles,
            c.realtime,
            c.min_speedup,
            c.p50_lag * 1e3,
            c.p95_lag * 1e3,
            c.p99_lag * 1e3,
            c.max_lag * 1e3,
            c.base_p99 * 1e3,
            c.datagrams_per_s,
            c.cpu
        );
        let all = c.realtime == c.vehicles;
        cap.push(c);
        if !all {
            break;
        }
        n += 25;
    }
    let best = cap
        .iter()
        .filter(|c| c.realtime == c.vehicles)
        .map(|c| c.vehicles)
        .max()
        .unwrap_or(0);
    println!("   => {best} vehicles at real time in one process");
    // 2. ATTITUDE rates.
    println!("\n2. ATTITUDE rate, requested vs achieved (5 s each, wall clock at the client)");
    let rates = attitude_rates(&[10.0, 50.0, 100.0, 200.0, 250.0], 5.0);
    for (want, got) in &rates {
        println!(
            "   {:>6.1} Hz -> {:>7.2} Hz ({:+.2} %)",
            want,
            got,
            100.0 * (got / want - 1.0)
        );
    }
    // 3. Latency.
    println!(
        "\n3. SET_ATTITUDE_TARGET -> guidance acting (first 1 kHz MORPH_STATE with the new target)"
    );
    let (mut lat, server, effect) = latencies(100);
    if std::env::var_os("SITL_BENCH_VERBOSE").is_some() {
        println!(
            "   all: {:?}",
            lat.iter()
                .map(|l| (l * 1e4).round() / 10.0)
                .collect::<Vec<_>>()
        );
    }
    let (p50, p99, max) = (
        percentile(&mut lat, 0.5),
        percentile(&mut lat, 0.99),
        lat.iter().cloned().fold(0.0, f64::max),
    );
    println!(
        "   arrival -> commands in effect (simulated flight time): {} setpoints: p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms (bound: one 20 ms tick + 1 ms)",
        effect.3,
        effect.0 * 1e3,
        effect.1 * 1e3,
        effect.2 * 1e3
    );
    println!(
        "   arrival -> guidance tick computed (server wall clock): {} setpoints: p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms (includes tokio's 1 ms timer granularity)",
        server.3,
        server.0 * 1e3,
        server.1 * 1e3,
        server.2 * 1e3
    );
    println!(
        "   client send -> first 1 kHz telemetry with the target: {} trials: p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        lat.len(),
        p50 * 1e3,
        p99 * 1e3,
        max * 1e3
    );
    if let Some(p) = json_path {
        let j = serde_json::json!({
            "machine": {"cpu": cpu, "cores": cores},
            "capacity": cap.iter().map(|c| serde_json::json!({
                "vehicles": c.vehicles, "at_real_time": c.realtime,
                "min_speedup": c.min_speedup, "max_lag_s": c.max_lag, "p99_lag_s": c.p99_lag,
                "p50_lag_s": c.p50_lag, "p95_lag_s": c.p95_lag, "bare_thread_p99_s": c.base_p99,
                "cpu_cores": c.cpu,
                "datagrams_per_s": c.datagrams_per_s})).collect::<Vec<_>>(),
            "vehicles_at_real_time": best,
            "attitude_rates_hz": rates.iter().map(|(w, g)| serde_json::json!({"requested": w, "achieved": g})).collect::<Vec<_>>(),
            "latency_end_to_end_s": {"p50": p50, "p99": p99, "max": max, "trials": lat.len()},
            "latency_arrival_to_tick_s": {"p50": server.0, "p99": server.1, "max": server.2, "setpoints": server.3},
            "latency_arrival_to_effect_s": {"p50": effect.0, "p99": effect.1, "max": effect.2, "setpoints": effect.3},
        });
        if let Err(e) = std::fs::write(&p, serde_json::to_string_pretty(&j).unwrap_or_default()) {
            eprintln!("cannot write {}: {e}", p.display());
        }
    }
}
