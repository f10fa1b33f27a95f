//! Reading maps and scenarios from text: MovingAI `.map` and `.scen`, and a plain text grid.
//!
//! The library never opens files: every function takes the text, and a caller that read it
//! from a file adds the file name to the error. Errors are [`FormatError`]s carrying a 1-based
//! line and column (0 when not applicable) and a [`FormatErrorKind`] saying what is wrong.
//!
//! # MovingAI `.map`
//!
//! The format of the MovingAI benchmarks (movingai.com/benchmarks/formats.html; Stern et al.,
//! 2019):
//!
//! ```text
//! type octile
//! height 3
//! width 4
//! map
//! ..@.
//! .T..
//! ....
//! ```
//!
//! The first line is `type <name>` (any name is accepted: the map is read 4-connected anyway),
//! then `height H` and `width W` in either order, then `map`, then exactly H rows of exactly W
//! cells, origin top-left. Keywords are lowercase, as in the benchmark files. A trailing `\r`
//! is stripped from every line (CRLF files are accepted); empty lines after the last row are
//! allowed, any other line after it is an error.
//!
//! Cell characters:
//!
//! | character | meaning | here |
//! |---|---|---|
//! | `.`, `G` | passable terrain | passable |
//! | `S` | swamp: passable from regular terrain | passable |
//! | `@`, `O` | out of bounds | obstacle |
//! | `T` | trees: unpassable | obstacle |
//! | `W` | water: passable only from water | obstacle (a robot on ground cannot enter it) |
//!
//! Any other character is an error naming it. W × H is checked against the cell limit before
//! the grid is allocated.
//!
//! # Plain text grid
//!
//! No header: every non-blank line is a row, `.` passable, `#` or `@` an obstacle. Lines whose
//! first non-blank character is `;` are comments. Trailing whitespace of a row is ignored; all
//! rows must have the same length, and there must be at least one.
//!
//! # MovingAI `.scen`
//!
//! A line `version 1` (or `version 1.0`), then one entry per line of nine tab-separated fields:
//! bucket, map, map width, map height, start x, start y, goal x, goal y, optimal length. A line
//! without any tab is split on runs of whitespace instead. Blank lines are skipped. The optimal
//! length is the octile distance of the benchmark (diagonals cost √2), not the 4-connected
//! distance; it is read but not checked. [`check_scen`] checks a scenario against its map.

use std::collections::hash_map::{Entry, HashMap};

use serde::{Deserialize, Serialize};

use super::{Grid, GridError, Position};

/// The cell characters of a MovingAI map, as listed in error messages.
const MAP_CELLS: &str = ". G S @ O T W";

/// The cell characters of a plain text grid, as listed in error messages.
const TEXT_CELLS: &str = ". # @";

/// Longest excerpt of an offending line kept in an error, in characters.
const EXCERPT_CHARS: usize = 60;

/// The number of fields of a `.scen` entry.
const SCEN_FIELDS: usize = 9;

/// An error in a map or scenario text, with where it is.
///
/// Displays as `line:column: message`, `line: message` when there is no column, or just the
/// message for a problem of the whole text (for example `empty file`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}{kind}", location_prefix(*.line, *.column))]
pub struct FormatError {
    /// 1-based line of the problem, 0 for the whole text.
    pub line: usize,
    /// 1-based column (in characters) of the problem, 0 when not applicable.
    pub column: usize,
    /// What is wrong.
    pub kind: FormatErrorKind,
}

impl FormatError {
    /// An error of `kind` at `line` and `column` (1-based; 0 when not applicable).
    #[must_use]
    pub fn new(line: usize, column: usize, kind: FormatErrorKind) -> Self {
        Self { line, column, kind }
    }

    /// An error of the whole text, with no line.
    fn whole(kind: FormatErrorKind) -> Self {
        Self::new(0, 0, kind)
    }

    /// `(line, column)` of the problem, or `None` for a problem of the whole text.
    ///
    /// The column is 0 when the problem is a whole line.
    #[must_use]
    pub fn location(&self) -> Option<(usize, usize)> {
        (self.line > 0).then_some((self.line, self.column))
    }

    /// Whether the map has more cells than the limit it was read with (a caller names the
    /// setting that raises the limit, `max_cells`).
    #[must_use]
    pub fn is_too_large(&self) -> bool {
        matches!(self.kind, FormatErrorKind::Grid(GridError::TooLarge { .. }))
    }
}

/// The two map formats, told apart by a file's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapFormat {
    /// A MovingAI `.map` ([`parse_movingai_map`]).
    MovingAi,
    /// A plain text grid ([`parse_text_grid`]).
    TextGrid,
}

impl MapFormat {
    /// The format of a file named `name`: MovingAI for a `.map` extension (any case), a plain
    /// text grid otherwise.
    #[must_use]
    pub fn of_file_name(name: &str) -> Self {
        let ext = name.rsplit_once('.').map(|(_, e)| e);
        if ext.is_some_and(|e| e.eq_ignore_ascii_case("map")) {
            Self::MovingAi
        } else {
            Self::TextGrid
        }
    }

    /// Read `text` in this format, at most `limit` cells.
    pub fn parse(self, text: &str, limit: u64) -> Result<Grid, FormatError> {
        match self {
            Self::MovingAi => parse_movingai_map(text, limit),
            Self::TextGrid => parse_text_grid(text, limit),
        }
    }
}

/// The `line:column: ` prefix of a displayed [`FormatError`].
fn location_prefix(line: usize, column: usize) -> String {
    match (line, column) {
        (0, _) => String::new(),
        (l, 0) => format!("{l}: "),
        (l, c) => format!("{l}:{c}: "),
    }
}

/// The two ends of a scenario entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Endpoint {
    /// The start position.
    Start,
    /// The goal position.
    Goal,
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Start => "start",
            Self::Goal => "goal",
        })
    }
}

