//! Atomic file writes: a file is written under a temporary name in its own directory, synced and
//! renamed over the destination, so that readers see either the old file or the complete new one,
//! never a partial write.
//!
//! A process killed mid-write (SIGKILL, power loss) leaves its temporary file behind, never a
//! partial destination; the next command writing into the same directory removes it with
//! [`remove_stale_temporaries`].

use std::fs::{self, File, OpenOptions};
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `bytes` to `path` atomically, creating missing directories: on any failure the
/// previous file at `path`, if any, stays intact and no temporary file is left behind.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut file = AtomicFile::create(path)?;
    file.write_all(bytes)?;
    file.commit()
}

/// A file being written under a temporary name next to its destination. [`AtomicFile::commit`]
/// syncs it and renames it over the destination; dropping it without committing removes the
/// temporary file and leaves the destination untouched.
#[derive(Debug)]
pub struct AtomicFile {
    file: File,
    temporary_path: PathBuf,
    destination: PathBuf,
    committed: bool,
}

/// Distinguishes the temporary files of one process, so that concurrent writers never collide.
static NEXT_TEMPORARY_NUMBER: AtomicU64 = AtomicU64::new(0);

impl AtomicFile {
    /// Creates the temporary file for `destination` in the destination's directory, creating
    /// that directory and its parents when missing and removing the temporaries of the same
    /// destination that a killed process left.
    pub fn create(destination: &Path) -> io::Result<Self> {
        let file_name = destination.file_name().ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{} does not name a file", destination.display()),
            )
        })?;
        let number = NEXT_TEMPORARY_NUMBER.fetch_add(1, Ordering::Relaxed);
        let temporary_path =
            destination.with_file_name(temporary_name(file_name, &format!("tmp-{number}")));
        if let Some(directory) = destination.parent() {
            fs::create_dir_all(directory)?;
            // A killed earlier writer of this file may have left its temporary here.
            remove_stale_temporaries_of(directory, |original| file_name == original)?;
        }
        let file = OpenOptions::new()
            .write(true)
            .read(true)
            .create_new(true)
            .open(&temporary_path)?;
        Ok(Self {
            file,
            temporary_path,
            destination: destination.to_path_buf(),
            committed: false,
        })
    }

    /// The path the file will have once committed.
    pub fn destination(&self) -> &Path {
        &self.destination
    }

    /// Syncs the written bytes to disk and renames the temporary file over the destination.
    pub fn commit(mut self) -> io::Result<()> {
        self.file.sync_all()?;
        fs::rename(&self.temporary_path, &self.destination)?;
        self.committed = true;
        sync_parent_directory(&self.destination);
        Ok(())
    }
}

/// The hidden name under which this process writes `name` before renaming it into place:
/// `.NAME.PID.KIND`, for example `.report.json.4242.tmp-0`. The process id lets
/// [`remove_stale_temporaries`] tell another (killed) process's leftovers from this one's.
pub fn temporary_name(name: &std::ffi::OsStr, kind: &str) -> std::ffi::OsString {
    let mut temporary = std::ffi::OsString::from(".");
    temporary.push(name);
    temporary.push(format!(".{}.{kind}", std::process::id()));
    temporary
}

/// Removes from `directory` the temporary files and directories ([`temporary_name`]) that
/// another process left there, killed before it could rename or remove them; returns how many.
/// A missing directory holds none.
///
/// **Invariant:** one command writes into an output directory at a time, so a temporary that is
/// not this process's is a dead process's.
pub fn remove_stale_temporaries(directory: &Path) -> io::Result<usize> {
    remove_stale_temporaries_of(directory, |_| true)
}

/// [`remove_stale_temporaries`] for the temporaries of the names `wanted` accepts.
fn remove_stale_temporaries_of(
    directory: &Path,
    wanted: impl Fn(&str) -> bool,
) -> io::Result<usize> {
    let entries = match fs::read_dir(directory) {
        Ok(entries) => entries,
        Err(error) if error.kind() == io::ErrorKind::NotFound => return Ok(0),
        Err(error) => return Err(error),
    };
    let own_process = std::process::id().to_string();
    let mut removed = 0;
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        let Some((original, process)) = name.to_str().and_then(temporary_of) else {
            continue;
        };
        if process == own_process || !wanted(original) {
            continue;
        }
        if entry.file_type()?.is_dir() {
            fs::remove_dir_all(entry.path())?;
        } else {
            fs::remove_file(entry.path())?;
        }
        removed += 1;
    }
    Ok(removed)
}

/// The original name and the writer's process id of a name [`temporary_name`] gave
/// (`.NAME.PID.KIND`); `None` for any other name.
fn temporary_of(name: &str) -> Option<(&str, &str)> {
    let mut parts = name.strip_prefix('.')?.rsplitn(3, '.');
    let (_kind, process, original) = (parts.next()?, parts.next()?, parts.next()?);
    let is_process_id = !process.is_empty() && process.bytes().all(|byte| byte.is_ascii_digit());
    (!original.is_empty() && is_process_id).then_some((original, process))
}

