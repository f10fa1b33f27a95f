//! The helpers of the end-to-end tests: a temporary folder and the `rhoplan` command run in it.

use std::path::{Path, PathBuf};

/// A temporary folder, removed when dropped.
pub struct TestDir {
    dir: tempfile::TempDir,
}

impl TestDir {
    /// A new empty folder.
    pub fn new() -> Self {
        Self {
            dir: tempfile::tempdir().expect("a temporary folder"),
        }
    }

    /// The path of `name` inside the folder.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Write `contents` to `name` (making its folders) and return its path.
    pub fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let path = self.path(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).expect("a folder in the temporary folder");
        }
        std::fs::write(&path, contents).expect("a file in the temporary folder");
        path
    }

    /// The text of `name`.
    pub fn read(&self, name: &str) -> String {
        std::fs::read_to_string(self.path(name)).expect("an output file")
    }

    /// `rhoplan` with `args`, run in this folder.
    pub fn rhoplan<I, S>(&self, args: I) -> assert_cmd::Command
    where
        I: IntoIterator<Item = S>,
        S: AsRef<std::ffi::OsStr>,
    {
        let mut cmd = assert_cmd::Command::new(env!("CARGO_BIN_EXE_rhoplan"));
        cmd.current_dir(self.dir.path()).args(args);
        cmd
    }
}

/// A file of the repository's test data (`tests/data/maps/`).
pub fn map_data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/maps")
        .join(name)
}

/// A file of the repository (for the example configs).
pub fn repo_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
}
