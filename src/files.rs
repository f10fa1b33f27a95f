//! Reading inputs with their file name in every error, and writing outputs atomically.
//!
//! Every output is written to a temporary file in the destination folder and renamed over
//! the destination only when complete, so a killed or failed run leaves either the old file
//! or the new one, never a torn one.
//!
//! A temporary file is named after its target and the process that writes it,
//! `.rhoplan-tmp-<target name>-<pid>-<6 random letters or digits>`, so that the next command
//! writing the same target (or `paper --resume` in a study folder) recognises one left by a
//! killed process and removes it ([`remove_stale_temps`]); one whose process still runs is
//! left alone.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::error::{CliError, CliResult};

/// Read a whole text file; a missing or unreadable file is an input error.
pub fn read_text(path: &Path) -> Result<String, CliError> {
    utf8(path, read_bytes(path)?)
}

/// Parse the JSON `text` of the file `path` as a `what` (`a valid trace`, `an LoRR problem
/// file`); malformed JSON is an input error naming the file, line and column.
pub fn parse_json<T: serde::de::DeserializeOwned>(
    path: &Path,
    text: &str,
    what: &str,
) -> Result<T, CliError> {
    serde_json::from_str(text).map_err(|e| {
        CliError::input(anyhow::anyhow!(
            "{}:{}:{}: not {what}: {e}",
            path.display(),
            e.line(),
            e.column()
        ))
    })
}

/// Read a whole file; a missing or unreadable file is an input error.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, CliError> {
    std::fs::read(path)
        .with_context(|| format!("cannot read {}", path.display()))
        .map_err(CliError::input)
}

/// The bytes read from `path` as text; not UTF-8 is an input error naming the offset.
pub fn utf8(path: &Path, bytes: Vec<u8>) -> Result<String, CliError> {
    String::from_utf8(bytes).map_err(|e| {
        CliError::input(anyhow::anyhow!(
            "{}: not UTF-8 text (invalid byte at offset {})",
            path.display(),
            e.utf8_error().valid_up_to()
        ))
    })
}

/// The size of the file `path` for a message: `812 B`, `14.2 KiB`, `3.1 MiB`.
pub fn size_of(path: &Path) -> String {
    let Ok(bytes) = std::fs::metadata(path).map(|m| m.len()) else {
        return "size unknown".to_string();
    };
    match bytes {
        b if b < 1024 => format!("{b} B"),
        b if b < 1024 * 1024 => format!("{:.1} KiB", b as f64 / 1024.0),
        b => format!("{:.1} MiB", b as f64 / (1024.0 * 1024.0)),
    }
}

/// The folder of `path` (`.` for a bare file name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// The start of the temporary files' names of a target named `name`: `.rhoplan-tmp-<name>-`
/// (a long name cut to 100 characters, so that the temporary name stays a valid file name).
fn temp_prefix(name: &str) -> String {
    let cut: String = name.chars().take(100).collect();
    format!(".rhoplan-tmp-{cut}-")
}

/// Random letters or digits that end a temporary file's name.
const TEMP_RANDOM: usize = 6;

/// A builder of temporary files for `target`, in its folder: `.rhoplan-tmp-<name>-<pid>-XXXXXX`.
fn temp_file(target: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!("{}{}-", temp_prefix(&name), std::process::id());
    tempfile::Builder::new()
        .prefix(&prefix)
        .rand_bytes(TEMP_RANDOM)
        .tempfile_in(folder_of(target))
}

/// Whether process `pid` is running (this process; on Linux, any process in `/proc`).
/// Elsewhere only this process is known to run, and other processes' files count as stale.
fn running(pid: u32) -> bool {
    pid == std::process::id() || Path::new("/proc").join(pid.to_string()).exists()
}

/// The process of a temporary file named `file` of a target whose prefix is `prefix`, if
/// `file` is one: `<prefix><pid>-<TEMP_RANDOM letters or digits>`.
fn temp_owner(file: &str, prefix: &str) -> Option<u32> {
    let (pid, random) = file.strip_prefix(prefix)?.split_once('-')?;
    let ours = !pid.is_empty()
        && pid.bytes().all(|b| b.is_ascii_digit())
        && random.len() == TEMP_RANDOM
        && random.bytes().all(|b| b.is_ascii_alphanumeric());
    ours.then(|| pid.parse().ok()).flatten()
}

