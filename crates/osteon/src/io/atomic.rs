//! Writing a file so that it is either fully there or not at all: the bytes go to a
//! temporary file beside the target, are flushed to disk, and the temporary file is
//! renamed over the target (rename is atomic within one file system). An interrupted
//! write leaves the old file, or none, never half a file.

use super::Error;
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

static COUNTER: AtomicU64 = AtomicU64::new(0);

fn temp_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    target.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()))
}

/// Calls `fill` with a writer on a temporary file, then renames it to `path`. On any
/// error the temporary file is removed and `path` is left as it was.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), Error> {
    write_atomic_with(path, true, fill)
}

/// [`write_atomic`] that leaves flushing to disk to the system (`sync: false`): still
/// whole or absent to any reader, and many small files (a store's chunks) write at
/// memory speed; the writer syncs once before the file that says they are complete.
pub fn write_atomic_with(
    path: &Path,
    sync: bool,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), Error> {
    let tmp = temp_path(path);
    let result = (|| {
        let file = File::create_new(&tmp)?;
        let mut w = std::io::BufWriter::with_capacity(1 << 16, file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        if sync {
            file.sync_all()?;
        }
        fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// Whether `name` is one of [`temp_path`]'s: `.NAME.PID.N.tmp`.
fn is_temp_name(name: &str) -> bool {
    let Some(inner) = name.strip_prefix('.').and_then(|n| n.strip_suffix(".tmp")) else {
        return false;
    };
    let mut parts = inner.rsplitn(3, '.');
    let digits =
        |p: Option<&str>| p.is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()));
    digits(parts.next()) && digits(parts.next()) && parts.next().is_some_and(|n| !n.is_empty())
}

/// Removes, anywhere below `dir`, the temporary files of writes that never finished
/// (a process killed between creating and renaming one: a Dask worker killed while
/// it wrote a chunk). Only for a folder nobody writes to any more. How many went.
pub fn remove_leftovers(dir: &Path) -> std::io::Result<usize> {
    let mut gone = 0;
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        let kind = entry.file_type()?;
        if kind.is_dir() {
            gone += remove_leftovers(&entry.path())?;
        } else if kind.is_file() && is_temp_name(&entry.file_name().to_string_lossy()) {
            fs::remove_file(entry.path())?;
            gone += 1;
        }
    }
    Ok(gone)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leftovers_of_killed_writes_go_and_nothing_else() {
        let dir = std::env::temp_dir().join(format!("osteon-leftovers-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(dir.join("a/b")).unwrap();
        let keep = [
            ".zattrs",
            ".zarray",
            "0.0.0",
            "x.1.2.tmp",
            ".x.1.tmp",
            ".x.a.2.tmp",
            ".1.2.tmp",
        ];
        for k in keep {
            fs::write(dir.join("a/b").join(k), b"k").unwrap();
        }
        // What temp_path makes, as a killed writer leaves it.
        let left = temp_path(&dir.join("a/b/2.0.0"));
        fs::write(&left, b"half").unwrap();
        fs::write(dir.join("a/.manifest.parquet.77.3.tmp"), b"half").unwrap();
        for k in keep {
            assert!(!is_temp_name(k), "{k}");
        }
        assert_eq!(remove_leftovers(&dir).unwrap(), 2);
        assert!(!left.exists());
        for k in keep {
            assert!(dir.join("a/b").join(k).exists(), "{k} removed");
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_write_leaves_old_file_and_no_temporary() {
        let dir = std::env::temp_dir().join(format!("osteon-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let target = dir.join("a.txt");
        fs::write(&target, b"old").unwrap();
        let r = write_atomic(&target, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("interrupted"))
        });
        assert!(r.is_err());
        assert_eq!(fs::read(&target).unwrap(), b"old");
        assert_eq!(
            fs::read_dir(&dir).unwrap().count(),
            1,
            "temporary file left behind"
        );
        write_atomic(&target, |w| w.write_all(b"new")).unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"new");
        fs::remove_dir_all(&dir).unwrap();
    }
}
