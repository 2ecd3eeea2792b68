//! Typed names of the two-angle trim's controls ([`Control`]) and of what
//! bounds the trim space at a point ([`Limit`]: a control at its limit, or
//! the fold of the trim branch). One typed name for the trim solves, the
//! feedback's inputs, the guidance's clamp, the maps, the reports and the
//! vehicle's `MORPHWING_LIMIT` codes; [`Control::name`] and [`Limit::name`]
//! are the text every output (CSV, JSON, STATUSTEXT, the CLI) shows.

use serde::{Serialize, Serializer};

use super::MorphDof;

/// One of the six controls of the two-angle trim, in the order of its
/// control vector ([`super::Controls::values`]), of
/// [`super::two_angle_limits`] and of the feedback's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Control {
    /// Thrust, N.
    Thrust,
    /// Elevator, rad.
    Elevator,
    /// Rudder, rad.
    Rudder,
    /// Symmetric incidence, rad.
    IncidenceSym,
    /// Asymmetric (roll) incidence, rad.
    IncidenceAsym,
    /// The active wing's morph DOF (dihedral or sweep), rad.
    Morph,
}

impl Control {
    /// Every control, in the order of the control vector.
    pub const ALL: [Control; 6] = [
        Control::Thrust,
        Control::Elevator,
        Control::Rudder,
        Control::IncidenceSym,
        Control::IncidenceAsym,
        Control::Morph,
    ];

    /// The position of the control in the control vector.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The name outputs show (`morph` for the morph DOF).
    pub const fn name(self) -> &'static str {
        match self {
            Control::Thrust => "thrust",
            Control::Elevator => "elevator",
            Control::Rudder => "rudder",
            Control::IncidenceSym => "incidence_sym",
            Control::IncidenceAsym => "incidence_asym",
            Control::Morph => "morph",
        }
    }

    /// The names of [`Control::ALL`], in order.
    pub const NAMES: [&'static str; 6] = [
        Control::Thrust.name(),
        Control::Elevator.name(),
        Control::Rudder.name(),
        Control::IncidenceSym.name(),
        Control::IncidenceAsym.name(),
        Control::Morph.name(),
    ];

    /// The limit this control reaches at its stop (the morph control's
    /// limit is its DOF's).
    pub const fn limit(self, dof: MorphDof) -> Limit {
        match self {
            Control::Thrust => Limit::Thrust,
            Control::Elevator => Limit::Elevator,
            Control::Rudder => Limit::Rudder,
            Control::IncidenceSym => Limit::IncidenceSym,
            Control::IncidenceAsym => Limit::IncidenceAsym,
            Control::Morph => match dof {
                MorphDof::Dihedral => Limit::Dihedral,
                MorphDof::Sweep => Limit::Sweep,
            },
        }
    }
}

impl std::fmt::Display for Control {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Control {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// A limiting control, or the branch fold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Limit {
    /// Thrust at its bound.
    Thrust,
    /// Elevator at its stop.
    Elevator,
    /// Rudder at its stop.
    Rudder,
    /// Symmetric incidence at a wing's stop.
    IncidenceSym,
    /// Asymmetric (roll) incidence at a wing's stop.
    IncidenceAsym,
    /// The active wing's dihedral at its stop.
    Dihedral,
    /// The active wing's sweep at its stop.
    Sweep,
    /// No control is at a limit: the trim branch folds (a lifting surface's
    /// lift curve turns over where a tail surface stalls).
    Fold,
}

impl Limit {
    /// Every limit, in the order of the controls.
    pub const ALL: [Limit; 8] = [
        Limit::Thrust,
        Limit::Elevator,
        Limit::Rudder,
        Limit::IncidenceSym,
        Limit::IncidenceAsym,
        Limit::Dihedral,
        Limit::Sweep,
        Limit::Fold,
    ];

    /// The name outputs show (`branch_fold` for the fold).
    pub const fn name(self) -> &'static str {
        match self {
            Limit::Thrust => "thrust",
            Limit::Elevator => "elevator",
            Limit::Rudder => "rudder",
            Limit::IncidenceSym => "incidence_sym",
            Limit::IncidenceAsym => "incidence_asym",
            Limit::Dihedral => "dihedral",
            Limit::Sweep => "sweep",
            Limit::Fold => "branch_fold",
        }
    }

    /// The limit of a [`Limit::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|l| l.name() == s)
    }
}

impl std::fmt::Display for Limit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Limit {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_distinct_and_round_trip() {
        for l in Limit::ALL {
            assert_eq!(Limit::from_name(l.name()), Some(l));
            assert_eq!(l.to_string(), l.name());
            assert_eq!(
                serde_json::to_string(&l).unwrap_or_default(),
                format!("\"{}\"", l.name())
            );
        }
        assert_eq!(Limit::from_name("other"), None);
    }

    #[test]
    fn controls_are_in_vector_order_and_name_their_limits() {
        for (i, c) in Control::ALL.into_iter().enumerate() {
            assert_eq!(c.index(), i);
            assert_eq!(Control::NAMES[i], c.name());
            assert_eq!(c.to_string(), c.name());
        }
        // Every control but the morph one is named as its limit.
        for c in &Control::ALL[..5] {
            for dof in [MorphDof::Dihedral, MorphDof::Sweep] {
                assert_eq!(c.limit(dof).name(), c.name());
            }
        }
        assert_eq!(Control::Morph.limit(MorphDof::Dihedral), Limit::Dihedral);
        assert_eq!(Control::Morph.limit(MorphDof::Sweep), Limit::Sweep);
    }
}