/// What is wrong with a map or scenario text.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FormatErrorKind {
    /// The text is empty or blank.
    #[error("empty file")]
    EmptyFile,
    /// The text ends where a header line is expected.
    #[error("unexpected end of file: expected {expected}")]
    UnexpectedEnd {
        /// The expected line, for example `` `map` ``.
        expected: &'static str,
    },
    /// A header line is missing or misspelled.
    #[error("expected {expected}, found {found:?}")]
    ExpectedHeader {
        /// The expected line, for example `` `height <H>` ``.
        expected: &'static str,
        /// The line found (shortened if long).
        found: String,
    },
    /// `height` or `width` is given twice.
    #[error("duplicate `{key}` line")]
    DuplicateHeader {
        /// `height` or `width`.
        key: &'static str,
    },
    /// The value of `height` or `width` is not a number.
    #[error("`{key}` must be a positive integer, found {value:?}")]
    BadSize {
        /// `height` or `width`.
        key: &'static str,
        /// The value found (shortened if long).
        value: String,
    },
    /// `height` or `width` is 0.
    #[error("`{key}` is 0: a map has at least one row and one column")]
    ZeroSize {
        /// `height` or `width`.
        key: &'static str,
    },
    /// The grid cannot be made, typically because W × H exceeds the cell limit.
    #[error("{0}")]
    Grid(GridError),
    /// A row has too few or too many cells.
    #[error("row has {found} cells, expected {expected}")]
    RowLength {
        /// The width: of the header, or of the first row of a text grid.
        expected: usize,
        /// The number of cells of this row.
        found: usize,
    },
    /// A cell character is not one of the format.
    #[error("unknown cell {ch:?} (expected one of {expected})")]
    UnknownCell {
        /// The character found.
        ch: char,
        /// The characters allowed, space-separated.
        expected: &'static str,
    },
    /// The text ends before the H rows announced by the header.
    #[error("too few rows: expected {expected}, found {found}")]
    MissingRows {
        /// H, from the header.
        expected: u32,
        /// The number of rows present.
        found: u32,
    },
    /// A non-blank line follows the last row of the map.
    #[error("trailing garbage after the {rows} rows of the map")]
    TrailingGarbage {
        /// H, from the header.
        rows: u32,
    },
    /// A text grid has only blank and comment lines.
    #[error("no grid rows (only blank lines and comments)")]
    NoRows,
    /// The first line of a scenario is not `version 1`.
    #[error("expected `version 1` as the first line, found {found:?}")]
    BadVersion {
        /// The line found (shortened if long).
        found: String,
    },
    /// A scenario entry does not have nine fields.
    #[error("expected {expected} fields, found {found}")]
    FieldCount {
        /// Nine.
        expected: usize,
        /// The number of fields of this line.
        found: usize,
    },
    /// A field of a scenario entry has a wrong value.
    #[error("field `{field}` must be {expected}, found {value:?}")]
    BadField {
        /// The name of the field, for example `start x`.
        field: &'static str,
        /// What the field must hold, for example `a non-negative integer`.
        expected: &'static str,
        /// The value found (shortened if long).
        value: String,
    },
    /// The scenario has a version line but no entry.
    #[error("the scenario has no entries")]
    NoEntries,
    /// A scenario entry names another map than the one it is checked against.
    #[error("entry is for map {found:?}, expected {expected:?}")]
    MapMismatch {
        /// The map column of the entry.
        found: String,
        /// The expected map file name.
        expected: String,
    },
    /// A scenario entry gives another map size than the map's.
    #[error("entry gives a {scen_width}×{scen_height} map, the map is {map_width}×{map_height}")]
    SizeMismatch {
        /// Width column of the entry.
        scen_width: u32,
        /// Height column of the entry.
        scen_height: u32,
        /// Width of the map.
        map_width: u32,
        /// Height of the map.
        map_height: u32,
    },
    /// A start or goal lies off the map.
    #[error("{which} {position} lies outside the {width}×{height} map")]
    OutOfBounds {
        /// Start or goal.
        which: Endpoint,
        /// The position.
        position: Position,
        /// Width of the map.
        width: u32,
        /// Height of the map.
        height: u32,
    },
    /// A start or goal is an obstacle.
    #[error("{which} {position} is an obstacle")]
    Blocked {
        /// Start or goal.
        which: Endpoint,
        /// The position.
        position: Position,
    },
    /// Two entries share a start, or two share a goal.
    #[error("{which} {position} is already used by the entry on line {first_line}")]
    Duplicate {
        /// Start or goal.
        which: Endpoint,
        /// The shared position.
        position: Position,
        /// The line of the earlier entry with that position.
        first_line: usize,
    },
}

/// One entry (line) of a MovingAI `.scen` scenario: one agent's start and goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenEntry {
    /// 1-based line of the entry in the scenario text.
    pub line: usize,
    /// Bucket (difficulty group) of the entry.
    pub bucket: u32,
    /// The map column, as written (may be a path).
    pub map: String,
    /// Map width given by the entry.
    pub width: u32,
    /// Map height given by the entry.
    pub height: u32,
    /// Start position.
    pub start: Position,
    /// Goal position.
    pub goal: Position,
    /// Optimal length given by the benchmark (octile distance, diagonals √2; may be 0).
    pub optimal_length: f64,
}

/// The lines of `text`, 1-based numbered, each without its trailing `\r`.
fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
}

/// Whether a line holds only whitespace.
fn is_blank(line: &str) -> bool {
    line.trim().is_empty()
}

/// `line`, shortened to [`EXCERPT_CHARS`] characters, for an error message.
fn excerpt(line: &str) -> String {
    let mut chars = line.chars();
    let mut out: String = chars.by_ref().take(EXCERPT_CHARS).collect();
    if chars.next().is_some() {
        out.push('…');
    }
    out
}

/// The 1-based character column where the subslice `part` of `line` starts.
fn column_of(line: &str, part: &str) -> usize {
    let offset = (part.as_ptr() as usize).saturating_sub(line.as_ptr() as usize);
    line.get(..offset)
        .map_or(1, |before| before.chars().count() + 1)
}

/// The 1-based column of the first non-whitespace character of `line` (1 if none).
fn first_text_column(line: &str) -> usize {
    line.chars().take_while(|c| c.is_whitespace()).count() + 1
}

/// Check one grid row of exactly `width` cells, calling `mark(x)` for each obstacle.
///
/// `classify` gives `Some(blocked)` for a cell character and `None` for an unknown one.
fn scan_row(
    line_no: usize,
    row: &str,
    width: usize,
    classify: fn(char) -> Option<bool>,
    expected: &'static str,
    mut mark: impl FnMut(usize),
) -> Result<(), FormatError> {
    let mut count = 0;
    for (x, ch) in row.chars().enumerate() {
        if x == width {
            let found = row.chars().count();
            let kind = FormatErrorKind::RowLength {
                expected: width,
                found,
            };
            return Err(FormatError::new(line_no, width + 1, kind));
        }
        match classify(ch) {
            Some(true) => mark(x),
            Some(false) => {}
            None => {
                let kind = FormatErrorKind::UnknownCell { ch, expected };
                return Err(FormatError::new(line_no, x + 1, kind));
            }
        }
        count += 1;
    }
    if count < width {
        let kind = FormatErrorKind::RowLength {
            expected: width,
            found: count,
        };
        return Err(FormatError::new(line_no, count + 1, kind));
    }
    Ok(())
}

/// A MovingAI cell: `Some(true)` for an obstacle, `Some(false)` passable, `None` unknown.
fn classify_map_cell(ch: char) -> Option<bool> {
    match ch {
        '.' | 'G' | 'S' => Some(false),
        '@' | 'O' | 'T' | 'W' => Some(true),
        _ => None,
    }
}

/// A text grid cell: `Some(true)` for an obstacle, `Some(false)` passable, `None` unknown.
fn classify_text_cell(ch: char) -> Option<bool> {
    match ch {
        '.' => Some(false),
        '#' | '@' => Some(true),
        _ => None,
    }
}

