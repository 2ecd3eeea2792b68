//! `morphwing mission list|run`.

use crate::*;

#[derive(Subcommand)]
pub(crate) enum MissionCmd {
    /// Fly mission specs headless, faster than real time, in parallel; print a
    /// pass/fail table; write report.json, timeseries.csv and plots per spec.
    /// Exit status 1 if any spec fails, 2 on bad input.
    #[command(after_help = EX_MISSION_RUN, verbatim_doc_comment)]
    Run {
        /// Spec files or folders (searched for *.toml).
        #[arg(required = true)]
        specs: Vec<PathBuf>,
        /// Output folder (one sub-folder per spec).
        #[arg(long, default_value = "out/missions")]
        out: PathBuf,
        /// Write JUnit XML here.
        #[arg(long, value_name = "FILE")]
        junit: Option<PathBuf>,
        /// Only specs with this tag.
        #[arg(long)]
        tag: Option<String>,
        /// Worker threads (default: all cores; at least 1).
        #[arg(long, value_parser = parse_jobs)]
        jobs: Option<u64>,
        /// Fly over MAVLink instead of headless: `udpout:HOST:PORT` (a
        /// running vehicle's local port, e.g. 127.0.0.1:14580),
        /// `udpin:HOST:PORT` (listen where the vehicle sends, e.g.
        /// 0.0.0.0:14540), or `spawn` (start a lockstep vehicle). Same
        /// criteria as headless; specs run one after another.
        #[arg(long, value_name = "LINK")]
        via: Option<String>,
        /// Seconds to wait for any one answer over MAVLink (for the
        /// vehicle's first heartbeat at least 5: heartbeats come at 1 Hz).
        #[arg(long, default_value_t = 5.0)]
        via_timeout: f64,
        /// Override every spec's `[run] feedback`: `lqr` (closed loop) or
        /// `none` (the paper's open loop), e.g. to compare the two.
        #[arg(long, value_parser = ["lqr", "none"])]
        feedback: Option<String>,
        /// Override every spec's aerodynamic profile (`[vehicle]
        /// aero_profile`, else its aircraft file's): physical, paper or fused.
        #[arg(long, value_name = "PROFILE")]
        aero_profile: Option<morphwing::aircraft::AeroProfile>,
        /// Override every spec's `[run] stall_protect`: the feedback does
        /// not push a wing's station angle of attack past RAD (default
        /// 0.17; `inf` turns the protection off).
        #[arg(long, value_name = "RAD")]
        stall_protect: Option<f64>,
        /// Override every spec's `[run] spread_design`: spread gain
        /// redesigns over guidance ticks (the default; `--spread-design
        /// false` designs at once).
        #[arg(long, value_name = "BOOL", num_args = 0..=1, default_missing_value = "true")]
        spread_design: Option<bool>,
        /// Override every spec's `[run] gust_feedforward`: the feedback
        /// shifts its inputs to cancel the gust it meets, from air data
        /// (the default; `--gust-feedforward false` leaves gusts to the
        /// feedback alone).
        #[arg(long, value_name = "BOOL", num_args = 0..=1, default_missing_value = "true")]
        gust_feedforward: Option<bool>,
    },
    /// List mission specs: name, path kind, period, duration, Γ,
    /// constrained side and tags (checking every spec as `run` does).
    #[command(after_help = EX_MISSION_LIST, verbatim_doc_comment)]
    List {
        /// Spec files or folders.
        #[arg(default_value = "mission_specs")]
        specs: Vec<PathBuf>,
        /// Only specs with this tag.
        #[arg(long)]
        tag: Option<String>,
    },
}

fn parse_jobs(s: &str) -> Result<u64, String> {
    match s.parse::<u64>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("{s:?} must be a whole number of threads ≥ 1")),
    }
}

