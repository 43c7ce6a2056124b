//! Atomic file writes shared by every writer of rupture.
//!
//! Contract: [`write_atomic`] (and its streaming forms [`write_atomic_with`]
//! and [`write_atomic_via`]) either leaves the old file (or no file) at the
//! path, or the complete new contents; never a half-written file, however the
//! process ends. The temporary file is `<path>.<pid>.tmp` beside the target
//! (`<path>.<pid>.tmp.<ext>` for [`write_atomic_via`], whose encoders pick the
//! format from the extension), so two processes never write the same
//! temporary file; on failure it is removed. It does not fsync (an fsync per
//! small file cost seconds per ensemble realization here): durability across
//! a power loss is the file system's rename ordering; the event log, the
//! source of truth, is synced when its run ends.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// An I/O error on one path.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct FsError {
    /// The file or directory.
    pub path: PathBuf,
    /// The I/O error.
    pub source: std::io::Error,
}

impl FsError {
    /// The error `source` on `path`.
    pub fn new(path: &Path, source: std::io::Error) -> Self {
        Self {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// `path` made absolute, with symbolic links of its existing part resolved.
pub fn resolved(path: &Path) -> PathBuf {
    if let Ok(p) = std::fs::canonicalize(path) {
        return p;
    }
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    match (abs.parent(), abs.file_name()) {
        (Some(parent), Some(name)) => resolved(parent).join(name),
        _ => abs,
    }
}

/// The temporary sibling `<path>.<pid>.tmp` used by [`write_atomic`].
pub fn tmp_sibling(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".{}.tmp", std::process::id()));
    path.with_file_name(name)
}

/// The temporary sibling `<path>.<pid>.tmp.<ext>` used by [`write_atomic_via`]
/// (the target's extension kept last).
fn tmp_sibling_keeping_extension(path: &Path) -> PathBuf {
    let tmp = tmp_sibling(path);
    match path.extension() {
        Some(ext) => {
            let mut name = tmp.file_name().unwrap_or_default().to_os_string();
            name.push(".");
            name.push(ext);
            tmp.with_file_name(name)
        }
        None => tmp,
    }
}

/// Rename `tmp` to `path` if `result` is Ok; otherwise, or if the rename
/// fails, remove `tmp` (best effort: it may not exist).
fn finish<E: From<FsError>>(path: &Path, tmp: &Path, result: Result<(), E>) -> Result<(), E> {
    let result =
        result.and_then(|()| std::fs::rename(tmp, path).map_err(|e| FsError::new(path, e).into()));
    if result.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    result
}

/// Write `contents` to `path` atomically: a temporary file, then a rename.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), FsError> {
    write_atomic_with(path, |w, tmp| {
        w.write_all(contents).map_err(|e| FsError::new(tmp, e))
    })
}

/// Write `path` atomically by streaming: `write` fills a buffered temporary
/// file (its path given for messages), which is then renamed over `path`.
pub fn write_atomic_with<E, F>(path: &Path, write: F) -> Result<(), E>
where
    E: From<FsError>,
    F: FnOnce(&mut BufWriter<File>, &Path) -> Result<(), E>,
{
    let tmp = tmp_sibling(path);
    let result = (|| {
        let file = File::create(&tmp).map_err(|e| FsError::new(&tmp, e))?;
        let mut writer = BufWriter::new(file);
        write(&mut writer, &tmp)?;
        writer
            .into_inner()
            .map_err(|e| FsError::new(&tmp, e.into_error()))?;
        Ok(())
    })();
    finish(path, &tmp, result)
}

/// Write `path` atomically through a temporary file that `write` creates
/// itself at the path it is given (an image encoder that picks the format
/// from the extension: the temporary file keeps the target's extension).
pub fn write_atomic_via<E, F>(path: &Path, write: F) -> Result<(), E>
where
    E: From<FsError>,
    F: FnOnce(&Path) -> Result<(), E>,
{
    let tmp = tmp_sibling_keeping_extension(path);
    let result = write(&tmp);
    finish(path, &tmp, result)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_atomic_replaces_whole_files_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("rupture-fs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.json");
        write_atomic(&path, b"one").unwrap();
        write_atomic(&path, b"two").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert!(!tmp_sibling(&path).exists());
        let missing = dir.join("no-such-dir").join("x");
        let e = write_atomic(&missing, b"x").unwrap_err();
        assert!(e.to_string().contains("no-such-dir"), "{e}");
        let png = dir.join("map.png");
        let via = write_atomic_via(&png, |tmp| {
            assert!(
                tmp.to_string_lossy().ends_with(".tmp.png"),
                "{}",
                tmp.display()
            );
            std::fs::write(tmp, b"image").map_err(|e| FsError::new(tmp, e))
        });
        via.unwrap();
        assert_eq!(std::fs::read(&png).unwrap(), b"image");
        let failed: Result<(), FsError> = write_atomic_via(&dir.join("b.png"), |tmp| {
            std::fs::write(tmp, b"half").unwrap();
            Err(FsError::new(tmp, std::io::Error::other("encoder failed")))
        });
        assert!(failed.is_err());
        assert!(!dir.join("b.png").exists());
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
