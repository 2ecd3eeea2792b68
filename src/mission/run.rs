//! The headless mission runner: trims at the path's start, flies the target
//! path with the QNPAS guidance (precomputed or in the loop) through the
//! actuator model and the full nonlinear model (Dormand–Prince), and judges
//! the result against the spec's criteria.

use serde::Serialize;

use super::spec::{FeedbackMode, GuidanceMode, MissionSpec};
use super::spectra::{analyse, SurfaceSpectrum};
use crate::aircraft::Aircraft;
use crate::dynamics::{FlightSnapshot, Inputs, Model, StateVec};
use crate::flight::{Command, Departure, Flight, FlightConfig, Frame, Tick};
use crate::guidance::feedback::{FeedbackCounters, FeedbackSettings, N_INPUTS};
use crate::guidance::{Guidance, GuidanceSettings};
use crate::integrate::DopriSettings;
use crate::sim::tip_flow_in;
use crate::trim::{Limit, MorphConfig, NewtonSettings, TrimTarget};

pub use crate::flight::{departure, DEPARTURE_ALPHA, DEPARTURE_RATE};

/// One sample of a mission (at every guidance tick).
#[derive(Debug, Clone, PartialEq)]
pub struct MissionSample {
    /// Time, s.
    pub t: f64,
    /// Target (α, β, roll), rad.
    pub target: (f64, f64, f64),
    /// Response: aerodynamic α, β and 3-2-1 roll, rad.
    pub response: (f64, f64, f64),
    /// Airspeed, m/s.
    pub airspeed: f64,
    /// State.
    pub x: StateVec,
    /// Applied inputs.
    pub u: Inputs,
    /// Tip (α, V) per surface.
    pub tips: Vec<(f64, f64)>,
    /// Guidance clamped the target.
    pub clamped: bool,
    /// Limiting control, when clamped.
    pub limiting: Option<&'static str>,
}

/// Tracking statistics of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct AxisStats {
    /// RMS error, rad.
    pub rms: f64,
    /// Max |error|, rad.
    pub max: f64,
}

/// Mission metrics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Evaluation window, s.
    pub window: [f64; 2],
    /// α tracking.
    pub alpha: AxisStats,
    /// β tracking.
    pub beta: AxisStats,
    /// Roll tracking (error w.r.t. the roll target).
    pub roll: AxisStats,
    /// Max |roll| over the window, rad.
    pub roll_abs_max: f64,
    /// Max commanded thrust, N.
    pub thrust_max_n: f64,
    /// … in g.
    pub thrust_max_g: f64,
    /// Fraction of ticks clamped to the trim-space edge.
    pub clamped_fraction: f64,
    /// Guidance solve failures.
    pub guidance_failures: u64,
    /// All surfaces quasisteady by the spectra verdict.
    pub quasisteady: bool,
    /// Max power share above κ = 0.01 over the surfaces.
    pub max_share_above: f64,
    /// Max peak amplitude above κ = 0.01, rad.
    pub max_peak_above: f64,
}

/// One judged criterion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// Criterion name (as in the spec).
    pub name: String,
    /// Measured value.
    pub value: f64,
    /// Limit.
    pub limit: f64,
    /// Passed.
    pub pass: bool,
}

/// The outcome of one mission.
#[derive(Debug, Clone)]
pub struct MissionResult {
    /// The spec.
    pub spec: MissionSpec,
    /// Samples.
    pub samples: Vec<MissionSample>,
    /// Surface names (sample `tips` order).
    pub surfaces: Vec<String>,
    /// Metrics (None if the run failed before producing samples).
    pub metrics: Option<Metrics>,
    /// Spectra per surface.
    pub spectra: Vec<SurfaceSpectrum>,
    /// Judged criteria.
    pub checks: Vec<Check>,
    /// Error that stopped the run, if any.
    pub error: Option<String>,
    /// Vehicle mass × g, N.
    pub weight_n: f64,
    /// What the feedback did.
    pub feedback: FeedbackReport,
    /// Wall time of this mission's run, s ([`run_mission`] and
    /// [`super::remote::run_mission_remote`] measure it; 0 until then).
    pub wall_s: f64,
}

impl MissionResult {
    /// Passed: no error and every check passed.
    pub fn passed(&self) -> bool {
        self.error.is_none() && self.checks.iter().all(|c| c.pass)
    }

