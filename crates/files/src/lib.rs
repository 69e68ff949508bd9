//! Files the project writes: atomically (a temporary file, synced, renamed over the target, so
//! a crash never leaves a half-written model, dataset or result and nothing saved is lost),
//! with the git revision that made them.

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, synced, then
/// renamed over the target, so a crash never leaves a half-written file. A symbolic link
/// keeps pointing where it did: the file it names is the one replaced. What is not a file to
/// replace — a device, a FIFO, a stream such as `/dev/stdout` (a link into `/proc` or `/dev`)
/// — is written in place, appending, as a shell redirect would.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let Ok(meta) = std::fs::symlink_metadata(path) else {
        return replace(path, bytes);
    };
    if meta.file_type().is_symlink() {
        let to = std::fs::read_link(path)?;
        if to.starts_with("/proc") || to.starts_with("/dev") {
            return append_in_place(path, bytes);
        }
        return match std::fs::metadata(path) {
            Ok(m) if m.is_file() => replace(&std::fs::canonicalize(path)?, bytes),
            Ok(m) if !m.is_dir() => append_in_place(path, bytes),
            // A dangling link (or one to a folder, which fails as a folder does).
            _ => replace(path, bytes),
        };
    }
    if meta.is_file() || meta.is_dir() {
        replace(path, bytes)
    } else {
        append_in_place(path, bytes)
    }
}

/// Writes to an existing stream or device.
fn append_in_place(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new().append(true).open(path)?;
    f.write_all(bytes)?;
    f.flush()
}

/// The temporary-file-and-rename write of [`atomic_write`].
fn replace(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("not a file path"))?;
    let prefix = format!(".{}.", name.to_string_lossy());
    remove_stale_temporaries(dir, &prefix);
    let tmp = dir.join(format!("{prefix}{}.tmp", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        // A full disk must not stay full of our half-written copy.
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Removes `.NAME.PID.tmp` files that `atomic_write` left for this target when a process was
/// killed mid-write, unless that process is still running (it may be writing now).
fn remove_stale_temporaries(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(pid) = file
            .to_str()
            .and_then(|f| f.strip_prefix(prefix))
            .and_then(|rest| rest.strip_suffix(".tmp"))
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        let alive = Path::new(&format!("/proc/{pid}")).exists();
        if pid == std::process::id() || !alive {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// The current git revision, if the working directory is in a repository.
pub fn git_revision() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}
