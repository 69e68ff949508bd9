//! Files the project writes: atomically (a temporary file, synced, renamed over the target, so
//! a crash never leaves a half-written model, dataset or result and nothing saved is lost),
//! with the git revision that made them; and files a user names, read with a bound on their
//! size, so that `/dev/zero` given as a physics file is an error rather than a hang.

use std::io::{Read, Write};
use std::path::Path;

/// The most a text input (a physics file, a config, a results file) may hold: 64 MiB, far
/// above any file the project writes of these kinds.
pub const TEXT_LIMIT: u64 = 64 << 20;

/// The most a model file (a prior or A3C checkpoint) may hold: 256 MiB, about 40 times the
/// prior's weights.
pub const MODEL_LIMIT: u64 = 256 << 20;

/// The most a dataset of recorded play may hold: 1 GiB, about nine times the largest that
/// `pbbot collect` writes (a million frames of about 112 bytes each).
pub const DATASET_LIMIT: u64 = 1 << 30;

/// Reads the whole of `path`, at most `limit` bytes. A file larger than that, or a stream
/// that has not ended by then (a device such as `/dev/zero`, a pipe that never closes), is
/// an error of kind [`std::io::ErrorKind::FileTooLarge`] that says so, and nothing more is
/// read: it can neither hang nor fill the memory. Pipes and `/dev/stdin` that end are read as
/// files are.
pub fn read_bounded(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    let file = std::fs::File::open(path)?;
    let too_large = || {
        std::io::Error::new(
            std::io::ErrorKind::FileTooLarge,
            format!(
                "larger than {}, the most this input may be",
                size_text(limit)
            ),
        )
    };
    // A folder opens but fails to read (EISDIR), as `std::fs::read` does.
    let meta = file.metadata()?;
    if meta.is_file() && meta.len() > limit {
        return Err(too_large());
    }
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large());
    }
    Ok(bytes)
}

/// [`read_bounded`] for a text file: UTF-8, at most `limit` bytes.
pub fn read_bounded_text(path: &Path, limit: u64) -> std::io::Result<String> {
    String::from_utf8(read_bounded(path, limit)?).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        )
    })
}

/// [`read_bounded_text`] for a file a resumed run appends to: `None` where there is no file
/// yet (a run that starts afresh), an error where there is one that cannot be read, so the
/// caller does not write over what it holds.
pub fn read_existing_text(path: &Path, limit: u64) -> std::io::Result<Option<String>> {
    match read_bounded_text(path, limit) {
        Ok(text) => Ok(Some(text)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e),
    }
}

/// A byte count as people write it: `64 MiB`, `1 GiB`, `512 bytes`.
fn size_text(bytes: u64) -> String {
    const UNITS: [(&str, u64); 3] = [("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)];
    UNITS
        .iter()
        .find(|(_, unit)| bytes >= *unit && bytes.is_multiple_of(*unit))
        .map_or_else(
            || format!("{bytes} bytes"),
            |(name, unit)| format!("{} {name}", bytes / unit),
        )
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, synced, then
/// renamed over the target, so a crash never leaves a half-written file. A symbolic link
/// keeps pointing where it did: the file it names is the one replaced (made, if the link
/// dangles), and a link to a folder is an error, as a folder is. What is not a file to
/// replace — a device, a FIFO, a stream such as `/dev/stdout` (a link into `/proc` or `/dev`)
/// — is written in place, appending, as a shell redirect would.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    match destination(path)? {
        Destination::Replace(target) => replace(&target, bytes),
        Destination::Append => append_in_place(path, bytes),
    }
}

/// Checks, before long work, that [`atomic_write`] will be able to save at `path`, so that a
/// mistyped output path fails at once rather than after an hour of training or play: a
/// stream or device must open for appending, and otherwise the folder that will hold the
/// file must take a new one (a probe file, named as `atomic_write`'s temporaries are, is
/// created there and removed; missing folders are created, as the write would). A folder at
/// `path` is an error.
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    match destination(path)? {
        Destination::Replace(target) => {
            let (_, _, probe) = temporary_beside(&target)?;
            std::fs::File::create(&probe)?;
            std::fs::remove_file(&probe)
        }
        Destination::Append => std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map(drop),
    }
}

/// Where a write to a path goes: one decision, so that [`check_writable`] checks the write
/// that [`atomic_write`] will make.
enum Destination {
    /// A regular file (or none yet) at this path, replaced by a temporary and a rename.
    Replace(std::path::PathBuf),
    /// A stream, device or FIFO, written in place.
    Append,
}

/// Decides how [`atomic_write`] writes `path`. A folder, or a link to one, is an error: a
/// rename over a link would replace the link itself with the file.
fn destination(path: &Path) -> std::io::Result<Destination> {
    let folder =
        || std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a folder, not a file");
    let Ok(meta) = std::fs::symlink_metadata(path) else {
        return Ok(Destination::Replace(path.to_path_buf()));
    };
    if !meta.file_type().is_symlink() {
        return if meta.is_dir() {
            Err(folder())
        } else if meta.is_file() {
            Ok(Destination::Replace(path.to_path_buf()))
        } else {
            Ok(Destination::Append)
        };
    }
    let to = std::fs::read_link(path)?;
    if to.starts_with("/proc") || to.starts_with("/dev") {
        return Ok(Destination::Append);
    }
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(folder()),
        Ok(m) if m.is_file() => Ok(Destination::Replace(std::fs::canonicalize(path)?)),
        Ok(_) => Ok(Destination::Append),
        Err(_) => {
            // A dangling link: the file it names is made, as a shell redirect makes it, unless
            // that name is itself a link (a chain or a loop), which would be replaced.
            let named = path.parent().unwrap_or(Path::new(".")).join(&to);
            if std::fs::symlink_metadata(&named).is_ok() {
                return Err(std::io::Error::other("a link that leads to no file"));
            }
            Ok(Destination::Replace(named))
        }
    }
}

/// The folder that holds `path` (made if missing), the prefix of its temporaries
/// (`.NAME.`) and this process's temporary (`.NAME.PID.tmp`) there.
fn temporary_beside(path: &Path) -> std::io::Result<(&Path, String, std::path::PathBuf)> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("not a file path"))?;
    let prefix = format!(".{}.", name.to_string_lossy());
    let tmp = dir.join(format!("{prefix}{}.tmp", std::process::id()));
    Ok((dir, prefix, tmp))
}

/// Writes to an existing stream or device.
fn append_in_place(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new().append(true).open(path)?;
    f.write_all(bytes)?;
    f.flush()
}

/// The temporary-file-and-rename write of [`atomic_write`].
fn replace(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let (dir, prefix, tmp) = temporary_beside(path)?;
    remove_stale_temporaries(dir, &prefix);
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
