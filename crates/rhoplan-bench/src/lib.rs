//! rhoplan's measurement programs (`src/bin/`: `large`, `scale`, `warehouse10k`, `lockstep`,
//! `sweep`, `static`, `repair_cost`; each binary's doc comment gives its use, and
//! `scripts/benchmarks.py` runs `large` and `warehouse10k` for BENCHMARKS.md) and what
//! they share: peak memory from `/proc/self/status`, atomic output files, charts saved as SVG
//! and PNG, the flag names of the library's settings, and the warehouse run ([`warehouse`]),
//! which `tests/commands/large.rs` runs too.

pub mod warehouse;

use std::io::Write;
use std::path::Path;

use rhoplan::config::{parse_name, Settings};
use rhoplan::motion::Motion;
use rhoplan::planning::PlannerKind;
use rhoplan::range::RangePolicy;
use rhoplan::repair::Replanning;
use rhoplan_draw::render;

pub use rhoplan_draw::font::FAMILY;
pub use rhoplan_draw::{drawing, log_tick, Chart};

/// Parse `--planner`: bfs or astar.
pub fn parse_planner(s: &str) -> Result<PlannerKind, String> {
    parse_name(s, "planner", "bfs or astar")
}

/// Parse `--motion`: hold, pibt, lacam or joint.
pub fn parse_motion(s: &str) -> Result<Motion, String> {
    parse_name(s, "motion layer", "hold, pibt, lacam or joint")
}

/// Parse `--tasks`: once or lifelong.
pub fn parse_tasks(s: &str) -> Result<rhoplan::tasks::Tasks, String> {
    parse_name(s, "tasks", "once or lifelong")
}

/// Parse `--replanning`: full or repair.
pub fn parse_replanning(s: &str) -> Result<Replanning, String> {
    parse_name(s, "replanning", "full or repair")
}

/// The warehouse instance of issue 15 (`tests/data/large/`) as flags (`#[command(flatten)]`):
/// the MovingAI map and its 10,000-agent scenario.
#[derive(Debug, Clone, clap::Args)]
pub struct WarehouseFiles {
    /// The map.
    #[arg(long, default_value = "tests/data/large/warehouse-20-40-10-2-2.map")]
    pub map: std::path::PathBuf,
    /// The scenario.
    #[arg(
        long,
        default_value = "tests/data/large/warehouse-20-40-10-2-2-10000agents-1.scen"
    )]
    pub scen: std::path::PathBuf,
}

/// The planning settings every measurement program takes as flags (`#[command(flatten)]`).
#[derive(Debug, Clone, clap::Args)]
pub struct Planning {
    /// Range policy: none, fixed:N, adaptive, window:W, …
    #[arg(long, default_value = "adaptive")]
    pub policy: RangePolicy,
    /// Trajectory planner: bfs or astar [default: the program's own: bfs for scale, astar for
    /// warehouse10k].
    #[arg(long, value_parser = parse_planner)]
    pub planner: Option<PlannerKind>,
    /// Master seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Replan only for obstacles on the next N steps of a path (default: the whole path).
    #[arg(long, value_name = "N")]
    pub replan_horizon: Option<u32>,
    /// Replanning of blocked paths: full (the paper's) or repair.
    #[arg(long, default_value = "full", value_parser = parse_replanning)]
    pub replanning: Replanning,
    /// Search collisions only up to the time window's end (`bounded_search`; window policies).
    #[arg(long)]
    pub bounded_search: bool,
    /// Motion layer: hold (the paper's safety check), pibt, lacam or joint.
    #[arg(long, default_value = "hold", value_parser = parse_motion)]
    pub motion: Motion,
    /// Leave out the avoidance's last escalation, the full space-time replan
    /// (`space_time_replan = false`).
    #[arg(long)]
    pub no_space_time_replan: bool,
    /// Index the paths' next N steps only (`index_horizon`; needs --bounded-search, a motion
    /// layer and --replan-horizon).
    #[arg(long, value_name = "N")]
    pub index_horizon: Option<u32>,
    /// The settings of `rhoplan run --profile scale` alone (the planning flags above but
    /// --seed are then not read).
    #[arg(long)]
    pub profile_scale: bool,
}

impl Planning {
    /// `config` with these settings, and `planner` where none was given.
    pub fn apply(&self, config: Settings, planner: PlannerKind) -> Settings {
        if self.profile_scale {
            return rhoplan::config::Profile::Scale.apply(Settings {
                seed: self.seed,
                ..config
            });
        }
        Settings {
            policy: self.policy,
            planner: self.planner.unwrap_or(planner),
            seed: self.seed,
            replan_horizon: self.replan_horizon,
            replanning: self.replanning,
            bounded_search: self.bounded_search,
            motion: self.motion,
            space_time_replan: !self.no_space_time_replan,
            index_horizon: self.index_horizon,
            ..config
        }
    }
}

/// `VmRSS` and `VmHWM` (peak resident set) of this process, in KiB, from `/proc/self/status`
/// (`None` where there is no such file, e.g. not on Linux).
pub fn memory_kib() -> Option<(u64, u64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// Reset the peak resident set (`VmHWM`) to the current one (Linux: `5` into
/// `/proc/self/clear_refs`); whether it worked.
pub fn reset_peak_memory() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Write `bytes` to `path` atomically (a temporary file in its folder, then a rename).
pub fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let fail = |e: std::io::Error| anyhow::anyhow!("cannot write {}: {e}", path.display());
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(fail)?;
    tmp.write_all(bytes).map_err(fail)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // Temporary files are private (0600); an output is an ordinary file.
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(fail)?;
    }
    tmp.persist(path).map_err(|e| fail(e.error))?;
    Ok(())
}

/// Draw `chart` as `stem.svg` and `stem.png`, `size` pixels.
pub fn save_chart(stem: &Path, size: (u32, u32), chart: &impl Chart) -> anyhow::Result<()> {
    let drawn = render(size, chart)?;
    write_file(&stem.with_extension("svg"), drawn.svg.as_bytes())?;
    write_file(&stem.with_extension("png"), &drawn.png)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Flags {
        #[command(flatten)]
        planning: Planning,
    }

    fn applied(args: &[&str]) -> Settings {
        let flags =
            Flags::try_parse_from(std::iter::once("bench").chain(args.iter().copied())).unwrap();
        flags.planning.apply(Settings::default(), PlannerKind::Bfs)
    }

    #[test]
    fn the_motion_and_replan_flags_reach_the_config() {
        let c = applied(&[]);
        assert_eq!((c.motion, c.space_time_replan), (Motion::Hold, true));
        let c = applied(&["--motion", "lacam", "--no-space-time-replan"]);
        assert_eq!((c.motion, c.space_time_replan), (Motion::Lacam, false));
        let e = Flags::try_parse_from(["bench", "--motion", "shove"])
            .err()
            .unwrap();
        assert!(e.to_string().contains("hold, pibt, lacam or joint"), "{e}");
    }
}
