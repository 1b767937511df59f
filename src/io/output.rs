//! Output directories and files written all-or-nothing: results are first written to a
//! temporary file beside the target and renamed into place, so a failed run leaves no partial
//! output. An existing file is replaced only when the user allowed it (`--force`) or when it
//! is musco's own earlier output, unchanged since: every committed file is recorded with a
//! hash of its contents in the directory's manifest ([`MANIFEST`]), so running the same
//! command twice works and no other file is ever touched.
//!
//! Every temporary file is also recorded in a process-wide registry, so that an interrupted
//! run can remove them all ([`abandon_staged`], called by the command line's signal handler).
//! Writing a temporary file and committing a set each hold the registry's lock, so an
//! interrupt sees either none or all of a set's files renamed, never half of them.
//!
//! Several processes may write into one directory at once (the shards of a job array share
//! `--out` and `--plot`): a commit holds an exclusive lock on each of its directories'
//! [`LOCK`] file (an advisory `flock`, released when the process exits, however it exits)
//! while it renames its files and re-reads, updates and replaces the manifest, so no process
//! loses another's entries. A temporary file's name carries the process id, and a target that
//! another process wrote after this set was staged is refused rather than replaced.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use crate::error::{Error, Result};

/// The manifest of the files musco wrote into a directory: one `<hash> <file name>` per line.
pub const MANIFEST: &str = ".musco-outputs";

/// The (empty) file of a directory whose lock a commit holds while it updates [`MANIFEST`].
/// It is a separate file because the manifest itself is replaced by a rename, and a lock on
/// a file opened for writing is what network file systems (NFS) honour.
pub const LOCK: &str = ".musco-outputs.lock";

/// The temporary files staged and not yet committed or discarded, by every set of the process.
/// Its lock also serialises manifest updates (sets of a parallel batch may share a directory).
static STAGED: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

/// The registry, locked (a thread that panicked holding it left it consistent: every update is
/// a single insert or remove).
fn registry() -> MutexGuard<'static, BTreeSet<PathBuf>> {
    STAGED
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Removes every staged temporary file of the process and returns how many there were. The
/// registry stays locked afterwards, so no thread can stage or commit another file: call it
/// only when the process is about to exit (on an interrupt).
pub fn abandon_staged() -> usize {
    let mut staged = registry();
    let count = staged.len();
    for temporary in std::mem::take(&mut *staged) {
        let _ = std::fs::remove_file(temporary);
    }
    std::mem::forget(staged);
    count
}

/// A set of output files that are committed together, possibly into several directories.
#[derive(Debug)]
pub struct OutputSet {
    directory: PathBuf,
    overwrite: bool,
    /// The files staged, in order.
    staged: Vec<Staged>,
    /// The manifests as read when the set first used their directory: directory → file name →
    /// hash of what musco wrote.
    written_before: BTreeMap<PathBuf, BTreeMap<String, u64>>,
}

/// A staged file.
#[derive(Debug)]
struct Staged {
    temporary: PathBuf,
    target: PathBuf,
    /// The hash of the contents.
    hash: u64,
    /// The hash of the target as it was when staged (`None`: missing), to notice another
    /// process writing it before this set is committed.
    found: Option<u64>,
}

/// The hash of the file at `path`, `None` when it cannot be read (missing).
fn file_hash(path: &Path) -> Option<u64> {
    std::fs::read(path).ok().map(|bytes| content_hash(&bytes))
}

/// What a file held at some moment (its hash, or missing), e.g. when a run began: see
/// [`OutputSet::unchanged_since`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileState(Option<u64>);

impl FileState {
    /// What `path` holds now.
    pub fn of(path: &Path) -> Self {
        Self(file_hash(path))
    }
}

/// Whether `path` is a file musco committed and nobody changed since: listed in its
/// directory's manifest with the hash of its present contents (`--resume` skips the inputs
/// whose whole output set passes this).
pub fn is_committed(path: &Path) -> bool {
    let (Some(directory), Some(name)) = (path.parent(), path.file_name()) else {
        return false;
    };
    let directory = if directory.as_os_str().is_empty() {
        Path::new(".")
    } else {
        directory
    };
    let listed = read_manifest(directory)
        .get(name.to_string_lossy().as_ref())
        .copied();
    listed.is_some() && listed == file_hash(path)
}

/// Holds the exclusive lock of `directory`'s [`LOCK`] file until the returned file is dropped
/// (`None` on a platform or file system without locks, where musco works as before: safely
/// for one process per directory).
fn lock_directory(directory: &Path) -> Result<Option<std::fs::File>> {
    let path = directory.join(LOCK);
    let io_error = |source: std::io::Error| Error::Io {
        path: path.clone(),
        source: std::io::Error::new(
            source.kind(),
            format!(
                "cannot lock the directory's manifest for an update ({source}); check that \
                 the directory is writable"
            ),
        ),
    };
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(io_error)?;
    match file.lock() {
        Ok(()) => Ok(Some(file)),
        Err(error) if error.kind() == std::io::ErrorKind::Unsupported => Ok(None),
        Err(error) => Err(io_error(error)),
    }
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

/// An error about the output path `path`.
fn refused(path: &Path, kind: std::io::ErrorKind, reason: &str) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(kind, reason.to_string()),
    }
}

