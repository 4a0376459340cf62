//! Writing files without leaving anything half-written, through the output
//! stage's [`Staging`]: every file goes to a temporary name in its
//! directory and is renamed into place only after all of them were written
//! and flushed; on any failure the temporaries are removed.

pub use cspr_plan::output::json_bytes;
use cspr_plan::output::{Staging, put};
use std::path::Path;

/// Write `files` (name, contents) into `dir`, all or nothing. With
/// `manifest` the folder is an output folder: its manifest lists these
/// files and the previous run's other files are removed.
pub fn write_all<N: AsRef<str>>(
    dir: &Path,
    files: &[(N, Vec<u8>)],
    manifest: bool,
) -> anyhow::Result<Vec<String>> {
    let mut staging = Staging::new(dir)?;
    for (name, bytes) in files {
        put(&mut staging, name.as_ref(), bytes)?;
    }
    Ok(if manifest {
        staging.commit()?
    } else {
        staging.commit_files()?
    })
}
