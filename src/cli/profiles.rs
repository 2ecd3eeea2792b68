//! `morphwing profiles`: the aero profiles side by side, against the paper's
//! numbers (trim-space extents, static margin, modes, the 20 maneuvers).

use crate::*;
use morphwing::aircraft::AeroProfile;
use morphwing::mission::run::{run_many, MissionResult};
use morphwing::mission::spec::FeedbackMode;
use morphwing::stability::ModeKind;
use morphwing::trim::space::{map_trim_space, GridSpec, MapSettings, Region};
use serde::Serialize;

#[derive(Args)]
pub(crate) struct ProfilesArgs {
    /// Aircraft definition (TOML); default: the built-in Pons & Cirak UAV.
    /// Each profile overrides its `aero_profile`.
    #[arg(long, value_name = "FILE")]
    pub(crate) aircraft: Option<PathBuf>,
    /// The profiles to compare, comma-separated: physical, paper, fused.
    #[arg(long, value_delimiter = ',', default_value = "physical,paper")]
    pub(crate) profiles: Vec<AeroProfile>,
    /// Airspeeds of the trim-space maps, m/s (the first is also the static
    /// margin's and the modes'; the size change is first → last).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "25,50",
        allow_negative_numbers = true
    )]
    pub(crate) speeds: Vec<f64>,
    /// Dihedral constraints Γ of the maps, rad (inboard, dihedral DOF).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0,0.3",
        allow_negative_numbers = true
    )]
    pub(crate) gammas: Vec<f64>,
    /// Grid points per axis of each map, over ±0.6 rad in α and β (49: the
    /// README's 0.025 rad grid; a coarser grid's continuation can hop a
    /// fold onto another branch: `fused` at 25 points reaches α 28.6°
    /// at β = 0, at 49 points 17.2°).
    #[arg(long, default_value_t = 49, allow_negative_numbers = true)]
    pub(crate) n: usize,
    /// The paper's maneuvers: a directory (or files) of mission specs, flown
    /// open loop as written and closed loop (`--feedback lqr`) per profile.
    #[arg(long, value_name = "PATH", default_value = "mission_specs/paper")]
    pub(crate) specs: PathBuf,
    /// Skip the maneuvers (the trim space, margins and modes only).
    #[arg(long)]
    pub(crate) no_missions: bool,
    /// Output directory: profiles.json, profiles.csv, profiles.md,
    /// trim_space_outlines.svg.
    #[arg(long, default_value = "out/profiles")]
    pub(crate) out: PathBuf,
}

/// One trim-space map's extents, the branch connected to level flight.
#[derive(Serialize)]
struct MapRow {
    speed: f64,
    gamma: f64,
    points: usize,
    area_rad2: f64,
    alpha_min_at_beta0_deg: Option<f64>,
    alpha_max_at_beta0_deg: Option<f64>,
    beta_abs_max_deg: Option<f64>,
    /// The limiting controls on the edge, most frequent first.
    edge: Vec<(String, usize)>,
    /// Where the guidance's continuation from level flight stops on the
    /// way to α = ±1.2 rad at β = 0 and to β = 1.2 rad at α = 0 (to the
    /// continuation's resolution, not the grid's), with what stops it.
    continuation_edges: Vec<EdgeRow>,
    /// The outline `(β, α)` in degrees.
    #[serde(skip)]
    outline: Vec<(f64, f64)>,
}

/// Where the trim space ends on a straight way from level flight.
#[derive(Serialize)]
struct EdgeRow {
    /// `alpha_max`, `alpha_min` or `beta_max`.
    way: &'static str,
    /// The edge's α or β, deg (None: no edge before 1.2 rad, or an error).
    deg: Option<f64>,
    /// The control at its limit there, `fold`, `none` (trims to 1.2 rad)
    /// or the error.
    bound: String,
}

