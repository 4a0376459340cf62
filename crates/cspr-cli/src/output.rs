//! Writing outputs without leaving anything half-written: every file goes to
//! a temporary name in the output directory and is renamed into place only
//! after all of them were written and flushed.

use anyhow::Context;
use std::io::Write;
use std::path::Path;

/// Pretty JSON (fields in declaration order) with a trailing newline.
pub fn json_bytes(v: &impl serde::Serialize) -> Vec<u8> {
    let mut b = serde_json::to_vec_pretty(v).unwrap_or_default();
    b.push(b'\n');
    b
}

/// Write `files` (name, contents) into `dir` atomically per file: all are
/// staged first; if any staging fails, the staged files are removed and
/// nothing in `dir` changes.
pub fn write_all<N: AsRef<str>>(dir: &Path, files: &[(N, Vec<u8>)]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("creating output directory {}", dir.display()))?;
    let pid = std::process::id();
    let mut staged = Vec::new();
    let stage = |name: &str, bytes: &[u8]| -> anyhow::Result<std::path::PathBuf> {
        let tmp = dir.join(format!(".{name}.{pid}.tmp"));
        let mut f =
            std::fs::File::create(&tmp).with_context(|| format!("writing {}", tmp.display()))?;
        f.write_all(bytes)
            .and_then(|_| f.sync_all())
            .with_context(|| format!("writing {}", tmp.display()))?;
        Ok(tmp)
    };
    for (name, bytes) in files {
        let name = name.as_ref();
        match stage(name, bytes) {
            Ok(tmp) => staged.push((tmp, dir.join(name))),
            Err(e) => {
                for (tmp, _) in &staged {
                    let _ = std::fs::remove_file(tmp);
                }
                return Err(e);
            }
        }
    }
    for (tmp, dest) in &staged {
        std::fs::rename(tmp, dest)
            .with_context(|| format!("moving {} into place", dest.display()))?;
    }
    Ok(())
}