pub(crate) fn load_specs(paths: &[PathBuf], tag: Option<&str>) -> Result<Vec<MissionSpec>> {
    let files = morphwing::mission::collect_spec_files(paths)?;
    let mut specs = Vec::new();
    let mut errors = Vec::new();
    for f in &files {
        match MissionSpec::from_file(f) {
            Ok(s) => {
                if tag.is_none_or(|t| s.tags.iter().any(|x| x == t)) {
                    specs.push(s);
                }
            }
            Err(e) => errors.push(e.to_string()),
        }
    }
    if !errors.is_empty() {
        bail!(
            "{} spec file(s) have errors:\n  {}",
            errors.len(),
            errors.join("\n  ")
        );
    }
    let mut names = std::collections::HashMap::new();
    let file = |s: &MissionSpec| {
        s.source
            .as_ref()
            .map_or_else(|| "?".to_string(), |p| p.display().to_string())
    };
    for s in &specs {
        if let Some(first) = names.insert(s.name.clone(), file(s)) {
            bail!(
                "two specs are named `{}`: {first} and {} (names must be unique: they name the output folders)",
                s.name,
                file(s)
            );
        }
    }
    Ok(specs)
}

pub(crate) fn mission_list(paths: &[PathBuf], tag: Option<&str>) -> Result<i32> {
    let specs = load_specs(paths, tag)?;
    println!(
        "{:<36} {:<11} {:>7} {:>6} {:<8} {:<10} tags",
        "name", "path", "T [s]", "dur", "Γ [rad]", "side"
    );
    for s in &specs {
        let kind = serde_json::to_value(&s.path)
            .ok()
            .and_then(|v| v.get("kind").and_then(|k| k.as_str().map(String::from)))
            .unwrap_or_default();
        println!(
            "{:<36} {:<11} {:>7} {:>6} {:<8} {:<10} {}",
            s.name,
            kind,
            s.path
                .period()
                .map(|p| format!("{p}"))
                .unwrap_or_else(|| "-".into()),
            s.run.duration,
            s.vehicle.gamma,
            format!("{:?}", s.vehicle.constraint).to_lowercase(),
            s.tags.join(",")
        );
    }
    println!("{} spec(s)", specs.len());
    Ok(0)
}

/// What `mission run` overrides in every spec.
pub(crate) struct SpecOverrides {
    /// `[run] feedback`.
    pub(crate) feedback: Option<morphwing::mission::spec::FeedbackMode>,
    /// `[vehicle] aero_profile`.
    pub(crate) aero_profile: Option<morphwing::aircraft::AeroProfile>,
    /// `[run] stall_protect`.
    pub(crate) stall_protect: Option<f64>,
    /// `[run] spread_design`.
    pub(crate) spread_design: Option<bool>,
    /// `[run] gust_feedforward`.
    pub(crate) gust_feedforward: Option<bool>,
}

