//! Session files (`.gapless`: the take, mask, previews, accepted fills and
//! history as JSON), the autosave recovery file and the recent-files list.

use super::document::{Document, Session};
use crate::io::{IoError, write_atomic};
use std::path::{Path, PathBuf};

pub const EXTENSION: &str = "gapless";

/// Gapless's own data folder (`$XDG_DATA_HOME/gapless` or `~/.local/share/gapless`).
pub fn data_dir() -> PathBuf {
    std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))
        .unwrap_or_else(std::env::temp_dir)
        .join("gapless")
}

pub fn recovery_path() -> PathBuf {
    data_dir().join(format!("recovery.{EXTENSION}"))
}

pub fn save(path: &Path, doc: &Document, take_path: Option<&Path>) -> Result<(), IoError> {
    let json = serde_json::to_vec(&doc.to_session(take_path))
        .map_err(|e| IoError::new(path, format!("cannot encode the session: {e}")))?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| IoError::new(path, format!("cannot create folder: {e}")))?;
    }
    write_atomic(path, &json)
}

pub fn load(path: &Path) -> Result<(Document, Option<PathBuf>), IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::new(path, format!("cannot read: {e}")))?;
    let s: Session =
        serde_json::from_slice(&bytes).map_err(|e| IoError::new(path, format!("not a Gapless session: {e}")))?;
    if s.version != 1 {
        return Err(IoError::new(path, format!("session version {} is not supported", s.version)));
    }
    let take_path = s.path.clone().map(PathBuf::from);
    Ok((Document::from_session(s), take_path))
}

fn recent_path() -> PathBuf {
    data_dir().join("recent.json")
}

/// Recently opened files, newest first.
pub fn recent() -> Vec<PathBuf> {
    std::fs::read(recent_path()).ok().and_then(|b| serde_json::from_slice::<Vec<PathBuf>>(&b).ok()).unwrap_or_default()
}

pub fn remember(path: &Path) {
    let mut r = recent();
    let abs = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    r.retain(|p| p != &abs);
    r.insert(0, abs);
    r.truncate(10);
    if let Ok(json) = serde_json::to_vec(&r) {
        let _ = std::fs::create_dir_all(data_dir());
        let _ = write_atomic(&recent_path(), &json);
    }
}
