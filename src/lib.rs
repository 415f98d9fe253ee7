//! bvh2gltf turns a 3D body scan and a BVH motion capture into one skinned, animated glTF 2.0
//! file.
//!
//! ```text
//! dance.bvh --bvh::read--> Bvh --------------------------------------+
//! scan.obj  --body::obj::read--> BodyMesh --scan::survey_mesh--> Body, Survey
//! Bvh + Body.skeleton --fit::map, fit::fit--> Fit (bind pose)
//! BodyMesh + Fit --skin::compute--> SkinWeights
//! Bvh + Fit --bake::bake--> Clip
//! BodyMesh + SkinWeights --export::mesh::prepare--> SkinnedMesh
//! SkinnedMeshes + Fit + Clip --export::write--> out.glb
//! out.glb --check::read--> Model; Bvh + Fit --expect::compare--> CheckReport
//! ```
//!
//! # Conventions
//! - Column vectors: a transform maps a point as `p' = M * p`, and `a_from_b * b_from_c`
//!   is `a_from_c`. Transforms are named `a_from_b`.
//! - Quaternions are `[x, y, z, w]`, unit length.
//! - Radians inside; degrees only as read from a BVH file.
//! - Scene space is metres, right-handed, +Y up, the body facing +Z (glTF's front), feet on
//!   y = 0. Only `space` converts units and axes; each reader keeps its file's own.
//! - BVH rotation channels compose in listed order: `Zrotation Xrotation Yrotation` is
//!   `Rz * Rx * Ry`.

/// Animation channels baked from the BVH onto the coincided skeleton.
pub mod bake;
/// Counting-sort bins (CSR), for the inside test's columns of points.
pub mod bins;
/// The body: OBJ intake, pieces, orientation, slicing and measurement.
pub mod body;
/// The drive skeleton: BVH reading, posing and analysis.
pub mod bvh;
/// The reference skinner: an independent reader of written glTF files.
pub mod check;
/// The closest point of a triangle mesh: a bounding volume hierarchy.
pub mod closest;
/// The conversion: every stage, then the check.
pub mod convert;
pub mod dress;
/// Errors by category, locations and the crate's `Result`.
pub mod error;
/// The deformation the pipeline means, compared with the written file.
pub mod expect;
/// The glTF writer and the mesh preparation for it.
pub mod export;
/// Skeleton coincidence: the BVH's bones scaled and turned onto the body's.
pub mod fit;
/// `inspect`: BVH summaries and posed frames.
pub mod inspect;
/// Motion edits: resampling, planted feet, key reduction, and their report.
pub mod motion;
/// `measure`: a scan found, oriented and measured.
pub mod scan;
/// Skin weights: influences per vertex, the methods that compute them, their transfer.
pub mod skin;
/// Units and axes: the one module that converts them.
pub mod space;
/// Generated inputs with known truth: a dancing humanoid BVH.
pub mod synth;
/// Coincident vertices: per position, the first one bit for bit the same (a leaf).
pub mod weld;

pub use error::{Error, Location, Result};

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so a
/// failed write leaves no partial file at `path`: any reader sees the whole file or none.
/// The file is not synced to the disk before the rename; on a 70 MB file that took as long
/// again as writing it, and it guards only against a power cut, not against a failed write.
///
/// # Errors
/// [`Error::Io`] naming `path`.
pub fn atomic_write(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    atomic_write_with(path, |w| std::io::Write::write_all(w, bytes))
}

/// [`atomic_write`] with the bytes streamed by `write` into a buffered writer.
///
/// # Errors
/// [`Error::Io`] naming `path`.
pub fn atomic_write_with(
    path: &std::path::Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<()> {
    let io = |source| Error::Io { path: path.into(), source };
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = std::fs::File::create(&tmp).and_then(|file| {
        let mut w = std::io::BufWriter::new(file);
        write(&mut w)?;
        std::io::Write::flush(&mut w)
    });
    if let Err(e) = result.and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}