/// Remove the stale temporary files of the targets `names` in `dir`: those a killed process
/// left (its process no longer runs). Returns how many were removed; a folder that cannot be
/// read has none.
pub fn remove_stale_temps_in(dir: &Path, names: &[&str]) -> usize {
    let prefixes: Vec<String> = names.iter().map(|n| temp_prefix(n)).collect();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(file) = file.to_str() else { continue };
        let stale = prefixes
            .iter()
            .filter_map(|p| temp_owner(file, p))
            .any(|pid| !running(pid));
        if stale && entry.file_type().is_ok_and(|t| t.is_file()) {
            // Another command may have removed it first: nothing left to do then.
            if std::fs::remove_file(entry.path()).is_ok() {
                removed += 1;
            }
        }
    }
    removed
}

/// Remove the stale temporary files of the target `path` (see [`remove_stale_temps_in`]).
pub fn remove_stale_temps(path: &Path) -> usize {
    match path.file_name().map(|n| n.to_string_lossy()) {
        Some(name) => remove_stale_temps_in(folder_of(path), &[&name]),
        None => 0,
    }
}

/// Check, before any work, that `path` can be written: its folder exists and is a folder;
/// then remove the stale temporary files a killed command left for it.
pub fn check_output(path: &Path) -> Result<(), CliError> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if parent.exists() && !parent.is_dir() {
        return Err(CliError::input(anyhow::anyhow!(
            "cannot write {}: {} is not a folder",
            path.display(),
            parent.display()
        )));
    }
    if !parent.is_dir() {
        return Err(CliError::input(anyhow::anyhow!(
            "cannot write {}: folder {} does not exist",
            path.display(),
            parent.display()
        )));
    }
    if path.is_dir() {
        return Err(CliError::input(anyhow::anyhow!(
            "cannot write {}: it is a folder",
            path.display()
        )));
    }
    if let Err(e) = temp_file(path) {
        return Err(CliError::input(anyhow::anyhow!(
            "cannot write {}: folder {} is not writable ({e})",
            path.display(),
            parent.display()
        )));
    }
    remove_stale_temps(path);
    Ok(())
}

/// A file a command reads or writes, with the flag (or argument) that names it.
#[derive(Debug, Clone)]
pub struct Named {
    /// How the command line or config names it: `--trace`, `the trace`, `[map] file of c.toml`.
    pub by: String,
    /// The path as given.
    pub path: PathBuf,
    /// Written by the command (otherwise read).
    pub output: bool,
}

impl Named {
    /// An input named `by`.
    pub fn input(by: impl Into<String>, path: &Path) -> Self {
        Self {
            by: by.into(),
            path: path.to_path_buf(),
            output: false,
        }
    }

    /// An output named `by`.
    pub fn output(by: impl Into<String>, path: &Path) -> Self {
        Self {
            by: by.into(),
            path: path.to_path_buf(),
            output: true,
        }
    }
}

/// What makes two paths one file: the canonical path (for a file not yet there, the canonical
/// folder and the name), and on Unix the device and inode of an existing file (hard links).
#[derive(Debug, PartialEq, Eq)]
struct Identity {
    canonical: PathBuf,
    inode: Option<(u64, u64)>,
}

impl Identity {
    fn of(path: &Path) -> Self {
        let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| {
            let parent = match path.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            let base = std::fs::canonicalize(parent).unwrap_or_else(|_| {
                std::env::current_dir()
                    .map(|d| d.join(parent))
                    .unwrap_or_else(|_| parent.to_path_buf())
            });
            match path.file_name() {
                Some(name) => base.join(name),
                None => base,
            }
        });
        #[cfg(unix)]
        let inode = {
            use std::os::unix::fs::MetadataExt;
            std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
        };
        #[cfg(not(unix))]
        let inode = None;
        Self { canonical, inode }
    }

    fn same(&self, other: &Self) -> bool {
        self.canonical == other.canonical || (self.inode.is_some() && self.inode == other.inode)
    }
}

/// Refuse (an input error, before any work) two paths of one command that name the same file
/// when at least one of them is written: an output over another output, or over an input.
pub fn check_distinct(files: &[Named]) -> CliResult {
    let ids: Vec<Identity> = files.iter().map(|f| Identity::of(&f.path)).collect();
    for (i, a) in files.iter().enumerate() {
        for (j, b) in files.iter().enumerate().skip(i + 1) {
            if !(a.output || b.output) || !ids[i].same(&ids[j]) {
                continue;
            }
            let file = ids[i].canonical.display();
            let message = match (a.output, b.output) {
                (true, true) => format!(
                    "{} {} and {} {} name the same file ({file}): one would overwrite the other",
                    a.by,
                    a.path.display(),
                    b.by,
                    b.path.display()
                ),
                _ => {
                    let (out, input) = if a.output { (a, b) } else { (b, a) };
                    format!(
                        "{} {} is the input {} {} ({file}): writing it would destroy the input",
                        out.by,
                        out.path.display(),
                        input.by,
                        input.path.display()
                    )
                }
            };
            return Err(CliError::input(anyhow::anyhow!(message)));
        }
    }
    Ok(())
}

