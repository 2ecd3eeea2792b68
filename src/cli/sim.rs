//! `morphwing sim`: a headless flight from a trim.

use crate::*;
use serde::Serialize;

/// `summary.json` of `morphwing sim`.
#[derive(Serialize)]
struct SimSummary {
    duration_s: f64,
    wall_s: f64,
    realtime_factor: f64,
    steps: usize,
    rejected: usize,
    rhs_evals: usize,
    r#final: FinalJson,
    error: Option<String>,
}

/// The state at the end of a `sim` run.
#[derive(Serialize)]
struct FinalJson {
    airspeed_mps: f64,
    alpha_rad: f64,
    beta_rad: f64,
    altitude_m: f64,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub(crate) enum IntegratorArg {
    /// Adaptive Dormand–Prince 5(4) (ode45's method).
    Dopri,
    /// Fixed-step RK4.
    Rk4,
}

/// The air of `sim --wind/--turbulence/--seed/--height`, checked.
pub(crate) fn sim_wind(a: &SimArgs) -> Result<Option<morphwing::atmosphere::WindSettings>> {
    use morphwing::atmosphere::{Severity, WindSettings};
    if a.turbulence.is_none() && a.seed.is_some() {
        // Said, not refused: the same command line with and without
        // --turbulence is a natural comparison.
        eprintln!("warning: --seed has no effect without --turbulence (still air has no noise)");
    }
    if a.wind.is_none() && a.turbulence.is_none() {
        return Ok(None);
    }
    let mut w = WindSettings {
        seed: a.seed.unwrap_or(0),
        height: a.height,
        ..WindSettings::default()
    };
    if let Some(m) = &a.wind {
        w.mean = [m[0], m[1], m[2]];
    }
    if let Some(t) = &a.turbulence {
        match (Severity::parse(t), t.parse::<f64>()) {
            (Some(v), _) => w.turbulence = Some(v),
            (None, Ok(s)) => w.sigma = Some(s),
            _ => anyhow::bail!(
                "--turbulence {t:?}: expected light, moderate, severe or a σ_w in m/s"
            ),
        }
    }
    if let Err((f, why)) = w.validate() {
        let flag = match f {
            "wind.mean" => "--wind",
            "wind.height" => "--height",
            _ => "--turbulence",
        };
        anyhow::bail!("{flag}: {why}");
    }
    Ok(Some(w))
}

#[derive(Args)]
pub(crate) struct SimArgs {
    #[command(flatten)]
    pub(crate) aircraft: AircraftArg,
    /// The initial flight condition (trimmed as `trim` trims it unless
    /// --no-trim).
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    /// The trim's morph configuration, as `trim`'s.
    #[command(flatten)]
    pub(crate) morph: MorphArgs,
    /// Initial flight-path angle (climb positive), rad (not zero: the
    /// flight starts off the trim's state, with the trim's controls).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub(crate) path: f64,
    /// Initial body rates p, q, r, rad/s (instead of the trim's: the
    /// flight starts off the trim's state, with the trim's controls).
    #[arg(long, num_args = 3, value_names = ["P", "Q", "R"], allow_negative_numbers = true)]
    pub(crate) rates: Option<Vec<f64>>,
    /// Steady wind, NED, m/s (the velocity of the air; the flight starts
    /// moving with it).
    #[arg(long, num_args = 3, value_names = ["N", "E", "D"], allow_negative_numbers = true)]
    pub(crate) wind: Option<Vec<f64>>,
    /// Dryden turbulence (MIL-F-8785C): light, moderate, severe, or a
    /// vertical intensity σ_w in m/s.
    #[arg(long, value_name = "LEVEL|SIGMA", allow_negative_numbers = true)]
    pub(crate) turbulence: Option<String>,
    /// Seed of the turbulence (default 0).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) seed: Option<u64>,
    /// Height above ground at the start, m (the turbulence's scales).
    #[arg(long, default_value_t = morphwing::atmosphere::DEFAULT_HEIGHT, allow_hyphen_values = true)]
    pub(crate) height: f64,
    /// Duration, s.
    #[arg(long, default_value_t = 60.0, allow_hyphen_values = true)]
    pub(crate) duration: f64,
    /// Do not trim first: start from the given controls (zero by default;
    /// --gamma, --constraint and --morph then are refused).
    #[arg(long)]
    pub(crate) no_trim: bool,
    /// Thrust, N (overrides the trim value).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) thrust: Option<f64>,
    /// Elevator, rad (overrides the trim value).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) elevator: Option<f64>,
    /// Rudder, rad.
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) rudder: Option<f64>,
    /// Symmetric incidence of both wings, rad (overrides the trim value).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) incidence: Option<f64>,
    /// Left wing [sweep dihedral incidence], rad.
    #[arg(long, num_args = 3, value_names = ["SWEEP", "DIHEDRAL", "INCIDENCE"], allow_negative_numbers = true)]
    pub(crate) left: Option<Vec<f64>>,
    /// Right wing [sweep dihedral incidence], rad.
    #[arg(long, num_args = 3, value_names = ["SWEEP", "DIHEDRAL", "INCIDENCE"], allow_negative_numbers = true)]
    pub(crate) right: Option<Vec<f64>>,
    /// Input schedule (TOML keyframes, smooth interpolation) over these inputs.
    #[arg(long, value_name = "FILE")]
    pub(crate) schedule: Option<PathBuf>,
    /// Integrator.
    #[arg(long, value_enum, default_value_t = IntegratorArg::Dopri)]
    pub(crate) integrator: IntegratorArg,
    /// Dormand–Prince relative tolerance.
    #[arg(long, default_value_t = 1e-6, allow_hyphen_values = true)]
    pub(crate) rtol: f64,
    /// Dormand–Prince absolute tolerance.
    #[arg(long, default_value_t = 1e-8, allow_hyphen_values = true)]
    pub(crate) atol: f64,
    /// RK4 step, s.
    #[arg(long, default_value_t = 1e-3, allow_hyphen_values = true)]
    pub(crate) dt: f64,
    /// Output sample period, s.
    #[arg(long, default_value_t = 0.02, allow_hyphen_values = true)]
    pub(crate) sample_dt: f64,
    /// Output directory (sim.csv, sim.svg, summary.json).
    #[arg(long, default_value = "out/sim")]
    pub(crate) out: PathBuf,
}

