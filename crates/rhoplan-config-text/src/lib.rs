//! The text of a config file: its tables and keys checked against the settings, with the
//! place of every key, and toml's errors told with the file, the key, its line and column.
//!
//! A crate of its own so that the command (`src/settings.rs`) and the Python package's
//! `Config.from_toml` (`crates/rhoplan-py/src/config.rs`) give one message for one file. It
//! reads no file: callers pass the text and the path to name. It depends on `toml`, `toml_edit` (toml's own parser, for the spans of keys) and
//! `strsim` (for "did you mean").

use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The keys of `[map]`.
const MAP_KEYS: [&str; 2] = ["file", "scen"];

/// Where the keys of a config file are.
#[derive(Debug, Default, Clone)]
pub struct Places {
    path: PathBuf,
    /// `table.key` → (line, column) of the key, and the byte range of its value.
    keys: HashMap<String, ((usize, usize), Range<usize>)>,
}

impl Places {
    /// The line and column of `key` of `[table]` (`width/height`: of the first of them the
    /// file sets), if the file sets it.
    pub fn place(&self, table: &str, key: &str) -> Option<(usize, usize)> {
        key.split('/')
            .find_map(|k| self.keys.get(&format!("{table}.{k}")))
            .map(|(at, _)| *at)
    }

    /// `file:line:column: ` of `key` of `[table]`, or `file: ` when the file does not set it.
    pub fn prefix(&self, table: &str, key: &str) -> String {
        match self.place(table, key) {
            Some((line, col)) => format!("{}:{line}:{col}: ", self.path.display()),
            None => format!("{}: ", self.path.display()),
        }
    }

    /// The key whose value holds byte `offset`, as (table, key).
    fn key_at(&self, offset: usize) -> Option<(&str, &str)> {
        self.keys
            .iter()
            .filter(|(_, (_, value))| value.contains(&offset))
            .min_by_key(|(_, (_, value))| value.len())
            .and_then(|(k, _)| k.split_once('.'))
    }
}

/// The option of `options` closest to `word`, if one is close (Jaro–Winkler similarity at
/// least 0.8, as a misspelling is).
fn closest<'a>(word: &str, options: &[&'a str]) -> Option<&'a str> {
    options
        .iter()
        .map(|o| (strsim::jaro_winkler(word, o), *o))
        .filter(|(score, _)| *score >= 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, o)| o)
}

/// The 1-based line and column (in characters) of byte `offset` of `text`.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// `file:line:column: message` for byte `offset` of `text` (`file: message` without one),
/// on one line.
fn located(path: &Path, text: &str, offset: Option<usize>, message: &str) -> String {
    let place = offset
        .map(|offset| {
            let (line, col) = line_col(text, offset);
            format!(":{line}:{col}")
        })
        .unwrap_or_default();
    // toml's messages may run over lines: the message stays one line.
    let message = message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    format!("{}{place}: {message}", path.display())
}

/// Check the TOML syntax, the tables and the keys of the config file `path` with `text`
/// against the `[simulation]` keys `simulation` (and `[map]`'s `file` and `scen`), and note
/// where every key is. The error names the file, the table or key, its line and column, and
/// the key meant when the name is close to one.
pub fn check_keys(path: &Path, text: &str, simulation: &[&str]) -> Result<Places, String> {
    use toml_edit::{Item, TableLike, Value};
    let doc = toml_edit::ImDocument::parse(text)
        .map_err(|e| located(path, text, e.span().map(|s| s.start), e.message()))?;
    let mut places = Places {
        path: path.to_path_buf(),
        keys: HashMap::new(),
    };
    let root = doc.as_table();
    for (name, item) in root.iter() {
        let at = root
            .key(name)
            .and_then(|k| k.span())
            .or_else(|| item.span());
        let fail = |message: String| located(path, text, at.map(|s| s.start), &message);
        match name {
            "simulation" | "map" => {}
            other if simulation.contains(&other) => {
                return Err(fail(format!(
                    "key `{other}` outside a table: settings go under [simulation]"
                )))
            }
            other if MAP_KEYS.contains(&other) => {
                return Err(fail(format!(
                    "key `{other}` outside a table: map files go under [map]"
                )))
            }
            other => {
                let hint = closest(other, &["simulation", "map"]).map_or_else(
                    || "a config file has the tables [simulation] and [map]".to_string(),
                    |t| format!("did you mean `{t}`?"),
                );
                return Err(fail(format!("unknown table `{other}` ({hint})")));
            }
        };
        let table: &dyn TableLike = match item {
            Item::Table(t) => t,
            Item::Value(Value::InlineTable(t)) => t,
            Item::ArrayOfTables(_) => {
                return Err(fail(format!(
                    "[[{name}]] is an array of tables, and a config file has one [{name}] \
                     table: write [{name}] (single brackets) once"
                )))
            }
            _ => {
                return Err(fail(format!(
                    "`{name}` must be a table: write [{name}] on a line of its own and its keys \
                     below it"
                )))
            }
        };
        for (key, value) in table.iter() {
            let key_at = table.key(key).and_then(|k| k.span());
            let start = key_at.as_ref().map(|s| s.start);
            if let Some(message) = unknown_key(name, key, simulation) {
                return Err(located(path, text, start, &message));
            }
            let value_span = value.span().or(key_at).unwrap_or(0..0);
            places.keys.insert(
                format!("{name}.{key}"),
                (line_col(text, start.unwrap_or(0)), value_span),
            );
        }
    }
    Ok(places)
}

