//! Files a scan refers to (`mtllib`, `map_Kd`, and any later reference), resolved so that
//! nothing outside the scan's folder is ever opened.
//!
//! A reference is resolved against the folder of the file that makes it and accepted only
//! when, after following every link, it is a regular file inside the scan's folder. An
//! absolute or foreign reference (a Windows drive or backslashes, a home directory, `..`
//! out of the folder, a link that leads out) falls back to the same file name in the
//! referring file's folder, then in its subfolders (breadth first, a bounded number of
//! folders). Devices, FIFOs and directories are never opened for reading, and a read stops
//! at a size limit.

use std::io::Read;
use std::path::{Component, Path, PathBuf};

/// The most folders searched below the referring file's folder for a fallback.
const MAX_FOLDERS_SEARCHED: usize = 256;

/// The folder every reference of one scan must stay inside.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScanFolder {
    /// The scan file's folder, with every link followed.
    root: PathBuf,
}

/// Why a reference was not read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// No regular file inside the scan's folder answers to it.
    NotFound,
    /// It resolves outside the scan's folder (a link, `..`, an absolute path) and no file of
    /// its name is inside.
    Outside(PathBuf),
    /// It is a device, a FIFO, a socket or a directory.
    NotAFile(PathBuf),
    /// It is larger than the limit.
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit, bytes.
        limit: u64,
    },
    /// It could not be read.
    Unreadable(PathBuf, String),
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::NotFound => write!(f, "no such file in the scan's folder"),
            Refusal::Outside(p) => write!(f, "{} is outside the scan's folder", p.display()),
            Refusal::NotAFile(p) => write!(f, "{} is not a regular file", p.display()),
            Refusal::TooLarge { path, limit } => {
                write!(f, "{} is larger than {} MB", path.display(), limit / (1 << 20))
            }
            Refusal::Unreadable(p, e) => write!(f, "{} could not be read ({e})", p.display()),
        }
    }
}

impl ScanFolder {
    /// The folder of `scan` (the file named on the command line).
    pub fn of(scan: &Path) -> ScanFolder {
        let dir = scan.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        ScanFolder { root: dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf()) }
    }

    /// Resolves `reference`, as written in the file at `referring`, to a regular file inside
    /// the scan's folder.
    ///
    /// # Errors
    /// A [`Refusal`] saying why no file was accepted.
    pub fn resolve(&self, referring: &Path, reference: &str) -> Result<PathBuf, Refusal> {
        let dir = referring.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let dir = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
        let reference = reference.trim();
        let foreign = is_foreign(reference);
        let mut first_refusal = Refusal::NotFound;
        if !foreign {
            match self.accept(&dir.join(reference)) {
                Ok(p) => return Ok(p),
                Err(r) => first_refusal = r,
            }
        }
        // The same file name beside the referring file, then below it.
        let Some(name) = reference.rsplit(['/', '\\']).next().filter(|n| !n.is_empty() && *n != "..") else {
            return Err(first_refusal);
        };
        let mut folders = vec![dir];
        let mut searched = 0;
        while searched < folders.len() && searched < MAX_FOLDERS_SEARCHED {
            let folder = folders[searched].clone();
            searched += 1;
            let candidate = folder.join(name);
            if std::fs::symlink_metadata(&candidate).is_ok() {
                match self.accept(&candidate) {
                    Ok(p) => return Ok(p),
                    Err(r) if first_refusal == Refusal::NotFound => first_refusal = r,
                    Err(_) => {}
                }
            }
            let Ok(entries) = std::fs::read_dir(&folder) else { continue };
            let mut subfolders: Vec<PathBuf> = entries
                .filter_map(|e| e.ok())
                // Real folders only: a linked folder could lead anywhere.
                .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
                .map(|e| e.path())
                .collect();
            subfolders.sort();
            folders.extend(subfolders);
        }
        Err(first_refusal)
    }

    /// `path` if, links followed, it is a regular file inside the scan's folder.
    fn accept(&self, path: &Path) -> Result<PathBuf, Refusal> {
        let real = path.canonicalize().map_err(|_| Refusal::NotFound)?;
        if !real.starts_with(&self.root) {
            return Err(Refusal::Outside(real));
        }
        let meta = std::fs::metadata(&real).map_err(|e| Refusal::Unreadable(real.clone(), e.to_string()))?;
        if !meta.is_file() {
            return Err(Refusal::NotAFile(real));
        }
        Ok(real)
    }
}

/// Reads a file, at most `limit` bytes, only if it is a regular file; the opened file is
/// checked again, so a file swapped for a device after resolving is still refused.
///
/// # Errors
/// A [`Refusal`] for a file that is not regular, too large or unreadable.
pub fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>, Refusal> {
    let unreadable = |e: std::io::Error| Refusal::Unreadable(path.to_path_buf(), e.to_string());
    // Opening a FIFO would wait for a writer: look before opening, and again after.
    if !std::fs::metadata(path).map_err(unreadable)?.is_file() {
        return Err(Refusal::NotAFile(path.to_path_buf()));
    }
    let file = std::fs::File::open(path).map_err(unreadable)?;
    let meta = file.metadata().map_err(unreadable)?;
    if !meta.is_file() {
        return Err(Refusal::NotAFile(path.to_path_buf()));
    }
    if meta.len() > limit {
        return Err(Refusal::TooLarge { path: path.to_path_buf(), limit });
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1).read_to_end(&mut bytes).map_err(unreadable)?;
    if bytes.len() as u64 > limit {
        return Err(Refusal::TooLarge { path: path.to_path_buf(), limit });
    }
    Ok(bytes)
}

/// Whether a reference was written for another machine: an absolute path, a Windows drive
/// or UNC path, backslashes, or a home directory. (A relative path with `..` is tried as
/// written: it may stay inside the scan's folder.)
fn is_foreign(reference: &str) -> bool {
    let bytes = reference.as_bytes();
    let drive = bytes.len() >= 2 && bytes[0].is_ascii_alphabetic() && bytes[1] == b':';
    drive
        || reference.contains('\\')
        || reference.starts_with('~')
        || Path::new(reference).components().any(|c| matches!(c, Component::RootDir | Component::Prefix(_)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn foreign_references_are_told_apart() {
        for r in ["/etc/passwd", "C:\\Users\\me\\tex.png", "c:/tex.png", "~/tex.png", "a\\b.png"] {
            assert!(is_foreign(r), "{r}");
        }
        for r in ["tex.png", "textures/tex.png", "my tex.png", "./tex.png", "../tex.png"] {
            assert!(!is_foreign(r), "{r}");
        }
    }
}
