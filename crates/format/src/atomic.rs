//! Outputs that survive failure: a file is written under a temporary name in its target's
//! folder, made durable (`fsync`) and renamed over the target only once it is complete. A
//! run that fails leaves an existing target byte for byte as it was and no half-file; the
//! temporary file is removed. (A live recording is the exception: the box's black box is
//! written in place, so a power cut keeps what was flushed.)

use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A file being written under a temporary name, renamed over its target by
/// [`Pending::commit`] and removed if dropped before.
#[derive(Debug)]
pub struct Pending {
    part: PathBuf,
    target: PathBuf,
    committed: bool,
}

static SERIAL: AtomicU64 = AtomicU64::new(0);

impl Pending {
    /// Creates the temporary file beside `target` (`.NAME.PID-N.part`).
    ///
    /// # Errors
    /// The OS's error when the folder cannot be written.
    pub fn create(target: &Path) -> std::io::Result<(Self, File)> {
        let name = target
            .file_name()
            .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
        let n = SERIAL.fetch_add(1, Ordering::Relaxed);
        let part = target.with_file_name(format!(".{name}.{}-{n}.part", std::process::id()));
        let file = File::options().write(true).create_new(true).open(&part)?;
        Ok((
            Self {
                part,
                target: target.to_owned(),
                committed: false,
            },
            file,
        ))
    }

    /// The temporary file's path.
    #[must_use]
    pub fn part(&self) -> &Path {
        &self.part
    }

    /// Renames the temporary file over the target (the folder is synced too, where the OS
    /// allows, so the rename survives a power cut). The caller has written the file
    /// completely and made it durable (`File::sync_all`) first.
    ///
    /// # Errors
    /// The OS's error; the target is then as it was and the temporary file is removed.
    pub fn commit(mut self) -> std::io::Result<()> {
        std::fs::rename(&self.part, &self.target)?;
        self.committed = true;
        if let Some(dir) = self.target.parent() {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.part);
        }
    }
}

/// Writes `bytes` to `path` atomically (see the module).
///
/// # Errors
/// The OS's error; `path` is then as it was.
pub fn write_file(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let (pending, mut file) = Pending::create(path)?;
    file.write_all(bytes)?;
    file.sync_all()?;
    pending.commit()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_target_changes_only_when_the_new_file_is_complete() {
        let dir = tempfile_dir();
        let target = dir.join("out.bin");
        std::fs::write(&target, b"old").unwrap();
        {
            let (pending, mut file) = Pending::create(&target).unwrap();
            file.write_all(b"half").unwrap();
            assert!(pending.part().exists());
            // Dropped before commit: a failed run.
        }
        assert_eq!(std::fs::read(&target).unwrap(), b"old");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "no half-file left"
        );
        write_file(&target, b"new").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        // A folder that does not exist: an error, nothing made.
        assert!(write_file(&dir.join("no/such/dir.bin"), b"x").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn tempfile_dir() -> PathBuf {
        let d = std::env::temp_dir().join(format!(
            "glass-format-atomic-{}-{}",
            std::process::id(),
            SERIAL.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&d).unwrap();
        d
    }
}