/// The error of key `key` in `[table]` when it is not one of the table's keys (`simulation`
/// the keys of `[simulation]`): it names the key and the table, and the key meant when the
/// name is close to one, or the table it belongs in.
pub fn unknown_key(table: &str, key: &str, simulation: &[&str]) -> Option<String> {
    let (keys, other, other_keys): (&[&str], &str, &[&str]) = if table == "map" {
        (&MAP_KEYS, "simulation", simulation)
    } else {
        (simulation, "map", &MAP_KEYS)
    };
    if keys.contains(&key) {
        return None;
    }
    let hint = if other_keys.contains(&key) {
        format!("it belongs in [{other}]")
    } else if let Some(k) = closest(key, keys) {
        format!("did you mean `{k}`?")
    } else {
        format!("the keys of [{table}]: {}", keys.join(", "))
    };
    Some(format!("unknown key `{key}` in [{table}] ({hint})"))
}

/// A message about key `key` of `[table]`: `key: message` for a setting of `[simulation]` (as
/// the command names settings everywhere: `invalid setting robots: …`), `` `key` in [map]:
/// message `` for `[map]`.
pub fn keyed(table: &str, key: &str, message: &str) -> String {
    if table == "simulation" {
        format!("{key}: {message}")
    } else {
        format!("`{key}` in [{table}]: {message}")
    }
}

/// toml's error reading the checked file (a value of the wrong type, or one its own parser
/// refuses), with the file, the key and the value's line and column.
pub fn type_error(path: &Path, text: &str, places: &Places, e: &toml::de::Error) -> String {
    let start = e.span().map(|s| s.start);
    let plain = plain_types(e.message());
    let message = match start.and_then(|offset| places.key_at(offset)) {
        Some((table, key)) => keyed(table, key, &plain),
        None => plain,
    };
    located(path, text, start, &message)
}

/// A reader's message with the Rust type it expected said as a user would
/// (`expected usize` → `expected a whole number from 0`, `expected f64` → `expected a
/// number`); the rest of the message as it is.
pub fn plain_types(message: &str) -> String {
    const PLAIN: [(&str, &str); 12] = [
        ("usize", "a whole number from 0"),
        ("u64", "a whole number from 0"),
        ("u32", "a whole number from 0 to 4294967295"),
        ("u16", "a whole number from 0 to 65535"),
        ("u8", "a whole number from 0 to 255"),
        ("isize", "a whole number"),
        ("i64", "a whole number"),
        ("i32", "a whole number"),
        ("f64", "a number"),
        ("f32", "a number"),
        ("bool", "true or false"),
        ("a boolean", "true or false"),
    ];
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(at) = rest.find("expected ") {
        let (head, tail) = rest.split_at(at + "expected ".len());
        out.push_str(head);
        let word_ends = |n: usize| {
            tail[n..]
                .chars()
                .next()
                .is_none_or(|c| !c.is_ascii_alphanumeric() && c != '_')
        };
        match PLAIN
            .iter()
            .find(|(rust, _)| tail.starts_with(rust) && word_ends(rust.len()))
        {
            Some((rust, plain)) => {
                out.push_str(plain);
                rest = &tail[rust.len()..];
            }
            None => rest = tail,
        }
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const KEYS: [&str; 4] = ["robots", "visibility", "communication", "steps"];

    #[test]
    fn rust_types_are_said_plainly() {
        assert_eq!(
            plain_types("invalid type: string \"x\", expected usize"),
            "invalid type: string \"x\", expected a whole number from 0"
        );
        assert_eq!(
            plain_types("invalid value: integer `-2`, expected u32"),
            "invalid value: integer `-2`, expected a whole number from 0 to 4294967295"
        );
        assert_eq!(plain_types("expected a boolean"), "expected true or false");
        // Only whole words: a name that starts like a type is left alone.
        assert_eq!(
            plain_types("expected u32x, expected `once`"),
            "expected u32x, expected `once`"
        );
    }

    #[test]
    fn close_names_are_suggested_and_far_ones_are_not() {
        assert_eq!(closest("visiblity", &KEYS), Some("visibility"));
        assert_eq!(closest("robts", &KEYS), Some("robots"));
        assert_eq!(closest("xyzzy", &KEYS), None);
    }

    #[test]
    fn keys_have_their_places_and_errors_theirs() {
        let path = Path::new("c.toml");
        let text = "# settings\n[simulation]\n  robots = 3\n\n[map]\nfile = \"m.map\"\n";
        let places = check_keys(path, text, &KEYS).unwrap();
        assert_eq!(places.place("simulation", "robots"), Some((3, 3)));
        assert_eq!(places.place("map", "file"), Some((6, 1)));
        assert_eq!(places.place("simulation", "steps/robots"), Some((3, 3)));
        assert_eq!(places.prefix("simulation", "steps"), "c.toml: ");
        let e = check_keys(path, "[simulation]\nstesp = 3\n", &KEYS).unwrap_err();
        assert_eq!(
            e,
            "c.toml:2:1: unknown key `stesp` in [simulation] (did you mean `steps`?)"
        );
        // A multi-byte character before the error counts as one column.
        let text = "[simulation]\nrobots = \"é\" \"x\"\n";
        let e = check_keys(path, text, &KEYS).unwrap_err();
        assert!(e.starts_with("c.toml:2:14: "), "{e}");
    }
}
