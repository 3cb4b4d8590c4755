#![doc = include_str!("../README.md")]
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used))]

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Suffix of temporary files: readers that pick files by extension (frames
/// by `.png`/`.jpg`, labels by `.json`) never take one for a finished file.
pub const TEMP_SUFFIX: &str = ".tmp";

/// Writes `bytes` to `path` atomically and durably.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes `bytes` to `path` atomically and durably unless `path` already
/// exists. Returns `true` when this call created it, `false` when another
/// writer got there first (its file is left untouched). Of several
/// processes racing to create the same file exactly one gets `true`
/// (tempfile's `persist_noclobber`: a hard link, which fails on an existing
/// name).
pub fn write_new_atomic(path: &Path, bytes: &[u8]) -> io::Result<bool> {
    let tmp = filled_temp(path, |w| w.write_all(bytes))?;
    match tmp.persist_noclobber(path) {
        Ok(_) => {
            sync_dir(parent_dir(path))?;
            Ok(true)
        }
        Err(e) if e.error.kind() == io::ErrorKind::AlreadyExists => Ok(false),
        Err(e) => Err(e.error),
    }
}

/// A file written piece by piece that appears under its name only when
/// [`AtomicFile::commit`] is called: the pieces go to a hidden temporary
/// file beside it, which commit flushes, `fsync`s, renames over the
/// destination and makes durable like [`write_atomic`]. Dropped without a
/// commit (an error, a panic), the temporary file is removed and the
/// destination is left as it was. For files too long to hold in memory
/// first (a long sequence's `frames.jsonl`).
#[derive(Debug)]
pub struct AtomicFile {
    path: std::path::PathBuf,
    writer: BufWriter<tempfile::NamedTempFile>,
}

impl AtomicFile {
    /// Starts writing `path` (its folder must exist).
    pub fn create(path: &Path) -> io::Result<Self> {
        let tmp = temp_beside(path)?;
        Ok(Self {
            path: path.to_path_buf(),
            writer: BufWriter::new(tmp),
        })
    }

    /// Puts the file in place, durably.
    pub fn commit(self) -> io::Result<()> {
        let tmp = self.writer.into_inner().map_err(|e| e.into_error())?;
        tmp.as_file().sync_all()?;
        tmp.persist(&self.path).map_err(|e| e.error)?;
        sync_dir(parent_dir(&self.path))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.writer.flush()
    }
}

/// Removes the temporary files an interrupted writer left in `dir` (hidden
/// `.NAME.XXXXXX.tmp` files, not in subfolders) and returns how many. A
/// resumed run calls it before writing into a folder again.
pub fn remove_stray_temps(dir: &Path) -> io::Result<usize> {
    let mut removed = 0;
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with('.') && name.ends_with(TEMP_SUFFIX) && entry.file_type()?.is_file() {
            fs::remove_file(entry.path())?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// A hidden temporary file `.NAME.XXXXXX.tmp` beside `path`.
fn temp_beside(path: &Path) -> io::Result<tempfile::NamedTempFile> {
    let prefix = format!(
        ".{}.",
        path.file_name().unwrap_or_default().to_string_lossy()
    );
    tempfile::Builder::new()
        .prefix(&prefix)
        .suffix(TEMP_SUFFIX)
        .tempfile_in(parent_dir(path))
}

/// Writes through `fill` into a temporary file beside `path`, then flushes,
/// `fsync`s and renames it over `path` and `fsync`s the folder. The writer
/// is buffered and seekable (for encoders that patch headers). On any error
/// — `fill`'s included — the temporary file is removed and `path` is left
/// as it was.
pub fn write_atomic_with<E: From<io::Error>>(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<&File>) -> Result<(), E>,
) -> Result<(), E> {
    let tmp = filled_temp(path, fill)?;
    tmp.persist(path).map_err(|e| e.error)?;
    sync_dir(parent_dir(path))?;
    Ok(())
}

/// A hidden temporary file beside `path`, filled through `fill`, flushed
/// and `fsync`ed; removed again when dropped unpersisted.
fn filled_temp<E: From<io::Error>>(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<&File>) -> Result<(), E>,
) -> Result<tempfile::NamedTempFile, E> {
    let tmp = temp_beside(path)?;
    {
        let mut w = BufWriter::new(tmp.as_file());
        fill(&mut w)?;
        w.flush()?;
    }
    tmp.as_file().sync_all()?;
    Ok(tmp)
}

/// Renames `from` to `to` (a file or a whole folder, within one file
/// system) and `fsync`s the destination's folder so the rename is durable.
pub fn rename_durable(from: &Path, to: &Path) -> io::Result<()> {
    fs::rename(from, to)?;
    sync_dir(parent_dir(to))
}

/// The folder `path` lives in (`.` for a bare file name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// `fsync` of a folder, so that the entries just created or renamed in it
/// survive a crash. Folders cannot be opened for syncing on every platform
/// (Windows); there the rename is as durable as the file system makes it.
fn sync_dir(dir: &Path) -> io::Result<()> {
    if cfg!(unix) {
        File::open(dir)?.sync_all()
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writes_and_replaces_leaving_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        assert_eq!(names(dir.path()), ["a.json"]);
    }

    #[test]
    fn failed_fill_leaves_the_old_file_and_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("b.bin");
        write_atomic(&p, b"old").unwrap();
        let err = write_atomic_with(&p, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("interrupted"))
        });
        assert_eq!(err.unwrap_err().to_string(), "interrupted");
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert_eq!(names(dir.path()), ["b.bin"]);
    }

    #[test]
    fn temp_file_is_hidden_beside_the_destination() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("000001.png");
        write_atomic_with(&p, |w| -> io::Result<()> {
            w.write_all(b"x")?;
            let during = names(dir.path());
            assert_eq!(during.len(), 1, "{during:?}");
            assert!(during[0].starts_with(".000001.png."), "{during:?}");
            assert!(during[0].ends_with(TEMP_SUFFIX), "{during:?}");
            Ok(())
        })
        .unwrap();
    }

    #[test]
    fn seekable_writer_patches_earlier_bytes() {
        use std::io::{Seek, SeekFrom};
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.bin");
        write_atomic_with(&p, |w| -> io::Result<()> {
            w.write_all(b"hello world")?;
            w.seek(SeekFrom::Start(0))?;
            w.write_all(b"J")
        })
        .unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"Jello world");
    }

    #[test]
    fn missing_folder_is_an_error_and_creates_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no/such/dir/d.json");
        assert_eq!(
            write_atomic(&p, b"x").unwrap_err().kind(),
            io::ErrorKind::NotFound
        );
        assert!(names(dir.path()).is_empty());
    }

    #[test]
    fn write_new_creates_once_and_never_replaces() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("manifest.json");
        assert!(write_new_atomic(&p, b"first").unwrap());
        assert!(!write_new_atomic(&p, b"second").unwrap());
        assert_eq!(fs::read(&p).unwrap(), b"first");
        assert_eq!(names(dir.path()), ["manifest.json"]);
    }

    #[test]
    fn of_racing_creators_exactly_one_wins() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.json");
        let wins: Vec<bool> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..8u8)
                .map(|i| {
                    let p = &p;
                    s.spawn(move || write_new_atomic(p, &[b'0' + i]).unwrap())
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert_eq!(wins.iter().filter(|w| **w).count(), 1, "{wins:?}");
        let winner = wins.iter().position(|w| *w).unwrap() as u8;
        assert_eq!(fs::read(&p).unwrap(), [b'0' + winner]);
        assert_eq!(names(dir.path()), ["m.json"]);
    }

    #[test]
    fn atomic_file_appears_only_on_commit() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("frames.jsonl");
        write_atomic(&p, b"old\n").unwrap();
        let mut f = AtomicFile::create(&p).unwrap();
        for i in 0..1000 {
            writeln!(f, "line {i}").unwrap();
        }
        assert_eq!(fs::read(&p).unwrap(), b"old\n", "not before the commit");
        f.commit().unwrap();
        let text = fs::read_to_string(&p).unwrap();
        assert_eq!(text.lines().count(), 1000);
        assert_eq!(text.lines().last(), Some("line 999"));
        assert_eq!(names(dir.path()), ["frames.jsonl"]);

        let mut dropped = AtomicFile::create(&p).unwrap();
        writeln!(dropped, "half").unwrap();
        drop(dropped);
        assert_eq!(
            fs::read_to_string(&p).unwrap(),
            text,
            "a dropped file changes nothing"
        );
        assert_eq!(names(dir.path()), ["frames.jsonl"]);
    }

    #[test]
    fn stray_temps_of_an_interrupted_writer_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let kept = dir.path().join("frames.jsonl");
        write_atomic(&kept, b"x").unwrap();
        let interrupted = AtomicFile::create(&dir.path().join("other.jsonl")).unwrap();
        std::mem::forget(interrupted); // as a killed process leaves it
        fs::write(dir.path().join("plain.tmp"), b"not ours").unwrap();
        assert_eq!(names(dir.path()).len(), 3);
        assert_eq!(remove_stray_temps(dir.path()).unwrap(), 1);
        assert_eq!(names(dir.path()), ["frames.jsonl", "plain.tmp"]);
    }

    #[test]
    fn renames_a_folder() {
        let dir = tempfile::tempdir().unwrap();
        let from = dir.path().join(".partial");
        fs::create_dir(&from).unwrap();
        write_atomic(&from.join("f"), b"1").unwrap();
        let to = dir.path().join("done");
        rename_durable(&from, &to).unwrap();
        assert_eq!(fs::read(to.join("f")).unwrap(), b"1");
        assert_eq!(names(dir.path()), ["done"]);
    }
}
