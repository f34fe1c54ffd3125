//! What the tool puts out while it runs: every file it writes goes through [`write_atomically`], so
//! a reader (or a killed run) never sees half a file; every progress bar comes from
//! [`progress_bar`].

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Why an output file could not be written; the I/O error is its source.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Writing the temporary file next to the destination failed.
    #[error("writing {}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Renaming the written temporary file onto the destination failed.
    #[error("renaming {} to {}", from.display(), to.display())]
    Rename {
        from: PathBuf,
        to: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Writes `bytes` to `path` atomically (temporary file + rename).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let temporary = sibling_temporary(path);
    let result = std::fs::write(&temporary, bytes)
        .map_err(|source| Error::Write {
            path: temporary.clone(),
            source,
        })
        .and_then(|()| {
            std::fs::rename(&temporary, path).map_err(|source| Error::Rename {
                from: temporary.clone(),
                to: path.to_path_buf(),
                source,
            })
        });
    if result.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    result
}

/// A temporary name next to `path` (same directory, so the final rename is atomic).
pub fn sibling_temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(
        ".{name}.tmp-{}-{}",
        std::process::id(),
        unique_counter()
    ))
}

/// A process-wide counter that makes temporary names unique within this process.
pub fn unique_counter() -> u64 {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    COUNTER.fetch_add(1, Ordering::Relaxed)
}

/// A progress bar of `len` steps on standard error drawn with the indicatif `template`, or a
/// hidden one when not `visible` (so callers update it unconditionally).
pub fn progress_bar(visible: bool, len: usize, template: &str) -> indicatif::ProgressBar {
    if !visible {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len as u64);
    // Every template is a literal of this workspace; a bad one would only lose the styling.
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style);
    }
    bar
}
