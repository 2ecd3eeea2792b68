//! aircraft (in progress)
