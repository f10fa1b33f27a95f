//! The map display (placeholder until the display lands).

use std::path::{Path, PathBuf};

use clap::Args;
use rhoplan::trace::Trace;

use crate::error::{CliError, CliResult};

/// Flags of `rhoplan render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The trace to draw.
    pub trace: PathBuf,
    /// Output file: .png, .svg or .gif.
    #[arg(long)]
    pub out: PathBuf,
}

/// Flags of `rhoplan view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// The trace to replay.
    pub trace: PathBuf,
    /// Output HTML file.
    #[arg(long)]
    pub out: PathBuf,
}

/// Flags of `rhoplan export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The trace to export.
    pub trace: PathBuf,
    /// Output file.
    #[arg(long)]
    pub out: PathBuf,
}

fn missing() -> CliError {
    CliError::failure(anyhow::anyhow!("the map display is not built yet"))
}

/// `rhoplan render`.
pub fn render(_args: RenderArgs) -> CliResult {
    Err(missing())
}

/// `rhoplan view`.
pub fn view(_args: ViewArgs) -> CliResult {
    Err(missing())
}

/// `rhoplan export`.
pub fn export(_args: ExportArgs) -> CliResult {
    Err(missing())
}

/// Write the HTML replay of `trace` to `path` (used by `run --view`).
pub fn write_view(_trace: &Trace, _path: &Path) -> CliResult {
    Err(missing())
}