    /// It flew: it has samples (it may still have departed, before its
    /// evaluation window too, or missed its criteria). A mission that never
    /// flew (its aircraft or initial trim refused, no vehicle answering)
    /// has none.
    pub fn flown(&self) -> bool {
        !self.samples.is_empty()
    }

    /// One-line reason for failure.
    pub fn reason(&self) -> String {
        if let Some(e) = &self.error {
            return e.clone();
        }
        let failed: Vec<String> = self
            .checks
            .iter()
            .filter(|c| !c.pass)
            .map(|c| match c.name.as_str() {
                "quasisteady" => "quasisteady: the spectra found the maneuver UNSTEADY".to_string(),
                _ => format!("{} = {:.4} > {:.4}", c.name, c.value, c.limit),
            })
            .collect();
        if failed.is_empty() {
            "all criteria met".into()
        } else {
            failed.join("; ")
        }
    }
}

/// The guidance's edge handling for the closed loop (the margin, probe,
/// kept ticks, rudder's edge, braking, acceleration limit and slide of
/// the constants below) or the open loop (the paper's: none of them, the
/// [`GuidanceSettings`] defaults): what missions, maps and `serve` share.
pub fn loop_defaults(closed: bool) -> GuidanceSettings {
    if closed {
        GuidanceSettings {
            edge_margin: EDGE_MARGIN,
            edge_probe: EDGE_PROBE,
            edge_keep_ticks: EDGE_KEEP_TICKS,
            rudder_edge: RUDDER_EDGE,
            edge_brake: EDGE_BRAKE,
            max_accel: MAX_ACCEL,
            slide: true,
            ..GuidanceSettings::default()
        }
    } else {
        GuidanceSettings::default()
    }
}

/// The onboard guidance's settings for a mission spec (morph
/// configuration, the loop's edge handling with the spec's overrides,
/// rate).
pub fn guidance_settings(spec: &MissionSpec) -> GuidanceSettings {
    let v = &spec.vehicle;
    let r = &spec.run;
    let d = loop_defaults(r.feedback() == FeedbackMode::Lqr);
    GuidanceSettings {
        morph: MorphConfig {
            gamma: v.gamma,
            side: v.constraint,
            dof: v.morph,
            held_sweep: 0.0,
            held: Default::default(),
        },
        newton: NewtonSettings::default(),
        edge_margin: r.edge_margin.unwrap_or(d.edge_margin),
        edge_keep_ticks: r.edge_keep_ticks.unwrap_or(d.edge_keep_ticks),
        rudder_edge: r.rudder_edge.unwrap_or(d.rudder_edge),
        edge_brake: r.edge_brake.unwrap_or(d.edge_brake),
        max_accel: r.max_accel.unwrap_or(d.max_accel),
        max_rate: r.max_rate.unwrap_or(d.max_rate),
        ..d
    }
}

impl MissionResult {
    /// A mission that could not be flown (or not to its end), and why.
    pub fn failed(spec: &MissionSpec, error: String, weight_n: f64) -> Self {
        Self {
            spec: spec.clone(),
            samples: vec![],
            surfaces: vec![],
            metrics: None,
            spectra: vec![],
            checks: vec![],
            error: Some(error),
            weight_n,
            feedback: FeedbackReport::default(),
            wall_s: 0.0,
        }
    }
}

/// Run one mission headless ([`MissionResult::wall_s`]: its wall time).
pub fn run_mission(spec: &MissionSpec) -> MissionResult {
    let t = std::time::Instant::now();
    let mut r = fly_headless(spec);
    r.wall_s = t.elapsed().as_secs_f64();
    r
}

