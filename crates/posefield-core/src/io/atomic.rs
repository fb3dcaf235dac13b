//! Writing a file so that it is either complete or absent: write a temporary file next to the
//! target, flush it to disk, then rename it over the target (atomic on POSIX file systems).

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Writes `bytes` to `path` atomically. A file already at `path` stays intact until the new one
/// is complete; an interrupted write leaves at most a hidden `.tmp` file behind, never a partial
/// `path`.
pub fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    remove_stale(path);
    let tmp = temp_path(path);
    let result = (|| -> std::io::Result<()> {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(source) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, source));
    }
    Ok(())
}

/// Like [`write()`], but `fill` writes the temporary file itself, given its path: for writers that
/// stream to a path rather than hand over one buffer.
pub fn write_via(path: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    remove_stale(path);
    let tmp = temp_path(path);
    let result = fill(&tmp).and_then(|()| {
        let finish = || -> std::io::Result<()> {
            // A writer may make its file private (safetensors' temporary files are 0600): the
            // file gets the mode any new file gets here, the user's umask applied.
            match_new_file_mode(&tmp)?;
            std::fs::File::open(&tmp)?.sync_all()?;
            std::fs::rename(&tmp, path)
        };
        finish().map_err(|source| Error::io(path, source))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Gives `file` the permissions a file newly created beside it gets (0666 less the umask).
#[cfg(unix)]
fn match_new_file_mode(file: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    let probe = file.with_extension("mode");
    let mode = {
        let created = std::fs::File::create(&probe)?;
        created.metadata()?.permissions().mode()
    };
    let _ = std::fs::remove_file(&probe);
    std::fs::set_permissions(file, std::fs::Permissions::from_mode(mode & 0o777))
}

#[cfg(not(unix))]
fn match_new_file_mode(_: &Path) -> std::io::Result<()> {
    Ok(())
}

/// Removes temporary files of earlier writes to `path` whose process is gone (killed before it
/// could rename or clean up). Only where `/proc` tells which processes live.
fn remove_stale(path: &Path) {
    let proc = Path::new("/proc");
    let (Some(dir), Some(name)) = (path.parent(), path.file_name()) else {
        return;
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    if !proc.is_dir() {
        return;
    }
    let prefix = format!(".{}.", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = file
            .strip_prefix(&prefix)
            .and_then(|rest| rest.strip_suffix(".tmp"))
        else {
            continue;
        };
        if pid
            .parse::<u32>()
            .is_ok_and(|pid| !proc.join(pid.to_string()).exists())
        {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// `dir/.name.<pid>.tmp` beside `path`, so the rename never crosses file systems.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = format!(".{name}.{}.tmp", std::process::id());
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

#[cfg(test)]
mod tests {
    /// An empty folder of this process's own under the temporary folder.
    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("posefield-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn replaces_whole_file() {
        let dir = scratch("atomic");
        let path = dir.join("a.txt");
        super::write(&path, b"first").unwrap();
        super::write(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "no temporary file left behind");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn stale_temporary_files_of_dead_processes_are_removed() {
        let dir = scratch("stale");
        let path = dir.join("db.pfdb");
        let dead = dir.join(".db.pfdb.4000000000.tmp");
        let mine = dir.join(format!(".db.pfdb.{}.tmp.keep", std::process::id()));
        std::fs::write(&dead, b"partial").unwrap();
        std::fs::write(&mine, b"other").unwrap();
        super::write(&path, b"complete").unwrap();
        if std::path::Path::new("/proc").is_dir() {
            assert!(!dead.exists());
        }
        assert!(mine.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_fill_leaves_the_old_file_and_no_temporary() {
        let dir = scratch("via");
        let path = dir.join("db.pfdb");
        super::write(&path, b"old").unwrap();
        let failed = super::write_via(&path, |tmp| {
            std::fs::write(tmp, b"half").unwrap();
            Err(crate::error::Error::invalid("stopped"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        let fill = |tmp: &std::path::Path| {
            std::fs::write(tmp, b"new").map_err(|e| crate::error::Error::io(tmp, e))
        };
        super::write_via(&path, fill).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_directory_is_an_error_naming_the_path() {
        let err = super::write(std::path::Path::new("/nonexistent-dir/x.bvh"), b"x").unwrap_err();
        assert!(
            err.to_string().starts_with("/nonexistent-dir/x.bvh"),
            "{err}"
        );
    }
}
