//! The glTF 2.0 writer (DESIGN §5): skinned meshes sharing one skin, its joint nodes in the
//! bind pose and one animation, as `.glb` (one file) or `.gltf` with a `.bin` beside it.
//!
//! `mesh` prepares a read mesh for it (one glTF vertex per position, UV and normal; normals;
//! the texture). `document` assembles a `gltf_json::Root` with `Root::push` and validates it
//! with gltf-json's own `Validate`; `write` writes atomically. The document is
//! byte-deterministic: nothing here iterates a hash map.

use std::path::Path;

use glam::{Mat4, Quat, Vec2, Vec3};
use gltf_json as json;

use crate::bake::Clip;
use crate::error::{Error, Result};
use crate::skin::Influences;

mod buffers;
mod document;
pub mod mesh;

pub use document::document;

/// A joint node.
#[derive(Debug, Clone, PartialEq)]
pub struct JointNode {
    /// Name, as in the BVH.
    pub name: String,
    /// Parent joint (index into [`Asset::joints`]), `None` for a root.
    pub parent: Option<usize>,
    /// Bind translation in the parent's frame, metres.
    pub translation: Vec3,
    /// Bind rotation in the parent's frame.
    pub rotation: Quat,
    /// The inverse bind matrix, `joint_from_model` in the bind pose. Invariant: an affine
    /// matrix whose last row is exactly `0 0 0 1`.
    pub joint_from_model: Mat4,
}

/// An embedded image: its bytes and the MIME type of the format they decode as.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Texture {
    /// The image file's bytes.
    pub bytes: Vec<u8>,
    /// `image/png` or `image/jpeg`.
    pub mime_type: &'static str,
}

/// A skinned mesh, scene space (metres, +Y up, facing +Z).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SkinnedMesh {
    /// The mesh's and its node's name.
    pub name: String,
    /// Vertex positions. Invariant: finite.
    pub positions: Vec<Vec3>,
    /// Unit normals, one per vertex.
    pub normals: Vec<Vec3>,
    /// Texture coordinates, one per vertex, or empty.
    pub uvs: Vec<Vec2>,
    /// Vertex colours (linear RGBA), one per vertex, or empty.
    pub colours: Vec<[f32; 4]>,
    /// Triangles, counter-clockwise from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex joints (indices into [`Asset::joints`]) and weights.
    pub influences: Vec<Influences>,
    /// The base-colour texture.
    pub texture: Option<Texture>,
    /// The base colour (linear RGBA), multiplied with the texture where there is one.
    pub base_colour: [f32; 4],
}

impl From<crate::body::texture::Image> for Texture {
    fn from(image: crate::body::texture::Image) -> Self {
        Texture { bytes: image.bytes, mime_type: image.mime_type }
    }
}

/// One joint node per BVH joint, from the coincidence: the root at its bind position, every
/// other joint at its scaled offset, each turned by its bind rotation, with its inverse bind
/// matrix (an exact rigid inverse).
pub fn joint_nodes(bvh: &crate::bvh::Bvh, fit: &crate::fit::Fit) -> Vec<JointNode> {
    bvh.joints
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let bind = &fit.bind_world[j];
            let inverse = bind.rotation.inverse();
            JointNode {
                name: joint.name.clone(),
                parent: joint.parent.map(|p| p.index()),
                translation: if joint.is_root() { bind.translation } else { fit.offset[j] },
                rotation: fit.bind_rotation[j],
                joint_from_model: Mat4::from_rotation_translation(inverse, -(inverse * bind.translation)),
            }
        })
        .collect()
}

/// Everything the file holds, in scene space (metres, +Y up, facing +Z).
#[derive(Debug, Clone, PartialEq)]
pub struct Asset {
    /// The skinned meshes; every one uses the same skin (the same joints and inverse bind
    /// matrices).
    pub meshes: Vec<SkinnedMesh>,
    /// The joints, parents before children.
    pub joints: Vec<JointNode>,
    /// The animation, with one track per joint.
    pub clip: Clip,
    /// The animation's name (the BVH file's stem).
    pub clip_name: String,
}

/// Output container.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// One binary `.glb`.
    Glb,
    /// `.gltf` JSON with a `.bin` beside it.
    Gltf,
}

impl Format {
    /// `.gltf` for a path ending in `.gltf`, `.glb` otherwise.
    pub fn for_path(path: &Path) -> Format {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("gltf") => Format::Gltf,
            _ => Format::Glb,
        }
    }
}

/// Writes the asset to `path`: `.glb`, or `.gltf` with `<stem>.bin` beside it. Atomic: on
/// failure nothing is left at `path`.
///
/// # Errors
/// [`Error::Io`] when a file cannot be written, [`Error::Check`] for an invalid document.
pub fn write(asset: &Asset, path: &Path, format: Format) -> Result<()> {
    match format {
        Format::Glb => {
            let (root, bin) = document(asset, None, path)?;
            let json = json::serialize::to_vec(&root).map_err(|e| io_error(path, e))?;
            let glb = gltf::binary::Glb {
                header: gltf::binary::Header { magic: *b"glTF", version: 2, length: 0 },
                json: std::borrow::Cow::Owned(pad(json, b' ')),
                bin: Some(std::borrow::Cow::Owned(bin)),
            };
            crate::atomic_write_with(path, |w| {
                glb.to_writer(w).map_err(|e| std::io::Error::other(format!("could not write GLB: {e}")))
            })
        }
        Format::Gltf => {
            let bin_path = path.with_extension("bin");
            let uri = bin_path.file_name().map(|n| n.to_string_lossy().into_owned());
            let (root, bin) = document(asset, uri, path)?;
            let json = json::serialize::to_vec_pretty(&root).map_err(|e| io_error(path, e))?;
            crate::atomic_write(&bin_path, &bin)?;
            crate::atomic_write(path, &json).inspect_err(|_| {
                let _ = std::fs::remove_file(&bin_path);
            })
        }
    }
}

fn io_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io { path: path.into(), source: std::io::Error::other(format!("could not write JSON: {e}")) }
}

fn pad(mut bytes: Vec<u8>, with: u8) -> Vec<u8> {
    while bytes.len() % 4 != 0 {
        bytes.push(with);
    }
    bytes
}