fn fly_headless(spec: &MissionSpec) -> MissionResult {
    let fail = |e: String, weight_n: f64| MissionResult::failed(spec, e, weight_n);
    let mut ac = match spec.aircraft_path() {
        Some(p) => match Aircraft::from_file(&p) {
            Ok(a) => a,
            Err(e) => return fail(e.to_string(), 0.0),
        },
        None => Aircraft::default(),
    };
    if let Some(p) = spec.vehicle.aero_profile {
        ac.aero_profile = p;
    }
    let model = match Model::new(&ac) {
        Ok(m) => m,
        Err(e) => return fail(e.to_string(), 0.0),
    };
    let weight = model.mass() * ac.gravity;
    let v = &spec.vehicle;
    let settings = guidance_settings(spec);
    let target_at = |t: f64| {
        let (a, b) = spec.path.at(t);
        TrimTarget {
            speed: v.speed,
            alpha: a,
            beta: b,
            roll: v.roll,
        }
    };
    let guidance = match Guidance::new(&model, settings, &target_at(0.0)) {
        Ok(g) => g,
        Err(e) => return fail(format!("initial trim: {e}"), weight),
    };
    let dt = 1.0 / spec.run.guidance_rate_hz;
    let n = (spec.run.duration / dt).round() as usize;
    // Commands: precomputed along the path (knows the next tick's target)
    // or computed in the loop for the current target.
    let mut commands = Vec::with_capacity(n);
    if spec.run.mode == GuidanceMode::Precomputed {
        let mut pre = guidance.clone();
        for k in 0..n {
            match pre.tick(&target_at((k + 1) as f64 * dt), dt) {
                Ok(c) => commands.push(*c),
                Err(e) => {
                    return fail(
                        format!("guidance at t = {:.3} s: {e}", k as f64 * dt),
                        weight,
                    )
                }
            }
        }
    }
    let mut flight = Flight::new(&model, guidance, flight_config(spec), 0.0);
    if let Some(w) = &spec.wind {
        flight.start_in_wind(w);
    }
    let surfaces = model.surface_names();
    let mut samples = Vec::with_capacity(n + 1);
    // The response is the aerodynamic α, β and the roll: so is the target.
    // Wings level the target's α, β are those angles; in a turn (roll ≠ 0)
    // they are Euler angles to the path, so the trim state's own
    // aerodynamic angles are the target.
    let target_angles = |t: f64| {
        let (a, b) = spec.path.at(t);
        if v.roll == 0.0 {
            (a, b, v.roll)
        } else {
            let s = FlightSnapshot::of(&target_at(t).state(&model));
            (s.alpha, s.beta, v.roll)
        }
    };
    // The response is judged in the mean air (the steady wind's frame);
    // the tips see all of the air's motion.
    let record = |flight: &Flight, u: &Inputs, clamped: bool, limiting: Option<&'static str>| {
        let (t, x) = (flight.time(), flight.state());
        let s = FlightSnapshot::of(&flight.air_state());
        MissionSample {
            t,
            target: target_angles(t),
            response: (s.alpha, s.beta, s.euler.0),
            airspeed: s.airspeed,
            x: *x,
            u: *u,
            tips: tip_flow_in(&model, x, u, &flight.air_now()),
            clamped,
            limiting,
        }
    };
    samples.push(record(&flight, &flight.inputs_at(0.0), false, None));
    let mut error = None;
    let mut failures = 0;
    let mut feedback = FeedbackReport::default();
    let frame = Frame::default();
    let mut faults: Vec<_> = spec.faults.iter().collect();
    faults.sort_by(|a, b| a.at.total_cmp(&b.at));
    let mut next_fault = 0;
    for k in 0..n {
        let tk = k as f64 * dt;
        while next_fault < faults.len() && faults[next_fault].at <= tk + 1e-9 {
            let f = faults[next_fault];
            next_fault += 1;
            let Some(ch) = crate::guidance::actuator::channel_of(&f.channel) else {
                continue;
            };
            let text = match f.kind.failure() {
                Some(kind) => flight.fail(ch, kind),
                None => flight.clear_fault(ch),
            };
            tracing::info!(mission = %spec.name, "t = {tk:.2} s: failure: {text}");
        }
        let target = target_at(tk);
        let cmd = match spec.run.mode {
            GuidanceMode::Precomputed => match commands.get(k) {
                Some(c) => Command::Feedforward(c),
                None => break,
            },
            GuidanceMode::Guidance => Command::Track(&target),
        };
        let tick = flight.tick(cmd, &frame, true, &[], |_, _, _| {});
        if let Some(text) = &tick.reconfigured {
            tracing::info!(mission = %spec.name, "t = {tk:.2} s: failure: {text}");
        }
        if let Some(e) = tick.rejected {
            error = Some(format!("guidance at t = {tk:.3} s: {e}"));
            break;
        }
        failures = tick.command.failures;
        feedback.add(&tick);
        let t1 = flight.time();
        let rec = record(
            &flight,
            &flight.inputs_at(t1),
            tick.command.clamped,
            tick.command.limiting_control.map(Limit::name),
        );
        samples.push(rec);
        if let Some(why) = tick.departure {
            error = Some(match why {
                Departure::Integration(e) => format!("simulation diverged: {e}"),
                d => format!("departed from controlled flight at t = {t1:.2} s ({d})"),
            });
            break;
        }
    }
    if let Some(fb) = flight.feedback() {
        feedback.counters = Some(*fb.counters());
    }
    let mut res = judge(spec, samples, surfaces, error, weight, &model, dt, failures);
    res.feedback = feedback;
    res
}