pub(crate) fn vec3(v: &Option<Vec<f64>>) -> Option<[f64; 3]> {
    v.as_ref().map(|v| [v[0], v[1], v[2]])
}

/// `--duration` cut into steps of `dt` stays within
/// [`morphwing::mission::spec::MAX_TICKS`] (every one is kept in memory).
fn within_ticks(duration: f64, dt: f64, how: &str, what: &str) -> Result<()> {
    let n = duration / dt;
    let max = morphwing::mission::spec::MAX_TICKS;
    if n > max as f64 {
        bail!("--duration {duration} s {how} is {n:.3e} steps; at most {max} {what}");
    }
    Ok(())
}

pub(crate) fn run_sim(a: SimArgs) -> Result<i32> {
    for (name, v) in [
        ("--speed", a.target.speed),
        ("--duration", a.duration),
        ("--sample-dt", a.sample_dt),
        ("--dt", a.dt),
        ("--rtol", a.rtol),
        ("--atol", a.atol),
    ] {
        if !(v.is_finite() && v > 0.0) {
            bail!("{name} must be a positive number, got {v}");
        }
    }
    if a.rtol >= 0.1 {
        bail!("--rtol must be below 0.1, got {}", a.rtol);
    }
    // The samples are kept for the CSV and the plot: a bound that keeps
    // them in memory (1e6 rows, ~0.3 GB; a run of 1e9 s aborted in the
    // allocator).
    within_ticks(
        a.duration,
        a.sample_dt,
        &format!("at --sample-dt {} s", a.sample_dt),
        "samples are kept; shorten the run or sample less often",
    )?;
    let rate_vals = a.rates.clone().unwrap_or_default();
    let control_vals = [a.thrust, a.elevator, a.rudder, a.incidence]
        .into_iter()
        .flatten();
    let wing_vals = a.left.iter().chain(a.right.iter()).flatten().copied();
    for (name, v) in [
        ("--alpha", a.target.alpha),
        ("--beta", a.target.beta),
        ("--roll", a.target.roll),
        ("--path", a.path),
    ]
    .into_iter()
    .chain(rate_vals.into_iter().map(|v| ("--rates", v)))
    .chain(control_vals.map(|v| ("a control (--thrust/--elevator/--rudder/--incidence)", v)))
    .chain(wing_vals.map(|v| ("--left/--right", v)))
    {
        if !v.is_finite() {
            bail!("{name} must be a finite number, got {v}");
        }
    }
    let wind = sim_wind(&a)?;
    // In moving air the flight is cut at every turbulence tick (0.02 s),
    // whatever the sampling: the same bound on those ticks (RK4 collects
    // them up front).
    if wind.as_ref().is_some_and(|w| !w.is_still()) {
        within_ticks(
            a.duration,
            sim::TURBULENCE_DT,
            "in moving air (turbulence ticks)",
            "ticks; shorten the run",
        )?;
    }
    let ac = a.aircraft.load()?;
    let model = Model::new(&ac)?;
    let config = a.morph.config(&ac)?;
    if a.no_trim && (a.morph.gamma != 0.0 || a.morph.named()) {
        bail!("--gamma, --constraint and --morph configure the trim: with --no-trim set the wings with --left/--right");
    }
    let target = a.target.target();
    let mut x0 = State::flight(
        target.speed,
        target.alpha,
        target.beta,
        target.roll,
        a.path,
        Vector3::from(vec3(&a.rates).unwrap_or([0.0; 3])),
    )
    .to_vec();
    let mut base = Inputs::default();
    if !a.no_trim {
        // The trim `trim` reports with these options: the same control set
        // (two-angle with a sideslip, a bank, --constraint or --morph) and
        // the same continuation from level flight (Newton from neutral
        // controls found other branches: at α 0.24 a stalled wing with 43 N
        // of thrust for 12 N).
        let two_angle = target.beta != 0.0 || target.roll != 0.0 || a.morph.named();
        let tp = match solve_point(&model, &target, &config, two_angle) {
            Ok(tp) => tp,
            Err(e) => {
                eprintln!(
                    "error: no trim at U {} m/s, α {} rad, β {} rad, roll {} rad: {e} (use --no-trim to fly from the given controls)",
                    target.speed, target.alpha, target.beta, target.roll
                );
                if !matches!(e, TrimError::InvalidTarget { .. }) {
                    if let Ok(Some((p, lim))) =
                        morphwing::guidance::edge_towards(&model, &target, &config)
                    {
                        eprint_edge(
                            "sim",
                            &p.target,
                            lim,
                            &format!("{}{}", a.aircraft.args(), a.morph.args()),
                        );
                    }
                }
                return Ok(match e {
                    TrimError::InvalidTarget { .. } => 2,
                    _ => 1,
                });
            }
        };
        base = tp.controls.inputs();
        let c = &tp.controls;
        let (l, r) = c.wing_angles();
        eprintln!(
            "trimmed: thrust {:.3} N, elevator {:.4} rad, rudder {:.4} rad, incidence {:.4} rad; wings [sweep dihedral incidence] left [{:.4} {:.4} {:.4}], right [{:.4} {:.4} {:.4}] rad (residual {:.1e})",
            z(c.thrust, 3), z(c.elevator, 4), z(c.rudder, 4), z(c.incidence_sym, 4), z(l[0], 4), z(l[1], 4), z(l[2], 4), z(r[0], 4), z(r[1], 4), z(r[2], 4), tp.residual_norm
        );
        let turn = target.turn_rate(model.gravity());
        eprintln!(
            "  the {} trim `morphwing trim` reports here (continued from level flight{}{}; Γ {} rad{}){}",
            trim::report::control_set(two_angle),
            if two_angle {
                format!(", active wing {}", c.active.name())
            } else {
                String::new()
            },
            if turn != 0.0 {
                format!(", coordinated level turn at {turn:.4} rad/s")
            } else {
                String::new()
            },
            config.gamma,
            if two_angle {
                format!(", {} constraint, {} DOF", config.side.name(), config.dof.name())
            } else {
                String::new()
            },
            if a.path != 0.0 || a.rates.is_some() {
                "; not the trim's state: --path/--rates start off it"
            } else {
                ""
            }
        );
        if a.path == 0.0 && a.rates.is_none() {
            // The trim state itself (a bank's coordinated-turn rates too).
            x0 = tp.state(&model);
        }
        let over: Vec<&str> = [
            ("--thrust", a.thrust.is_some()),
            ("--elevator", a.elevator.is_some()),
            ("--rudder", a.rudder.is_some()),
            ("--incidence", a.incidence.is_some()),
            ("--left", a.left.is_some()),
            ("--right", a.right.is_some()),
        ]
        .into_iter()
        .filter_map(|(n, given)| given.then_some(n))
        .collect();
        if !over.is_empty() {
            eprintln!(
                "  not trimmed: {} override the trim's controls",
                over.join(", ")
            );
        }
    } else {
        eprintln!("not trimmed (--no-trim): the flight starts from the given controls");
    }
    if let Some(v) = a.thrust {
        base.thrust = v;
    }
    if let Some(v) = a.elevator {
        base.elevator = v;
    }
    if let Some(v) = a.rudder {
        base.rudder = v;
    }
    if let Some(v) = a.incidence {
        base.left.angles[2] = v;
        base.right.angles[2] = v;
    }
    if let Some(l) = vec3(&a.left) {
        base.left = WingMorph::fixed(l);
    }
    if let Some(r) = vec3(&a.right) {
        base.right = WingMorph::fixed(r);
    }
    let schedule = match &a.schedule {
        Some(p) => Schedule::from_file(p, base)?,
        None => Schedule::constant(base),
    };
    // Every input within the aircraft's limits: `sim` flies what it is
    // given, and an actuator does not go past its stop.
    let (lo, hi) = morphwing::flight::channel_limits(&ac);
    if let Some((c, t, v)) = schedule.outside(&lo, &hi) {
        let name = morphwing::guidance::actuator::CHANNEL_NAMES[c];
        let unit = if c == 0 { "N" } else { "rad" };
        let from = match (t, &a.schedule) {
            (Some(t), Some(p)) => format!("schedule {}: keyframe at t = {t}", p.display()),
            _ => "the initial inputs (--thrust/--elevator/--rudder/--incidence/--left/--right or the trim)".to_string(),
        };
        bail!(
            "{from}: {name} = {v} {unit} is outside the aircraft's limits {} … {} {unit}",
            lo[c],
            hi[c]
        );
    }
    let integrator = match a.integrator {
        IntegratorArg::Dopri => Integrator::Dopri {
            rtol: a.rtol,
            atol: a.atol,
        },
        IntegratorArg::Rk4 => Integrator::Rk4 { dt: a.dt },
    };
    let settings = SimSettings {
        duration: a.duration,
        sample_dt: a.sample_dt,
        integrator,
    };
    let moving_air = wind.as_ref().is_some_and(|w| !w.is_still());
    let wall = Instant::now();
    let res = sim::simulate_in_air(&model, &x0, &schedule, &settings, wind.as_ref());
    let wall_s = wall.elapsed().as_secs_f64();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let names = model.surface_names();
    let mut csv = sim::csv_header(&names);
    csv.push('\n');
    for s in &res.samples {
        csv.push_str(&sim::csv_row(s));
        csv.push('\n');
    }
    let csv_path = a.out.join("sim.csv");
    std::fs::write(&csv_path, csv).with_context(|| format!("writing {}", csv_path.display()))?;
    let svg_path = a.out.join("sim.svg");
    plot_sim(&svg_path, &res.samples, &names)?;
    let last = res.samples.last().context("no samples")?;
    let first = &res.samples[0];
    let t_end = last.t;
    let range = |f: &dyn Fn(&sim::Sample) -> f64| {
        res.samples
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let (amin, amax) = range(&|s| s.snap.alpha);
    let (vmin, vmax) = range(&|s| s.snap.airspeed);
    let (bmin, bmax) = range(&|s| s.snap.beta);
    let st0 = State::from_vec(&first.x);
    let st1 = State::from_vec(&last.x);
    println!(
        "morphwing sim: {} over {:.2} s simulated in {:.3} s wall ({:.0}× real time)",
        match a.integrator {
            IntegratorArg::Dopri => format!("Dormand–Prince rtol {:e}", a.rtol),
            IntegratorArg::Rk4 => rk4_step_text(a.dt, a.sample_dt, moving_air),
        },
        t_end,
        wall_s,
        t_end / wall_s.max(1e-9)
    );
    println!(
        "  steps {}  rejected {}  rhs evaluations {}",
        res.stats.steps, res.stats.rejected, res.stats.rhs_evals
    );
    println!(
        "  airspeed   {:7.2} → {:7.2} m/s   (min {:.2}, max {:.2})",
        first.snap.airspeed, last.snap.airspeed, vmin, vmax
    );
    let d3 = |v: f64| z(v.to_degrees(), 3);
    println!(
        "  alpha      {:7.3} → {:7.3} deg   (min {:.3}, max {:.3})",
        d3(first.snap.alpha),
        d3(last.snap.alpha),
        d3(amin),
        d3(amax)
    );
    println!(
        "  beta       {:7.3} → {:7.3} deg   (min {:.3}, max {:.3})",
        d3(first.snap.beta),
        d3(last.snap.beta),
        d3(bmin),
        d3(bmax)
    );
    println!(
        "  altitude   {:7.2} → {:7.2} m     distance north {:.1} m, east {:.1} m",
        z(-st0.pos_n.z, 2),
        z(-st1.pos_n.z, 2),
        z(st1.pos_n.x, 1),
        z(st1.pos_n.y, 1)
    );
    let (r, p, y) = last.snap.euler;
    let d2 = |v: f64| z(v.to_degrees(), 2);
    println!(
        "  attitude at end: roll {:.2}°, pitch {:.2}°, yaw {:.2}°",
        d2(r),
        d2(p),
        d2(y)
    );
    let summary_path = a.out.join("summary.json");
    println!(
        "  wrote {} ({} rows), {} and {}",
        csv_path.display(),
        res.samples.len(),
        svg_path.display(),
        summary_path.display()
    );
    let summary = SimSummary {
        duration_s: t_end,
        wall_s,
        realtime_factor: t_end / wall_s.max(1e-9),
        steps: res.stats.steps,
        rejected: res.stats.rejected,
        rhs_evals: res.stats.rhs_evals,
        r#final: FinalJson {
            airspeed_mps: last.snap.airspeed,
            alpha_rad: last.snap.alpha,
            beta_rad: last.snap.beta,
            altitude_m: -st1.pos_n.z,
        },
        error: res.error.as_ref().map(|e| e.to_string()),
    };
    std::fs::write(&summary_path, serde_json::to_string_pretty(&summary)?)
        .with_context(|| format!("writing {}", summary_path.display()))?;
    if let Some(e) = res.error {
        eprintln!("error: the simulation stopped early: {e} (samples up to then are in the CSV)");
        return Ok(1);
    }
    Ok(0)
}