/// Write `path` atomically with what `fill` writes into a buffered temporary file.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> anyhow::Result<()>,
) -> Result<(), CliError> {
    let parent = folder_of(path);
    let result = (|| -> anyhow::Result<()> {
        let tmp = temp_file(path)
            .with_context(|| format!("cannot create a temporary file in {}", parent.display()))?;
        {
            let mut w = std::io::BufWriter::new(tmp.as_file());
            fill(&mut w)?;
            w.flush()?;
        }
        tmp.as_file().sync_all()?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // Temporary files are private (0600); an output is an ordinary file.
            tmp.as_file()
                .set_permissions(std::fs::Permissions::from_mode(0o644))?;
        }
        tmp.persist(path)?;
        Ok(())
    })();
    result
        .with_context(|| format!("cannot write {}", path.display()))
        .map_err(CliError::failure)
}

/// Write bytes to `path` atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    write_atomic(path, |w| Ok(w.write_all(bytes)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_whole_files_only() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        write_bytes(&p, b"old").unwrap();
        // A failing writer leaves the old content and no temporary file.
        let r = write_atomic(&p, |w| {
            w.write_all(b"partial")?;
            anyhow::bail!("interrupted")
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        write_bytes(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
    }

    #[test]
    fn only_stale_temporary_files_of_the_target_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let dead = u32::MAX; // no process has this id
        let me = std::process::id();
        let keep = [
            format!(".rhoplan-tmp-t.json-{me}-abc123"), // this process: still running
            format!(".rhoplan-tmp-t.json-x-{dead}-abc123"), // another target, `t.json-x`
            format!(".rhoplan-tmp-u.json-{dead}-abc123"), // another target
            format!(".rhoplan-tmp-t.json-{dead}-abc12"), // not a name we make
            format!(".rhoplan-tmp-t.json-{dead}-abc123.bak"),
            ".rhoplan-abc123".to_string(),
            "t.json".to_string(),
        ];
        let stale = format!(".rhoplan-tmp-t.json-{dead}-Zz09aB");
        for name in keep.iter().chain([&stale]) {
            std::fs::write(dir.path().join(name), "x").unwrap();
        }
        assert_eq!(remove_stale_temps(&dir.path().join("t.json")), 1);
        assert!(!dir.path().join(&stale).exists());
        for name in &keep {
            assert!(dir.path().join(name).exists(), "{name} removed");
        }
        // The temporary files it makes are the ones it recognises.
        let tmp = temp_file(&dir.path().join("t.json")).unwrap();
        let name = tmp
            .path()
            .file_name()
            .unwrap()
            .to_str()
            .unwrap()
            .to_string();
        assert_eq!(
            temp_owner(&name, &temp_prefix("t.json")),
            Some(me),
            "{name}"
        );
    }

    #[test]
    fn a_file_in_place_of_the_folder_is_an_input_error() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("notes.txt");
        std::fs::write(&file, "a file").unwrap();
        let e = check_output(&file.join("x.json")).unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.to_string().contains("notes.txt is not a folder"), "{e}");
    }

    #[test]
    fn two_spellings_of_one_file_are_refused_when_one_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("m.map");
        std::fs::write(&input, "x").unwrap();
        let other = dir.path().join("sub/../m.map");
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        // Two inputs may be one file; an output may not be an input or another output.
        let ok = [
            Named::input("--map", &input),
            Named::input("--scen", &other),
        ];
        assert!(check_distinct(&ok).is_ok());
        let e = check_distinct(&[
            Named::input("--map", &input),
            Named::output("--trace", &other),
        ])
        .unwrap_err();
        assert_eq!(e.code, 2);
        let msg = e.to_string();
        assert!(msg.contains("--trace") && msg.contains("--map"), "{msg}");
        assert!(msg.contains("destroy the input"), "{msg}");
        let new = dir.path().join("new.json");
        let e = check_distinct(&[
            Named::output("--trace", &new),
            Named::output("--metrics", &dir.path().join("sub/../new.json")),
        ])
        .unwrap_err();
        assert!(e.to_string().contains("name the same file"), "{e}");
        #[cfg(unix)]
        {
            let link = dir.path().join("hard.map");
            std::fs::hard_link(&input, &link).unwrap();
            let e = check_distinct(&[
                Named::input("--map", &input),
                Named::output("--view", &link),
            ]);
            assert!(e.is_err(), "a hard link is the same file");
        }
    }

    #[test]
    fn missing_folder_is_an_input_error() {
        let e = check_output(Path::new("/no/such/folder/x.json")).unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.to_string().contains("does not exist"));
    }
}