pub(crate) fn mission_run(
    paths: &[PathBuf],
    out: &Path,
    junit: Option<&Path>,
    tag: Option<&str>,
    jobs: Option<u64>,
    remote: Option<morphwing::mission::remote::RemoteOptions>,
    overrides: SpecOverrides,
) -> Result<i32> {
    let mut specs = load_specs(paths, tag)?;
    for s in &mut specs {
        if let Some(f) = overrides.feedback {
            s.run.feedback = Some(f);
        }
        if let Some(p) = overrides.aero_profile {
            s.vehicle.aero_profile = Some(p);
        }
        if let Some(a) = overrides.stall_protect {
            s.run.stall_protect = Some(a);
        }
        if let Some(b) = overrides.spread_design {
            s.run.spread_design = Some(b);
        }
        if let Some(b) = overrides.gust_feedforward {
            s.run.gust_feedforward = Some(b);
        }
    }
    if let Some(a) = overrides.stall_protect {
        morphwing::guidance::feedback::check_stall_protect(a)
            .map_err(|p| anyhow::anyhow!("--stall-protect {p}"))?;
    }
    if specs.is_empty() {
        bail!("no mission specs selected");
    }
    if remote.is_some() {
        // What the SITL vehicle does not fly is the specs' error, before
        // any flight.
        let refused: Vec<String> = specs
            .iter()
            .filter_map(|s| {
                morphwing::mission::remote::remote_refusal(s).map(|why| {
                    let file = s.source.as_ref().map(|p| p.display().to_string());
                    format!("  {}: {why}", file.unwrap_or_else(|| s.name.clone()))
                })
            })
            .collect();
        if !refused.is_empty() {
            bail!(
                "{} spec(s) cannot be flown over MAVLink:\n{}",
                refused.len(),
                refused.join("\n")
            );
        }
    }
    // Over MAVLink the specs fly one after another.
    let threads = match (&remote, jobs) {
        (Some(_), _) => 1,
        (None, Some(j)) => usize::try_from(j).unwrap_or(usize::MAX),
        (None, None) => std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
    };
    let bar = indicatif::ProgressBar::new(specs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} missions  {elapsed_precise}  {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let wall = Instant::now();
    // Each mission's outputs are written as it finishes: a run cut short
    // (a CI timeout, Ctrl-C) keeps the reports of the missions flown.
    let write_errors = std::sync::Mutex::new(Vec::new());
    let progress = |r: &morphwing::mission::MissionResult| {
        let dir = out.join(&r.spec.name);
        if let Err(e) = morphwing::mission::report::write_outputs(r, &dir, r.wall_s) {
            if let Ok(mut w) = write_errors.lock() {
                w.push(format!("writing {}: {e}", dir.display()));
            }
        }
        bar.inc(1);
        bar.set_message(r.spec.name.clone());
        if bar.is_hidden() {
            println!("{}", morphwing::mission::report::summary_line(r));
        } else {
            bar.println(morphwing::mission::report::summary_line(r));
        }
    };
    let results = match &remote {
        None => morphwing::mission::run_many(&specs, threads, &progress),
        Some(opts) => specs
            .iter()
            .map(|s| {
                let r = morphwing::mission::remote::run_mission_remote(s, opts);
                progress(&r);
                r
            })
            .collect(),
    };
    bar.finish_and_clear();
    let total = wall.elapsed().as_secs_f64();
    // Each mission's own wall time (on a shared pool: with the other
    // missions running beside it).
    let mut with_time = Vec::new();
    let (mut failed, mut not_flown) = (0, 0);
    for r in results {
        let w = r.wall_s;
        if !r.passed() {
            failed += 1;
        }
        if !r.flown() {
            not_flown += 1;
        }
        with_time.push((r, w));
    }
    println!();
    println!("{}", morphwing::mission::report::TABLE_HEADER);
    for (r, _) in &with_time {
        println!("{}", morphwing::mission::report::summary_line(r));
    }
    // What was flown: a mission that stopped early counts its samples'
    // time, one that never flew none.
    let sim_s: f64 = with_time
        .iter()
        .map(|(r, _)| r.samples.last().map_or(0.0, |s| s.t))
        .sum();
    let errors = if not_flown > 0 {
        format!(" ({not_flown} never flew)")
    } else {
        String::new()
    };
    println!(
        "\n{} mission(s), {} passed, {failed} failed{errors}; {sim_s:.0} s simulated in {total:.2} s wall on {threads} thread(s); outputs in {}",
        with_time.len(),
        with_time.len() - failed,
        out.display()
    );
    if let Some(j) = junit {
        if let Some(parent) = j.parent() {
            std::fs::create_dir_all(parent).ok();
        }
        std::fs::write(j, morphwing::mission::report::junit_xml(&with_time))
            .with_context(|| format!("writing {}", j.display()))?;
    }
    let write_errors = write_errors.into_inner().unwrap_or_default();
    if !write_errors.is_empty() {
        bail!("{}", write_errors.join("\n"));
    }
    Ok(if failed > 0 { 1 } else { 0 })
}