/// The header line at index `idx` of `lines`, or [`FormatErrorKind::UnexpectedEnd`] when the
/// rest of the text is blank.
fn header_line<'a>(
    lines: &[&'a str],
    idx: usize,
    expected: &'static str,
) -> Result<&'a str, FormatError> {
    match lines.get(idx) {
        Some(&line) if !lines[idx..].iter().all(|l| is_blank(l)) => Ok(line),
        _ => Err(FormatError::new(
            idx + 1,
            0,
            FormatErrorKind::UnexpectedEnd { expected },
        )),
    }
}

/// Parse a MovingAI `.map` text into a grid of at most `limit` cells.
///
/// See the [module documentation](self) for the format and the meaning of each cell
/// character. W × H is checked against `limit` before the grid is allocated.
///
/// # Errors
/// A [`FormatError`] for an empty text, a missing or misspelled header line, a size that is
/// not a positive integer, a map past `limit` ([`FormatErrorKind::Grid`]), a row of the wrong
/// length, an unknown cell character, too few rows, or a non-blank line after the last row.
///
/// # Example
/// ```
/// use rhoplan::map::formats::parse_movingai_map;
/// let grid = parse_movingai_map("type octile\nheight 2\nwidth 3\nmap\n..@\nT..\n", 100).unwrap();
/// assert_eq!((grid.width(), grid.height(), grid.obstacle_count()), (3, 2, 2));
/// ```
pub fn parse_movingai_map(text: &str, limit: u64) -> Result<Grid, FormatError> {
    parse_movingai_cells(text, limit, classify_map_cell)
}

/// Parse a League of Robot Runners map: MovingAI's header and rows, with `@` and `T`
/// obstacles and every other character free (the warehouse maps' `E` emitters and `S`
/// service points among them), as the competition reads its maps.
///
/// # Errors
/// As [`parse_movingai_map`], but for an unknown cell character (there is none).
pub fn parse_lorr_map(text: &str, limit: u64) -> Result<Grid, FormatError> {
    parse_movingai_cells(text, limit, |ch| Some(matches!(ch, '@' | 'T')))
}

/// A MovingAI map whose cell characters `classify` reads.
fn parse_movingai_cells(
    text: &str,
    limit: u64,
    classify: fn(char) -> Option<bool>,
) -> Result<Grid, FormatError> {
    let lines: Vec<&str> = numbered_lines(text).map(|(_, l)| l).collect();
    if lines.iter().all(|l| is_blank(l)) {
        return Err(FormatError::whole(FormatErrorKind::EmptyFile));
    }

    // `type <name>`
    let expected = "`type <name>`";
    let line = header_line(&lines, 0, expected)?;
    let mut words = line.split_whitespace();
    if !matches!(
        (words.next(), words.next(), words.next()),
        (Some("type"), Some(_), None)
    ) {
        let kind = FormatErrorKind::ExpectedHeader {
            expected,
            found: excerpt(line),
        };
        return Err(FormatError::new(1, 1, kind));
    }

    // `height H` and `width W`, in either order.
    let mut height: Option<u64> = None;
    let mut width: Option<u64> = None;
    for idx in 1..3 {
        let expected = match (height, width) {
            (None, None) => "`height <H>` or `width <W>`",
            (None, Some(_)) => "`height <H>`",
            _ => "`width <W>`",
        };
        let line = header_line(&lines, idx, expected)?;
        let line_no = idx + 1;
        let key_text = line.split_whitespace().next().unwrap_or("");
        let (key, slot) = match key_text {
            "height" => ("height", &mut height),
            "width" => ("width", &mut width),
            _ => {
                let kind = FormatErrorKind::ExpectedHeader {
                    expected,
                    found: excerpt(line),
                };
                return Err(FormatError::new(line_no, first_text_column(line), kind));
            }
        };
        let key_column = column_of(line, key_text);
        if slot.is_some() {
            let kind = FormatErrorKind::DuplicateHeader { key };
            return Err(FormatError::new(line_no, key_column, kind));
        }
        let after_key = &line[line.len() - line.trim_start().len() + key_text.len()..];
        let value = after_key.trim();
        let value_column = if value.is_empty() {
            line.chars().count() + 1
        } else {
            column_of(line, value)
        };
        match value.parse::<u64>() {
            Ok(0) => {
                let kind = FormatErrorKind::ZeroSize { key };
                return Err(FormatError::new(line_no, value_column, kind));
            }
            Ok(n) => *slot = Some(n),
            Err(_) => {
                let kind = FormatErrorKind::BadSize {
                    key,
                    value: excerpt(value),
                };
                return Err(FormatError::new(line_no, value_column, kind));
            }
        }
    }
    let (Some(height), Some(width)) = (height, width) else {
        unreachable!("two distinct size lines were read");
    };

    // `map`
    let expected = "`map`";
    let line = header_line(&lines, 3, expected)?;
    if line.trim() != "map" {
        let kind = FormatErrorKind::ExpectedHeader {
            expected,
            found: excerpt(line),
        };
        return Err(FormatError::new(4, first_text_column(line), kind));
    }

    let mut grid = Grid::with_limit(width, height, limit)
        .map_err(|e| FormatError::whole(FormatErrorKind::Grid(e)))?;
    let (w, h) = (grid.width(), grid.height());

    let first_row = 4;
    for y in 0..h {
        let idx = first_row + y as usize;
        let at_end = match lines.get(idx) {
            None => true,
            Some(line) => is_blank(line) && lines[idx..].iter().all(|l| is_blank(l)),
        };
        if at_end {
            let kind = FormatErrorKind::MissingRows {
                expected: h,
                found: y,
            };
            return Err(FormatError::new(idx + 1, 0, kind));
        }
        scan_row(idx + 1, lines[idx], w as usize, classify, MAP_CELLS, |x| {
            let cell = grid.cell(x as u32, y);
            grid.set_blocked(cell, true);
        })?;
    }

    let rest = first_row + h as usize;
    if let Some((i, line)) = lines
        .iter()
        .enumerate()
        .skip(rest)
        .find(|(_, l)| !is_blank(l))
    {
        let kind = FormatErrorKind::TrailingGarbage { rows: h };
        return Err(FormatError::new(i + 1, first_text_column(line), kind));
    }
    Ok(grid)
}

/// Parse a plain text grid (no header; `.` passable, `#` or `@` obstacle; `;` comments) into a
/// grid of at most `limit` cells.
///
/// See the [module documentation](self) for the format.
///
/// # Errors
/// A [`FormatError`] for an empty text, a text without rows, a map past `limit`
/// ([`FormatErrorKind::Grid`]), rows of different lengths or an unknown cell character.
///
/// # Example
/// ```
/// use rhoplan::map::formats::parse_text_grid;
/// let grid = parse_text_grid("; a 3×2 map\n..#\n@..\n", 100).unwrap();
/// assert_eq!((grid.width(), grid.height(), grid.obstacle_count()), (3, 2, 2));
/// ```
pub fn parse_text_grid(text: &str, limit: u64) -> Result<Grid, FormatError> {
    if is_blank(text) {
        return Err(FormatError::whole(FormatErrorKind::EmptyFile));
    }
    let rows: Vec<(usize, &str)> = numbered_lines(text)
        .filter(|(_, l)| !is_blank(l) && !l.trim_start().starts_with(';'))
        .map(|(n, l)| (n, l.trim_end()))
        .collect();
    let Some(&(_, first)) = rows.first() else {
        return Err(FormatError::whole(FormatErrorKind::NoRows));
    };
    let width = first.chars().count();
    let mut grid = Grid::with_limit(width as u64, rows.len() as u64, limit)
        .map_err(|e| FormatError::whole(FormatErrorKind::Grid(e)))?;
    for (y, &(line_no, row)) in rows.iter().enumerate() {
        scan_row(line_no, row, width, classify_text_cell, TEXT_CELLS, |x| {
            let cell = grid.cell(x as u32, y as u32);
            grid.set_blocked(cell, true);
        })?;
    }
    Ok(grid)
}

