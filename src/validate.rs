//! `rhoplan validate`: check a trace on its own.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use clap::Args;
use rhoplan::trace::{Trace, FORMAT, VERSION};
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
    // Another format or version is not a trace this build can judge: an input error.
    if trace.format != FORMAT {
        return Err(CliError::input(anyhow!(
            "{}: not a rhoplan trace: format {:?}, expected {FORMAT:?}",
            args.trace.display(),
            trace.format
        )));
    }
    if trace.version != VERSION {
        return Err(CliError::input(anyhow!(
            "{}: trace version {} is not supported (this build reads version {VERSION})",
            args.trace.display(),
            trace.version
        )));
    }
    let report = check(&trace);
    if report.is_valid() {
        outln!("{}: {report}", args.trace.display())?;
        Ok(())
    } else {
        Err(CliError::failure(anyhow!(
            "{}: invalid trace\n{report}",
            args.trace.display()
        )))
    }
}
