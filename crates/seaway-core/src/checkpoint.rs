//! Checkpoint folders shared by training runs and the diffusion model: each checkpoint is a
//! folder `ckpt-N/` written in full under a temporary name, renamed into place, and only then
//! named by the `checkpoint` pointer file (written atomically); older folders are removed last.
//! A process killed at any moment leaves the previous checkpoint intact and named.

use crate::io::write_atomic;
use std::path::{Path, PathBuf};

/// A file the checkpoint machinery could not read or write, and why.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {msg}")]
pub struct CheckpointError {
    pub path: PathBuf,
    pub msg: String,
}

impl CheckpointError {
    pub fn new(path: &Path, e: impl std::fmt::Display) -> Self {
        Self {
            path: path.to_path_buf(),
            msg: e.to_string(),
        }
    }
}

/// The folder `dir/checkpoint` names, if any.
pub fn latest(dir: &Path) -> Result<Option<PathBuf>, CheckpointError> {
    let p = dir.join("checkpoint");
    match std::fs::read_to_string(&p) {
        Ok(name) => Ok(Some(dir.join(name.trim()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(CheckpointError::new(&p, e)),
    }
}

/// Writes checkpoint `name` (`ckpt-…`) of `dir`: `fill` writes its files into a temporary
/// folder, which is then renamed to `name` and made the latest.
pub fn commit<E: From<CheckpointError>>(
    dir: &Path,
    name: &str,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let io = |p: &Path, e: std::io::Error| E::from(CheckpointError::new(p, e));
    let tmp = dir.join(format!(".{name}.tmp"));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| io(&tmp, e))?;
    fill(&tmp)?;
    let fin = dir.join(name);
    let _ = std::fs::remove_dir_all(&fin);
    std::fs::rename(&tmp, &fin).map_err(|e| io(&fin, e))?;
    let ptr = dir.join("checkpoint");
    write_atomic(&ptr, name.as_bytes()).map_err(|e| io(&ptr, e))?;
    // Older checkpoints are no longer needed.
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if n.starts_with("ckpt-") && n != name {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
    Ok(())
}
