//! Plan files: what `rhoplan solve` writes and `rhoplan validate` reads back.
//!
//! Three formats, one plan (every robot's cell at t = 0, 1, …, T, the makespan):
//! - `lacam`: lacam3's result file. `key=value` lines (`agents`, `map_file`, `solver`,
//!   `solved`, `soc`, `soc_lb`, `makespan`, `makespan_lb`, `sum_of_loss`, `sum_of_loss_lb`,
//!   `comp_time` in ms, `seed`), then `starts=` and `goals=` as `(x,y),` lists and
//!   `solution=` followed by one line `t:(x,y),(x,y),…,` per time step. Kei18's
//!   mapf-visualizer reads it with the map.
//! - `json`: the same keys in one object with `"format": "rhoplan-plan"`, `starts` and `goals`
//!   as `[x, y]` pairs and `paths`, one list of `[x, y]` per robot from t = 0 to T.
//! - `csv`: the plan alone, a header `agent,t,x,y` and one row per robot and time step.
//!
//! x is the column and y the row, origin top-left, as in MovingAI files.

use std::fmt::Write as _;
use std::io::Write;

use anyhow::{anyhow, bail, Context};
use rhoplan::map::{Cell, Grid, Position};
use serde::{Deserialize, Serialize};

/// The format of a plan file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlanFormat {
    /// lacam3's result file (mapf-visualizer reads it).
    Lacam,
    /// One JSON object (format rhoplan-plan).
    Json,
    /// One row per robot and time step: agent,t,x,y.
    Csv,
}

impl PlanFormat {
    /// The format a file name asks for: `.json` and `.csv` by extension, lacam3's otherwise.
    pub fn of_file_name(path: &std::path::Path) -> Self {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("json") => Self::Json,
            Some(e) if e.eq_ignore_ascii_case("csv") => Self::Csv,
            _ => Self::Lacam,
        }
    }

    /// The format's name, as `--format` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Lacam => "lacam",
            Self::Json => "json",
            Self::Csv => "csv",
        }
    }

    /// The extension of a file of this format.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Lacam => "txt",
            Self::Json => "json",
            Self::Csv => "csv",
        }
    }
}

/// What a plan file says of its plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanSummary {
    /// The map's file name (without folders, as lacam3 writes it).
    pub map_file: String,
    /// Whether every robot ends on its goal.
    pub solved: bool,
    /// Sum of costs.
    pub soc: u64,
    /// Its lower bound (Σ of shortest distances).
    pub soc_lb: u64,
    /// Makespan T.
    pub makespan: u32,
    /// Its lower bound (the longest shortest distance).
    pub makespan_lb: u32,
    /// Sum of loss.
    pub sum_of_loss: u64,
    /// The solve's time in milliseconds (not deterministic).
    pub comp_time_ms: f64,
    /// The seed.
    pub seed: u64,
}

/// The JSON plan file.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonPlan {
    format: String,
    version: u32,
    agents: usize,
    #[serde(flatten)]
    summary: PlanSummary,
    starts: Vec<[u32; 2]>,
    goals: Vec<[u32; 2]>,
    paths: Vec<Vec<[u32; 2]>>,
}

/// The `format` of a JSON plan.
pub const JSON_FORMAT: &str = "rhoplan-plan";

/// A plan read from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadPlan {
    /// The file's own figures, where its format has them (not CSV).
    pub summary: Option<PlanSummary>,
    /// The goals the file names (CSV has none).
    pub goals: Option<Vec<Position>>,
    /// Every robot's position at t = 0, 1, …
    pub configurations: Vec<Vec<Position>>,
}

