//! Missions: maneuvers as automated tests. Spec files in, judged results,
//! reports and plots out.
//!
//! - [`spec`]: the TOML format, validated into core types;
//! - [`run`]: the headless runner (guidance → actuators → nonlinear model);
//! - [`spectra`]: the unsteadiness analysis of §6.2;
//! - [`report`]: summary lines, JSON, CSV, SVG plots, JUnit XML;
//! - [`hold_map`]: a hold flown at every point of a trim-space map.

pub mod hold_map;
pub mod remote;
pub mod report;
pub mod run;
pub mod spec;
pub mod spectra;

pub use run::{run_many, run_mission, MissionResult};
pub use spec::{collect_spec_files, MissionSpec, SpecError};
