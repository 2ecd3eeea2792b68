//! The holding map with a failed morph channel (`trim-space --hold …
//! --hold-stuck-morph T`): every point is flown with the active wing's
//! dihedral stuck at `T`, and judged held, clamped at the reduced edge with
//! the reason, or neither.

use morphwing::aircraft::Aircraft;
use morphwing::dynamics::Model;
use morphwing::mission::hold_map::{hold_map, HoldSettings};
use morphwing::trim::space::{map_trim_space, GridSpec, MapSettings};
use morphwing::trim::{ConstraintSide, MorphConfig, MorphDof};

/// Near level flight (α 0…0.1, β ±0.1 at Γ 0.3 inboard, 25 m/s) a stuck
/// active-wing dihedral is reconfigured around and every point is held
/// within 1° with no departure; and the fault was flown (the errors differ
/// from the healthy map's).
#[test]
fn a_stuck_active_wing_dihedral_is_held_near_level_flight() {
    let model = Model::new(&Aircraft::default()).unwrap();
    let config = MorphConfig {
        gamma: 0.3,
        side: ConstraintSide::Inboard,
        dof: MorphDof::Dihedral,
    };
    let spec = GridSpec::uniform((0.0, 0.1), 3, (-0.1, 0.1), 3, 25.0, config);
    let map = map_trim_space(&model, &spec, &MapSettings::default(), &|_, _| {}).unwrap();
    let mut healthy = HoldSettings::new(20.0);
    healthy.angle_tol = 1f64.to_radians();
    let mut failed = healthy.clone();
    failed.stuck_morph_at = Some(5.0);
    let h = hold_map(&map, &healthy, &|_, _| {}).unwrap();
    let f = hold_map(&map, &failed, &|_, _| {}).unwrap();
    assert_eq!(f.flown, 9);
    assert_eq!(f.departures, 0);
    assert_eq!(f.stuck_morph_at, Some(5.0));
    for c in &f.cells {
        assert!(c.held, "({}, {}) not held: {c:?}", c.alpha, c.beta);
    }
    // The sideslip points fly a different (reconfigured) flight.
    let moved = h
        .cells
        .iter()
        .zip(&f.cells)
        .filter(|(a, b)| a.beta != 0.0 && a.alpha_err_max != b.alpha_err_max)
        .count();
    assert!(moved >= 4, "{moved} of 6 sideslip points changed");
}
