//! Typed errors of the engine. Every error names the file (or input) and the element that was wrong.

use std::path::{Path, PathBuf};

pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A write that failed over a file that was already there (full disk, no permission): that file is
    /// still the old one, whole.
    #[error("{}: cannot write: {source}; the file already there is unchanged", path.display())]
    WriteKept {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file was read but its content is not what we expected.
    #[error("{}: {element}: {message}", path.display())]
    Format {
        path: PathBuf,
        element: String,
        message: String,
    },
    /// A shipped asset (model weights, tokenizer) is missing or corrupt.
    #[error("{}: {problem}; {rebuild}", path.display())]
    Asset {
        path: PathBuf,
        problem: String,
        rebuild: String,
    },
    /// A request that cannot be met with the given data (a clip that does not exist, a mesh without a skin…).
    #[error("{context}: {message}")]
    Invalid { context: String, message: String },
}

impl Error {
    pub fn format(path: &Path, element: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Format {
            path: path.to_path_buf(),
            element: element.into(),
            message: message.into(),
        }
    }

    pub fn invalid(context: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid {
            context: context.into(),
            message: message.into(),
        }
    }

    pub fn read(path: &Path, source: std::io::Error) -> Self {
        Self::Read {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Reads a whole file, naming it in the error.
pub fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::read(path, e))
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a rename, so a crash or a full disk
/// never leaves a half-written file where the user's file was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let existed = path.is_file();
    let werr = |e| {
        let path = path.to_path_buf();
        if existed {
            Error::WriteKept { path, source: e }
        } else {
            Error::Write { path, source: e }
        }
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(werr)
}
