//! One vehicle's task: its links, the pacing (real time, speed-up,
//! lockstep) with the stall guard, the setpoint cadence, the exit report.

use super::*;

pub(super) struct Link {
    pub(super) name: String,
    pub(super) sock: Arc<UdpSocket>,
    /// The socket's inode, its key in the kernel's drop counts.
    pub(super) inode: Option<u64>,
    pub(super) remote: Option<SocketAddr>,
    pub(super) peers: Vec<(SocketAddr, Instant)>,
}

pub(super) struct Runner {
    pub(super) v: Vehicle,
    pub(super) links: Vec<Link>,
    pub(super) signing: Option<Signing>,
    pub(super) tlog: Option<Tlog>,
    pub(super) seq: u8,
    pub(super) rx: RxStats,
    pub(super) flood: Arc<std::sync::atomic::AtomicU64>,
    pub(super) sent: u64,
    pub(super) datagrams_sent: u64,
    pub(super) queue: VecDeque<(f64, Vec<u8>)>,
    pub(super) max_lag: f64,
    pub(super) seen: Vec<String>,
    /// The wall-clock origin the pacer's times are seconds since.
    pub(super) start: Instant,
    /// The pacing schedule (paced runs only, not lockstep): maps the
    /// arrival of a datagram to the simulation time it stands for.
    pub(super) pacer: Option<Pacer>,
    /// Arrival of the oldest setpoint not yet acted on.
    pub(super) pending_setpoint: Option<Instant>,
    /// Arrival-to-tick latencies, s.
    pub(super) latencies: Histogram,
    /// Arrival-to-effect latencies, s.
    pub(super) effect_latencies: Histogram,
    /// Tick lateness, s.
    pub(super) lateness: Histogram,
    /// Kernel drops on the links' sockets (as last read).
    pub(super) kernel_dropped: u64,
}

/// Age of the kernel's drop counts the vehicles use (they are in
/// SYS_STATUS, sent at 2 Hz by default; one reading serves the process).
pub(super) const KERNEL_DROPS_AGE: Duration = Duration::from_millis(250);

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

    /// Seconds of wall clock since `start` at `t`.
    fn wall(&self, t: Instant) -> f64 {
        t.saturating_duration_since(self.start).as_secs_f64()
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
        if let Some(p) = &self.pacer {
            self.v.set_receive_time(p.sim_at(self.wall(Instant::now())));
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
                    let ack = crate::sitl::vehicle::ack(c.command, result, 0, &f.header);
                    self.send(&ack).await;
                    continue;
                }
            }
            if matches!(f.msg, MavMessage::SET_ATTITUDE_TARGET(_)) {
                let now = Instant::now();
                if self.pending_setpoint.is_none() {
                    self.pending_setpoint = Some(now);
                }
                let (wall, sim) = (self.wall(now), self.v.time());
                if let Some(p) = &mut self.pacer {
                    p.on_setpoint(wall, sim);
                }
            }
            let mut out = Vec::new();
            self.v.set_link_errors(self.link_errors());
            let began = Instant::now();
            self.v.handle(f.header, &f.msg, &mut out);
            // A command that re-trims (MORPHWING_RESET, a parameter that
            // moves the trim) can take milliseconds of wall clock, tens of
            // ticks at --speedup 50: the schedule waits for it
            // (`Pacer::handled`) before the commands queued behind it (the
            // OFFBOARD a mission runner sends with its reset) are read.
            let took = began.elapsed().as_secs_f64();
            if let Some(p) = &mut self.pacer {
                p.handled(took);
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
        let pacing = self.pacer.as_ref().map(Pacer::counters).unwrap_or_default();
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
            slips: pacing.slips,
            slipped: pacing.slipped,
            guard_holds: pacing.guard_holds,
            guard_held: pacing.guard_held,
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

pub(super) async fn run_vehicle(
    mut r: Runner,
    mut rx: mpsc::Receiver<(usize, SocketAddr, Vec<u8>)>,
    mut shutdown: watch::Receiver<bool>,
) -> VehicleReport {
    let speedup = r.v.config().speedup;
    let lockstep = r.v.config().lockstep;
    let start = Instant::now();
    r.start = start;
    if !lockstep {
        r.pacer = Some(Pacer::new(speedup, 0.0));
    }
    // The wall-clock instant of simulation time `t` (the pacer's schedule).
    let wall_of = |r: &Runner, t: f64| {
        let w = r.pacer.as_ref().map_or(0.0, |p| p.wall_of(t));
        start + Duration::from_secs_f64(w.max(0.0))
    };
    let mut next_hb = start;
    // At speed-up a tick is 20 ms / K of wall clock: wake with sub-ms
    // precision (`timer`), not on tokio's 1 ms wheel.
    let sleeper = Sleeper::new(!lockstep && speedup > 1.0);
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
            let wall = r.wall(Instant::now());
            let (sim, offboard) = (r.v.time(), r.v.mode() == Mode::Offboard);
            let loss = r.v.offboard_loss_time();
            // The stall guard and the catch-up bound (`Pacer::round`).
            let round = r.pacer.as_mut().map_or(
                Round {
                    target: sim,
                    failsafe: false,
                },
                |p| p.round(wall, sim, offboard, loss),
            );
            let target = round.target;
            if round.failsafe {
                // COM_OF_LOSS_T of wall clock without a setpoint.
                r.v.offboard_failsafe();
                r.flush_statustext().await;
            }
            let mut n = 0;
            r.refresh_kernel_drops(KERNEL_DROPS_AGE);
            while r.v.time() <= target && n < MAX_TICKS_PER_ROUND {
                let late = (target - r.v.time()) / speedup;
                r.max_lag = r.max_lag.max(late);
                r.lateness.record(late);
                if let Some(a) = r.pending_setpoint.take() {
                    r.latencies.record(a.elapsed().as_secs_f64());
                    let met = r.pacer.as_ref().map_or(0.0, |p| p.sim_at(r.wall(a)));
                    r.effect_latencies
                        .record(((r.v.time() - met) / speedup).max(0.0));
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
            wake = wake.min(wall_of(&r, r.v.time()));
            let held = r.pacer.as_ref().and_then(Pacer::held_until);
            if let Some(until) = held.map(|u| start + Duration::from_secs_f64(u.max(0.0))) {
                // Held: poll each ms (a setpoint wakes it at once).
                wake = wake
                    .max(Instant::now() + Duration::from_millis(1))
                    .min(until)
                    .min(next_hb);
            }
            if let Some((t, _)) = r.queue.front() {
                wake = wake.min(wall_of(&r, *t));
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
