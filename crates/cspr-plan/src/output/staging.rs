//! Output files that never show half-written: each is written to a
//! temporary name in the output directory (`.NAME.PID.tmp`) and renamed
//! into place only when every file of the run was written and flushed
//! ([`Staging::commit`]). A staging dropped without a commit (an error, a
//! panic) removes every temporary file it made.
//!
//! The directory keeps a manifest, [`MANIFEST`], listing the files the last
//! run wrote. After a commit has put the new files in place, the files of
//! the previous manifest that this run did not write are removed, so a
//! folder never mixes the outputs of two plans.

use super::{OutFile, RenderError, Store};
use std::collections::BTreeSet;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// The manifest of what the last run wrote into an output directory.
pub const MANIFEST: &str = ".cspr-outputs";

const MANIFEST_HEADER: &str = "# files the last cspr run wrote into this folder (one per line); the next run removes those it does not write\n";

/// Files being written into `dir`.
#[derive(Debug)]
pub struct Staging {
    dir: PathBuf,
    /// `(temporary path, final name)` in creation order.
    staged: Vec<(PathBuf, String)>,
    /// Directories this staging created, deepest first (removed again,
    /// when empty, if nothing is committed).
    created: Vec<PathBuf>,
    committed: bool,
}

/// A staged file: buffered, synced to disk on close.
struct StagedFile {
    out: BufWriter<File>,
}

impl Write for StagedFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.out.write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.out.write_all(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

impl Seek for StagedFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.out.seek(pos)
    }
}

impl OutFile for StagedFile {
    fn close(self: Box<Self>) -> std::io::Result<()> {
        let file = self.out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()
    }
}

/// A name that stays inside the output directory: one plain component.
fn plain_name(name: &str) -> bool {
    !name.is_empty()
        && name != "."
        && name != ".."
        && !name.contains(['/', '\\', '\0'])
        && Path::new(name).components().count() == 1
}

