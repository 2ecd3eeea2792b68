//! Errors of the aerodynamic-data layer.

/// Everything that can go wrong when section data are read, assembled or
/// looked up by name. No constructor in [`crate::aero`] panics on bad input
/// text; it returns one of these.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AeroError {
    /// A line of a CSV table could not be used.
    #[error("section table `{table}`, line {line}: {problem}")]
    Csv {
        /// Name given to the table by the caller.
        table: String,
        /// 1-based line number in the text (the header is line 1).
        line: usize,
        /// What is wrong with the line.
        problem: String,
    },
    /// The table as a whole is unusable (a column too short, not covering
    /// the required range, not periodic, not odd where it must be, ...).
    #[error("section table `{table}`: {problem}")]
    Table {
        /// Name of the table.
        table: String,
        /// What is wrong.
        problem: String,
    },
    /// [`crate::aero::SectionTable::by_name`] was asked for a table it does
    /// not know.
    #[error("unknown section table `{name}` (known: {known})")]
    UnknownTable {
        /// The requested name.
        name: String,
        /// Comma-separated list of the known names.
        known: String,
    },
    /// A flap configuration is out of range.
    #[error("flap configuration: {problem}")]
    Flap {
        /// What is wrong.
        problem: String,
    },
}