/// Parse a MovingAI `.scen` text into its entries, in order.
///
/// The entries are not checked against a map: see [`check_scen`].
///
/// # Errors
/// A [`FormatError`] for an empty text, a first line other than `version 1`, a line without
/// nine fields, a field of the wrong type (the error names it), or no entry at all.
///
/// # Example
/// ```
/// use rhoplan::map::formats::parse_scen;
/// let entries = parse_scen("version 1\n0\tm.map\t4\t4\t0\t0\t3\t1\t4.4\n").unwrap();
/// assert_eq!(entries[0].goal, rhoplan::map::Position::new(3, 1));
/// ```
pub fn parse_scen(text: &str) -> Result<Vec<ScenEntry>, FormatError> {
    let mut lines = numbered_lines(text).filter(|(_, l)| !is_blank(l));
    let Some((version_line, version)) = lines.next() else {
        return Err(FormatError::whole(FormatErrorKind::EmptyFile));
    };
    let words: Vec<&str> = version.split_whitespace().collect();
    if !matches!(words.as_slice(), ["version", "1" | "1.0"]) {
        let kind = FormatErrorKind::BadVersion {
            found: excerpt(version),
        };
        return Err(FormatError::new(
            version_line,
            first_text_column(version),
            kind,
        ));
    }
    let entries = lines
        .map(|(line_no, line)| parse_scen_entry(line_no, line))
        .collect::<Result<Vec<_>, _>>()?;
    if entries.is_empty() {
        return Err(FormatError::whole(FormatErrorKind::NoEntries));
    }
    Ok(entries)
}

/// Parse one entry line of a `.scen` text.
fn parse_scen_entry(line_no: usize, line: &str) -> Result<ScenEntry, FormatError> {
    let fields: Vec<&str> = if line.contains('\t') {
        line.split('\t').collect()
    } else {
        line.split_whitespace().collect()
    };
    if fields.len() != SCEN_FIELDS {
        let column = match fields.get(SCEN_FIELDS) {
            Some(extra) => column_of(line, extra),
            None => line.trim_end().chars().count() + 1,
        };
        let kind = FormatErrorKind::FieldCount {
            expected: SCEN_FIELDS,
            found: fields.len(),
        };
        return Err(FormatError::new(line_no, column, kind));
    }
    let bad = |i: usize, field: &'static str, expected: &'static str| {
        let kind = FormatErrorKind::BadField {
            field,
            expected,
            value: excerpt(fields[i]),
        };
        FormatError::new(line_no, column_of(line, fields[i]), kind)
    };
    let int = |i: usize, field: &'static str| {
        fields[i]
            .trim()
            .parse::<u32>()
            .map_err(|_| bad(i, field, "a non-negative integer"))
    };
    let bucket = int(0, "bucket")?;
    let map = fields[1].trim();
    if map.is_empty() {
        return Err(bad(1, "map", "a map name"));
    }
    let width = int(2, "map width")?;
    let height = int(3, "map height")?;
    let start = Position::new(int(4, "start x")?, int(5, "start y")?);
    let goal = Position::new(int(6, "goal x")?, int(7, "goal y")?);
    let optimal_length = fields[8]
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && *v >= 0.0)
        .ok_or_else(|| bad(8, "optimal length", "a non-negative number"))?;
    Ok(ScenEntry {
        line: line_no,
        bucket,
        map: map.to_string(),
        width,
        height,
        start,
        goal,
        optimal_length,
    })
}

/// The file name of a path: the part after the last `/` or `\`.
fn file_name(path: &str) -> &str {
    path.rsplit(['/', '\\']).next().unwrap_or(path)
}

/// The first entry whose map column names another file than `map_file_name` (folders
/// ignored on both sides), as a [`FormatErrorKind::MapMismatch`] at its line: a warning, not
/// an error (lacam3 and the other MAPF tools ignore the column, and scenario files are often
/// renamed or generated for a copy of the map).
pub fn scen_map_mismatch(entries: &[ScenEntry], map_file_name: &str) -> Option<FormatError> {
    let expected = file_name(map_file_name);
    entries
        .iter()
        .find(|e| file_name(&e.map) != expected)
        .map(|e| {
            let kind = FormatErrorKind::MapMismatch {
                found: e.map.clone(),
                expected: expected.to_string(),
            };
            FormatError::new(e.line, 0, kind)
        })
}

/// Check scenario entries against their map.
///
/// Every entry must give the grid's width and height, its start and goal must lie on the map
/// and be passable, no two entries may share a start, and no two may share a goal. With
/// `map_file_name`, every entry's map column must name that file: both are compared by file
/// name only (the part after the last `/` or `\`), since the column is often a path from
/// another machine. Entries are checked in order, so the error is the first problem.
///
/// # Errors
/// A [`FormatError`] at the line of the offending entry (column 0):
/// [`FormatErrorKind::SizeMismatch`], [`FormatErrorKind::OutOfBounds`],
/// [`FormatErrorKind::Blocked`] or [`FormatErrorKind::Duplicate`].
pub fn check_scen(entries: &[ScenEntry], grid: &Grid) -> Result<(), FormatError> {
    let mut starts: HashMap<Position, usize> = HashMap::with_capacity(entries.len());
    let mut goals: HashMap<Position, usize> = HashMap::with_capacity(entries.len());
    for entry in entries {
        let fail = |kind| Err(FormatError::new(entry.line, 0, kind));
        if (entry.width, entry.height) != (grid.width(), grid.height()) {
            return fail(FormatErrorKind::SizeMismatch {
                scen_width: entry.width,
                scen_height: entry.height,
                map_width: grid.width(),
                map_height: grid.height(),
            });
        }
        for (which, position, seen) in [
            (Endpoint::Start, entry.start, &mut starts),
            (Endpoint::Goal, entry.goal, &mut goals),
        ] {
            let Some(cell) = grid.cell_at(position) else {
                return fail(FormatErrorKind::OutOfBounds {
                    which,
                    position,
                    width: grid.width(),
                    height: grid.height(),
                });
            };
            if grid.is_blocked(cell) {
                return fail(FormatErrorKind::Blocked { which, position });
            }
            match seen.entry(position) {
                Entry::Occupied(first) => {
                    return fail(FormatErrorKind::Duplicate {
                        which,
                        position,
                        first_line: *first.get(),
                    });
                }
                Entry::Vacant(slot) => {
                    slot.insert(entry.line);
                }
            }
        }
    }
    Ok(())
}