impl Staging {
    /// Stage files into `dir` (created if missing, and removed again if
    /// the staging ends without a commit).
    pub fn new(dir: &Path) -> Result<Staging, RenderError> {
        let created: Vec<PathBuf> = dir
            .ancestors()
            .take_while(|d| !d.as_os_str().is_empty() && !d.exists())
            .map(Path::to_path_buf)
            .collect();
        std::fs::create_dir_all(dir).map_err(|e| RenderError::io(dir, "creating", e))?;
        Ok(Staging {
            dir: dir.to_path_buf(),
            staged: Vec::new(),
            created,
            committed: false,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn temp_path(&self, name: &str) -> PathBuf {
        self.dir.join(format!(".{name}.{}.tmp", std::process::id()))
    }

    /// The final names staged so far, in order.
    pub fn names(&self) -> Vec<String> {
        self.staged.iter().map(|s| s.1.clone()).collect()
    }

    /// Rename every staged file into place, write the manifest, then remove
    /// the files of the previous manifest that this run did not write.
    /// Returns the names written, in order.
    pub fn commit(mut self) -> Result<Vec<String>, RenderError> {
        let names = self.names();
        let previous = self.read_manifest();
        let mut manifest = String::from(MANIFEST_HEADER);
        for n in &names {
            manifest.push_str(n);
            manifest.push('\n');
        }
        super::put(&mut self, MANIFEST, manifest.as_bytes())?;
        self.rename_all()?;
        let now: BTreeSet<&str> = names.iter().map(String::as_str).collect();
        for old in previous.iter().filter(|o| !now.contains(o.as_str())) {
            // Only plain names inside the folder, whatever the manifest says.
            if plain_name(old) && old != MANIFEST {
                let _ = std::fs::remove_file(self.dir.join(old));
            }
        }
        Ok(names)
    }

    /// Rename every staged file into place, leaving the folder's other
    /// files and any manifest alone (a file written into a folder that is
    /// not cspr's, e.g. `cspr import -o`).
    pub fn commit_files(mut self) -> Result<Vec<String>, RenderError> {
        let names = self.names();
        self.rename_all()?;
        Ok(names)
    }

    fn rename_all(&mut self) -> Result<(), RenderError> {
        let staged = std::mem::take(&mut self.staged);
        for (k, (tmp, name)) in staged.iter().enumerate() {
            let dest = self.dir.join(name);
            if let Err(e) = std::fs::rename(tmp, &dest) {
                for (rest, _) in &staged[k..] {
                    let _ = std::fs::remove_file(rest);
                }
                return Err(RenderError::io(&dest, "moving into place", e));
            }
        }
        self.committed = true;
        Ok(())
    }

    /// The names in the current manifest (none if there is none).
    fn read_manifest(&self) -> Vec<String> {
        std::fs::read_to_string(self.dir.join(MANIFEST))
            .map(|text| {
                text.lines()
                    .map(str::trim)
                    .filter(|l| !l.is_empty() && !l.starts_with('#'))
                    .map(String::from)
                    .collect()
            })
            .unwrap_or_default()
    }
}

impl Store for Staging {
    fn create(&mut self, name: &str) -> Result<Box<dyn OutFile>, RenderError> {
        if !plain_name(name) {
            return Err(RenderError::io(
                &self.dir.join(name),
                "writing",
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "an output name must be a plain file name",
                ),
            ));
        }
        let tmp = self.temp_path(name);
        let file = File::create(&tmp).map_err(|e| RenderError::io(&tmp, "writing", e))?;
        // Staged again under the same name: the later one wins.
        self.staged.retain(|s| s.1 != name);
        self.staged.push((tmp, name.to_string()));
        Ok(Box::new(StagedFile {
            out: BufWriter::with_capacity(1 << 16, file),
        }))
    }

    fn path(&self, name: &str) -> String {
        self.dir.join(name).display().to_string()
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            for (tmp, _) in &self.staged {
                let _ = std::fs::remove_file(tmp);
            }
            for d in &self.created {
                let _ = std::fs::remove_dir(d);
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The names in `dir`, sorted (shared by the output stage's tests).
    pub(crate) fn listing(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn nothing_shows_until_commit_and_a_drop_removes_the_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        {
            let mut s = Staging::new(dir.path()).unwrap();
            super::super::put(&mut s, "a.csv", b"1\n").unwrap();
            let mut f = s.create("b.mcap").unwrap();
            f.write_all(b"partial").unwrap();
            assert_eq!(listing(dir.path()).len(), 2, "two temporaries");
            assert!(!dir.path().join("a.csv").exists());
            // dropped without commit: an error somewhere later
        }
        assert!(listing(dir.path()).is_empty(), "{:?}", listing(dir.path()));
        // A folder the staging made is removed again.
        let made = dir.path().join("new/out");
        drop(Staging::new(&made).unwrap());
        assert!(!dir.path().join("new").exists());
    }

    #[test]
    fn commit_replaces_the_previous_run_and_removes_its_stale_files() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Staging::new(dir.path()).unwrap();
        for n in ["plan.json", "sweep.svg", "transition-1-curve.csv"] {
            super::super::put(&mut s, n, b"first").unwrap();
        }
        s.commit().unwrap();
        std::fs::write(dir.path().join("mine.txt"), "not cspr's").unwrap();
        let mut s = Staging::new(dir.path()).unwrap();
        super::super::put(&mut s, "plan.json", b"second").unwrap();
        assert_eq!(s.commit().unwrap(), vec!["plan.json".to_string()]);
        assert_eq!(listing(dir.path()), [MANIFEST, "mine.txt", "plan.json"]);
        assert_eq!(
            std::fs::read_to_string(dir.path().join("plan.json")).unwrap(),
            "second"
        );
    }

    #[test]
    fn a_tampered_manifest_cannot_remove_files_outside_the_folder() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(root.path().join("precious"), "keep").unwrap();
        std::fs::write(dir.join(MANIFEST), "../precious\n/etc/passwd\n").unwrap();
        let mut s = Staging::new(&dir).unwrap();
        super::super::put(&mut s, "plan.json", b"x").unwrap();
        s.commit().unwrap();
        assert!(root.path().join("precious").exists());
        assert!(s_name_refused());
    }

    fn s_name_refused() -> bool {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Staging::new(dir.path()).unwrap();
        s.create("../escape").is_err() && s.create("a/b").is_err()
    }
}
