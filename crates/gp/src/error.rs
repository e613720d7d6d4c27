//! The one error type of the crate.

/// Everything that can go wrong building or updating a GP.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GpError {
    /// A hyperparameter is out of range.
    #[error("GP hyperparameter {field} must be {what}, got {value}")]
    BadHyperparameter {
        /// Its name.
        field: &'static str,
        /// What is accepted.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// Slices that must have one entry per measurement (or query) differ in length.
    #[error("{what}: {left} vs {right} entries")]
    LengthMismatch {
        /// Which slices.
        what: &'static str,
        /// Length of the first.
        left: usize,
        /// Length of the second.
        right: usize,
    },
    /// A position or value is not finite.
    #[error("measurement {index}: {what} is {value}; positions and values must be finite")]
    NonFinite {
        /// Index within the batch.
        index: usize,
        /// Which part.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// More measurements than one exact GP holds ([`crate::MAX_MEASUREMENTS`]).
    #[error("{n} measurements in one GP, more than the {max} an exact GP holds (its factor is 8·n² bytes)")]
    TooLarge {
        /// Measurements it would hold.
        n: usize,
        /// The limit.
        max: usize,
    },
    /// A point is not a cell centre of the lattice asked for.
    #[error("{value} is not a cell centre (i + 1/2)·{spacing} of the lattice")]
    NotOnLattice {
        /// The coordinate.
        value: f64,
        /// The lattice spacing.
        spacing: f64,
    },
    /// `K + σ_ε² I` could not be factorised even with the largest jitter.
    #[error(
        "the kernel matrix is not positive definite even with jitter {jitter:e} on the diagonal; \
         check for a zero noise std or extreme length scales"
    )]
    NotPositiveDefinite {
        /// The largest jitter tried.
        jitter: f64,
    },
}
