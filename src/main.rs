//! The `morphwing` command line: parse, call the library, print.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use morphwing::aircraft::Aircraft;
use morphwing::dynamics::{Inputs, Model, State, WingMorph, OMEGA, POS};
use morphwing::mission::MissionSpec;
use morphwing::plot::{self, Panel, Series};
use morphwing::sim::{self, Integrator, Schedule, SimSettings};
use morphwing::trim::{self, ConstraintSide, Limit, MorphConfig, MorphDof, TrimError, TrimTarget};
use nalgebra::Vector3;

mod cli;
use cli::*;

#[derive(Parser)]
#[command(
    name = "morphwing",
    version,
    about = "Morphing-wing UAV flight model, trim-space analysis and SITL vehicle",
    after_help = EX_TOP
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Args, Clone)]
struct AircraftArg {
    /// Aircraft definition (TOML); default: the built-in Pons & Cirak UAV.
    #[arg(long, value_name = "FILE", global = true)]
    aircraft: Option<PathBuf>,
    /// Aerodynamic modelling choices, overriding the aircraft file's
    /// `aero_profile`: physical (the default: standard section moments,
    /// plain-flap model, axial body drag) or paper (Pons & Cirak as written:
    /// Eq. 3's halved moment, deflection shifts the whole section curve,
    /// fuselage cross-section drag only) or fused (XFOIL data fusion:
    /// fused flapped-section tables, XFOIL wing cm, streamlined body drag).
    #[arg(long, value_name = "PROFILE", global = true)]
    aero_profile: Option<morphwing::aircraft::AeroProfile>,
}

impl AircraftArg {
    /// The options as given (for a command line to paste).
    fn args(&self) -> String {
        let mut s = String::new();
        if let Some(p) = &self.aircraft {
            s += &format!(" --aircraft {}", shell_word(&p.display().to_string()));
        }
        if let Some(p) = self.aero_profile {
            s += &format!(" --aero-profile {}", p.name());
        }
        s
    }

    fn load(&self) -> Result<Aircraft> {
        let mut ac = match &self.aircraft {
            Some(p) => Aircraft::from_file(p)?,
            None => Aircraft::default(),
        };
        if let Some(p) = self.aero_profile {
            ac.aero_profile = p;
        }
        Ok(ac)
    }
}

/// `w` as one word of a POSIX shell command line: as it is when it is
/// made of safe characters, else in single quotes.
fn shell_word(w: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_./,:=+@%".contains(c);
    if !w.is_empty() && w.chars().all(safe) {
        w.to_string()
    } else {
        format!("'{}'", w.replace('\'', "'\\''"))
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Print or export the aircraft definition with its mass properties
    #[command(after_help = EX_AIRCRAFT, subcommand, verbatim_doc_comment)]
    Aircraft(AircraftCmd),
    /// Open-loop simulation to a CSV time series, a summary and a plot
    #[command(after_help = EX_SIM, verbatim_doc_comment)]
    Sim(Box<SimArgs>),
    /// Solve one trim point (pitch-plane, two-angle, coordinated turn)
    #[command(after_help = EX_TRIM, verbatim_doc_comment)]
    Trim(TrimArgs),
    /// Map the trim space over an (α, β) grid; holding maps with --hold.
    ///
    /// Natural continuation over an (α, β) grid (and
    /// the pitch plane over α): CSV of every point, extents, plots like
    /// Figs. 4–5; `--stability` adds the Dutch-roll damping map (Fig. 7A),
    /// `--deviation` the δψ, δφ maps of Eq. 7.
    #[command(after_help = EX_TRIM_SPACE, verbatim_doc_comment)]
    TrimSpace(Box<TrimSpaceArgs>),
    /// Dryden turbulence against its model spectra (MIL-F-8785C)
    ///
    /// Generates a record of the six components at a fixed airspeed and
    /// height with the flight's own filters, estimates their spectra (Welch,
    /// Hann, half overlap) and compares them with the model per octave band:
    /// psd.csv, psd.svg (estimate and model, log-log), bands.csv, check.json.
    #[command(after_help = EX_TURBULENCE, verbatim_doc_comment)]
    Turbulence(TurbulenceArgs),
    /// Linear stability at a trim point (modes, Eq. 7; the LQR with --lqr).
    ///
    /// Linearize the full nonlinear model at a trim point: eigenvalues, modes
    /// (short period, phugoid, Dutch roll, roll subsidence, spiral) and the
    /// yaw-perturbation metrics of Eq. 7.
    #[command(after_help = EX_STABILITY, verbatim_doc_comment)]
    Stability(Box<StabilityArgs>),
    /// The aero profiles side by side, against the paper's numbers.
    ///
    /// For each aero profile: the trim space connected to level flight at
    /// each airspeed and Γ (inboard, dihedral; α at β = 0, max |β|, area,
    /// what bounds the edge, the area's change with speed), the static
    /// margin at the level trims, the Dutch roll at the level trims, and the
    /// paper's maneuvers flown as written and closed loop; each beside the
    /// paper's figure. Writes profiles.md (the table it prints),
    /// profiles.csv, profiles.json and trim_space_outlines.svg.
    #[command(after_help = EX_PROFILES, verbatim_doc_comment)]
    Profiles(Box<ProfilesArgs>),
    /// Run mission specs (maneuvers as tests) or list them
    #[command(after_help = EX_MISSION, subcommand, verbatim_doc_comment)]
    Mission(MissionCmd),
    /// The MAVLink 2 SITL vehicle on UDP (PX4-flavoured).
    ///
    /// A PX4-flavoured MAVLink 2 autopilot on UDP,
    /// trimmed in level flight, whose onboard QNPAS guidance flies attitude
    /// targets (SET_ATTITUDE_TARGET in OFFBOARD) by wing morphing.
    ///
    /// Links as PX4 SITL: sends to 127.0.0.1:14550 (ground stations) and
    /// 127.0.0.1:14540 (API scripts), answers whoever talks to it.
    #[command(after_help = EX_SERVE, verbatim_doc_comment)]
    Serve(Box<ServeArgs>),
    /// Print or write the MAVLink dialect (morphwing.xml).
    ///
    /// The dialect (morphwing.xml, including
    /// common.xml) for clients that generate their own bindings.
    #[command(after_help = EX_DIALECT, verbatim_doc_comment)]
    Dialect {
        /// Omit the <include> of common.xml (one self-contained file).
        #[arg(long)]
        standalone: bool,
        /// Write the dialect and its includes into this folder instead.
        #[arg(long, value_name = "DIR")]
        write: Option<PathBuf>,
    },
}

/// Restore the default SIGPIPE action so that `morphwing … | head` ends
/// quietly, as command-line tools do, instead of panicking on a closed pipe.
#[cfg(unix)]
fn reset_sigpipe() {
    unsafe extern "C" {
        fn signal(signum: i32, handler: usize) -> usize;
    }
    const SIGPIPE: i32 = 13;
    const SIG_DFL: usize = 0;
    // SAFETY: installing the default disposition for SIGPIPE at start-up,
    // before any other thread exists, is the documented use of signal(2).
    unsafe {
        signal(SIGPIPE, SIG_DFL);
    }
}

#[cfg(not(unix))]
fn reset_sigpipe() {}

fn main() {
    reset_sigpipe();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let code = match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            2
        }
    };
    std::process::exit(code);
}