/// The edges of [`EdgeRow`] at one speed and Γ.
fn continuation_edges(model: &Model, speed: f64, config: &MorphConfig) -> Vec<EdgeRow> {
    [
        ("alpha_max", 1.2, 0.0),
        ("alpha_min", -1.2, 0.0),
        ("beta_max", 0.0, 1.2),
    ]
    .into_iter()
    .map(|(way, alpha, beta)| {
        let t = TrimTarget {
            speed,
            alpha,
            beta,
            roll: 0.0,
        };
        let (deg, bound) = match morphwing::guidance::edge_towards(model, &t, config) {
            Ok(Some((p, lim))) => {
                let v = if way == "beta_max" {
                    p.target.beta
                } else {
                    p.target.alpha
                };
                let name = if lim == Limit::Fold {
                    "fold".to_string()
                } else {
                    lim.to_string()
                };
                (Some(v.to_degrees()), name)
            }
            Ok(None) => (None, "none".to_string()),
            Err(e) => (None, e.to_string()),
        };
        EdgeRow { way, deg, bound }
    })
    .collect()
}

/// The Dutch roll at one level trim (β = 0).
#[derive(Serialize)]
struct DutchRollRow {
    gamma: f64,
    alpha: f64,
    /// Real part, 1/s (positive: unstable); None: no trim or no mode.
    re: Option<f64>,
    zeta: Option<f64>,
    all_stable: Option<bool>,
    error: Option<String>,
}

/// One flight of the maneuver set.
#[derive(Serialize)]
struct FlightRow {
    name: String,
    passed: bool,
    departed: bool,
    alpha_rms_deg: Option<f64>,
    beta_rms_deg: Option<f64>,
    thrust_max_g: Option<f64>,
}

/// A maneuver set flown one way.
#[derive(Serialize)]
struct SetRow {
    feedback: &'static str,
    flown: usize,
    passed: usize,
    departed: usize,
    /// The largest thrust of the multiaxis scrolls (paper: ≤ 0.2 g).
    multiaxis_thrust_max_g: Option<f64>,
    flights: Vec<FlightRow>,
}

#[derive(Serialize)]
struct ProfileReport {
    profile: &'static str,
    maps: Vec<MapRow>,
    /// Area change first → last speed per Γ, %.
    size_change_pct: Vec<(f64, Option<f64>)>,
    /// Static margin at the level-flight trims (pitch plane, Γ 0) at the
    /// first speed, % of the wing chord, per α (None: no trim).
    static_margin_pct: Vec<(f64, Option<f64>)>,
    /// Static margin at zero morph and zero elevator, %.
    static_margin_zero_controls_pct: f64,
    dutch_roll: Vec<DutchRollRow>,
    missions: Vec<SetRow>,
}

/// The paper's figures each row is compared with.
const PAPER_ALPHA_EDGE: &str = "≈ 30° (Fig. 4, 5), elevator-bounded";
const PAPER_BETA: &str = "≈ 20° (Fig. 5)";
const PAPER_SIZE: &str = "< 5 % (§4)";
const PAPER_EDGE: &str = "elevator and rudder (§4)";
const PAPER_DUTCH: &str = "unstable for α < 0 at Γ 0.3 inboard (Fig. 7A)";
const PAPER_THRUST: &str = "≤ 0.2 g (§7)";

fn deg(v: Option<f64>) -> Option<f64> {
    v.map(f64::to_degrees)
}

/// An angle in degrees to one decimal, `-` for none.
pub(crate) fn fmt_deg(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.1}°")).unwrap_or_else(|| "-".into())
}

/// The maps' control set: Γ on the inboard wing, the outboard one morphing
/// in dihedral.
fn inboard(gamma: f64) -> MorphConfig {
    MorphConfig {
        gamma,
        side: ConstraintSide::Inboard,
        dof: MorphDof::Dihedral,
        held_sweep: 0.0,
        held: Default::default(),
    }
}

