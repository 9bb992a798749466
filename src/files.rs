//! Files written whole or not at all: a temporary name unique to the writer, then a rename.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::AppError;

/// Creates `out` and writes each `(file name, contents)` into it with [`write_atomic`]; errors
/// name the file.
pub fn write_files_into(out: &Path, files: &[(&str, Vec<u8>)]) -> Result<(), AppError> {
    std::fs::create_dir_all(out).map_err(|e| {
        AppError(format!(
            "{}: cannot create the output folder: {e}",
            out.display()
        ))
    })?;
    for (name, bytes) in files {
        let path = out.join(name);
        write_atomic(&path, bytes)
            .map_err(|e| AppError(format!("{}: cannot write: {e}", path.display())))?;
    }
    Ok(())
}

/// Writes `contents` to `path` through a temporary file in the same folder and a rename, so that
/// a reader (or a crash) never sees a half-written file. The temporary name is unique to the
/// process and the call, so that two writers of one folder do not collide.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let call = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp: PathBuf = dir.join(format!(".{name}.{}.{call}.partial", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}
