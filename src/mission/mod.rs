//! Missions: maneuvers as automated tests. Spec files in, judged results,
//! reports and plots out.
//!
//! - [`spec`]: the TOML format, validated into core types;
//! - [`run`]: the headless runner (guidance → actuators → nonlinear model);
//! - [`spectra`]: the unsteadiness analysis of §6.2;
//! - [`report`]: summary lines, JSON, CSV, SVG plots, JUnit XML.

pub mod remote;
pub mod report;
pub mod run;
pub mod spec;
pub mod spectra;

pub use run::{run_many, run_mission, MissionResult};
pub use spec::{collect_spec_files, MissionSpec, SpecError};