/// The specs flown with `profile` (and the LQR feedback if `lqr`) on the
/// aircraft file `aircraft` (absolute) where given, else each spec's own.
fn fly(
    specs: &[MissionSpec],
    aircraft: Option<&std::path::Path>,
    profile: AeroProfile,
    lqr: bool,
) -> SetRow {
    let specs: Vec<MissionSpec> = specs
        .iter()
        .cloned()
        .map(|mut s| {
            s.vehicle.aero_profile = Some(profile);
            if let Some(a) = aircraft {
                s.vehicle.aircraft = Some(a.to_path_buf());
            }
            if lqr {
                s.run.feedback = Some(FeedbackMode::Lqr);
            }
            s
        })
        .collect();
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let results: Vec<MissionResult> = run_many(&specs, threads, &|_| {});
    let flights: Vec<FlightRow> = results
        .iter()
        .map(|r| FlightRow {
            name: r.spec.name.clone(),
            passed: r.passed(),
            departed: r.error.is_some(),
            alpha_rms_deg: r.metrics.as_ref().map(|m| m.alpha.rms.to_degrees()),
            beta_rms_deg: r.metrics.as_ref().map(|m| m.beta.rms.to_degrees()),
            thrust_max_g: r.metrics.as_ref().map(|m| m.thrust_max_g),
        })
        .collect();
    let multiaxis_thrust_max_g = flights
        .iter()
        .filter(|f| f.name.contains("multiaxis"))
        .filter_map(|f| f.thrust_max_g)
        .reduce(f64::max);
    SetRow {
        feedback: if lqr { "lqr" } else { "as written" },
        flown: flights.len(),
        passed: flights.iter().filter(|f| f.passed).count(),
        departed: flights.iter().filter(|f| f.departed).count(),
        multiaxis_thrust_max_g,
        flights,
    }
}

