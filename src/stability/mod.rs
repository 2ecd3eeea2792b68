//! Linearization and modes (in progress).
