//! `rhoplan`: the command-line tool around the `rhoplan` library.
//!
//! A thin shell: it turns flags and files into library calls, and results into files, plots,
//! pictures and a short summary. See `rhoplan --help`.

// Every print goes through `output` (a closed pipe or a full disk must not panic).
#![deny(clippy::print_stdout, clippy::print_stderr)]

#[macro_use]
mod output;

mod display;
mod error;
mod files;
mod lorr;
mod numbers;
mod paper;
mod plan;
mod run;
mod settings;
mod solve;
mod validate;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Collision-free path planning of a robot group on a grid map whose obstacles keep moving,
/// with the adaptive collision-avoidance range ρ.
#[derive(Debug, Parser)]
#[command(name = "rhoplan", version, about, long_about = None, max_term_width = 100)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulate one run and print a summary (defaults: the paper's Table I scenario at ω = 5 %
    /// with the adaptive policy).
    Run(Box<run::RunArgs>),
    /// Solve a MAPF instance on a map that stands still (a MovingAI map and scenario, as
    /// lacam3 does) and write a validated plan to the makespan.
    Solve(Box<solve::SolveArgs>),
    /// Check a trace on its own: map changes, unit moves, no collision; say what is wrong, where.
    Validate(validate::ValidateArgs),
    /// Reproduce the paper's study: stage 1, stage 2, figures, tables and a report.
    Paper(Box<paper::PaperArgs>),
    /// Combine the result folders of shards of a study into the full result folder.
    Merge(paper::MergeArgs),
    /// Draw a trace: one frame as PNG or SVG, or an animation as GIF.
    Render(display::RenderArgs),
    /// Write a self-contained HTML file that replays a trace in any browser.
    View(display::ViewArgs),
    /// Export a trace for other tools (Kei18's mapf-visualizer) or its map as MovingAI `.map`.
    Export(display::ExportArgs),
    /// The League of Robot Runners' problems (robots that turn): run one, or check a
    /// solution's score under the competition's rules.
    Lorr(lorr::LorrArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return ExitCode::from(output::clap_message(&e)),
    };
    let result = match cli.command {
        Command::Run(args) => run::run(*args),
        Command::Solve(args) => solve::solve(*args),
        Command::Validate(args) => validate::validate(args),
        Command::Paper(args) => paper::paper(*args),
        Command::Merge(args) => paper::merge(args),
        Command::Render(args) => display::render(args),
        Command::View(args) => display::view(args),
        Command::Export(args) => display::export(args),
        Command::Lorr(args) => lorr::lorr(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            output::report(&e);
            ExitCode::from(e.code)
        }
    }
}