/// Write `configurations` (cells of `grid`) for robots bound for `goals` in `format`.
pub fn write_plan(
    w: &mut dyn Write,
    format: PlanFormat,
    grid: &Grid,
    summary: &PlanSummary,
    configurations: &[Vec<Cell>],
    goals: &[Cell],
) -> anyhow::Result<()> {
    let xy = |c: Cell| rhoplan::trace::xy(grid, c);
    let n = goals.len();
    match format {
        PlanFormat::Lacam => {
            let s = summary;
            writeln!(w, "agents={n}")?;
            writeln!(w, "map_file={}", s.map_file)?;
            writeln!(w, "solver=rhoplan")?;
            writeln!(w, "solved={}", u8::from(s.solved))?;
            writeln!(w, "soc={}", s.soc)?;
            writeln!(w, "soc_lb={}", s.soc_lb)?;
            writeln!(w, "makespan={}", s.makespan)?;
            writeln!(w, "makespan_lb={}", s.makespan_lb)?;
            writeln!(w, "sum_of_loss={}", s.sum_of_loss)?;
            writeln!(w, "sum_of_loss_lb={}", s.soc_lb)?;
            writeln!(w, "comp_time={}", s.comp_time_ms.round())?;
            writeln!(w, "seed={}", s.seed)?;
            let list = |cells: &mut dyn Iterator<Item = Cell>| {
                let mut line = String::with_capacity(n * 9);
                for c in cells {
                    let [x, y] = xy(c);
                    // Writing to a String cannot fail.
                    let _ = write!(line, "({x},{y}),");
                }
                line
            };
            let starts = configurations.first().map_or(&[][..], Vec::as_slice);
            writeln!(w, "starts={}", list(&mut starts.iter().copied()))?;
            writeln!(w, "goals={}", list(&mut goals.iter().copied()))?;
            writeln!(w, "solution=")?;
            for (t, cells) in configurations.iter().enumerate() {
                writeln!(w, "{t}:{}", list(&mut cells.iter().copied()))?;
            }
        }
        PlanFormat::Json => {
            let starts = configurations.first().map_or(&[][..], Vec::as_slice);
            let plan = JsonPlan {
                format: JSON_FORMAT.to_string(),
                version: 1,
                agents: n,
                summary: summary.clone(),
                starts: starts.iter().map(|&c| xy(c)).collect(),
                goals: goals.iter().map(|&c| xy(c)).collect(),
                paths: (0..n)
                    .map(|k| configurations.iter().map(|c| xy(c[k])).collect())
                    .collect(),
            };
            serde_json::to_writer(&mut *w, &plan)?;
            writeln!(w)?;
        }
        PlanFormat::Csv => {
            writeln!(w, "agent,t,x,y")?;
            for k in 0..n {
                for (t, cells) in configurations.iter().enumerate() {
                    let [x, y] = xy(cells[k]);
                    writeln!(w, "{k},{t},{x},{y}")?;
                }
            }
        }
    }
    Ok(())
}

/// Whether `text` looks like a plan file, and of which format.
pub fn format_of(text: &str) -> Option<PlanFormat> {
    let start = text.trim_start_matches('\u{feff}').trim_start();
    let first = start.lines().next().unwrap_or("").trim();
    if first.starts_with("agents=") {
        Some(PlanFormat::Lacam)
    } else if first.replace(' ', "") == "agent,t,x,y" {
        Some(PlanFormat::Csv)
    } else if start.starts_with('{') && start.contains(&format!("\"{JSON_FORMAT}\"")) {
        Some(PlanFormat::Json)
    } else {
        None
    }
}

/// Read a plan file of `format`; errors name the line (and for JSON the column).
pub fn read_plan(text: &str, format: PlanFormat) -> anyhow::Result<ReadPlan> {
    match format {
        PlanFormat::Lacam => read_lacam(text),
        PlanFormat::Json => {
            let plan: JsonPlan = serde_json::from_str(text)
                .map_err(|e| anyhow!("{}:{}: not a valid plan: {e}", e.line(), e.column()))?;
            if plan.format != JSON_FORMAT || plan.version != 1 {
                bail!(
                    "format {} version {}: this reads {JSON_FORMAT} version 1",
                    plan.format,
                    plan.version
                );
            }
            let pos = |[x, y]: [u32; 2]| Position::new(x, y);
            let steps = plan.paths.first().map_or(0, Vec::len);
            if plan.paths.len() != plan.agents {
                bail!(
                    "`agents` is {} but there are {} paths",
                    plan.agents,
                    plan.paths.len()
                );
            }
            if let Some(k) = plan.paths.iter().position(|p| p.len() != steps) {
                bail!(
                    "path {k} has {} cells, path 0 has {steps}: every path runs from t = 0 to \
                     the makespan",
                    plan.paths[k].len()
                );
            }
            let configurations = (0..steps)
                .map(|t| plan.paths.iter().map(|p| pos(p[t])).collect())
                .collect();
            Ok(ReadPlan {
                summary: Some(plan.summary),
                goals: Some(plan.goals.into_iter().map(pos).collect()),
                configurations,
            })
        }
        PlanFormat::Csv => read_csv(text),
    }
}