/// The RK4 step `sim` takes, said as it is: `--dt`, cut to the sample
/// period and (in moving air) the turbulence tick, where they are shorter
/// (the integrator stops at each).
fn rk4_step_text(dt: f64, sample_dt: f64, moving_air: bool) -> String {
    let tick = if moving_air {
        sim::TURBULENCE_DT
    } else {
        f64::INFINITY
    };
    let step = dt.min(sample_dt).min(tick);
    if step >= dt {
        format!("RK4 dt {dt} s")
    } else if step >= sample_dt {
        format!("RK4 dt {step} s (--dt {dt} s cut to the --sample-dt period)")
    } else {
        format!("RK4 dt {step} s (--dt {dt} s cut to the turbulence's {tick} s tick)")
    }
}

pub(crate) fn plot_sim(path: &Path, samples: &[sim::Sample], names: &[String]) -> Result<()> {
    let t: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let col = |f: &dyn Fn(&sim::Sample) -> f64| samples.iter().map(f).collect::<Vec<f64>>();
    let deg = |f: &dyn Fn(&sim::Sample) -> f64| {
        samples
            .iter()
            .map(|s| f(s).to_degrees())
            .collect::<Vec<f64>>()
    };
    let s = |n: &str, y: Vec<f64>| Series::new(n, t.clone(), y);
    let mut tips = Panel::new("Tip effective angle of attack", "t [s]", "deg");
    for (i, n) in names.iter().enumerate() {
        tips = tips.with_series(s(n, deg(&|x: &sim::Sample| x.tips[i].0)));
    }
    let panels = vec![
        Panel::new("Airspeed", "t [s]", "m/s")
            .with_series(s("airspeed", col(&|x| x.snap.airspeed))),
        Panel::new("Aerodynamic angles", "t [s]", "deg")
            .with_series(s("alpha", deg(&|x| x.snap.alpha)))
            .with_series(s("beta", deg(&|x| x.snap.beta))),
        Panel::new("Attitude (3-2-1)", "t [s]", "deg")
            .with_series(s("roll", deg(&|x| x.snap.euler.0)))
            .with_series(s("pitch", deg(&|x| x.snap.euler.1)))
            .with_series(s("yaw", deg(&|x| x.snap.euler.2))),
        Panel::new("Altitude", "t [s]", "m").with_series(s("altitude", col(&|x| -x.x[POS + 2]))),
        Panel::new("Body rates", "t [s]", "deg/s")
            .with_series(s("p", deg(&|x| x.x[OMEGA])))
            .with_series(s("q", deg(&|x| x.x[OMEGA + 1])))
            .with_series(s("r", deg(&|x| x.x[OMEGA + 2]))),
        Panel::new("Controls", "t [s]", "deg / N")
            .with_series(s("elevator [deg]", deg(&|x| x.u.elevator)))
            .with_series(s("rudder [deg]", deg(&|x| x.u.rudder)))
            .with_series(s("thrust [N]", col(&|x| x.u.thrust))),
        Panel::new("Wing morph", "t [s]", "deg")
            .with_series(s("left dihedral", deg(&|x| x.u.left.angles[1])))
            .with_series(s("right dihedral", deg(&|x| x.u.right.angles[1])))
            .with_series(s("left incidence", deg(&|x| x.u.left.angles[2])))
            .with_series(s("right incidence", deg(&|x| x.u.right.angles[2])))
            .with_series(s("left sweep", deg(&|x| x.u.left.angles[0])))
            .with_series(s("right sweep", deg(&|x| x.u.right.angles[0]))),
        tips,
    ];
    plot::write_panels(path, "morphwing sim", &panels, 2)?;
    Ok(())
}