fn run(cli: Cli) -> Result<i32> {
    match cli.cmd {
        Cmd::Aircraft(AircraftCmd::Show {
            aircraft,
            write,
            speed,
            sections,
        }) => {
            let ac = aircraft.load()?;
            let code = aircraft_show(&ac, write.as_deref(), speed)?;
            if let Some(dir) = sections {
                write_sections(&ac, &dir)?;
            }
            Ok(code)
        }
        Cmd::Sim(a) => run_sim(*a),
        Cmd::Trim(a) => run_trim(a),
        Cmd::Stability(a) => run_stability(*a),
        Cmd::TrimSpace(a) => run_trim_space(*a),
        Cmd::Turbulence(a) => run_turbulence(a),
        Cmd::Profiles(a) => run_profiles(*a),
        Cmd::Mission(MissionCmd::Run {
            specs,
            out,
            junit,
            tag,
            jobs,
            via,
            via_timeout,
            feedback,
            aero_profile,
            stall_protect,
            spread_design,
            gust_feedforward,
        }) => {
            let remote = match via {
                Some(v) => {
                    if !(via_timeout.is_finite() && via_timeout > 0.0) {
                        bail!("--via-timeout {via_timeout}: must be a positive number of seconds");
                    }
                    Some(morphwing::mission::remote::RemoteOptions {
                        via: morphwing::mission::remote::Via::parse(&v)
                            .map_err(anyhow::Error::msg)?,
                        bin: std::env::current_exe().context("locating the morphwing binary")?,
                        timeout: std::time::Duration::from_secs_f64(via_timeout),
                    })
                }
                None => None,
            };
            let feedback = feedback.map(|f| match f.as_str() {
                "lqr" => morphwing::mission::spec::FeedbackMode::Lqr,
                _ => morphwing::mission::spec::FeedbackMode::None,
            });
            mission_run(
                &specs,
                &out,
                junit.as_deref(),
                tag.as_deref(),
                jobs,
                remote,
                SpecOverrides {
                    feedback,
                    aero_profile,
                    stall_protect,
                    spread_design,
                    gust_feedforward,
                },
            )
        }
        Cmd::Mission(MissionCmd::List { specs, tag }) => mission_list(&specs, tag.as_deref()),
        Cmd::Serve(a) => run_serve(*a),
        Cmd::Dialect { standalone, write } => {
            use morphwing::sitl::dialect;
            match write {
                Some(dir) => {
                    let p = dialect::write_to(&dir)
                        .with_context(|| format!("writing the dialect to {}", dir.display()))?;
                    eprintln!("wrote {} and its includes", p.display());
                }
                None if standalone => print!("{}", dialect::standalone_xml()),
                None => print!("{}", dialect::MORPHWING_XML),
            }
            Ok(0)
        }
    }
}
