//! dynamics (in progress)