/// `(x,y),(x,y),…,` as positions; errors name `line`.
fn positions(list: &str, line: usize) -> anyhow::Result<Vec<Position>> {
    let list = list.trim();
    let mut out = Vec::new();
    let mut rest = list;
    while !rest.is_empty() {
        let inner = rest
            .strip_prefix('(')
            .and_then(|r| r.split_once(')'))
            .with_context(|| format!("line {line}: expected `(x,y),` at `{}`", excerpt(rest)))?;
        let (pair, after) = inner;
        let (x, y) = pair
            .split_once(',')
            .with_context(|| format!("line {line}: expected `(x,y)`, found `({pair})`"))?;
        let num = |s: &str| {
            s.trim()
                .parse::<u32>()
                .with_context(|| format!("line {line}: `{}` is not a coordinate", s.trim()))
        };
        out.push(Position::new(num(x)?, num(y)?));
        rest = after.strip_prefix(',').unwrap_or(after).trim_start();
    }
    Ok(out)
}

fn excerpt(s: &str) -> String {
    s.chars().take(20).collect()
}

fn read_lacam(text: &str) -> anyhow::Result<ReadPlan> {
    let mut keys = std::collections::HashMap::new();
    let mut starts = None;
    let mut goals = None;
    let mut configurations = Vec::new();
    let mut in_solution = false;
    for (i, line) in text.lines().enumerate() {
        let no = i + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if in_solution {
            let Some((t, list)) = line.split_once(':') else {
                bail!("line {no}: expected `t:(x,y),…` in the solution");
            };
            let t: usize = t
                .trim()
                .parse()
                .with_context(|| format!("line {no}: `{t}` is not a time step"))?;
            if t != configurations.len() {
                bail!(
                    "line {no}: time step {t} where {} was expected",
                    configurations.len()
                );
            }
            configurations.push(positions(list, no)?);
            continue;
        }
        let Some((key, value)) = line.split_once('=') else {
            bail!("line {no}: expected `key=value`, found `{}`", excerpt(line));
        };
        match key {
            "starts" => starts = Some(positions(value, no)?),
            "goals" => goals = Some(positions(value, no)?),
            "solution" => in_solution = true,
            _ => {
                keys.insert(key.to_string(), (no, value.to_string()));
            }
        }
    }
    let number = |key: &str| -> anyhow::Result<Option<f64>> {
        keys.get(key)
            .map(|(no, v)| {
                v.trim()
                    .parse::<f64>()
                    .with_context(|| format!("line {no}: `{key}={v}` is not a number"))
            })
            .transpose()
    };
    let whole = |key: &str| -> anyhow::Result<u64> { Ok(number(key)?.unwrap_or(0.0) as u64) };
    let Some(agents) = number("agents")? else {
        bail!("no `agents=` line");
    };
    if !in_solution {
        bail!("no `solution=` line (a result file written with lacam3's --log_short has no plan)");
    }
    let agents = agents as usize;
    for (t, c) in configurations.iter().enumerate() {
        if c.len() != agents {
            bail!(
                "time step {t} has {} positions for agents={agents}",
                c.len()
            );
        }
    }
    if let Some(s) = &starts {
        if configurations.first().is_some_and(|c| c != s) {
            bail!("`starts=` differs from the plan's time step 0");
        }
    }
    let summary = PlanSummary {
        map_file: keys
            .get("map_file")
            .map(|(_, v)| v.clone())
            .unwrap_or_default(),
        solved: whole("solved")? == 1,
        soc: whole("soc")?,
        soc_lb: whole("soc_lb")?,
        makespan: whole("makespan")? as u32,
        makespan_lb: whole("makespan_lb")? as u32,
        sum_of_loss: whole("sum_of_loss")?,
        comp_time_ms: number("comp_time")?.unwrap_or(0.0),
        seed: whole("seed")?,
    };
    Ok(ReadPlan {
        summary: Some(summary),
        goals,
        configurations,
    })
}

