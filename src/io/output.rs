//! Output directories and files written all-or-nothing: results are first written to a
//! temporary file beside the target and renamed into place, so a failed run leaves no partial
//! output. An existing file is replaced only when the user allowed it (`--force`) or when it
//! is musco's own earlier output, unchanged since: every committed file is recorded with a
//! hash of its contents in the directory's manifest ([`MANIFEST`]), so running the same
//! command twice works and no other file is ever touched.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The manifest of the files musco wrote into a directory: one `<hash> <file name>` per line.
pub const MANIFEST: &str = ".musco-outputs";

/// Serialises manifest updates within the process.
static MANIFEST_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A set of output files that are committed together.
#[derive(Debug)]
pub struct OutputSet {
    directory: PathBuf,
    overwrite: bool,
    /// (temporary, target, hash of the contents).
    staged: Vec<(PathBuf, PathBuf, u64)>,
    /// The manifest as read: file name → hash of what musco wrote.
    written_before: BTreeMap<String, u64>,
}

/// FNV-1a, 64 bit (Fowler, Noll & Vo): enough to tell musco's own file from an edited one.
fn content_hash(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The manifest of `directory` (empty when there is none or it cannot be read).
fn read_manifest(directory: &Path) -> BTreeMap<String, u64> {
    let text = std::fs::read_to_string(directory.join(MANIFEST)).unwrap_or_default();
    text.lines()
        .filter_map(|line| {
            let (hash, name) = line.split_once(' ')?;
            Some((name.to_string(), u64::from_str_radix(hash, 16).ok()?))
        })
        .collect()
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
            written_before: read_manifest(directory),
        })
    }

    /// Whether `target` (named `file_name`) is musco's own earlier output, unchanged since.
    fn is_own_output(&self, file_name: &str, target: &Path) -> bool {
        match (self.written_before.get(file_name), std::fs::read(target)) {
            (Some(&hash), Ok(contents)) => content_hash(&contents) == hash,
            _ => false,
        }
    }

    /// Stages `contents` under `file_name`; nothing is visible until [`OutputSet::commit`].
    pub fn stage(&mut self, file_name: &str, contents: &[u8]) -> Result<()> {
        let target = self.directory.join(file_name);
        if target.exists() && !self.overwrite && !self.is_own_output(file_name, &target) {
            self.discard();
            return Err(Error::Io {
                path: target,
                source: std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    "file exists and is not musco's unchanged earlier output; pass --force to \
                     overwrite it",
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
        self.staged
            .push((temporary, target, content_hash(contents)));
        Ok(())
    }

    /// Renames every staged file into place, records them in the manifest, and returns their
    /// paths.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let staged = std::mem::take(&mut self.staged);
        if staged.is_empty() {
            return Ok(Vec::new());
        }
        // Output sets of a parallel batch may share a directory (plots): one commit at a time,
        // each re-reading the manifest the others updated.
        let _turn = MANIFEST_LOCK
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        let mut manifest = read_manifest(&self.directory);
        let mut written = Vec::new();
        for (temporary, target, hash) in staged {
            std::fs::rename(&temporary, &target).map_err(|source| Error::Io {
                path: target.clone(),
                source,
            })?;
            if let Some(name) = target.file_name() {
                manifest.insert(name.to_string_lossy().into_owned(), hash);
            }
            written.push(target);
        }
        let text: String = manifest
            .iter()
            .map(|(name, hash)| format!("{hash:016x} {name}\n"))
            .collect();
        let path = self.directory.join(MANIFEST);
        let temporary = self.directory.join(format!("{MANIFEST}.partial"));
        std::fs::write(&temporary, text)
            .and_then(|()| std::fs::rename(&temporary, &path))
            .map_err(|source| Error::Io { path, source })?;
        Ok(written)
    }

    /// Removes every staged file.
    pub fn discard(&mut self) {
        for (temporary, _, _) in self.staged.drain(..) {
            let _ = std::fs::remove_file(temporary);
        }
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        self.discard();
    }
}
