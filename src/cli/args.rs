//! Argument types and helpers the subcommands share: the constraint side, the morph DOF, the morph configuration, the trim-space edge messages.

use crate::*;

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub(crate) enum SideArg {
    Inboard,
    Outboard,
    /// The left wing always (e.g. its dihedral failed at Γ).
    Left,
    /// The right wing always.
    Right,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub(crate) enum DofArg {
    Dihedral,
    Sweep,
}

impl From<SideArg> for ConstraintSide {
    fn from(s: SideArg) -> Self {
        match s {
            SideArg::Inboard => ConstraintSide::Inboard,
            SideArg::Outboard => ConstraintSide::Outboard,
            SideArg::Left => ConstraintSide::Left,
            SideArg::Right => ConstraintSide::Right,
        }
    }
}

impl From<DofArg> for MorphDof {
    fn from(d: DofArg) -> Self {
        match d {
            DofArg::Dihedral => MorphDof::Dihedral,
            DofArg::Sweep => MorphDof::Sweep,
        }
    }
}

/// A robust (cold) trim solve: natural continuation from level flight to the
/// target, so the physically meaningful branch is found.
pub(crate) fn solve_point(
    model: &Model,
    target: &TrimTarget,
    config: &MorphConfig,
    two_angle: bool,
) -> Result<trim::TrimPoint, TrimError> {
    let cs = trim::cold::ColdSettings::default();
    if two_angle {
        trim::cold::solve_cold(model, target, config, &cs)
    } else {
        trim::cold::solve_cold_pitch_plane(model, target.speed, target.alpha, config.gamma, &cs)
    }
}

/// The trim target's options (`trim`, `stability`, `serve`, `sim`).
#[derive(Args, Clone, Copy)]
pub(crate) struct TargetArgs {
    /// Airspeed U, m/s (`serve`, `sim`: the initial trim's).
    #[arg(long, default_value_t = 25.0, allow_hyphen_values = true)]
    pub(crate) speed: f64,
    /// Angle of attack α to the flight path, rad (`serve`: also HOLD's).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub(crate) alpha: f64,
    /// Sideslip β, rad (`trim`, `sim`: non-zero, or any of --roll,
    /// --constraint, --morph, selects the two-angle set; `serve`: HOLD
    /// returns to zero).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub(crate) beta: f64,
    /// Bank, rad: a non-zero roll is the coordinated level turn at that bank
    /// (turn rate g·tan φ / U, positive turns right; `serve`: HOLD returns
    /// to wings level; `sim`: trimmed so too, unless --no-trim).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub(crate) roll: f64,
}

impl TargetArgs {
    /// The trim target.
    pub(crate) fn target(&self) -> TrimTarget {
        TrimTarget {
            speed: self.speed,
            alpha: self.alpha,
            beta: self.beta,
            roll: self.roll,
        }
    }
}

/// The morph configuration's options (`trim`, `stability`, `serve`,
/// `trim-space`, `sim`).
#[derive(Args, Clone, Copy)]
pub(crate) struct MorphArgs {
    /// Dihedral constraint Γ, rad.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub(crate) gamma: f64,
    /// Which wing is held at Γ (default inboard).
    #[arg(long, value_enum)]
    pub(crate) constraint: Option<SideArg>,
    /// Single-wing morph DOF (default dihedral).
    #[arg(long, value_enum)]
    pub(crate) morph: Option<DofArg>,
}

impl MorphArgs {
    /// The morph configuration (inboard and dihedral unless given); a Γ
    /// that is not a dihedral angle within the aircraft's limits
    /// (`wing.limits.dihedral`) is refused, named.
    pub(crate) fn config(&self, ac: &Aircraft) -> anyhow::Result<MorphConfig> {
        check_gamma("--gamma", self.gamma, ac)?;
        Ok(MorphConfig {
            gamma: self.gamma,
            side: self.constraint.unwrap_or(SideArg::Inboard).into(),
            dof: self.morph.unwrap_or(DofArg::Dihedral).into(),
            held_sweep: 0.0,
            held: Default::default(),
        })
    }

    /// A constraint side or a morph DOF was named (selects the two-angle
    /// set in `trim` and `stability`).
    pub(crate) fn named(&self) -> bool {
        self.constraint.is_some() || self.morph.is_some()
    }

    /// The options as given (for a command line to paste).
    pub(crate) fn args(&self) -> String {
        let mut s = String::new();
        if self.gamma != 0.0 {
            s += &format!(" --gamma {}", self.gamma);
        }
        if let Some(v) = self.constraint.and_then(|c| c.to_possible_value()) {
            s += &format!(" --constraint {}", v.get_name());
        }
        if let Some(v) = self.morph.and_then(|m| m.to_possible_value()) {
            s += &format!(" --morph {}", v.get_name());
        }
        s
    }
}

/// `v` for text output at `decimals` decimals: 0 where it rounds to zero,
/// so that no "-0.000" is printed.
pub(crate) fn z(v: f64, decimals: i32) -> f64 {
    if (v * 10f64.powi(decimals)).round() == 0.0 {
        0.0
    } else {
        v
    }
}

/// A dihedral constraint Γ (`flag`'s value), checked: a finite dihedral
/// angle within the aircraft's limits (`wing.limits.dihedral`).
pub(crate) fn check_gamma(flag: &str, gamma: f64, ac: &Aircraft) -> anyhow::Result<()> {
    if !gamma.is_finite() {
        anyhow::bail!("{flag} must be a finite number (rad), got {gamma}");
    }
    let [lo, hi] = ac.wing.limits.dihedral;
    if !(lo..=hi).contains(&gamma) {
        anyhow::bail!(
            "{flag} must be a dihedral angle within the aircraft's limits [{lo}, {hi}] rad (wing.limits.dihedral), got {gamma}"
        );
    }
    Ok(())
}

/// [`edge_lines`] on stderr, with the options that change the answer as
/// given (`opts`: the aircraft, the profile, the morph configuration).
pub(crate) fn eprint_edge(command: &str, edge: &TrimTarget, limiting: Limit, opts: &str) {
    for l in edge_lines(command, edge, limiting, opts) {
        eprintln!("{l}");
    }
}

/// Where the trim space ends on the way from level flight to a target
/// (`edge`, the last trim with the control at its limit or the fold), and
/// the command (`trim` or `stability`) at a point just inside it.
pub(crate) fn edge_lines(
    command: &str,
    edge: &TrimTarget,
    limiting: Limit,
    config: &str,
) -> Vec<String> {
    let t = edge;
    // 0.003 rad back towards level flight, printed to 3 decimals: inside
    // the edge.
    let d = (t.alpha.powi(2) + t.beta.powi(2) + t.roll.powi(2)).sqrt();
    let k = ((d - 0.003) / d.max(1e-9)).max(0.0);
    let opt = |name: &str, v: f64| {
        if v != 0.0 {
            format!(" --{name} {:.3}", k * v)
        } else {
            String::new()
        }
    };
    vec![
        format!(
            "  the trim space ends on the way from level flight at α {:.4} rad ({:.2}°), β {:.4} rad ({:.2}°), roll {:.4} rad: {}",
            t.alpha,
            t.alpha.to_degrees(),
            t.beta,
            t.beta.to_degrees(),
            t.roll,
            edge_reason(limiting)
        ),
        format!(
            "  nearest trim on that way: morphwing {command} --speed {}{}{}{}{config}",
            t.speed,
            opt("alpha", t.alpha),
            opt("beta", t.beta),
            opt("roll", t.roll),
        ),
    ]
}

/// Why the trim space ends where [`morphwing::guidance::edge_towards`]
/// stopped.
pub(crate) fn edge_reason(limiting: Limit) -> String {
    if limiting == Limit::Fold {
        "the trim branch folds (no control is at a limit: a lifting surface's \
         lift curve turns over where a tail surface stalls, README \"The paper, side by side\")"
            .to_string()
    } else {
        format!("{limiting} at its limit")
    }
}