/// Creates `directory` if missing, refusing an existing path that is not a directory.
fn create_directory(directory: &Path) -> Result<()> {
    check_directory(directory)?;
    std::fs::create_dir_all(directory).map_err(|source| Error::Io {
        path: directory.to_path_buf(),
        source,
    })
}

/// Checks, before any work, that `directory` can hold outputs: it is missing (it will be
/// created) or a directory.
pub fn check_directory(directory: &Path) -> Result<()> {
    match std::fs::metadata(directory) {
        Ok(metadata) if !metadata.is_dir() => Err(refused(
            directory,
            std::io::ErrorKind::AlreadyExists,
            "exists and is not a directory; name a directory for the outputs",
        )),
        _ => Ok(()),
    }
}

/// Checks, before any work, that the output file `path` may be written: it is missing, or
/// musco's own unchanged earlier output, or `overwrite` is set; and it is not a directory.
/// [`OutputSet::stage`] checks the same again when it writes.
pub fn check_file(path: &Path, overwrite: bool) -> Result<()> {
    let (directory, _) = split_file_path(path)?;
    check_directory(&directory)?;
    check_target(&read_manifest(&directory), path, overwrite)
}

/// [`check_file`] for several files of one directory.
pub fn check_files<'a>(
    directory: &Path,
    file_names: impl IntoIterator<Item = &'a str>,
    overwrite: bool,
) -> Result<()> {
    check_directory(directory)?;
    let manifest = read_manifest(directory);
    file_names
        .into_iter()
        .try_for_each(|name| check_target(&manifest, &directory.join(name), overwrite))
}

/// The directory (`.` for a bare name) and the file name of an output file path.
pub fn split_file_path(path: &Path) -> Result<(PathBuf, String)> {
    let directory = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| {
            refused(
                path,
                std::io::ErrorKind::InvalidInput,
                "does not name a file; give a file name such as summary.csv",
            )
        })?;
    Ok((directory.to_path_buf(), name))
}

/// Whether `target` may be replaced, given the manifest of its directory.
fn check_target(manifest: &BTreeMap<String, u64>, target: &Path, overwrite: bool) -> Result<()> {
    let Ok(metadata) = std::fs::metadata(target) else {
        return Ok(());
    };
    if metadata.is_dir() {
        return Err(refused(
            target,
            std::io::ErrorKind::AlreadyExists,
            "is a directory, where musco writes a file; move it or choose another output path",
        ));
    }
    let own = || {
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned());
        match (name.and_then(|n| manifest.get(&n)), std::fs::read(target)) {
            (Some(&hash), Ok(contents)) => content_hash(&contents) == hash,
            _ => false,
        }
    };
    if overwrite || own() {
        Ok(())
    } else {
        Err(refused(
            target,
            std::io::ErrorKind::AlreadyExists,
            "file exists and is not musco's unchanged earlier output; pass --force to overwrite it",
        ))
    }
}

impl OutputSet {
    /// Outputs into `directory` (created if missing); `overwrite` allows replacing files.
    pub fn new(directory: &Path, overwrite: bool) -> Result<Self> {
        create_directory(directory)?;
        Ok(Self {
            directory: directory.to_path_buf(),
            overwrite,
            staged: Vec::new(),
            written_before: BTreeMap::from([(directory.to_path_buf(), read_manifest(directory))]),
        })
    }

    /// Stages `contents` under `file_name` in the set's directory; nothing is visible until
    /// [`OutputSet::commit`]. On an error every file of the set is discarded.
    pub fn stage(&mut self, file_name: &str, contents: &[u8]) -> Result<()> {
        let directory = self.directory.clone();
        self.stage_in(&directory, file_name, contents)
    }

    /// Stages `contents` under `file_name` in `directory` (created if missing), committed with
    /// the rest of the set (e.g. a figure into a separate plot directory).
    pub fn stage_in(&mut self, directory: &Path, file_name: &str, contents: &[u8]) -> Result<()> {
        let result = self.write_temporary(directory, file_name, contents);
        if result.is_err() {
            self.discard();
        }
        result
    }

