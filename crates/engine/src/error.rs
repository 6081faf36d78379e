//! The engine's one error type: no Python in it; the bindings map each variant
//! to its own exception class.

use std::fmt;

/// Everything the engine can refuse or fail at.
#[derive(Debug, Clone, PartialEq)]
pub enum EngineError {
    /// An argument is malformed: wrong length, not finite, out of range.
    InvalidArgument {
        /// The name of the argument as the caller knows it (e.g. `softening`).
        argument: &'static str,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// The integration broke down: some particles went non-finite.
    NumericalBreakdown {
        /// Which particles, where, and since when.
        report: String,
    },
}

impl fmt::Display for EngineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EngineError::InvalidArgument { argument, reason } => write!(f, "{argument}: {reason}"),
            EngineError::NumericalBreakdown { report } => write!(f, "{report}"),
        }
    }
}

impl std::error::Error for EngineError {}

/// Result with the engine's error.
pub type Result<T> = std::result::Result<T, EngineError>;

/// Returns `EngineError::InvalidArgument` from the enclosing function unless `cond` holds.
#[macro_export]
macro_rules! ensure_argument {
    ($cond:expr, $argument:expr, $($reason:tt)+) => {
        if !$cond {
            return Err($crate::error::EngineError::InvalidArgument {
                argument: $argument,
                reason: format!($($reason)+),
            });
        }
    };
}
