//! Section aerodynamics: full-range (±180°) airfoil tables and a plain
//! trailing-edge flap (elevator, rudder) model.
//!
//! * [`SectionTable`] — quasi-steady `cl, cd, cm` of a 2-D section at any
//!   angle of attack, piecewise linear on one merged breakpoint grid, O(1)
//!   lookup ([`section`]).
//! * [`FlapModel`] — a plain flap of chord ratio E = cf/c on top of a
//!   section table: thin-airfoil effectiveness with a large-deflection
//!   fall-off in attached flow, a bent flat plate in separated flow, a
//!   leading-edge flap in reversed flow, blended continuously ([`flap`]).
//!
//! # Conventions
//! Alpha in radians from the (undeflected) chord line, positive when the
//! flow meets the section from its `normal` side (see the aircraft file).
//! `cl` ⟂ free stream, `cd` ∥ free stream, `cm` about the quarter chord,
//! positive nose-up, all on the full chord. Flap `delta > 0` moves the
//! trailing edge towards the positive-alpha normal side (trailing edge down
//! on an elevator), increasing cl.
//!
//! # Validity
//! Quasi-steady (no dynamic stall, no hysteresis, no unsteady flap terms);
//! 2-D section data without 3-D corrections. The default NACA 0012 table
//! (the substitute for the UAV's ST50 section) uses Sheldahl–Klimas
//! synthesized cl/cd at Re 360k, which stall abruptly at 11–12° (low-Re
//! synthesis, no hysteresis), and a cm that above 25° comes from NACA
//! TN 3361 at Re 1.8 × 10⁶ (seven times the UAV's Re ≈ 2.5 × 10⁵),
//! corrected for a digitization offset. Details and caveats are in the
//! [`section`] and [`flap`] documentation and in `src/aero/data/README.md`.
//!
//! # Sources
//! * Sheldahl, R. E. & Klimas, P. C., SAND80-2114, Sandia, 1981.
//! * Critzos, C. C., Heyson, H. H. & Boswinkle, R. W., NACA TN 3361, 1955.
//! * L. Lazauskas' tabulation of the SAND80-2114 NACA 0012 cm.
//! * Glauert thin-airfoil flap theory (Houghton & Carpenter Eq. 4.52;
//!   Schlichting & Truckenbrodt Eq. 12.7); USAF DATCOM §6.1.1.1 trend for
//!   the large-deflection effectiveness; Selig, AIAA 2010-7635, for the
//!   full-envelope approach.

mod csv;
mod error;
pub mod fastmath;
pub mod flap;
pub mod fused;
pub mod section;

pub use error::AeroError;
pub use fastmath::atan2_odd;
pub use flap::{FlapAt, FlapConfig, FlapModel};
pub use fused::{AttachedWindow, FusedAt, FusedFlapTable, XfoilPoint, XfoilPolars};
pub use section::{
    wrap_pi, Breakpoint, Column, SectionCoeffs, SectionColumns, SectionTable, SheldahlKlimasRe,
    TABLE_NAMES,
};

/// Tiny deterministic generator for the random-angle tests.
#[cfg(test)]
pub(crate) mod test_rng {
    /// A 64-bit linear congruential generator (Knuth's MMIX constants).
    pub(crate) struct Lcg(pub(crate) u64);

    impl Lcg {
        /// The next value, uniform in [0, 1) with 53 bits.
        pub(crate) fn next_f64(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }
}
