//! Frames, morph kinematics and the exact multibody equations of motion:
//! one pure right-hand side ([`Model::rhs`]).
//!
//! Nothing here does I/O or reads a clock; `t` is never stored — the
//! prescribed inputs at time t are passed in as [`Inputs`].

pub mod frames;
pub mod kinematics;
pub mod model;

pub use kinematics::{
    hinge_b, wing_kinematics, wing_rotation, Side, WingKinematics, WingMorph, DIHEDRAL, INCIDENCE,
    SWEEP,
};
pub use model::{
    normalize_quat, AirMotion, FlightSnapshot, Inputs, LoadSwitches, Loads, Model, ModelRef, State,
    StateVec, StaticMargin, StationFlow, StationSink, FLIGHT_ERROR_BLOCKS, N_STATES, OMEGA, POS,
    QUAT, RATE_REFERENCE_LENGTH, VEL,
};