fn read_csv(text: &str) -> anyhow::Result<ReadPlan> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut paths: Vec<Vec<Position>> = Vec::new();
    for (i, row) in reader.deserialize::<(usize, usize, u32, u32)>().enumerate() {
        let no = i + 2;
        let (k, t, x, y) = row.with_context(|| format!("line {no}: expected agent,t,x,y"))?;
        if k > paths.len() || (k == paths.len() && t != 0) {
            bail!("line {no}: agent {k} at t = {t}: rows go by agent, from t = 0");
        }
        if k == paths.len() {
            paths.push(Vec::new());
        }
        if k + 1 != paths.len() || t != paths[k].len() {
            bail!("line {no}: agent {k} at t = {t}: rows go by agent, then by time step");
        }
        paths[k].push(Position::new(x, y));
    }
    let steps = paths.first().map_or(0, Vec::len);
    if let Some(k) = paths.iter().position(|p| p.len() != steps) {
        bail!(
            "agent {k} has {} time steps, agent 0 has {steps}",
            paths[k].len()
        );
    }
    Ok(ReadPlan {
        summary: None,
        goals: None,
        configurations: (0..steps)
            .map(|t| paths.iter().map(|p| p[t]).collect())
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rhoplan::map::formats::parse_text_grid;

    fn sample() -> (Grid, PlanSummary, Vec<Vec<Cell>>, Vec<Cell>) {
        let grid = parse_text_grid("...\n...\n", 100).unwrap();
        let summary = PlanSummary {
            map_file: "m.map".into(),
            solved: true,
            soc: 3,
            soc_lb: 3,
            makespan: 2,
            makespan_lb: 2,
            sum_of_loss: 3,
            comp_time_ms: 1.0,
            seed: 0,
        };
        (
            grid,
            summary,
            vec![vec![0, 5], vec![1, 4], vec![2, 4]],
            vec![2, 4],
        )
    }

    #[test]
    fn every_format_reads_back_the_plan_it_wrote() {
        let (grid, summary, plan, goals) = sample();
        let expect: Vec<Vec<Position>> = plan
            .iter()
            .map(|c| c.iter().map(|&x| grid.position(x)).collect())
            .collect();
        for format in [PlanFormat::Lacam, PlanFormat::Json, PlanFormat::Csv] {
            let mut out = Vec::new();
            write_plan(&mut out, format, &grid, &summary, &plan, &goals).unwrap();
            let text = String::from_utf8(out).unwrap();
            assert_eq!(format_of(&text), Some(format), "{text}");
            let read = read_plan(&text, format).unwrap();
            assert_eq!(read.configurations, expect, "{format:?}");
            if format != PlanFormat::Csv {
                assert_eq!(read.summary.as_ref(), Some(&summary));
            }
        }
    }

    #[test]
    fn the_lacam_file_has_lacam3s_lines() {
        let (grid, summary, plan, goals) = sample();
        let mut out = Vec::new();
        write_plan(&mut out, PlanFormat::Lacam, &grid, &summary, &plan, &goals).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("agents=2\nmap_file=m.map\nsolver=rhoplan\nsolved=1\n"));
        assert!(text.ends_with("solution=\n0:(0,0),(2,1),\n1:(1,0),(1,1),\n2:(2,0),(1,1),\n"));
    }

    #[test]
    fn malformed_plans_name_the_line() {
        let bad = "agents=1\nsolution=\n0:(0,0),\n2:(1,0),\n";
        let e = read_plan(bad, PlanFormat::Lacam).unwrap_err().to_string();
        assert!(e.contains("line 4") && e.contains("time step 2"), "{e}");
        let bad = "agents=2\nsolution=\n0:(0,0),(1,x),\n";
        let e = read_plan(bad, PlanFormat::Lacam).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("`x`"), "{e}");
        let e = read_plan("agent,t,x,y\n0,1,0,0\n", PlanFormat::Csv)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2"), "{e}");
    }
}
