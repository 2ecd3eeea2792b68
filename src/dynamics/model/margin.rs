//! Longitudinal static stability (the static margin).

use super::*;

/// Longitudinal static stability of the aircraft at zero morph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticMargin {
    /// Neutral point, body x (from S), m.
    pub neutral_point_x: f64,
    /// Centre of mass, body x, m.
    pub cg_x: f64,
    /// Reference chord (wing chord), m.
    pub chord: f64,
    /// (x_cg − x_np)/c: positive is statically stable.
    pub margin: f64,
}

impl Model {
    /// Neutral point and static margin at airspeed `speed`, wings at zero
    /// morph, from the aerodynamic loads alone (central differences in α
    /// about α = 0, zero rates): the body-x position about which the
    /// pitching moment does not change with α.
    pub fn static_margin(&self, speed: f64) -> StaticMargin {
        self.static_margin_at(speed, 0.0, &Inputs::default())
    }

    /// The static margin about angle of attack `alpha` with the controls
    /// and morph `u` held (e.g. a trim's: [`crate::trim::Controls::inputs`]):
    /// the body-x position about which the pitching moment does not change
    /// with α there (level path, zero rates, central differences of ±1e-3
    /// rad). At a trim this is the margin the aircraft flies with, which
    /// the elevator and incidence of the trim change.
    pub fn static_margin_at(&self, speed: f64, alpha: f64, u: &Inputs) -> StaticMargin {
        let u = *u;
        let mut m = self.clone();
        m.switches = LoadSwitches {
            aero: true,
            gravity: false,
            thrust: false,
        };
        let cg = self.cg_b(&u);
        let da = 1e-3;
        let at = |a: f64| {
            let x = State::flight(speed, a, 0.0, 0.0, 0.0, Vector3::zeros()).to_vec();
            m.loads(&x, &u)
        };
        let (lp, lm) = (at(alpha + da), at(alpha - da));
        let dfx = (lp.force_b.x - lm.force_b.x) / (2.0 * da);
        let dfz = (lp.force_b.z - lm.force_b.z) / (2.0 * da);
        let dmy = (lp.moment_s_b.y - lm.moment_s_b.y) / (2.0 * da);
        // M_P = M_S − (z_P F_x − x_P F_z) with z_P = z_cg.
        let x_np = (cg.z * dfx - dmy) / dfz;
        let chord = self.aircraft.wing.chord;
        StaticMargin {
            neutral_point_x: x_np,
            cg_x: cg.x,
            chord,
            margin: (cg.x - x_np) / chord,
        }
    }
}