pub(crate) fn run_profiles(a: ProfilesArgs) -> Result<i32> {
    if a.profiles.is_empty() {
        bail!("--profiles: name at least one of physical, paper, fused");
    }
    if a.speeds.is_empty() || a.speeds.iter().any(|u| !(u.is_finite() && *u > 0.0)) {
        bail!("--speeds must be airspeeds > 0 m/s, got {:?}", a.speeds);
    }
    if a.gammas.is_empty() || a.gammas.iter().any(|g| !(g.is_finite() && g.abs() < 1.5)) {
        bail!(
            "--gammas must be dihedral angles within ±1.5 rad, got {:?}",
            a.gammas
        );
    }
    if !(5..=201).contains(&a.n) {
        bail!("--n must be 5 to 201 grid points per axis, got {}", a.n);
    }
    let base = match &a.aircraft {
        Some(p) => Aircraft::from_file(p)?,
        None => Aircraft::default(),
    };
    // The maneuvers fly the same aircraft as the maps (the specs resolve a
    // relative file against their own folder: made absolute here).
    let aircraft = match &a.aircraft {
        Some(p) if p.is_relative() => Some(std::env::current_dir()?.join(p)),
        p => p.clone(),
    };
    let specs = if a.no_missions {
        Vec::new()
    } else {
        if !a.specs.exists() {
            bail!(
                "--specs {}: no such file or directory (run from the repository root, pass the paper's specs, or --no-missions)",
                a.specs.display()
            );
        }
        load_specs(std::slice::from_ref(&a.specs), None)?
    };
    let speed0 = a.speeds[0];
    let steps = a.profiles.len()
        * (a.speeds.len() * a.gammas.len() + 1 + if a.no_missions { 0 } else { 2 });
    let bar = indicatif::ProgressBar::new(steps as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}  {elapsed_precise}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let wall = Instant::now();
    let mut reports = Vec::new();
    for &profile in &a.profiles {
        let mut ac = base.clone();
        ac.aero_profile = profile;
        let model = Model::new(&ac)?;
        let mut maps = Vec::new();
        for &gamma in &a.gammas {
            for &speed in &a.speeds {
                bar.set_message(format!(
                    "{} trim space {speed} m/s Γ {gamma}",
                    profile.name()
                ));
                let spec =
                    GridSpec::uniform((-0.6, 0.6), a.n, (-0.6, 0.6), a.n, speed, inboard(gamma));
                let map = map_trim_space(&model, &spec, &MapSettings::default(), &|_, _| {})?;
                let o = map.extents().origin_branch;
                let outline = map
                    .boundary_of(Region::OriginBranch)
                    .polygon
                    .iter()
                    .map(|(b, al)| (b.to_degrees(), al.to_degrees()))
                    .collect();
                let continuation_edges = continuation_edges(&model, speed, &inboard(gamma));
                maps.push(MapRow {
                    speed,
                    gamma,
                    continuation_edges,
                    points: o.points,
                    area_rad2: o.area_rad2,
                    alpha_min_at_beta0_deg: deg(o.alpha_min_at_beta0),
                    alpha_max_at_beta0_deg: deg(o.alpha_max_at_beta0),
                    beta_abs_max_deg: deg(o.beta_abs_max),
                    edge: o
                        .edge_limits
                        .iter()
                        .map(|c| (c.control.clone(), c.count))
                        .collect(),
                    outline,
                });
                bar.inc(1);
            }
        }
        let size_change_pct = a
            .gammas
            .iter()
            .map(|&g| {
                let at = |u: f64| {
                    maps.iter()
                        .find(|m| m.gamma == g && m.speed == u)
                        .map(|m| m.area_rad2)
                };
                let first = at(speed0);
                let last = at(a.speeds[a.speeds.len() - 1]);
                let change = match (first, last) {
                    (Some(f), Some(l)) if f > 0.0 && a.speeds.len() > 1 => {
                        Some(100.0 * (l / f - 1.0))
                    }
                    _ => None,
                };
                (g, change)
            })
            .collect();
        bar.set_message(format!("{} static margin and modes", profile.name()));
        let cs = trim::cold::ColdSettings::default();
        let static_margin_pct = [-0.1, 0.0, 0.1, 0.2]
            .iter()
            .map(|&alpha| {
                let m = level_trim_margin(&model, speed0, alpha)
                    .ok()
                    .map(|(m, _)| 100.0 * m.margin);
                (alpha, m)
            })
            .collect();
        let mut dutch_roll = Vec::new();
        for &gamma in &a.gammas {
            let config = inboard(gamma);
            for alpha in [-0.1, 0.0, 0.1] {
                let target = TrimTarget::level(speed0, alpha);
                let row = match trim::cold::solve_cold(&model, &target, &config, &cs) {
                    Ok(p) => {
                        let r = morphwing::stability::stability_report(&model, &p);
                        let dr = r.modes.iter().find(|m| m.kind == ModeKind::DutchRoll);
                        DutchRollRow {
                            gamma,
                            alpha,
                            re: dr.map(|m| m.re),
                            zeta: dr.map(|m| m.zeta),
                            all_stable: Some(r.all_stable),
                            error: r.error.clone().or_else(|| {
                                dr.is_none().then(|| "no Dutch roll identified".to_string())
                            }),
                        }
                    }
                    Err(e) => DutchRollRow {
                        gamma,
                        alpha,
                        re: None,
                        zeta: None,
                        all_stable: None,
                        error: Some(e.to_string()),
                    },
                };
                dutch_roll.push(row);
            }
        }
        bar.inc(1);
        let mut missions = Vec::new();
        if !a.no_missions {
            for lqr in [false, true] {
                bar.set_message(format!(
                    "{} maneuvers {}",
                    profile.name(),
                    if lqr { "closed loop" } else { "as written" }
                ));
                missions.push(fly(&specs, aircraft.as_deref(), profile, lqr));
                bar.inc(1);
            }
        }
        reports.push(ProfileReport {
            profile: profile.name(),
            maps,
            size_change_pct,
            static_margin_pct,
            static_margin_zero_controls_pct: 100.0 * model.static_margin(speed0).margin,
            dutch_roll,
            missions,
        });
    }
    bar.finish_and_clear();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let md = markdown(&reports, &a);
    std::fs::write(a.out.join("profiles.md"), &md)?;
    std::fs::write(a.out.join("profiles.csv"), csv(&reports))?;
    std::fs::write(
        a.out.join("profiles.json"),
        serde_json::to_string_pretty(&reports)?,
    )?;
    outlines(&reports, &a)?;
    println!("{md}");
    println!(
        "{} profile(s) in {:.1} s; wrote {} (profiles.md, profiles.csv, profiles.json, trim_space_outlines.svg)",
        reports.len(),
        wall.elapsed().as_secs_f64(),
        a.out.display()
    );
    Ok(0)
}

