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

pub(crate) fn morph_config(
    gamma: f64,
    constraint: Option<SideArg>,
    morph: Option<DofArg>,
) -> MorphConfig {
    MorphConfig {
        gamma,
        side: constraint.unwrap_or(SideArg::Inboard).into(),
        dof: match morph.unwrap_or(DofArg::Dihedral) {
            DofArg::Dihedral => MorphDof::Dihedral,
            DofArg::Sweep => MorphDof::Sweep,
        },
    }
}

/// The morph-configuration options as given (for a command line to paste).
pub(crate) fn config_args(
    gamma: f64,
    constraint: Option<SideArg>,
    morph: Option<DofArg>,
) -> String {
    let mut s = String::new();
    if gamma != 0.0 {
        s += &format!(" --gamma {gamma}");
    }
    if let Some(c) = constraint {
        if let Some(v) = c.to_possible_value() {
            s += &format!(" --constraint {}", v.get_name());
        }
    }
    if let Some(m) = morph {
        if let Some(v) = m.to_possible_value() {
            s += &format!(" --morph {}", v.get_name());
        }
    }
    s
}

/// [`edge_lines`] on stderr, with the morph options as given.
pub(crate) fn eprint_edge(
    command: &str,
    edge: &TrimTarget,
    limiting: Limit,
    gamma: f64,
    constraint: Option<SideArg>,
    morph: Option<DofArg>,
) {
    for l in edge_lines(
        command,
        edge,
        limiting,
        &config_args(gamma, constraint, morph),
    ) {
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