/// Write `grid` as a MovingAI `.map` text: header `type octile`, `height H`, `width W`, `map`,
/// then one line per row, `@` for an obstacle and `.` otherwise.
///
/// [`parse_movingai_map`] reads the text back to an equal grid.
#[must_use]
pub fn write_movingai_map(grid: &Grid) -> String {
    let width = grid.width() as usize;
    let header = format!(
        "type octile\nheight {}\nwidth {}\nmap\n",
        grid.height(),
        grid.width()
    );
    let mut out = String::with_capacity(header.len() + (width + 1) * grid.height() as usize);
    out.push_str(&header);
    for row in grid.blocked_cells().chunks(width) {
        out.extend(row.iter().map(|&b| if b { '@' } else { '.' }));
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_formats_by_file_name() {
        assert_eq!(MapFormat::of_file_name("maps/a.map"), MapFormat::MovingAi);
        assert_eq!(MapFormat::of_file_name("A.MAP"), MapFormat::MovingAi);
        assert_eq!(MapFormat::of_file_name("grid.txt"), MapFormat::TextGrid);
        assert_eq!(MapFormat::of_file_name("map"), MapFormat::TextGrid);
        let e = MapFormat::TextGrid.parse("...\n...\n", 4).unwrap_err();
        assert!(e.is_too_large(), "{e}");
        assert!(!MapFormat::TextGrid
            .parse("..x\n", 10)
            .unwrap_err()
            .is_too_large());
    }
    use crate::map::DEFAULT_MAX_CELLS;

    const EMPTY_32: &str = include_str!("../../../../tests/data/maps/empty-32-32.map");
    const RANDOM_10: &str = include_str!("../../../../tests/data/maps/random-32-32-10.map");
    const RANDOM_10_SCEN: &str =
        include_str!("../../../../tests/data/maps/random-32-32-10-random-1.scen");
    const RANDOM_20: &str = include_str!("../../../../tests/data/maps/random-32-32-20.map");
    const MAZE: &str = include_str!("../../../../tests/data/maps/maze-32-32-2.map");
    const ROOM: &str = include_str!("../../../../tests/data/maps/room-64-64-8.map");
    const WAREHOUSE: &str = include_str!("../../../../tests/data/maps/warehouse-10-20-10-2-1.map");

    fn map(text: &str) -> Grid {
        parse_movingai_map(text, DEFAULT_MAX_CELLS).unwrap()
    }

    fn blocked(grid: &Grid, x: u32, y: u32) -> bool {
        grid.is_blocked(grid.cell(x, y))
    }

    /// The error of parsing a MovingAI map, as (line, column, kind).
    fn map_err(text: &str) -> (usize, usize, FormatErrorKind) {
        let e = parse_movingai_map(text, DEFAULT_MAX_CELLS).unwrap_err();
        (e.line, e.column, e.kind)
    }

    fn text_err(text: &str) -> (usize, usize, FormatErrorKind) {
        let e = parse_text_grid(text, DEFAULT_MAX_CELLS).unwrap_err();
        (e.line, e.column, e.kind)
    }

    fn scen_err(text: &str) -> (usize, usize, FormatErrorKind) {
        let e = parse_scen(text).unwrap_err();
        (e.line, e.column, e.kind)
    }

    const HEAD_2X3: &str = "type octile\nheight 2\nwidth 3\nmap\n";

    // ---- benchmark maps ----

    #[test]
    fn benchmark_maps_parse_with_known_cells() {
        let g = map(EMPTY_32);
        assert_eq!((g.width(), g.height(), g.obstacle_count()), (32, 32, 0));

        let g = map(RANDOM_10);
        assert_eq!((g.width(), g.height(), g.obstacle_count()), (32, 32, 102));
        assert!(!blocked(&g, 0, 0));
        assert!(blocked(&g, 7, 0));
        assert!(blocked(&g, 31, 1));

        // 204 `@` and one `T` at (30, 17).
        let g = map(RANDOM_20);
        assert_eq!((g.width(), g.height(), g.obstacle_count()), (32, 32, 205));
        assert!(blocked(&g, 30, 17));
        assert!(!blocked(&g, 28, 17));

        let g = map(MAZE);
        assert_eq!((g.width(), g.height(), g.obstacle_count()), (32, 32, 358));
        assert!((0..32).all(|x| blocked(&g, x, 0)));
        assert!(!blocked(&g, 1, 1));
        assert!(blocked(&g, 3, 1));

        let g = map(ROOM);
        assert_eq!((g.width(), g.height(), g.obstacle_count()), (64, 64, 864));
        assert!(blocked(&g, 0, 0));
        assert!(!blocked(&g, 3, 0));
        assert!(blocked(&g, 8, 63));

        let g = map(WAREHOUSE);
        assert_eq!((g.width(), g.height(), g.obstacle_count()), (161, 63, 4444));
        assert!(blocked(&g, 0, 1));
        assert!(!blocked(&g, 1, 1));
        assert!(blocked(&g, 26, 2));
        assert!(!blocked(&g, 36, 2));
    }

    #[test]
    fn benchmark_scenario_parses_and_fits_its_map() {
        let entries = parse_scen(RANDOM_10_SCEN).unwrap();
        assert_eq!(entries.len(), 461);
        let first = &entries[0];
        assert_eq!(first.line, 2);
        assert_eq!(first.bucket, 3);
        assert_eq!(first.map, "random-32-32-10.map");
        assert_eq!((first.width, first.height), (32, 32));
        assert_eq!(first.start, Position::new(11, 6));
        assert_eq!(first.goal, Position::new(7, 18));
        assert!((first.optimal_length - 13.656_854_25).abs() < 1e-9);
        assert_eq!(entries[460].line, 462);

        let grid = map(RANDOM_10);
        check_scen(&entries, &grid).unwrap();
        assert_eq!(scen_map_mismatch(&entries, "random-32-32-10.map"), None);
        assert_eq!(
            scen_map_mismatch(&entries, "/data/maps/random-32-32-10.map"),
            None
        );
        let e = scen_map_mismatch(&entries, "random-32-32-20.map").unwrap();
        assert_eq!(e.location(), Some((2, 0)));
        assert!(matches!(e.kind, FormatErrorKind::MapMismatch { .. }));
    }

    // ---- MovingAI map: accepted variants ----

    #[test]
    fn round_trip_write_then_parse() {
        for text in [EMPTY_32, RANDOM_20, ROOM, WAREHOUSE] {
            let g = map(text);
            let written = write_movingai_map(&g);
            assert_eq!(map(&written), g);
        }
        let mut g = Grid::new(3, 2).unwrap();
        g.set_blocked(g.cell(2, 0), true);
        assert_eq!(
            write_movingai_map(&g),
            "type octile\nheight 2\nwidth 3\nmap\n..@\n...\n"
        );
        // The benchmark files only use `.`, `@` and `T`: written back with `@` for `T`.
        assert_eq!(write_movingai_map(&map(RANDOM_10)), RANDOM_10);
    }

    #[test]
    fn lorr_maps_read_at_and_t_as_obstacles_and_the_rest_as_free() {
        let g = parse_lorr_map("type octile\nheight 1\nwidth 5\nmap\n.ES@T\n", 100).unwrap();
        assert_eq!(
            (0..5).map(|c| g.is_blocked(c)).collect::<Vec<_>>(),
            [false, false, false, true, true]
        );
        assert!(parse_movingai_map("type octile\nheight 1\nwidth 5\nmap\n.ES@T\n", 100).is_err());
        let e = parse_lorr_map("type octile\nheight 2\nwidth 5\nmap\n.....\n", 100).unwrap_err();
        assert_eq!(e.line, 6, "{e}");
    }

    #[test]
    fn map_accepts_crlf_any_type_swapped_sizes_and_trailing_blank_lines() {
        let g = map("type octile\r\nheight 2\r\nwidth 3\r\nmap\r\n.G@\r\nSOW\r\n\r\n\n");
        assert_eq!((g.width(), g.height()), (3, 2));
        let flags: Vec<bool> = g.blocked_cells().to_vec();
        assert_eq!(flags, vec![false, false, true, false, true, true]);

        let g = map("type tile\nwidth 3\nheight 2\nmap\n...\nT..");
        assert_eq!((g.width(), g.height(), g.obstacle_count()), (3, 2, 1));
        assert!(blocked(&g, 0, 1));
    }

    // ---- MovingAI map: errors ----

    #[test]
    fn map_empty_file() {
        for text in ["", "\n\n", "  \r\n\t\n"] {
            assert_eq!(map_err(text), (0, 0, FormatErrorKind::EmptyFile));
        }
        let e = parse_movingai_map("", 10).unwrap_err();
        assert_eq!(e.to_string(), "empty file");
        assert_eq!(e.location(), None);
    }

    #[test]
    fn map_misspelled_type_line() {
        let (line, col, kind) = map_err("typ octile\nheight 2\nwidth 3\nmap\n");
        assert_eq!((line, col), (1, 1));
        assert_eq!(
            kind,
            FormatErrorKind::ExpectedHeader {
                expected: "`type <name>`",
                found: "typ octile".into()
            }
        );
    }

    #[test]
    fn map_type_without_name_or_missing() {
        let (line, col, kind) = map_err("type\nheight 2\nwidth 3\nmap\n...\n...\n");
        assert_eq!((line, col), (1, 1));
        assert!(matches!(kind, FormatErrorKind::ExpectedHeader { .. }));
        // No type line at all: the height line is where `type` was expected.
        let (line, col, kind) = map_err("height 2\nwidth 3\nmap\n...\n...\n");
        assert_eq!((line, col), (1, 1));
        assert!(
            matches!(kind, FormatErrorKind::ExpectedHeader { found, .. } if found == "height 2")
        );
    }

    #[test]
    fn map_misspelled_height_line() {
        let (line, col, kind) = map_err("type octile\nheigth 2\nwidth 3\nmap\n...\n...\n");
        assert_eq!((line, col), (2, 1));
        assert_eq!(
            kind,
            FormatErrorKind::ExpectedHeader {
                expected: "`height <H>` or `width <W>`",
                found: "heigth 2".into()
            }
        );
    }

    #[test]
    fn map_missing_width_line() {
        let (line, col, kind) = map_err("type octile\nheight 2\nmap\n...\n...\n");
        assert_eq!((line, col), (3, 1));
        assert!(matches!(
            kind,
            FormatErrorKind::ExpectedHeader {
                expected: "`width <W>`",
                ..
            }
        ));
    }

    #[test]
    fn map_duplicate_size_line() {
        let (line, col, kind) = map_err("type octile\nheight 2\n height 3\nmap\n");
        assert_eq!((line, col), (3, 2));
        assert_eq!(kind, FormatErrorKind::DuplicateHeader { key: "height" });
    }

    #[test]
    fn map_non_numeric_size() {
        let (line, col, kind) = map_err("type octile\nheight two\nwidth 3\nmap\n");
        assert_eq!((line, col), (2, 8));
        assert_eq!(
            kind,
            FormatErrorKind::BadSize {
                key: "height",
                value: "two".into()
            }
        );
        let (line, col, kind) = map_err("type octile\nheight 2\nwidth  -3\nmap\n");
        assert_eq!((line, col), (3, 8));
        assert!(matches!(
            kind,
            FormatErrorKind::BadSize { key: "width", .. }
        ));
        // Past u64.
        let (line, col, kind) = map_err("type octile\nheight 99999999999999999999999\nwidth 3\n");
        assert_eq!((line, col), (2, 8));
        assert!(matches!(
            kind,
            FormatErrorKind::BadSize { key: "height", .. }
        ));
    }

    #[test]
    fn map_missing_size_value() {
        let (line, col, kind) = map_err("type octile\nheight\nwidth 3\nmap\n");
        assert_eq!((line, col), (2, 7));
        assert_eq!(
            kind,
            FormatErrorKind::BadSize {
                key: "height",
                value: String::new()
            }
        );
    }

    #[test]
    fn map_zero_size() {
        let (line, col, kind) = map_err("type octile\nheight 2\nwidth 0\nmap\n");
        assert_eq!((line, col), (3, 7));
        assert_eq!(kind, FormatErrorKind::ZeroSize { key: "width" });
    }

    #[test]
    fn map_missing_map_line() {
        let (line, col, kind) = map_err("type octile\nheight 2\nwidth 3\nmaps\n...\n...\n");
        assert_eq!((line, col), (4, 1));
        assert!(matches!(
            kind,
            FormatErrorKind::ExpectedHeader {
                expected: "`map`",
                ..
            }
        ));
        // Rows right after the sizes.
        let (line, _, kind) = map_err("type octile\nheight 2\nwidth 3\n...\n...\n");
        assert_eq!(line, 4);
        assert!(
            matches!(kind, FormatErrorKind::ExpectedHeader { expected: "`map`", found } if found == "...")
        );
    }

    #[test]
    fn map_header_cut_short() {
        let (line, col, kind) = map_err("type octile\nheight 2\n\n");
        assert_eq!((line, col), (3, 0));
        assert_eq!(
            kind,
            FormatErrorKind::UnexpectedEnd {
                expected: "`width <W>`"
            }
        );
        let (line, _, kind) = map_err("type octile\nheight 2\nwidth 3");
        assert_eq!(line, 4);
        assert_eq!(kind, FormatErrorKind::UnexpectedEnd { expected: "`map`" });
    }

    #[test]
    fn map_too_large_is_refused_before_allocation() {
        // 100000 × 100000 cells would take 10 GB: refused from the header alone.
        let e = parse_movingai_map(
            "type octile\nheight 100000\nwidth 100000\nmap\n",
            DEFAULT_MAX_CELLS,
        )
        .unwrap_err();
        assert_eq!(e.location(), None);
        assert!(matches!(
            e.kind,
            FormatErrorKind::Grid(GridError::TooLarge {
                cells: 10_000_000_000,
                ..
            })
        ));
        let e = parse_movingai_map(&format!("{HEAD_2X3}...\n...\n"), 5).unwrap_err();
        assert!(matches!(
            e.kind,
            FormatErrorKind::Grid(GridError::TooLarge { limit: 5, .. })
        ));
        assert!(e.to_string().starts_with("the map is too large"));
        assert!(parse_movingai_map(&format!("{HEAD_2X3}...\n...\n"), 6).is_ok());
    }

    #[test]
    fn map_short_row() {
        let (line, col, kind) = map_err(&format!("{HEAD_2X3}...\n..\n"));
        assert_eq!((line, col), (6, 3));
        assert_eq!(
            kind,
            FormatErrorKind::RowLength {
                expected: 3,
                found: 2
            }
        );
        // An empty line inside the map is a row of 0 cells.
        let (line, col, kind) = map_err(&format!("{HEAD_2X3}\n...\n"));
        assert_eq!((line, col), (5, 1));
        assert_eq!(
            kind,
            FormatErrorKind::RowLength {
                expected: 3,
                found: 0
            }
        );
    }

    #[test]
    fn map_long_row() {
        let (line, col, kind) = map_err(&format!("{HEAD_2X3}....\n...\n"));
        assert_eq!((line, col), (5, 4));
        assert_eq!(
            kind,
            FormatErrorKind::RowLength {
                expected: 3,
                found: 4
            }
        );
        // A trailing space counts as a cell.
        let (line, col, _) = map_err(&format!("{HEAD_2X3}...\n... \n"));
        assert_eq!((line, col), (6, 4));
    }

    #[test]
    fn map_too_few_rows() {
        let (line, col, kind) = map_err(&format!("{HEAD_2X3}...\n"));
        assert_eq!((line, col), (6, 0));
        assert_eq!(
            kind,
            FormatErrorKind::MissingRows {
                expected: 2,
                found: 1
            }
        );
        let (line, _, kind) = map_err(&format!("{HEAD_2X3}...\n\n\n"));
        assert_eq!(line, 6);
        assert!(matches!(
            kind,
            FormatErrorKind::MissingRows { found: 1, .. }
        ));
        let (line, _, kind) = map_err(HEAD_2X3);
        assert_eq!(line, 5);
        assert!(matches!(
            kind,
            FormatErrorKind::MissingRows { found: 0, .. }
        ));
    }

    #[test]
    fn map_unknown_cell() {
        let e = parse_movingai_map(&format!("{HEAD_2X3}...\n.x.\n"), 100).unwrap_err();
        assert_eq!(e.location(), Some((6, 2)));
        assert_eq!(
            e.kind,
            FormatErrorKind::UnknownCell {
                ch: 'x',
                expected: MAP_CELLS
            }
        );
        assert_eq!(
            e.to_string(),
            "6:2: unknown cell 'x' (expected one of . G S @ O T W)"
        );
        // Non-printable characters are escaped; `#` belongs to the text grid only.
        let e = parse_movingai_map(&format!("{HEAD_2X3}..\t\n...\n"), 100).unwrap_err();
        assert_eq!(e.location(), Some((5, 3)));
        assert!(e.to_string().starts_with("5:3: unknown cell '\\t'"));
        let (line, col, kind) = map_err(&format!("{HEAD_2X3}...\n#..\n"));
        assert_eq!((line, col), (6, 1));
        assert!(matches!(kind, FormatErrorKind::UnknownCell { ch: '#', .. }));
        // Columns count characters, not bytes.
        let (line, col, kind) = map_err(&format!("{HEAD_2X3}é..\n...\n"));
        assert_eq!((line, col), (5, 1));
        assert!(matches!(kind, FormatErrorKind::UnknownCell { ch: 'é', .. }));
    }

    #[test]
    fn map_trailing_garbage() {
        let (line, col, kind) = map_err(&format!("{HEAD_2X3}...\n...\n\n  ...\n"));
        assert_eq!((line, col), (8, 3));
        assert_eq!(kind, FormatErrorKind::TrailingGarbage { rows: 2 });
    }

    // ---- plain text grid ----

    #[test]
    fn text_grid_parses_with_comments_and_crlf() {
        let g = parse_text_grid("; demo\r\n\r\n..#\r\n@..  \r\n ; more\n...\n", 100).unwrap();
        assert_eq!((g.width(), g.height(), g.obstacle_count()), (3, 3, 2));
        assert!(blocked(&g, 2, 0));
        assert!(blocked(&g, 0, 1));
    }

    #[test]
    fn text_grid_errors() {
        assert_eq!(text_err(""), (0, 0, FormatErrorKind::EmptyFile));
        assert_eq!(
            text_err("; only\n;comments\n"),
            (0, 0, FormatErrorKind::NoRows)
        );
        assert_eq!(
            text_err("...\n; c\n....\n"),
            (
                3,
                4,
                FormatErrorKind::RowLength {
                    expected: 3,
                    found: 4
                }
            )
        );
        assert_eq!(
            text_err("...\n.\n"),
            (
                2,
                2,
                FormatErrorKind::RowLength {
                    expected: 3,
                    found: 1
                }
            )
        );
        assert_eq!(
            text_err("..\n.T\n"),
            (
                2,
                2,
                FormatErrorKind::UnknownCell {
                    ch: 'T',
                    expected: TEXT_CELLS
                }
            )
        );
        let e = parse_text_grid("...\n...\n", 5).unwrap_err();
        assert!(matches!(
            e.kind,
            FormatErrorKind::Grid(GridError::TooLarge { .. })
        ));
    }

    // ---- scenarios ----

    const ROW: &str = "0\tm.map\t4\t3\t0\t0\t3\t2\t5.0";

    #[test]
    fn scen_accepts_spaces_version_1_0_and_blank_lines() {
        let entries = parse_scen("\nversion 1.0\r\n\n2 dir/m.map 4 3 1 0 0 2 3.5\r\n\n").unwrap();
        assert_eq!(entries.len(), 1);
        let e = &entries[0];
        assert_eq!(e.line, 4);
        assert_eq!((e.bucket, e.map.as_str()), (2, "dir/m.map"));
        assert_eq!(
            (e.start, e.goal),
            (Position::new(1, 0), Position::new(0, 2))
        );
        assert_eq!(e.optimal_length, 3.5);
    }

    #[test]
    fn scen_version_errors() {
        assert_eq!(scen_err(""), (0, 0, FormatErrorKind::EmptyFile));
        assert_eq!(scen_err(" \n\n"), (0, 0, FormatErrorKind::EmptyFile));
        assert_eq!(
            scen_err(&format!("version 2\n{ROW}\n")),
            (
                1,
                1,
                FormatErrorKind::BadVersion {
                    found: "version 2".into()
                }
            )
        );
        // Missing version line: the first entry is where it was expected.
        let (line, col, kind) = scen_err(&format!("\n{ROW}\n"));
        assert_eq!((line, col), (2, 1));
        assert!(matches!(kind, FormatErrorKind::BadVersion { .. }));
        assert_eq!(
            scen_err("version 1\n\n"),
            (0, 0, FormatErrorKind::NoEntries)
        );
    }

    #[test]
    fn scen_field_count_errors() {
        let (line, col, kind) = scen_err("version 1\n0\tm.map\t4\t3\t0\t0\t3\t2\n");
        assert_eq!((line, col), (2, 20));
        assert_eq!(
            kind,
            FormatErrorKind::FieldCount {
                expected: 9,
                found: 8
            }
        );
        let (line, col, kind) = scen_err(&format!("version 1\n{ROW}\n{ROW}\t7\n"));
        assert_eq!((line, col), (3, 25));
        assert_eq!(
            kind,
            FormatErrorKind::FieldCount {
                expected: 9,
                found: 10
            }
        );
    }

    #[test]
    fn scen_bad_fields_are_named() {
        let e = parse_scen("version 1\n0\tm.map\t4\t3\tx1\t0\t3\t2\t5\n").unwrap_err();
        assert_eq!(e.location(), Some((2, 13)));
        assert_eq!(
            e.kind,
            FormatErrorKind::BadField {
                field: "start x",
                expected: "a non-negative integer",
                value: "x1".into()
            }
        );
        assert_eq!(
            e.to_string(),
            "2:13: field `start x` must be a non-negative integer, found \"x1\""
        );
        let (line, col, kind) = scen_err("version 1\n0 m.map 4 3 0 0 3 -2 5\n");
        assert_eq!((line, col), (2, 19));
        assert!(matches!(
            kind,
            FormatErrorKind::BadField {
                field: "goal y",
                ..
            }
        ));
        let (line, col, kind) = scen_err("version 1\n0 m.map 4 3 0 0 3 2 NaN\n");
        assert_eq!((line, col), (2, 21));
        assert!(matches!(
            kind,
            FormatErrorKind::BadField {
                field: "optimal length",
                ..
            }
        ));
        let (_, _, kind) = scen_err("version 1\nb m.map 4 3 0 0 3 2 1\n");
        assert!(matches!(
            kind,
            FormatErrorKind::BadField {
                field: "bucket",
                ..
            }
        ));
        let (line, col, kind) = scen_err("version 1\n0\t\t4\t3\t0\t0\t3\t2\t1\n");
        assert_eq!((line, col), (2, 3));
        assert!(matches!(
            kind,
            FormatErrorKind::BadField { field: "map", .. }
        ));
        let (_, _, kind) = scen_err("version 1\n0 m.map 4 3.0 0 0 3 2 1\n");
        assert!(matches!(
            kind,
            FormatErrorKind::BadField {
                field: "map height",
                ..
            }
        ));
    }

    /// A 4×3 grid with an obstacle at (1, 1), and a scenario text over it.
    fn small_grid() -> Grid {
        parse_text_grid("....\n.#..\n....\n", 100).unwrap()
    }

    /// `check_scen`, then with `name` the map names (a warning, here as an error).
    fn check(rows: &[&str], name: Option<&str>) -> Result<(), FormatError> {
        let text = format!("version 1\n{}\n", rows.join("\n"));
        let entries = parse_scen(&text).unwrap();
        check_scen(&entries, &small_grid())?;
        name.and_then(|n| scen_map_mismatch(&entries, n))
            .map_or(Ok(()), Err)
    }

    #[test]
    fn check_scen_accepts_a_good_scenario() {
        let rows = [ROW, "0\tC:\\maps\\m.map\t4\t3\t1\t0\t0\t0\t1"];
        check(&rows, Some("m.map")).unwrap();
        check(&rows, Some("/elsewhere/m.map")).unwrap();
    }

    #[test]
    fn check_scen_errors_name_the_entry_line() {
        let at = |rows: &[&str], name| {
            let e = check(rows, name).unwrap_err();
            (e.line, e.column, e.kind)
        };
        assert_eq!(
            at(&[ROW, "0\tother.map\t4\t3\t1\t0\t0\t0\t1"], Some("m.map")),
            (
                3,
                0,
                FormatErrorKind::MapMismatch {
                    found: "other.map".into(),
                    expected: "m.map".into()
                }
            )
        );
        assert_eq!(
            at(&["0\tm.map\t3\t4\t0\t0\t3\t2\t5"], None),
            (
                2,
                0,
                FormatErrorKind::SizeMismatch {
                    scen_width: 3,
                    scen_height: 4,
                    map_width: 4,
                    map_height: 3
                }
            )
        );
        assert_eq!(
            at(&[ROW, "0\tm.map\t4\t3\t4\t0\t0\t0\t1"], None),
            (
                3,
                0,
                FormatErrorKind::OutOfBounds {
                    which: Endpoint::Start,
                    position: Position::new(4, 0),
                    width: 4,
                    height: 3
                }
            )
        );
        assert_eq!(
            at(&["0\tm.map\t4\t3\t0\t0\t1\t3\t1"], None).2,
            FormatErrorKind::OutOfBounds {
                which: Endpoint::Goal,
                position: Position::new(1, 3),
                width: 4,
                height: 3
            }
        );
        assert_eq!(
            at(&[ROW, "0\tm.map\t4\t3\t2\t2\t1\t1\t1"], None),
            (
                3,
                0,
                FormatErrorKind::Blocked {
                    which: Endpoint::Goal,
                    position: Position::new(1, 1)
                }
            )
        );
        assert_eq!(
            at(&["0\tm.map\t4\t3\t1\t1\t0\t0\t1"], None).2,
            FormatErrorKind::Blocked {
                which: Endpoint::Start,
                position: Position::new(1, 1)
            }
        );
        let (line, col, kind) = at(&[ROW, "", "0\tm.map\t4\t3\t0\t0\t2\t2\t1"], None);
        assert_eq!((line, col), (4, 0));
        assert_eq!(
            kind,
            FormatErrorKind::Duplicate {
                which: Endpoint::Start,
                position: Position::new(0, 0),
                first_line: 2
            }
        );
        let e = check(&[ROW, "0\tm.map\t4\t3\t1\t0\t3\t2\t1"], None).unwrap_err();
        assert_eq!(e.location(), Some((3, 0)));
        assert_eq!(
            e.to_string(),
            "3: goal (3, 2) is already used by the entry on line 2"
        );
    }

    #[test]
    fn long_lines_are_shortened_in_errors() {
        let long = format!("typ {}", "o".repeat(200));
        let (_, _, kind) = map_err(&long);
        let FormatErrorKind::ExpectedHeader { found, .. } = kind else {
            panic!("expected a header error, got {kind:?}");
        };
        assert_eq!(found.chars().count(), EXCERPT_CHARS + 1);
        assert!(found.ends_with('…'));
    }
}