/// The side-by-side table, one column per profile and one for the paper.
fn markdown(reports: &[ProfileReport], a: &ProfilesArgs) -> String {
    let mut s = String::new();
    let head: Vec<&str> = reports.iter().map(|r| r.profile).collect();
    s += &format!(
        "| | {} | Pons & Cirak |\n|---|{}---|\n",
        head.join(" | "),
        "---|".repeat(head.len())
    );
    let mut row = |name: String, cells: Vec<String>, paper: &str| {
        s += &format!("| {name} | {} | {paper} |\n", cells.join(" | "));
    };
    for (k, _) in reports[0].maps.iter().enumerate() {
        let m0 = &reports[0].maps[k];
        let tag = format!("{} m/s, Γ {}", m0.speed, m0.gamma);
        row(
            format!("α at β = 0 on the grid, {tag}"),
            reports
                .iter()
                .map(|r| {
                    let m = &r.maps[k];
                    format!(
                        "{} … {}",
                        fmt_deg(m.alpha_min_at_beta0_deg),
                        fmt_deg(m.alpha_max_at_beta0_deg)
                    )
                })
                .collect(),
            PAPER_ALPHA_EDGE,
        );
        row(
            format!("α edge at β = 0 by continuation (to 1e-3 rad), {tag}"),
            reports
                .iter()
                .map(|r| {
                    let e = &r.maps[k].continuation_edges;
                    let f = |w: &EdgeRow| format!("{} ({})", fmt_deg(w.deg), w.bound);
                    format!("{} … {}", f(&e[1]), f(&e[0]))
                })
                .collect(),
            PAPER_ALPHA_EDGE,
        );
        row(
            format!("β edge at α = 0 by continuation, {tag}"),
            reports
                .iter()
                .map(|r| {
                    let w = &r.maps[k].continuation_edges[2];
                    format!("{} ({})", fmt_deg(w.deg), w.bound)
                })
                .collect(),
            PAPER_BETA,
        );
        row(
            format!("max \\|β\\|, {tag}"),
            reports
                .iter()
                .map(|r| fmt_deg(r.maps[k].beta_abs_max_deg))
                .collect(),
            PAPER_BETA,
        );
        row(
            format!("points, area, {tag}"),
            reports
                .iter()
                .map(|r| format!("{}, {:.3} rad²", r.maps[k].points, r.maps[k].area_rad2))
                .collect(),
            "",
        );
        row(
            format!("edge bounded by, {tag}"),
            reports
                .iter()
                .map(|r| {
                    r.maps[k]
                        .edge
                        .iter()
                        .take(3)
                        .map(|(c, n)| format!("{c} ×{n}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .collect(),
            PAPER_EDGE,
        );
    }
    if a.speeds.len() > 1 {
        for (k, (g, _)) in reports[0].size_change_pct.iter().enumerate() {
            row(
                format!(
                    "area change {} → {} m/s, Γ {g}",
                    a.speeds[0],
                    a.speeds[a.speeds.len() - 1]
                ),
                reports
                    .iter()
                    .map(|r| {
                        r.size_change_pct[k]
                            .1
                            .map(|c| format!("{c:+.0} %"))
                            .unwrap_or_else(|| "-".into())
                    })
                    .collect(),
                PAPER_SIZE,
            );
        }
    }
    row(
        format!(
            "static margin at the level trims α −0.1 / 0 / 0.1 / 0.2, {} m/s",
            a.speeds[0]
        ),
        reports
            .iter()
            .map(|r| {
                r.static_margin_pct
                    .iter()
                    .map(|(_, m)| m.map(|v| format!("{v:+.1}")).unwrap_or_else(|| "-".into()))
                    .collect::<Vec<_>>()
                    .join(" / ")
                    + " %"
            })
            .collect(),
        "",
    );
    row(
        "static margin at zero controls".into(),
        reports
            .iter()
            .map(|r| format!("{:+.1} %", r.static_margin_zero_controls_pct))
            .collect(),
        "",
    );
    for (k, d0) in reports[0].dutch_roll.iter().enumerate() {
        row(
            format!(
                "Dutch roll σ at the level trim α {:+.1}, Γ {} inboard",
                d0.alpha, d0.gamma
            ),
            reports
                .iter()
                .map(|r| {
                    let d = &r.dutch_roll[k];
                    match (d.re, d.zeta) {
                        (Some(re), Some(z)) => format!(
                            "{re:+.2} /s (ζ {z:.2}){}",
                            if re > 0.0 { " unstable" } else { "" }
                        ),
                        _ => d.error.clone().unwrap_or_else(|| "-".into()),
                    }
                })
                .collect(),
            if d0.gamma == 0.3 && d0.alpha < 0.0 {
                PAPER_DUTCH
            } else {
                ""
            },
        );
    }
    if let Some(n_sets) = reports.first().map(|r| r.missions.len()) {
        for k in 0..n_sets {
            let fb = reports[0].missions[k].feedback;
            row(
                format!("the paper's maneuvers, {fb}: passed / departed of flown"),
                reports
                    .iter()
                    .map(|r| {
                        let m = &r.missions[k];
                        format!("{} / {} of {}", m.passed, m.departed, m.flown)
                    })
                    .collect(),
                "all flown (§5–7)",
            );
            row(
                format!("multiaxis scroll thrust, {fb}"),
                reports
                    .iter()
                    .map(|r| {
                        r.missions[k]
                            .multiaxis_thrust_max_g
                            .map(|g| format!("{g:.3} g"))
                            .unwrap_or_else(|| "-".into())
                    })
                    .collect(),
                PAPER_THRUST,
            );
        }
    }
    s
}

/// Long form: profile, quantity, condition, value.
fn csv(reports: &[ProfileReport]) -> String {
    let mut s = String::from("profile,quantity,speed_mps,gamma_rad,alpha_rad,value\n");
    let o = |v: Option<f64>| v.map(|x| format!("{x}")).unwrap_or_default();
    for r in reports {
        let p = r.profile;
        for m in &r.maps {
            let (u, g) = (m.speed, m.gamma);
            s += &format!(
                "{p},alpha_min_at_beta0_deg,{u},{g},,{}\n",
                o(m.alpha_min_at_beta0_deg)
            );
            s += &format!(
                "{p},alpha_max_at_beta0_deg,{u},{g},,{}\n",
                o(m.alpha_max_at_beta0_deg)
            );
            s += &format!("{p},beta_abs_max_deg,{u},{g},,{}\n", o(m.beta_abs_max_deg));
            s += &format!("{p},points,{u},{g},,{}\n", m.points);
            s += &format!("{p},area_rad2,{u},{g},,{}\n", m.area_rad2);
            for e in &m.continuation_edges {
                s += &format!("{p},{}_edge_deg,{u},{g},,{}\n", e.way, o(e.deg));
            }
        }
        for (g, c) in &r.size_change_pct {
            s += &format!("{p},area_change_pct,,{g},,{}\n", o(*c));
        }
        for (al, m) in &r.static_margin_pct {
            s += &format!("{p},static_margin_pct,,0,{al},{}\n", o(*m));
        }
        for d in &r.dutch_roll {
            s += &format!("{p},dutch_roll_re,,{},{},{}\n", d.gamma, d.alpha, o(d.re));
        }
        for m in &r.missions {
            let fb = m.feedback.replace(' ', "_");
            s += &format!("{p},missions_passed_{fb},,,,{}\n", m.passed);
            s += &format!("{p},missions_departed_{fb},,,,{}\n", m.departed);
            s += &format!(
                "{p},multiaxis_thrust_max_g_{fb},,,,{}\n",
                o(m.multiaxis_thrust_max_g)
            );
        }
    }
    s
}

/// The outlines of the level-flight branch, one panel per (speed, Γ), one
/// line per profile.
fn outlines(reports: &[ProfileReport], a: &ProfilesArgs) -> Result<()> {
    let panels: Vec<Panel> = reports[0]
        .maps
        .iter()
        .enumerate()
        .map(|(k, m0)| {
            let mut p = Panel::new(
                format!("{} m/s, Γ {} inboard", m0.speed, m0.gamma),
                "β, deg",
                "α, deg",
            );
            for (i, r) in reports.iter().enumerate() {
                let m = &r.maps[k];
                let mut xs: Vec<f64> = m.outline.iter().map(|q| q.0).collect();
                let mut ys: Vec<f64> = m.outline.iter().map(|q| q.1).collect();
                if let (Some(x), Some(y)) = (xs.first().copied(), ys.first().copied()) {
                    xs.push(x);
                    ys.push(y);
                }
                p = p.with_series(Series::new(r.profile, xs, ys).with_color(i));
            }
            p
        })
        .collect();
    plot::write_panels(
        &a.out.join("trim_space_outlines.svg"),
        "trim space connected to level flight, by aero profile",
        &panels,
        a.speeds.len().max(1),
    )?;
    Ok(())
}