/// Makes the rename itself durable where the platform allows syncing a directory. This is best
/// effort: the file is already complete and in place when it runs.
fn sync_parent_directory(path: &Path) {
    #[cfg(unix)]
    if let Some(directory) = path.parent() {
        let directory = if directory.as_os_str().is_empty() {
            Path::new(".")
        } else {
            directory
        };
        if let Ok(handle) = File::open(directory) {
            let _ = handle.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

impl Write for AtomicFile {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        self.file.write(bytes)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

impl Seek for AtomicFile {
    fn seek(&mut self, position: SeekFrom) -> io::Result<u64> {
        self.file.seek(position)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_file(&self.temporary_path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn directory_entries(directory: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(directory)
            .unwrap()
            .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn write_creates_and_replaces_the_file_without_leftovers() {
        let directory = tempfile::tempdir().unwrap();
        let path = directory.path().join("data.bin");
        write_atomically(&path, b"first").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"first");
        write_atomically(&path, b"second, longer").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second, longer");
        assert_eq!(directory_entries(directory.path()), ["data.bin"]);
    }

    #[test]
    fn aborted_write_leaves_the_old_file_intact() {
        let directory = tempfile::tempdir().unwrap();
        let path = directory.path().join("data.bin");
        write_atomically(&path, b"old contents").unwrap();
        {
            let mut file = AtomicFile::create(&path).unwrap();
            file.write_all(b"half of the new con").unwrap();
            // Dropped without commit, as when an error interrupts the writer.
        }
        assert_eq!(fs::read(&path).unwrap(), b"old contents");
        assert_eq!(directory_entries(directory.path()), ["data.bin"]);
    }

    #[test]
    fn failed_rename_leaves_the_destination_intact_and_no_temporary_file() {
        let directory = tempfile::tempdir().unwrap();
        // A non-empty directory cannot be replaced by a file, so the rename fails.
        let destination = directory.path().join("occupied");
        fs::create_dir(&destination).unwrap();
        fs::write(destination.join("inside.txt"), b"kept").unwrap();
        assert!(write_atomically(&destination, b"new").is_err());
        assert_eq!(fs::read(destination.join("inside.txt")).unwrap(), b"kept");
        assert_eq!(directory_entries(directory.path()), ["occupied"]);
    }

    #[test]
    fn missing_directories_are_created() {
        let directory = tempfile::tempdir().unwrap();
        let path = directory
            .path()
            .join("absent")
            .join("deeper")
            .join("data.bin");
        write_atomically(&path, b"x").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"x");
    }

    #[test]
    fn stale_temporaries_of_other_processes_are_removed_and_nothing_else() {
        let directory = tempfile::tempdir().unwrap();
        let path = directory.path();
        fs::write(path.join("report.json"), b"{}").unwrap();
        fs::write(path.join(".hidden-but-ours.txt"), b"kept").unwrap();
        fs::write(path.join(".report.json.999999999.tmp-3"), b"{\"half").unwrap();
        fs::create_dir(path.join(".update-000002.999999999.partial")).unwrap();
        fs::write(
            path.join(".update-000002.999999999.partial")
                .join("model.json"),
            b"{",
        )
        .unwrap();
        // This process's own temporary is in use, not stale.
        let own = path.join(temporary_name(std::ffi::OsStr::new("curves.png"), "tmp-0"));
        fs::write(&own, b"being written").unwrap();
        assert_eq!(remove_stale_temporaries(path).unwrap(), 2);
        let mut expected = vec![
            ".hidden-but-ours.txt".to_string(),
            own.file_name().unwrap().to_string_lossy().into_owned(),
            "report.json".to_string(),
        ];
        expected.sort();
        assert_eq!(directory_entries(path), expected);
        assert_eq!(remove_stale_temporaries(&path.join("absent")).unwrap(), 0);
    }

    #[test]
    fn writing_a_file_removes_the_temporaries_a_killed_writer_of_it_left() {
        let directory = tempfile::tempdir().unwrap();
        let path = directory.path();
        fs::write(path.join(".report.json.999999999.tmp-0"), b"{\"half").unwrap();
        fs::write(path.join(".maps.png.999999999.tmp-0"), b"another file's").unwrap();
        write_atomically(&path.join("report.json"), b"{}").unwrap();
        assert_eq!(
            directory_entries(path),
            [".maps.png.999999999.tmp-0", "report.json"]
        );
    }

    #[test]
    fn a_path_without_a_file_name_is_an_error() {
        assert!(write_atomically(Path::new("/"), b"x").is_err());
    }
}
