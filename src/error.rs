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
    // Before the write, not after: whoever sees the new file (a watcher, a test) then also sees the
    // dead writers' leftovers gone, even if this process dies the moment after the rename.
    remove_stale_temporaries(&dir, &name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        // The rename itself lives in the folder: without this a power cut can still lose it. Best
        // effort, as some file systems refuse to sync a folder.
        if let Ok(d) = std::fs::File::open(&dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(werr)
}

/// Removes `.{name}.tmp-<pid>` files that a killed writer (power loss, `kill -9`) left beside the file: those
/// of processes no longer running, or, where that cannot be told, older than an hour. Best effort: a
/// file that cannot be removed stays.
fn remove_stale_temporaries(dir: &Path, name: &str) {
    let prefix = format!(".{name}.tmp-");
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let ours = std::process::id();
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(pid) = file_name
            .to_str()
            .and_then(|n| n.strip_prefix(&prefix))
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid != ours && !writer_may_be_running(pid, &entry.path()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

fn writer_may_be_running(pid: u32, tmp: &Path) -> bool {
    let proc = Path::new("/proc");
    if proc.is_dir() {
        // A killed process nobody has reaped yet (its parent gone, an init that does not reap, as
        // in some containers) still has its /proc entry: a zombie writes nothing.
        return match std::fs::read_to_string(proc.join(pid.to_string()).join("stat")) {
            Ok(stat) => !stat
                .rsplit_once(')')
                .is_some_and(|(_, rest)| rest.trim_start().starts_with(['Z', 'X'])),
            Err(_) => false,
        };
    }
    let age = std::fs::metadata(tmp)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok());
    age.is_none_or(|a| a < std::time::Duration::from_secs(3600))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_clears_what_killed_writers_left_and_spares_a_live_one() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("shot.tapmo");
        // A temporary of a process that cannot be running (pids stay far below this on every system),
        // one of a live process (ourselves, as if a second window were saving), another file's.
        let stale = dir.path().join(".shot.tapmo.tmp-4000000000");
        let live = dir
            .path()
            .join(format!(".shot.tapmo.tmp-{}", std::process::id()));
        let other = dir.path().join(".take.glb.tmp-4000000000");
        for p in [&stale, &other] {
            std::fs::write(p, b"half a file").expect("write");
        }
        write_atomic(&path, b"{}").expect("write");
        assert_eq!(std::fs::read(&path).expect("read"), b"{}");
        assert!(!stale.exists(), "the dead writer's temporary is removed");
        assert!(
            other.exists(),
            "another file's temporary is left for its own writes"
        );
        assert!(!live.exists(), "our own temporary became the file");
        // A live writer's temporary stays (pid 1 runs on every Unix; elsewhere it is young).
        let running = dir.path().join(".shot.tapmo.tmp-1");
        std::fs::write(&running, b"in progress").expect("write");
        write_atomic(&path, b"{ }").expect("write");
        assert!(running.exists(), "a running writer's temporary is kept");
    }

    /// A writer killed and not yet reaped is a zombie: its /proc entry stays, its temporary goes.
    #[cfg(target_os = "linux")]
    #[test]
    fn an_unreaped_killed_writer_counts_as_gone() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut child = std::process::Command::new("sh")
            .args(["-c", "exit 0"])
            .spawn()
            .expect("sh");
        let pid = child.id();
        let t = std::time::Instant::now();
        let zombie = || {
            std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
                s.rsplit_once(')')
                    .is_some_and(|(_, r)| r.trim_start().starts_with('Z'))
            })
        };
        while !zombie() {
            assert!(t.elapsed().as_secs() < 10, "sh did not exit");
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let left = dir.path().join(format!(".shot.tapmo.tmp-{pid}"));
        std::fs::write(&left, b"half a file").expect("write");
        write_atomic(&dir.path().join("shot.tapmo"), b"{}").expect("write");
        let gone = !left.exists();
        let _ = child.wait();
        assert!(gone, "a zombie's temporary is removed");
    }
}
