//! `morphwing trim-space`: the map, the speed sweep, the pitch plane, the holding map.

use crate::*;
use serde::Serialize;

#[derive(Args)]
pub(crate) struct TrimSpaceArgs {
    #[command(flatten)]
    pub(crate) aircraft: AircraftArg,
    /// Airspeed, m/s.
    #[arg(long, default_value_t = 25.0, allow_hyphen_values = true)]
    pub(crate) speed: f64,
    #[command(flatten)]
    pub(crate) morph: MorphArgs,
    /// Map what is left with a failed channel: with the dihedral DOF
    /// `left_dihedral=RAD` or `right_dihedral=RAD` (that wing held at RAD
    /// whatever the sideslip, the other one morphing: `--constraint
    /// left|right --gamma RAD`); with `--morph sweep` `left_sweep=RAD` or
    /// `right_sweep=RAD` (what the flight reconfigures to: that wing held
    /// at Γ with its sweep at RAD, the other one morphing in dihedral);
    /// `thrust=N`, `elevator=RAD` or `rudder=RAD` (held in the trim, which
    /// solves for the path angle, the airspeed or a skidding turn instead:
    /// CSV columns path_rad, speed_offset_mps, turn_rad_s).
    #[arg(long, value_name = "CHANNEL=VALUE")]
    pub(crate) fault: Option<String>,
    /// α range, rad.
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"], allow_negative_numbers = true, default_values_t = [-0.6, 0.6])]
    pub(crate) alpha: Vec<f64>,
    /// β range, rad.
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"], allow_negative_numbers = true, default_values_t = [-0.6, 0.6])]
    pub(crate) beta: Vec<f64>,
    /// Bank, rad: map the coordinated level turns at this roll (turn rate
    /// g·tan φ / U) instead of straight flight.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub(crate) roll: f64,
    /// Grid points in α.
    #[arg(long, default_value_t = 49, allow_negative_numbers = true)]
    pub(crate) n_alpha: usize,
    /// Grid points in β.
    #[arg(long, default_value_t = 49, allow_negative_numbers = true)]
    pub(crate) n_beta: usize,
    /// Also sweep these airspeeds (comma-separated) and print the extents.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub(crate) speeds: Vec<f64>,
    /// Add the Dutch-roll damping map over the feasible points.
    #[arg(long)]
    pub(crate) stability: bool,
    /// Add the yaw-perturbation deviation maps (slow: one 15 s run per point).
    #[arg(long)]
    pub(crate) deviation: bool,
    /// Fly a hold of this many seconds at every point of the level-flight
    /// branch (a step from level trim at 2 s, judged over the second half:
    /// 0.5° in α and β, 1° in roll, no departure) and write the holding
    /// map: hold_map.csv, hold_map.svg, hold_map.json with the fraction of
    /// interior points held.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub(crate) hold: Option<f64>,
    /// Feedback of the --hold flights: `lqr` (closed loop) or `none` (the
    /// paper's open loop).
    #[arg(long, value_parser = ["lqr", "none"], default_value = "lqr")]
    pub(crate) hold_feedback: String,
    /// The --hold flights' stall protection, rad (`[run] stall_protect`;
    /// default 0.17, `inf` off).
    #[arg(long, value_name = "RAD", allow_hyphen_values = true)]
    pub(crate) hold_stall_protect: Option<f64>,
    /// The --hold flights spread their gain redesigns over ticks (`[run]
    /// spread_design`; the default, `false` designs at once).
    #[arg(long, value_name = "BOOL", num_args = 0..=1, default_missing_value = "true")]
    pub(crate) hold_spread_design: Option<bool>,
    /// The --hold flights fail the active wing's morph channel (the map's
    /// DOF on the wing that moves at each point's trim) stuck at this time,
    /// s: the map of what the reconfiguration holds (a point not held but
    /// clamped at the reduced edge with the reason counts apart).
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub(crate) hold_stuck_morph: Option<f64>,
    /// The --hold flights' α and β tolerance, rad (default 0.5° =
    /// 0.00873).
    #[arg(long, value_name = "RAD", allow_hyphen_values = true)]
    pub(crate) hold_angle_tol: Option<f64>,
    /// Output directory.
    #[arg(long, default_value = "out/trim_space")]
    pub(crate) out: PathBuf,
    /// Print the extents as JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

/// `morphwing trim-space --json`: the extents with what else was asked for.
#[derive(Serialize)]
struct TrimSpaceJson<'a> {
    #[serde(flatten)]
    extents: &'a morphwing::trim::space::TrimSpaceExtents,
    map_wall_s: f64,
    speed_sweep: Option<morphwing::trim::space::SpeedSweep>,
    hold: Option<morphwing::mission::hold_map::HoldSummary>,
    healthy: Option<HealthyComparison>,
}

