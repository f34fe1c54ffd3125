//! Import errors: each names the file and what is missing or wrong.

use std::path::PathBuf;

/// What can go wrong reading and preparing an external modal model.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("reading {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file does not follow its format (line or element named in `what`).
    #[error("{path}: {what}")]
    Format { path: PathBuf, what: String },
    /// Something the import needs is not in the file (frequencies, modes, the surface, ...).
    #[error("{path}: {what}")]
    Missing { path: PathBuf, what: String },
    /// A non-finite value in the file.
    #[error("{path}: {what} is not a finite number")]
    NotFinite { path: PathBuf, what: String },
    /// Two nodes with the same number or the same position.
    #[error("{path}: duplicate nodes: {what}")]
    DuplicateNodes { path: PathBuf, what: String },
    /// Writing an output file failed (the temporary file or its rename: the source says which).
    #[error("writing {path}")]
    Write {
        path: PathBuf,
        #[source]
        source: stage_files::Error,
    },
    /// The modal-model TOML is malformed or inconsistent (the key is named).
    #[error("{path}: {what}")]
    Spec { path: PathBuf, what: String },
}

pub type Result<T> = std::result::Result<T, ImportError>;