    fn write_temporary(
        &mut self,
        directory: &Path,
        file_name: &str,
        contents: &[u8],
    ) -> Result<()> {
        if !self.written_before.contains_key(directory) {
            create_directory(directory)?;
            self.written_before
                .insert(directory.to_path_buf(), read_manifest(directory));
        }
        let target = directory.join(file_name);
        if self.staged.iter().any(|staged| staged.target == target) {
            return Err(refused(
                &target,
                std::io::ErrorKind::AlreadyExists,
                "would be written twice by the same run; give the runs distinct names",
            ));
        }
        check_target(&self.written_before[directory], &target, self.overwrite)?;
        // Only needed to refuse another process's file, which `overwrite` allows replacing.
        let found = if self.overwrite {
            None
        } else {
            file_hash(&target)
        };
        // The process id keeps two processes staging the same name from sharing a file.
        let temporary = directory.join(format!(".{file_name}.{}.partial", std::process::id()));
        // Registered and written under the lock: an interrupt removes it, whole or not.
        let mut registry = registry();
        registry.insert(temporary.clone());
        let result = std::fs::File::create(&temporary).and_then(|mut f| f.write_all(contents));
        if let Err(source) = result {
            let _ = std::fs::remove_file(&temporary);
            registry.remove(&temporary);
            return Err(Error::Io {
                path: temporary,
                source,
            });
        }
        self.staged.push(Staged {
            temporary,
            target,
            hash: content_hash(contents),
            found,
        });
        Ok(())
    }

    /// Refuses at commit to replace the staged `target` if it no longer holds what `state`
    /// recorded (unless the set may overwrite): another process wrote it since, e.g. since the
    /// run began, not only since it was staged. For a file written at the end of a long run,
    /// such as a batch's summary, which another run given the same path may have written
    /// meanwhile.
    pub fn unchanged_since(&mut self, target: &Path, state: FileState) {
        if self.overwrite {
            return;
        }
        for file in self.staged.iter_mut().filter(|f| f.target == target) {
            file.found = state.0;
        }
    }

    /// Renames every staged file into place, records them in the manifests, and returns their
    /// paths.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let staged = std::mem::take(&mut self.staged);
        if staged.is_empty() {
            return Ok(Vec::new());
        }
        // One commit at a time, each re-reading the manifests the others updated; an
        // interrupt waits for the whole set.
        let mut registry = registry();
        let abandon = |registry: &mut BTreeSet<PathBuf>, staged: &[Staged]| {
            for file in staged {
                let _ = std::fs::remove_file(&file.temporary);
                registry.remove(&file.temporary);
            }
        };
        // Every process locks a set's directories in the same (sorted) order, so two
        // commits never wait on each other.
        let directories: BTreeSet<PathBuf> = staged
            .iter()
            .map(|file| file.target.parent().unwrap_or(Path::new(".")).to_path_buf())
            .collect();
        let mut locks = Vec::new();
        for directory in &directories {
            match lock_directory(directory) {
                Ok(lock) => locks.push(lock),
                Err(error) => {
                    abandon(&mut registry, &staged);
                    return Err(error);
                }
            }
        }
        // Under the locks: a target another process wrote since it was staged is not
        // replaced (two runs given the same output path, e.g. one `--summary` for every
        // shard), unless the user allowed overwriting.
        if !self.overwrite {
            if let Some(changed) = staged.iter().find(|f| file_hash(&f.target) != f.found) {
                let error = refused(
                    &changed.target,
                    std::io::ErrorKind::AlreadyExists,
                    "was written by another process while this run worked (two runs given the \
                     same output path, e.g. the same --summary for every shard?); give each \
                     run its own output path, or pass --force to overwrite",
                );
                abandon(&mut registry, &staged);
                return Err(error);
            }
        }
        let mut manifests: BTreeMap<PathBuf, BTreeMap<String, u64>> = BTreeMap::new();
        let mut written = Vec::new();
        let mut failure = None;
        for Staged {
            temporary,
            target,
            hash,
            ..
        } in staged
        {
            if failure.is_some() {
                let _ = std::fs::remove_file(&temporary);
            } else if let Err(source) = std::fs::rename(&temporary, &target) {
                let _ = std::fs::remove_file(&temporary);
                failure = Some(Error::Io {
                    path: target.clone(),
                    source,
                });
            } else {
                let directory = target.parent().unwrap_or(Path::new(".")).to_path_buf();
                if let Some(name) = target.file_name() {
                    manifests
                        .entry(directory.clone())
                        .or_insert_with(|| read_manifest(&directory))
                        .insert(name.to_string_lossy().into_owned(), hash);
                }
                written.push(target);
            }
            registry.remove(&temporary);
        }
        // The files renamed before a failure are recorded, so a re-run may replace them.
        for (directory, manifest) in manifests {
            let text: String = manifest
                .iter()
                .map(|(name, hash)| format!("{hash:016x} {name}\n"))
                .collect();
            let path = directory.join(MANIFEST);
            let temporary = directory.join(format!("{MANIFEST}.{}.partial", std::process::id()));
            std::fs::write(&temporary, text)
                .and_then(|()| std::fs::rename(&temporary, &path))
                .map_err(|source| {
                    let _ = std::fs::remove_file(&temporary);
                    Error::Io { path, source }
                })?;
        }
        drop(locks);
        match failure {
            Some(error) => Err(error),
            None => Ok(written),
        }
    }

    /// Removes every staged file.
    pub fn discard(&mut self) {
        if self.staged.is_empty() {
            return;
        }
        let mut registry = registry();
        for file in self.staged.drain(..) {
            let _ = std::fs::remove_file(&file.temporary);
            registry.remove(&file.temporary);
        }
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        self.discard();
    }
}