/// With `--fault`: the healthy map's level-flight branch against the
/// faulted one's.
#[derive(Serialize)]
struct HealthyComparison {
    config: MorphConfig,
    origin_branch_points: usize,
    faulted_origin_branch_points: usize,
    change_percent: f64,
}

/// `--hold-stall-protect`, checked (the spec's range).
fn hs_protect_checked(v: Option<f64>) -> Result<Option<f64>> {
    if let Some(a) = v {
        morphwing::guidance::feedback::check_stall_protect(a)
            .map_err(|p| anyhow::anyhow!("--hold-stall-protect {p}"))?;
    }
    Ok(v)
}

pub(crate) fn run_trim_space(a: TrimSpaceArgs) -> Result<i32> {
    use morphwing::trim::space::{
        map_pitch_plane, map_trim_space, sweep_speeds, GridSpec, MapSettings,
    };
    if !(a.speed.is_finite() && a.speed > 0.0) {
        bail!("--speed must be > 0 m/s, got {}", a.speed);
    }
    if a.n_alpha < 2 || a.n_beta < 2 || a.n_alpha * a.n_beta > 1_000_000 {
        bail!("--n-alpha and --n-beta must be ≥ 2 (and the grid at most 10⁶ points)");
    }
    for (name, r) in [("--alpha", &a.alpha), ("--beta", &a.beta)] {
        if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1] && r[0] > -1.5 && r[1] < 1.5) {
            bail!(
                "{name} needs MIN < MAX within ±1.5 rad, got {} {}",
                r[0],
                r[1]
            );
        }
    }
    hs_protect_checked(a.hold_stall_protect)?;
    if a.speeds.iter().any(|u| !(u.is_finite() && *u > 0.0)) {
        bail!("--speeds must be airspeeds > 0 m/s, got {:?}", a.speeds);
    }
    if !(a.roll.is_finite() && a.roll.abs() < 1.5) {
        bail!("--roll must be a bank within ±1.5 rad, got {}", a.roll);
    }
    let ac = a.aircraft.load()?;
    let model = Model::new(&ac)?;
    let mut config = a.morph.config(&ac)?;
    if let Some(f) = &a.fault {
        let (ch, v) = f
            .split_once('=')
            .ok_or_else(|| anyhow::anyhow!("--fault {f:?}: expected CHANNEL=VALUE"))?;
        let v: f64 = v
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| anyhow::anyhow!("--fault {f:?}: {v:?} is not a number"))?;
        // Thrust, elevator or rudder: held in the trim, its slot solving for
        // the freedom its job goes to (`trim::HeldSurfaces`).
        let held_limit = match ch.trim() {
            "thrust" => Some((ac.thrust.limits[0], ac.thrust.limits[1], "N")),
            "elevator" | "rudder" => {
                let role = if ch.trim() == "elevator" {
                    morphwing::aircraft::ControlRole::Elevator
                } else {
                    morphwing::aircraft::ControlRole::Rudder
                };
                let l = ac.surface_limit(role);
                Some((-l, l, "rad"))
            }
            _ => None,
        };
        if let Some((lo, hi, unit)) = held_limit {
            if !(lo..=hi).contains(&v) {
                bail!(
                    "--fault {f:?}: {v} {unit} outside the {} limits [{lo}, {hi}]",
                    ch.trim()
                );
            }
            if config.dof != MorphDof::Dihedral {
                bail!(
                    "--fault {f:?}: a held {} is mapped with the dihedral DOF (--morph dihedral)",
                    ch.trim()
                );
            }
            match ch.trim() {
                "thrust" => config.held.thrust = Some(v),
                "elevator" => config.held.elevator = Some(v),
                _ => config.held.rudder = Some(v),
            }
        }
        let (side, dof) = match ch.trim() {
            _ if held_limit.is_some() => (config.side, config.dof),
            "left_dihedral" => (ConstraintSide::Left, MorphDof::Dihedral),
            "right_dihedral" => (ConstraintSide::Right, MorphDof::Dihedral),
            "left_sweep" => (ConstraintSide::Left, MorphDof::Sweep),
            "right_sweep" => (ConstraintSide::Right, MorphDof::Sweep),
            other => bail!(
                "--fault {other:?}: the channels that reshape the trim space are thrust (N), elevator and rudder (rad; held in the trim), and the morph DOF's (left_dihedral, right_dihedral; left_sweep, right_sweep with --morph sweep); the incidences are flown through by the feedback"
            ),
        };
        if config.dof != dof {
            bail!(
                "--fault {f:?}: a failed {} is mapped with that morph DOF (--morph {})",
                dof.name(),
                dof.name()
            );
        }
        let [lo, hi] = match dof {
            _ if held_limit.is_some() => [f64::NEG_INFINITY, f64::INFINITY],
            MorphDof::Dihedral => ac.wing.limits.dihedral,
            MorphDof::Sweep => ac.wing.limits.sweep,
        };
        if !(lo..=hi).contains(&v) {
            bail!(
                "--fault {f:?}: {v} rad outside the {} limits [{lo}, {hi}]",
                dof.name()
            );
        }
        config.side = side;
        match dof {
            _ if held_limit.is_some() => {}
            MorphDof::Dihedral => config.gamma = v,
            // What the flight reconfigures to (`Flight::fail`): that wing
            // held at Γ and its frozen sweep, the other one morphing in
            // dihedral.
            MorphDof::Sweep => {
                config.held_sweep = v;
                config.dof = MorphDof::Dihedral;
            }
        }
    }
    let mut spec = GridSpec::uniform(
        (a.alpha[0], a.alpha[1]),
        a.n_alpha,
        (a.beta[0], a.beta[1]),
        a.n_beta,
        a.speed,
        config,
    );
    spec.roll = a.roll;
    let settings = MapSettings::default();
    let total = a.n_alpha * a.n_beta;
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} trim points  {elapsed_precise}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let wall = Instant::now();
    let map = map_trim_space(&model, &spec, &settings, &|done, _| {
        bar.set_position(done as u64)
    })
    .map_err(|e| -> anyhow::Error {
        match &a.fault {
            // The map starts from its origin trim (level flight at the
            // roll): where the healthy aircraft has one, the failure took it.
            Some(f) => {
                let mut hs = spec.clone();
                match a.morph.config(&ac) {
                    Ok(c) => hs.config = c,
                    Err(e) => return e,
                }
                hs.alphas = vec![0.0];
                hs.betas = vec![0.0];
                if map_trim_space(&model, &hs, &settings, &|_, _| {}).is_err() {
                    return e.into();
                }
                anyhow::anyhow!(
                    "--fault {f:?}: no trim at the map's start (alpha 0, beta 0, roll {} rad at {} m/s) with it, where the healthy aircraft has one ({e}): nothing of the trim space is left there",
                    a.roll,
                    a.speed
                )
            }
            None => e.into(),
        }
    })?;
    bar.finish_and_clear();
    let map_s = wall.elapsed().as_secs_f64();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    std::fs::write(a.out.join("trim_space.csv"), map.to_csv())?;
    let plots = map.write_plots(&a.out)?;
    // What this run writes into --out, for the "wrote" line.
    let mut wrote: Vec<String> = vec!["trim_space.csv".into(), "extents.json".into()];
    wrote.push(format!("{} plots", plots.len()));
    let ext = map.extents();
    std::fs::write(
        a.out.join("extents.json"),
        serde_json::to_string_pretty(&ext)?,
    )?;
    // With a failure: the healthy map beside it (out/healthy), compared.
    let healthy = match &a.fault {
        None => None,
        Some(_) => {
            let mut hs = spec.clone();
            hs.config = a.morph.config(&ac)?;
            let h = map_trim_space(&model, &hs, &settings, &|_, _| {})?;
            let dir = a.out.join("healthy");
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            std::fs::write(dir.join("trim_space.csv"), h.to_csv())?;
            h.write_plots(&dir)?;
            let he = h.extents();
            std::fs::write(dir.join("extents.json"), serde_json::to_string_pretty(&he)?)?;
            wrote.push("healthy/".into());
            let (hp, fp) = (he.origin_branch.points, ext.origin_branch.points);
            let change = 100.0 * (fp as f64 / hp.max(1) as f64 - 1.0);
            if !a.json {
                println!(
                    "healthy ({} constraint, Γ = {} rad): {hp} points on the level-flight branch; with {}: {fp} ({change:+.1} %); healthy maps in {}",
                    hs.config.side.name(),
                    hs.config.gamma,
                    a.fault.as_deref().unwrap_or(""),
                    dir.display()
                );
            }
            Some(HealthyComparison {
                config: hs.config,
                origin_branch_points: hp,
                faulted_origin_branch_points: fp,
                change_percent: change,
            })
        }
    };
    let alphas: Vec<f64> =
        morphwing::trim::space::linspace(a.alpha[0].max(-0.5), a.alpha[1].min(0.8), 131);
    // The pitch-plane map is of straight flight only.
    let pitch_plane = if a.roll == 0.0 {
        map_pitch_plane(&model, a.speed, &alphas, a.morph.gamma, &settings).ok()
    } else {
        None
    };
    if let Some(pp) = pitch_plane {
        std::fs::write(a.out.join("pitch_plane.csv"), pp.to_csv())?;
        pp.write_plot(&a.out.join("pitch_plane.svg"))?;
        std::fs::write(
            a.out.join("pitch_plane.json"),
            serde_json::to_string_pretty(&pp.extents())?,
        )?;
        wrote.push("pitch_plane.*".into());
    }
    let mut speed_sweep = None;
    if !a.speeds.is_empty() {
        let sw = sweep_speeds(&model, &spec, &a.speeds, &settings, &|_, _| {})?;
        std::fs::write(
            a.out.join("speed_sweep.json"),
            serde_json::to_string_pretty(&sw)?,
        )?;
        wrote.push("speed_sweep.json".into());
        speed_sweep = Some(sw);
    }
    if a.stability || a.deviation {
        let sp = a.speed;
        let pts: Vec<(f64, f64, Option<trim::TrimPoint>)> = map
            .points
            .iter()
            .map(|p| {
                let tp = p.controls.filter(|_| p.feasible).map(|c| trim::TrimPoint {
                    target: TrimTarget {
                        speed: sp,
                        alpha: p.alpha,
                        beta: p.beta,
                        roll: a.roll,
                    },
                    controls: c,
                    residual_norm: p.residual_norm,
                    iterations: p.iterations,
                    evaluations: 0,
                });
                (p.alpha, p.beta, tp)
            })
            .collect();
        if a.stability {
            let cells = morphwing::stability::dutch_roll_map(&model, &pts, &|_, _| {});
            morphwing::stability::write_dutch_roll_csv(&a.out.join("dutch_roll.csv"), &cells)?;
            morphwing::stability::plot_dutch_roll_map(
                &a.out.join("dutch_roll.svg"),
                "Dutch-roll damping over the trim space (Fig. 7A)",
                &cells,
            )?;
            wrote.push("dutch_roll.csv, dutch_roll.svg".into());
        }
        if a.deviation {
            let cells =
                morphwing::stability::deviation_map(&model, &pts, &Default::default(), &|_, _| {});
            morphwing::stability::write_deviation_csv(&a.out.join("deviation.csv"), &cells)?;
            morphwing::stability::plot_deviation_maps(
                &a.out.join("delta_psi.svg"),
                &a.out.join("delta_phi.svg"),
                "Yaw-perturbation deviation (Eq. 7, Δψ = 0.05 rad, 15 s)",
                &cells,
            )?;
            wrote.push("deviation.csv, delta_psi.svg, delta_phi.svg".into());
        }
    }
    let mut hold = None;
    if let Some(duration) = a.hold {
        use morphwing::mission::hold_map::{hold_map, HoldSettings};
        let mut hs = HoldSettings::new(duration);
        hs.stall_protect = hs_protect_checked(a.hold_stall_protect)?;
        hs.spread_design = a.hold_spread_design;
        if let Some(t) = a.hold_stuck_morph {
            if !(t.is_finite() && t >= 0.0 && t < duration) {
                bail!("--hold-stuck-morph {t}: must be a time in [0, {duration}) s");
            }
            hs.stuck_morph_at = Some(t);
        }
        if let Some(t) = a.hold_angle_tol {
            if !(t.is_finite() && t > 0.0 && t <= 0.5) {
                bail!("--hold-angle-tol {t}: must be in (0, 0.5] rad");
            }
            hs.angle_tol = t;
        }
        hs.aircraft = a.aircraft.aircraft.clone();
        hs.feedback = match a.hold_feedback.as_str() {
            "none" => morphwing::mission::spec::FeedbackMode::None,
            _ => morphwing::mission::spec::FeedbackMode::Lqr,
        };
        let bar = indicatif::ProgressBar::new(0);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} holds  {elapsed_precise}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        let t0 = Instant::now();
        let hm = hold_map(&map, &hs, &|d, n| {
            bar.set_length(n as u64);
            bar.set_position(d as u64)
        })
        .map_err(anyhow::Error::msg)?;
        bar.finish_and_clear();
        std::fs::write(a.out.join("hold_map.csv"), hm.to_csv())?;
        std::fs::write(
            a.out.join("hold_map.json"),
            serde_json::to_string_pretty(&hm)?,
        )?;
        hm.write_plot(
            &a.out.join("hold_map.svg"),
            &format!(
                "Held {} s: {} of {} interior points ({:.1} %), U {} m/s, Γ {} rad, bank {} rad, feedback {}",
                duration,
                hm.interior_held,
                hm.interior,
                100.0 * hm.interior_fraction,
                a.speed,
                config.gamma,
                a.roll,
                a.hold_feedback
            ),
        )?;
        if !a.json {
            println!(
                "holding map ({} s, feedback {}{}): {} of {} interior points held ({:.1} %), {} clamped at the edge with the reason; {} of {} branch points held, {} clamped, {} departures; {:.1} s; wrote hold_map.csv, hold_map.svg, hold_map.json",
                duration,
                a.hold_feedback,
                match hs.stuck_morph_at {
                    Some(t) => format!(", active-wing morph stuck at {t} s"),
                    None => String::new(),
                },
                hm.interior_held,
                hm.interior,
                100.0 * hm.interior_fraction,
                hm.interior_clamped,
                hm.held,
                hm.flown,
                hm.clamped,
                hm.departures,
                t0.elapsed().as_secs_f64()
            );
        }
        wrote.push("hold_map.*".into());
        hold = Some(hm.summary());
    }
    if a.json {
        let out = TrimSpaceJson {
            extents: &ext,
            map_wall_s: map_s,
            speed_sweep,
            hold,
            healthy,
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        let o = &ext.origin_branch;
        let deg = |v: Option<f64>| fmt_deg(v.map(f64::to_degrees));
        let turn = if a.roll == 0.0 {
            String::new()
        } else {
            let t = TrimTarget::level(a.speed, 0.0);
            let w = TrimTarget { roll: a.roll, ..t }.turn_rate(model.gravity());
            format!(
                ", coordinated turns at bank {:.1}° ({:.3} rad/s)",
                a.roll.to_degrees(),
                w
            )
        };
        println!(
            "trim space at {} m/s, Γ = {} rad, {:?} constraint, {:?} control ({}×{} grid){turn}",
            a.speed, config.gamma, config.side, config.dof, ext.grid.0, ext.grid.1
        );
        println!(
            "  branch of level flight: {} points ({:.1} % of the grid), α at β=0 from {} to {}, |β| at α=0 up to {}, |β| max {}",
            o.points,
            100.0 * o.fraction,
            deg(o.alpha_min_at_beta0),
            deg(o.alpha_max_at_beta0),
            deg(o.beta_abs_max_at_alpha0),
            deg(o.beta_abs_max)
        );
        let lims: Vec<String> = o
            .edge_limits
            .iter()
            .map(|c| format!("{} ×{}", c.control, c.count))
            .collect();
        println!("  edge bounded by: {}", lims.join(", "));
        println!(
            "  all feasible points: {}, trim branches found: {}",
            ext.all.points, ext.branches
        );
        if let Some(sw) = &speed_sweep {
            println!(
                "  speed sweep (level-flight branch; area change over the speeds {:.1} %, all feasible points {:.1} %):",
                100.0 * sw.area_variation,
                100.0 * sw.area_variation_all
            );
            println!(
                "    {:>7}  {:>6}  {:>10}  {:>17}  {:>11}  {:>7}  edge bounded by",
                "U [m/s]", "points", "area [rad²]", "α at β=0", "|β| at α=0", "|β| max"
            );
            for e in &sw.extents {
                let o = &e.origin_branch;
                let lims: Vec<String> = o
                    .edge_limits
                    .iter()
                    .map(|c| format!("{} ×{}", c.control, c.count))
                    .collect();
                println!(
                    "    {:>7}  {:>6}  {:>11.4}  {:>17}  {:>11}  {:>7}  {}",
                    e.speed,
                    o.points,
                    o.area_rad2,
                    format!(
                        "{} … {}",
                        deg(o.alpha_min_at_beta0),
                        deg(o.alpha_max_at_beta0)
                    ),
                    deg(o.beta_abs_max_at_alpha0),
                    deg(o.beta_abs_max),
                    lims.join(", ")
                );
            }
        }
        println!(
            "{total} points mapped in {map_s:.3} s; wrote {} ({})",
            a.out.display(),
            wrote.join(", ")
        );
    }
    Ok(0)
}
