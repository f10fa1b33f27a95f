//! Reading inputs with their file name in every error, and writing outputs atomically.
//!
//! Every output is written to a temporary file in the destination folder and renamed over
//! the destination only when complete, so a killed or failed run leaves either the old file
//! or the new one, never a torn one.

use std::io::Write;
use std::path::Path;

use anyhow::Context;

use crate::error::CliError;

/// Read a whole text file; a missing or unreadable file is an input error.
pub fn read_text(path: &Path) -> Result<String, CliError> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("cannot read {}", path.display()))
        .map_err(CliError::input)?;
    String::from_utf8(bytes).map_err(|e| {
        CliError::input(anyhow::anyhow!(
            "{}: not UTF-8 text (invalid byte at offset {})",
            path.display(),
            e.utf8_error().valid_up_to()
        ))
    })
}

/// Check, before any work, that `path` can be written: its folder exists and is a folder.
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
    let probe = tempfile::Builder::new()
        .prefix(".rhoplan-probe")
        .tempfile_in(parent);
    if let Err(e) = probe {
        return Err(CliError::input(anyhow::anyhow!(
            "cannot write {}: folder {} is not writable ({e})",
            path.display(),
            parent.display()
        )));
    }
    Ok(())
}

/// Write `path` atomically with what `fill` writes into a buffered temporary file.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> anyhow::Result<()>,
) -> Result<(), CliError> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let result = (|| -> anyhow::Result<()> {
        let tmp = tempfile::Builder::new()
            .prefix(".rhoplan-")
            .tempfile_in(parent)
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
    fn a_file_in_place_of_the_folder_is_an_input_error() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("notes.txt");
        std::fs::write(&file, "a file").unwrap();
        let e = check_output(&file.join("x.json")).unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.to_string().contains("notes.txt is not a folder"), "{e}");
    }

    #[test]
    fn missing_folder_is_an_input_error() {
        let e = check_output(Path::new("/no/such/folder/x.json")).unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.to_string().contains("does not exist"));
    }
}
