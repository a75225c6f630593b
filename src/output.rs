//! Writing output files safely: every file robc writes (reports, JSON, CSV, SVG, generated
//! Rust, design snapshots, formatted specs) goes through [`write_atomic`], and the command
//! line checks its planned outputs with [`Outputs`] before writing any of them (issue 14,
//! items 5 and 6).

use crate::diag::Diagnostic;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `contents` to `path` so that `path` holds either its old contents or all of the
/// new ones, never a truncated file: the bytes go to a uniquely named temporary file in the
/// same directory (so the rename stays on one file system), which is then renamed over
/// `path`. An interrupt or a full disk leaves at worst a stray `.NAME.robc-*.tmp` file.
/// A `path` that is not a regular file (`/dev/stdout`, `/dev/null`, a named pipe) is
/// written to directly: renaming over it would replace the device with a plain file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let mut file = AtomicFile::create(path)?;
    file.write_all(contents)?;
    file.commit()
}

/// A file being written in place of `path` ([`write_atomic`] for contents that are produced
/// piece by piece, such as a CSV streamed row by row): writes go to the temporary file, and
/// only [`AtomicFile::commit`] renames it over `path`. Dropped without a commit (an error,
/// a panic, an early return), it removes the temporary and `path` keeps its old contents.
#[derive(Debug)]
pub struct AtomicFile {
    /// The file a commit replaces (a symlink's target: see [`AtomicFile::create`]).
    target: PathBuf,
    /// The temporary written in place of `target`; `None` when `target` is a device or a
    /// pipe, which is written directly (there is nothing to replace atomically).
    tmp: Option<PathBuf>,
    /// The open temporary; `None` after [`AtomicFile::close`].
    file: Option<std::fs::File>,
    /// Renamed into place: nothing left to clean up.
    committed: bool,
}

impl AtomicFile {
    /// Creates the temporary file next to `path`; nothing at `path` changes yet.
    pub fn create(path: &Path) -> io::Result<AtomicFile> {
        // A device or a pipe (also behind a link, as /dev/stdout is) is written directly.
        match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(io::Error::new(
                    io::ErrorKind::IsADirectory,
                    "it is a directory, not a file",
                ));
            }
            Ok(m) if !m.is_file() => {
                let file = std::fs::OpenOptions::new().write(true).open(path)?;
                return Ok(AtomicFile {
                    target: path.to_path_buf(),
                    tmp: None,
                    file: Some(file),
                    committed: false,
                });
            }
            _ => {}
        }
        // A symlinked output is written through, as a plain write would: the rename replaces
        // the link's target, not the link.
        let target = match std::fs::symlink_metadata(path) {
            Ok(m) if m.file_type().is_symlink() => std::fs::canonicalize(path)?,
            _ => path.to_path_buf(),
        };
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = target
            .file_name()
            .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file path"))?;
        let (tmp, file) = create_temp(&dir, &name.to_string_lossy())?;
        Ok(AtomicFile {
            target,
            tmp: Some(tmp),
            file: Some(file),
            committed: false,
        })
    }

    /// Ends the writing: syncs and closes the temporary, which stays pending until
    /// [`AtomicFile::commit`] (so that many files can wait for their commit without holding
    /// a descriptor each). Writing after it is an error.
    pub fn close(&mut self) -> io::Result<()> {
        if let Some(file) = self.file.take() {
            // A device or a pipe has nothing to sync (and may refuse to).
            if self.tmp.is_some() {
                file.sync_all()?;
            }
        }
        Ok(())
    }

    /// Renames the temporary over the target (closing it first): from now on the target
    /// holds everything written. On an error the temporary is removed.
    pub fn commit(mut self) -> io::Result<()> {
        let done = (|| {
            self.close()?;
            let Some(tmp) = &self.tmp else {
                // Written directly: every byte is already there.
                return Ok(());
            };
            // Keep the permissions of the file being replaced (a rename would drop them).
            if let Ok(old) = std::fs::metadata(&self.target) {
                std::fs::set_permissions(tmp, old.permissions())?;
            }
            std::fs::rename(tmp, &self.target)
        })();
        // On success there is no temporary left; on an error `drop` removes it.
        self.committed = done.is_ok();
        done
    }

    fn file(&mut self) -> io::Result<&mut std::fs::File> {
        self.file
            .as_mut()
            .ok_or_else(|| io::Error::other("the file was already closed"))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file()?.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.file()?.flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.committed {
            self.file = None;
            if let Some(tmp) = &self.tmp {
                let _ = std::fs::remove_file(tmp);
            }
        }
    }
}

/// A new, uniquely named file `DIR/.NAME.robc-PID-N.tmp`; `create_new` never opens a file
/// someone else made, whatever its name.
fn create_temp(dir: &Path, name: &str) -> io::Result<(PathBuf, std::fs::File)> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.robc-{}-{n}.tmp", std::process::id()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

/// The code of an output that would replace an input or another output of the same run.
pub const COLLISION: &str = "E0603";

/// The files one run reads and the files it is about to write. An output may replace
/// neither an input (`robc compile x.json -o .` would replace the spec with its own report)
/// nor an output planned earlier in the run (one of them would be lost).
#[derive(Debug, Default)]
pub struct Outputs {
    inputs: Vec<(PathBuf, Key)>,
    planned: Vec<(PathBuf, Key)>,
}

/// What identifies a file: its resolved absolute path and, for a file that exists, its
/// device and inode (so that a hard link to an input is seen too).
#[derive(Clone, Debug, PartialEq, Eq)]
struct Key {
    path: PathBuf,
    id: Option<(u64, u64)>,
}

