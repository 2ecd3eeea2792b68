//! aero (in progress)
