//! `rhoplan validate`: check a trace on its own.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use clap::Args;
use rhoplan::trace::Trace;
use rhoplan::validation::validate as check;

use crate::error::{CliError, CliResult};
use crate::files::read_text;

/// Flags of `rhoplan validate`.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// The trace file (JSON, format rhoplan-trace).
    pub trace: PathBuf,
}

/// Read and parse a trace file; malformed JSON is an input error naming line and column.
pub fn read_trace(path: &Path) -> CliResult<Trace> {
    let text = read_text(path)?;
    serde_json::from_str(&text).map_err(|e| {
        CliError::input(anyhow!(
            "{}:{}:{}: not a valid trace: {e}",
            path.display(),
            e.line(),
            e.column()
        ))
    })
}

/// Run `rhoplan validate`: exit 0 when valid, 1 with the violations listed when not.
pub fn validate(args: ValidateArgs) -> CliResult {
    let trace = read_trace(&args.trace)?;
    let report = check(&trace);
    if report.is_valid() {
        println!("{}: {report}", args.trace.display());
        Ok(())
    } else {
        Err(CliError::failure(anyhow!(
            "{}: invalid trace\n{report}",
            args.trace.display()
        )))
    }
}
