//! A study on a given map (a MovingAI benchmark map, say): its description for `study.json`,
//! its contents and their digest, and the scenario rows each simulation takes.

use std::fmt;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{same_rate, StudyError};
use crate::map::{Grid, Position};

/// How the simulations of a study on a given map take their robots from a scenario file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScenRows {
    /// Simulation s takes the n rows from row s·n on (0-based, wrapping around the file):
    /// every simulation a different instance, and the same instance at every ω.
    Blocks,
    /// Every simulation takes the first n rows (the benchmark's usual reading of a scenario
    /// file); simulations then differ only in their dynamic obstacles and their motion.
    First,
}

impl ScenRows {
    /// The row indices (0-based) of simulation `sim` with `robots` robots and `rows` rows.
    pub fn rows(self, sim: u32, robots: usize, rows: usize) -> impl Iterator<Item = usize> {
        let rows = rows.max(1) as u64;
        let start = match self {
            ScenRows::Blocks => (u64::from(sim) * robots as u64) % rows,
            ScenRows::First => 0,
        };
        (0..robots as u64).map(move |i| ((start + i) % rows) as usize)
    }
}

impl fmt::Display for ScenRows {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ScenRows::Blocks => "blocks",
            ScenRows::First => "first",
        })
    }
}

/// A given map of a study, with its starts and targets from a scenario file or drawn per run.
///
/// The description (file names, size, dynamic share, how rows are taken, and a digest of the
/// contents) is what `study.json` holds; the map itself ([`MapData`]) is read by the caller and
/// attached with [`StudyMap::new`] or [`StudyMap::attach`] (the library reads no file). Two
/// studies on a map are the same when the digests, the dynamic share and the rows agree, not
/// the paths (a folder may be resumed or merged from another working directory).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyMap {
    /// The map file, as given.
    pub file: String,
    /// The scenario file, as given (`None`: starts and targets drawn per run from its seed,
    /// in the largest connected free area, targets assigned at random).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scen: Option<String>,
    /// How the simulations take their rows of the scenario file (`None` without one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scen_rows: Option<ScenRows>,
    /// Rows of the scenario file (0 without one).
    pub scen_len: usize,
    /// Obstacles of the map.
    pub obstacles: usize,
    /// Share of the map's obstacles that are dynamic, in % (the others stay as walls); ω is a
    /// share of the dynamic ones.
    pub dynamic_share: f64,
    /// FNV-1a (64 bits) of the map's cells and the scenario's pairs, as `fnv1a64:` and 16 hex
    /// digits.
    pub digest: String,
    /// The map and pairs the runs use (not in `study.json`).
    #[serde(skip)]
    pub data: Option<Arc<MapData>>,
}

/// The contents of a study's map: the grid and the scenario's (start, goal) pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct MapData {
    /// The map at t = 0.
    pub grid: Grid,
    /// Every row of the scenario file, in order (`None` without one).
    pub pairs: Option<Vec<(Position, Position)>>,
}

/// FNV-1a over the map's size and cells and the pairs: a stable digest of a study's input.
fn digest(data: &MapData) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    eat(&data.grid.width().to_le_bytes());
    eat(&data.grid.height().to_le_bytes());
    for &blocked in data.grid.blocked_cells() {
        eat(&[u8::from(blocked)]);
    }
    if let Some(pairs) = &data.pairs {
        eat(&(pairs.len() as u64).to_le_bytes());
        for (s, g) in pairs {
            for v in [s.x, s.y, g.x, g.y] {
                eat(&v.to_le_bytes());
            }
        }
    }
    format!("fnv1a64:{h:016x}")
}

impl StudyMap {
    /// The description of `data`, read from `file` (and `scen`), with the map's contents
    /// attached. `scen_rows` is kept only with pairs (default [`ScenRows::Blocks`]).
    pub fn new(
        file: String,
        scen: Option<String>,
        scen_rows: Option<ScenRows>,
        dynamic_share: f64,
        data: MapData,
    ) -> StudyMap {
        let scen_len = data.pairs.as_ref().map_or(0, Vec::len);
        let has_pairs = data.pairs.is_some();
        StudyMap {
            file,
            scen: scen.filter(|_| has_pairs),
            scen_rows: has_pairs.then(|| scen_rows.unwrap_or(ScenRows::Blocks)),
            scen_len,
            obstacles: data.grid.obstacle_count(),
            dynamic_share,
            digest: digest(&data),
            data: Some(Arc::new(data)),
        }
    }

    /// Attach the map's contents to a description read from `study.json`, checking them
    /// against its digest.
    ///
    /// # Errors
    /// [`StudyError::MapMismatch`] when `data` is not the map the study was made on.
    pub fn attach(&mut self, data: MapData) -> Result<(), StudyError> {
        let found = digest(&data);
        if found != self.digest {
            return Err(StudyError::MapMismatch {
                expected: self.digest.clone(),
                found,
            });
        }
        self.data = Some(Arc::new(data));
        Ok(())
    }

    /// The map's obstacle share α, in %.
    pub fn obstacle_share(&self, width: u32, height: u32) -> f64 {
        let cells = u64::from(width) * u64::from(height);
        if cells == 0 {
            0.0
        } else {
            self.obstacles as f64 * 100.0 / cells as f64
        }
    }

    /// The (start, target) pairs of simulation `sim` with `robots` robots (`None` without a
    /// scenario file), by [`ScenRows`].
    pub fn pairs_of(&self, sim: u32, robots: usize) -> Option<Vec<(Position, Position)>> {
        let data = self.data.as_ref()?;
        let pairs = data.pairs.as_ref()?;
        let how = self.scen_rows.unwrap_or(ScenRows::Blocks);
        Some(
            how.rows(sim, robots, pairs.len())
                .map(|i| pairs[i])
                .collect(),
        )
    }

    /// Whether two descriptions are of the same study map (digest, dynamic share, rows).
    pub(crate) fn same_as(&self, other: &StudyMap) -> bool {
        self.digest == other.digest
            && same_rate(self.dynamic_share, other.dynamic_share)
            && self.scen_rows == other.scen_rows
            && self.scen_len == other.scen_len
    }
}