impl Key {
    fn of(path: &Path) -> Key {
        Key {
            path: resolve(path),
            id: file_id(path),
        }
    }
    fn same(&self, other: &Key) -> bool {
        self.path == other.path || (self.id.is_some() && self.id == other.id)
    }
}

#[cfg(unix)]
fn file_id(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn file_id(_path: &Path) -> Option<(u64, u64)> {
    None
}

/// The absolute path with symlinks resolved as far as the file system allows: a path that
/// does not exist (yet) is its nearest existing ancestor, canonicalised, joined with the
/// rest. Never fails: at worst the path joined to the current directory.
fn resolve(path: &Path) -> PathBuf {
    use std::path::Component;
    if let Ok(p) = std::fs::canonicalize(path) {
        return p;
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match path.components().next_back() {
        Some(Component::Normal(name)) => resolve(parent).join(name),
        // `..` of a directory that does not exist: lexically its parent (no link to follow).
        Some(Component::ParentDir) => {
            let mut p = resolve(parent);
            p.pop();
            p
        }
        // The root, or a current directory that cannot be canonicalised.
        _ => std::env::current_dir()
            .map(|d| d.join(path))
            .unwrap_or_else(|_| path.to_path_buf()),
    }
}

impl Outputs {
    /// No inputs recorded and no outputs planned yet.
    pub fn new() -> Outputs {
        Outputs::default()
    }

    /// Records a file the run reads.
    pub fn input(&mut self, path: &Path) {
        self.inputs.push((path.to_path_buf(), Key::of(path)));
    }

    /// Records a file the run is about to write; refuses (E0603) when it is an input or was
    /// already planned.
    pub fn plan(&mut self, path: &Path) -> Result<(), Box<Diagnostic>> {
        let key = Key::of(path);
        if let Some((input, _)) = self.inputs.iter().find(|(_, k)| k.same(&key)) {
            return Err(Box::new(
                Diagnostic::error(
                    COLLISION,
                    format!(
                        "refusing to write `{}`: it is the input `{}`",
                        path.display(),
                        input.display()
                    ),
                )
                .with_help("choose another output directory or file name"),
            ));
        }
        if let Some((first, _)) = self.planned.iter().find(|(_, k)| k.same(&key)) {
            return Err(Box::new(
                Diagnostic::error(
                    COLLISION,
                    format!(
                        "refusing to write `{}`: this run also writes `{}` there",
                        path.display(),
                        first.display()
                    ),
                )
                .with_help("give the outputs different names"),
            ));
        }
        self.planned.push((path.to_path_buf(), key));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("robc-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn atomic_write_replaces_the_whole_file_and_leaves_no_temporary() {
        let d = dir("atomic");
        let p = d.join("a.txt");
        write_atomic(&p, b"first, longer contents").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.txt")]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // The replaced file's permissions survive, and a symlink is written through.
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
            let link = d.join("link.txt");
            std::os::unix::fs::symlink(&p, &link).unwrap();
            write_atomic(&link, b"third").unwrap();
            assert!(
                std::fs::symlink_metadata(&link)
                    .unwrap()
                    .file_type()
                    .is_symlink()
            );
            assert_eq!(std::fs::read(&p).unwrap(), b"third");
            let mode = std::fs::metadata(&p).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o600);
            std::fs::remove_file(&link).unwrap();
        }
        // A file dropped before its commit leaves the old contents and no temporary.
        let before = std::fs::read(&p).unwrap();
        let mut abandoned = AtomicFile::create(&p).unwrap();
        abandoned.write_all(b"half a fi").unwrap();
        drop(abandoned);
        assert_eq!(std::fs::read(&p).unwrap(), before);
        let names: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.txt")]);
        // A directory that does not exist is an error, not a panic; so is a directory.
        assert!(write_atomic(&d.join("no/such/b.txt"), b"x").is_err());
        let e = write_atomic(&d, b"x").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::IsADirectory, "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    /// A device is written to, never replaced: `--csv /dev/null` keeps /dev/null a device,
    /// and a device that refuses the bytes (/dev/full: no space left) is an error, not a
    /// success with the device replaced by a plain file.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_device_is_written_through_not_replaced() {
        use std::os::unix::fs::FileTypeExt;
        write_atomic(Path::new("/dev/null"), b"discarded").unwrap();
        let kind = std::fs::metadata("/dev/null").unwrap().file_type();
        assert!(kind.is_char_device());
        if Path::new("/dev/full").exists() {
            let e = write_atomic(Path::new("/dev/full"), &[b'x'; 1 << 16]).unwrap_err();
            assert_eq!(e.raw_os_error(), Some(28), "{e}"); // ENOSPC
            let kind = std::fs::metadata("/dev/full").unwrap().file_type();
            assert!(kind.is_char_device());
        }
    }

    #[test]
    fn an_output_may_be_neither_an_input_nor_planned_twice() {
        let d = dir("plan");
        let spec = d.join("x.txt");
        std::fs::write(&spec, "spec").unwrap();
        let mut o = Outputs::new();
        o.input(&spec);
        // The same file through another spelling of its path.
        let other = d.join(".").join("x.txt");
        assert_eq!(o.plan(&other).unwrap_err().code, COLLISION);
        o.plan(&d.join("x.json")).unwrap();
        assert_eq!(o.plan(&d.join("x.json")).unwrap_err().code, COLLISION);
        // Paths that do not exist, below a directory that does not exist, resolve too.
        o.plan(&d.join("new/y.svg")).unwrap();
        assert!(o.plan(&d.join("new/../new/y.svg")).is_err());
        let _ = std::fs::remove_dir_all(&d);
    }
}
