//! A glTF or GLB file's document and its buffers, as the check needs them: a GLB's binary
//! chunk stays where it lies in the file's bytes instead of being copied out of them, and
//! images are not decoded. On a million-vertex body that keeps one copy of the file in
//! memory, not two, and skips work the check has no use for.

use std::ops::Range;
use std::path::Path;

use gltf::buffer::{Data, Source};

use crate::error::{Error, Mismatch, Result};

/// A file read for the check.
pub struct Loaded {
    /// The document, validated.
    pub document: gltf::Document,
    file: Vec<u8>,
    /// Per buffer of the document, its bytes.
    buffers: Vec<Bytes>,
}

enum Bytes {
    /// A GLB's binary chunk, in `file`.
    InFile(Range<usize>),
    /// A buffer read from its URI.
    Read(Data),
}

impl Loaded {
    /// The bytes of buffer `index`, if the document has it.
    pub fn buffer(&self, index: usize) -> Option<&[u8]> {
        match self.buffers.get(index)? {
            Bytes::InFile(range) => self.file.get(range.clone()),
            Bytes::Read(data) => Some(&data.0),
        }
    }
}

/// GLB layout (glTF 2.0, "Binary glTF Layout"): a 12-byte header, then chunks, each an
/// 8-byte length and type before its data.
const GLB_HEADER: usize = 12;
const CHUNK_HEADER: usize = 8;

/// Reads `path`: a GLB (by its magic) or a glTF JSON file, with the buffers its URIs name
/// resolved from the file's folder.
///
/// # Errors
/// [`Error::Gltf`] for a file that cannot be read, a GLB shorter than its header says, and
/// the `gltf` crate's errors (a file that is not glTF, a document that does not validate, a
/// buffer that cannot be read or is shorter than declared).
pub fn load(path: &Path) -> Result<Loaded> {
    let unreadable = |e: gltf::Error| super::bad(path, "a readable glTF file", e.to_string());
    let file = read_whole(path).map_err(|e| unreadable(e.into()))?;
    if let Some(declared) = file.get(8..12).filter(|_| file.starts_with(b"glTF")) {
        let declared = u32::from_le_bytes([declared[0], declared[1], declared[2], declared[3]]) as usize;
        if file.len() < declared {
            let problem =
                Mismatch::new(format!("the {declared} bytes the GLB header declares"), format!("{}", file.len()));
            return Err(Error::Gltf { path: path.into(), problem });
        }
    }
    parse(path, file).map_err(unreadable)
}

/// Files from this size are read in two halves side by side.
const SPLIT_READ: usize = 1 << 24;

/// The whole file at `path`. A large one is read in two halves on two threads: most of the
/// time is the kernel's copy into a fresh buffer and the faults that bring its pages in,
/// which two threads share (the bench's 77 MB file: about half the time of one read).
fn read_whole(path: &Path) -> std::io::Result<Vec<u8>> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileExt;
        let file = std::fs::File::open(path)?;
        let len = usize::try_from(file.metadata()?.len()).map_err(std::io::Error::other)?;
        if len >= SPLIT_READ {
            let mut bytes = vec![0u8; len];
            let (first, second) = bytes.split_at_mut(len / 2);
            let (a, b) = rayon::join(|| file.read_exact_at(first, 0), || file.read_exact_at(second, (len / 2) as u64));
            a?;
            b?;
            return Ok(bytes);
        }
    }
    std::fs::read(path)
}

fn parse(path: &Path, file: Vec<u8>) -> gltf::Result<Loaded> {
    let (root, bin) = if file.starts_with(b"glTF") {
        let glb = gltf::binary::Glb::from_slice(&file)?;
        let root = gltf::json::deserialize::from_slice(&glb.json)?;
        // The JSON chunk comes first, the binary chunk right after it.
        let bin = glb.bin.as_ref().map(|b| {
            let start = GLB_HEADER + CHUNK_HEADER + glb.json.len() + CHUNK_HEADER;
            start..start + b.len()
        });
        (root, bin)
    } else {
        (gltf::json::deserialize::from_slice(&file)?, None)
    };
    let document = gltf::Document::from_json(root)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut buffers = Vec::with_capacity(document.buffers().len());
    for buffer in document.buffers() {
        buffers.push(match buffer.source() {
            Source::Bin => Bytes::InFile(bin.clone().ok_or(gltf::Error::MissingBlob)?),
            source @ Source::Uri(_) => Bytes::Read(Data::from_source_and_blob(source, Some(base), &mut None)?),
        });
    }
    let loaded = Loaded { document, file, buffers };
    for buffer in loaded.document.buffers() {
        let actual = loaded.buffer(buffer.index()).map_or(0, <[u8]>::len);
        if actual < buffer.length() {
            return Err(gltf::Error::BufferLength { buffer: buffer.index(), expected: buffer.length(), actual });
        }
    }
    Ok(loaded)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_binary_chunk_is_the_one_the_crate_reads() {
        let dir = std::env::temp_dir().join(format!("bvh2gltf-load-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let path = dir.join("sample.glb");
        let json = br#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":5}]} "#;
        let bin = b"\x01\x02\x03\x04\x05\0\0\0";
        let glb = gltf::binary::Glb {
            header: gltf::binary::Header { magic: *b"glTF", version: 2, length: 0 },
            json: std::borrow::Cow::Borrowed(&json[..]),
            bin: Some(std::borrow::Cow::Borrowed(&bin[..])),
        };
        std::fs::write(&path, glb.to_vec().unwrap_or_else(|e| panic!("{e}"))).unwrap_or_else(|e| panic!("{e}"));
        let loaded = load(&path).unwrap_or_else(|e| panic!("{e}"));
        let (_, theirs, _) = gltf::import(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(loaded.buffer(0).map(|b| &b[..5]), Some(&theirs[0].0[..5]));
        assert_eq!(loaded.buffer(0).map(<[u8]>::len), Some(bin.len()));
        assert!(loaded.buffer(1).is_none());
        std::fs::remove_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    }
}
