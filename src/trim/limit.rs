//! What bounds the trim space at a point: a control at its limit, or the
//! fold of the trim branch. One typed name for the trim solves, the
//! guidance's clamp, the maps, the reports and the vehicle's
//! `MORPHWING_LIMIT` codes; [`Limit::name`] is the text every output
//! (CSV, JSON, STATUSTEXT, the CLI) shows.

use serde::{Serialize, Serializer};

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
}
