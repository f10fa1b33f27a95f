//! The command's errors: an error chain and the exit code it ends with.
//!
//! Exit codes: 0 success; 1 a failure that is not the user's input (a write that failed, an
//! invalid trace found by `validate`); 2 a usage or input error (bad flag, malformed file,
//! impossible setting). The command never ends in a panic on bad input.

use std::fmt;

/// An error and its exit code.
#[derive(Debug)]
pub struct CliError {
    /// The exit code: 1 failure, 2 usage or input error.
    pub code: u8,
    /// The cause chain.
    pub error: anyhow::Error,
}

impl CliError {
    /// A usage or input error (exit 2).
    pub fn input(error: impl Into<anyhow::Error>) -> Self {
        Self {
            code: 2,
            error: error.into(),
        }
    }

    /// Any other failure (exit 1).
    pub fn failure(error: impl Into<anyhow::Error>) -> Self {
        Self {
            code: 1,
            error: error.into(),
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // The whole cause chain, outermost first.
        write!(f, "{:#}", self.error)
    }
}

/// Shorthand for command results.
pub type CliResult<T = ()> = Result<T, CliError>;