/// How far (rad) beyond a reached target the closed loop's guidance looks
/// for the trim-space edge.
pub const EDGE_PROBE: f64 = 0.02;

/// The closed loop's [`GuidanceSettings::edge_keep_ticks`].
pub const EDGE_KEEP_TICKS: u32 = 3;

/// The closed loop's [`GuidanceSettings::rudder_edge`].
pub const RUDDER_EDGE: f64 = 0.95;

/// The closed loop's [`GuidanceSettings::edge_brake`], s.
pub const EDGE_BRAKE: f64 = 0.3;

/// The closed loop's [`GuidanceSettings::max_accel`], rad/s².
pub const MAX_ACCEL: f64 = 2.0;

/// The margin (rad) the closed loop holds inside the trim-space edge.
pub const EDGE_MARGIN: f64 = 0.06;

/// The flight-loop configuration of a mission spec.
pub fn flight_config(spec: &MissionSpec) -> FlightConfig {
    let dt = 1.0 / spec.run.guidance_rate_hz;
    FlightConfig {
        dt,
        dopri: DopriSettings {
            rtol: spec.run.rtol,
            atol: spec.run.atol,
            h_max: dt,
            max_steps: 5000,
            blocks: Some(&crate::dynamics::FLIGHT_ERROR_BLOCKS),
            ..DopriSettings::default()
        },
        actuator: spec.run.actuator,
        feedback: match spec.run.feedback() {
            FeedbackMode::Lqr => {
                let d = FeedbackSettings::default();
                Some(FeedbackSettings {
                    weights: spec.run.weights,
                    stall_protect: spec.run.stall_protect.unwrap_or(d.stall_protect),
                    spread: spec.run.spread_design.unwrap_or(d.spread),
                    gust_feedforward: spec.run.gust_feedforward.unwrap_or(d.gust_feedforward),
                    protect_rate: spec.run.protect_rate.unwrap_or(d.protect_rate),
                    ..d
                })
            }
            FeedbackMode::None => None,
        },
    }
}

/// What the feedback did over a mission (in report.json).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct FeedbackReport {
    /// The feedback in effect.
    pub mode: Option<FeedbackMode>,
    /// Max |feedback share| per input (closed-loop − trim), in the order of
    /// [`crate::guidance::feedback::INPUT_NAMES`].
    pub max_delta: [f64; N_INPUTS],
    /// RMS feedback share per input.
    pub rms_delta: [f64; N_INPUTS],
    /// Ticks flown.
    pub ticks: u64,
    /// Counters of the loop.
    pub counters: Option<FeedbackCounters>,
    #[serde(skip)]
    sum_sq: [f64; N_INPUTS],
}

impl FeedbackReport {
    fn add(&mut self, tick: &Tick) {
        let Some(f) = &tick.feedback else { return };
        self.ticks += 1;
        for i in 0..N_INPUTS {
            self.max_delta[i] = self.max_delta[i].max(f.delta[i].abs());
            self.sum_sq[i] += f.delta[i] * f.delta[i];
            self.rms_delta[i] = (self.sum_sq[i] / self.ticks as f64).sqrt();
        }
    }
}

/// Assemble a mission's result from its flown samples and judge it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn judge(
    spec: &MissionSpec,
    samples: Vec<MissionSample>,
    surfaces: Vec<String>,
    error: Option<String>,
    weight_n: f64,
    model: &Model,
    dt: f64,
    failures: u64,
) -> MissionResult {
    let mut res = MissionResult {
        spec: spec.clone(),
        samples,
        surfaces,
        metrics: None,
        spectra: vec![],
        checks: vec![],
        error,
        weight_n,
        feedback: FeedbackReport {
            mode: Some(spec.run.feedback()),
            ..FeedbackReport::default()
        },
        wall_s: 0.0,
    };
    evaluate(&mut res, model, dt, failures);
    res
}

