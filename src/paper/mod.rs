//! The paper's study (placeholder until the study lands).

use std::path::PathBuf;

use clap::Args;

use crate::error::{CliError, CliResult};

/// Flags of `rhoplan paper`.
#[derive(Debug, Args)]
pub struct PaperArgs {
    /// Output folder.
    #[arg(long, default_value = "results/paper")]
    pub out: PathBuf,
}

/// Flags of `rhoplan merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Shard folders.
    pub dirs: Vec<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// `rhoplan paper`.
pub fn paper(_args: PaperArgs) -> CliResult {
    Err(CliError::failure(anyhow::anyhow!(
        "the study is not built yet"
    )))
}

/// `rhoplan merge`.
pub fn merge(_args: MergeArgs) -> CliResult {
    Err(CliError::failure(anyhow::anyhow!(
        "the study is not built yet"
    )))
}
