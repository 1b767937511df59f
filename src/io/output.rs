//! Output directories and files written all-or-nothing: results are first written to a
//! temporary file beside the target and renamed into place, so a failed run leaves no partial
//! output, and an existing file is replaced only when the user allowed it (`--force`).

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A set of output files that are committed together.
#[derive(Debug)]
pub struct OutputSet {
    directory: PathBuf,
    overwrite: bool,
    staged: Vec<(PathBuf, PathBuf)>,
}

impl OutputSet {
    /// Outputs into `directory` (created if missing); `overwrite` allows replacing files.
    pub fn new(directory: &Path, overwrite: bool) -> Result<Self> {
        std::fs::create_dir_all(directory).map_err(|source| Error::Io {
            path: directory.to_path_buf(),
            source,
        })?;
        Ok(Self {
            directory: directory.to_path_buf(),
            overwrite,
            staged: Vec::new(),
        })
    }

    /// Stages `contents` under `file_name`; nothing is visible until [`OutputSet::commit`].
    pub fn stage(&mut self, file_name: &str, contents: &[u8]) -> Result<()> {
        let target = self.directory.join(file_name);
        if target.exists() && !self.overwrite {
            self.discard();
            return Err(Error::Io {
                path: target,
                source: std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    "file exists; pass --force to overwrite it",
                ),
            });
        }
        let temporary = self.directory.join(format!(".{file_name}.partial"));
        let result = std::fs::File::create(&temporary).and_then(|mut f| f.write_all(contents));
        if let Err(source) = result {
            let _ = std::fs::remove_file(&temporary);
            self.discard();
            return Err(Error::Io {
                path: temporary,
                source,
            });
        }
        self.staged.push((temporary, target));
        Ok(())
    }

    /// Renames every staged file into place and returns their paths.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let staged = std::mem::take(&mut self.staged);
        let mut written = Vec::new();
        for (temporary, target) in staged {
            std::fs::rename(&temporary, &target).map_err(|source| Error::Io {
                path: target.clone(),
                source,
            })?;
            written.push(target);
        }
        Ok(written)
    }

    /// Removes every staged file.
    pub fn discard(&mut self) {
        for (temporary, _) in self.staged.drain(..) {
            let _ = std::fs::remove_file(temporary);
        }
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        self.discard();
    }
}