fn evaluate(res: &mut MissionResult, model: &Model, dt: f64, failures: u64) {
    let spec = &res.spec;
    let [w0, w1] = spec.window();
    let win: Vec<&MissionSample> = res
        .samples
        .iter()
        .filter(|s| s.t >= w0 - 1e-9 && s.t <= w1 + 1e-9)
        .collect();
    if win.len() < 2 {
        return;
    }
    let stats = |f: &dyn Fn(&MissionSample) -> f64| {
        let e: Vec<f64> = win.iter().map(|s| f(s)).collect();
        AxisStats {
            rms: (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt(),
            max: e.iter().fold(0.0, |m, x| m.max(x.abs())),
        }
    };
    let alpha = stats(&|s| s.response.0 - s.target.0);
    let beta = stats(&|s| s.response.1 - s.target.1);
    let roll = stats(&|s| s.response.2 - s.target.2);
    let roll_abs_max = win.iter().fold(0.0f64, |m, s| m.max(s.response.2.abs()));
    let thrust_max_n = res.samples.iter().fold(0.0f64, |m, s| m.max(s.u.thrust));
    let clamped_fraction =
        res.samples.iter().filter(|s| s.clamped).count() as f64 / res.samples.len() as f64;
    let semis = model.surface_semichords();
    res.spectra = res
        .surfaces
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let a: Vec<f64> = win.iter().map(|s| s.tips[i].0).collect();
            let v: Vec<f64> = win.iter().map(|s| s.tips[i].1).collect();
            analyse(name, &a, &v, dt, semis[i], spec.path.period())
        })
        .collect();
    let quasisteady = res.spectra.iter().all(|s| s.quasisteady());
    let m = Metrics {
        window: [w0, w1],
        alpha,
        beta,
        roll,
        roll_abs_max,
        thrust_max_n,
        thrust_max_g: thrust_max_n / res.weight_n,
        clamped_fraction,
        guidance_failures: failures,
        quasisteady,
        max_share_above: res.spectra.iter().fold(0.0, |m, s| m.max(s.share_above)),
        max_peak_above: res.spectra.iter().fold(0.0, |m, s| m.max(s.peak_above)),
    };
    let c = &spec.criteria;
    let mut checks = Vec::new();
    let mut check = |name: &str, value: f64, limit: Option<f64>| {
        if let Some(limit) = limit {
            checks.push(Check {
                name: name.into(),
                value,
                limit,
                pass: value <= limit,
            });
        }
    };
    check("alpha_rms_max", m.alpha.rms, c.alpha_rms_max);
    check("alpha_err_max", m.alpha.max, c.alpha_err_max);
    check("beta_rms_max", m.beta.rms, c.beta_rms_max);
    check("beta_err_max", m.beta.max, c.beta_err_max);
    check("roll_rms_max", m.roll.rms, c.roll_rms_max);
    check("roll_err_max", m.roll.max, c.roll_err_max);
    check("roll_max", m.roll_abs_max, c.roll_max);
    check("thrust_max_g", m.thrust_max_g, c.thrust_max_g);
    check(
        "clamped_fraction_max",
        m.clamped_fraction,
        c.clamped_fraction_max,
    );
    if let Some(q) = c.quasisteady {
        // value 1 = quasisteady, limit: 1 when required (pass if equal)
        let val = if m.quasisteady { 0.0 } else { 1.0 };
        let lim = if q { 0.0 } else { 1.0 };
        checks.push(Check {
            name: "quasisteady".into(),
            value: val,
            limit: lim,
            pass: val <= lim,
        });
    }
    res.checks = checks;
    res.metrics = Some(m);
}

/// Run many missions on up to `threads` threads, reporting progress.
pub fn run_many(
    specs: &[MissionSpec],
    threads: usize,
    progress: &(dyn Fn(&MissionResult) + Sync),
) -> Vec<MissionResult> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let out = std::sync::Mutex::new(Vec::with_capacity(specs.len()));
    std::thread::scope(|s| {
        for _ in 0..threads.max(1).min(specs.len().max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(spec) = specs.get(i) else { break };
                let r = run_mission(spec);
                progress(&r);
                if let Ok(mut o) = out.lock() {
                    o.push((i, r));
                }
            });
        }
    });
    let mut v = out.into_inner().unwrap_or_default();
    v.sort_by_key(|(i, _)| *i);
    v.into_iter().map(|(_, r)| r).collect()
}
