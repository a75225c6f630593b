//! Writing output files safely: the command line checks its planned outputs with
//! [`Outputs`] before writing any of them (issue 14, item 5).

use crate::diag::Diagnostic;
use std::path::{Path, PathBuf};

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
