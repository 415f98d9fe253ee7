//! The body: a scan read from OBJ, PLY, STL or glTF, its connected components, its
//! orientation and units, and the skeleton found in it by measurement (DESIGN §2).
//!
//! `read::read` (by content: `obj`, `ply`, `stl`, `gltf_scan`) gives a `BodyMesh` in the
//! file's units and axes; `components` finds its pieces; `orient` finds its units, up and
//! front, which `crate::space` applies; `measure` slices the normalised body into contours
//! and places the joints.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};

use crate::error::{Error, Mismatch, Result};

pub mod components;
pub mod gltf_scan;
pub mod joint;
pub mod measure;
pub mod mtl;
pub mod obj;
pub mod orient;
pub mod ply;
pub mod read;
pub mod refs;
pub mod slice;
pub mod stl;
pub mod texture;

/// A named run of triangles (an OBJ `o` or `g` group).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Group {
    /// The group's name, as written.
    pub name: String,
    /// Index of its first triangle in [`BodyMesh::triangles`].
    pub first_triangle: usize,
    /// How many triangles it has.
    pub triangle_count: usize,
}

/// A triangle mesh as read, in the file's units and axes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BodyMesh {
    /// Positions in the order of the file's `v` lines. Invariant: finite.
    pub positions: Vec<Vec3>,
    /// Triangles as indices into `positions`. Invariant: every index `< positions.len()`.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates, as read.
    pub texcoords: Vec<Vec2>,
    /// Per-triangle indices into `texcoords`; empty when the file has none, `u32::MAX` for a
    /// triangle of a group without them.
    pub triangle_texcoords: Vec<[u32; 3]>,
    /// Normals, as read.
    pub normals: Vec<Vec3>,
    /// Per position, its colour (linear RGBA), or empty when the file has none.
    pub colours: Vec<[f32; 4]>,
    /// Per-triangle indices into `normals`, as `triangle_texcoords`.
    pub triangle_normals: Vec<[u32; 3]>,
    /// The `o`/`g` groups in file order.
    pub groups: Vec<Group>,
    /// The first material's `map_Kd` file, resolved inside the scan's folder (see `refs`).
    pub texture: Option<PathBuf>,
    /// A base-colour image held in the file itself (a glTF scan's), not yet verified.
    pub embedded_texture: Option<Vec<u8>>,
    /// The file's format.
    pub format: read::ScanFormat,
    /// `v` lines that no face uses.
    pub unreferenced_vertices: usize,
    /// Extra vertices a single-index mesh needs for UV and normal seams.
    pub split_vertices: usize,
    /// Per position, the first position bit for bit the same, when the reader found it on
    /// the way (the OBJ reader sorts the positions anyway); `None` to find it when needed.
    pub weld: Option<Vec<u32>>,
    /// Oddities the reader accepted.
    pub warnings: Vec<String>,
}

impl BodyMesh {
    /// Per position, the first position bit for bit the same: the reader's weld when it
    /// found one, else found now.
    pub fn welded(&self) -> Vec<u32> {
        match &self.weld {
            Some(weld) if weld.len() == self.positions.len() => weld.clone(),
            _ => crate::weld::weld(&self.positions),
        }
    }

    /// Checks the invariants: at least one triangle, indices in range, finite positions.
    ///
    /// # Errors
    /// [`Error::Mesh`] naming the first problem.
    pub fn sanity_check(&self, path: &Path) -> Result<()> {
        let problem = |expected: String, found: String| {
            Err(Error::Mesh { path: path.into(), problem: Mismatch::new(expected, found) })
        };
        if self.triangles.is_empty() {
            return problem("at least one face with three or more vertices".into(), "none".into());
        }
        let n = self.positions.len();
        if let Some((t, tri)) = self.triangles.iter().enumerate().find(|(_, t)| t.iter().any(|&i| i as usize >= n)) {
            return problem(format!("face {} to use vertices among the {n} of the file", t + 1), format!("{tri:?}"));
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return problem("finite vertex positions".into(), format!("{} at vertex {}", self.positions[i], i + 1));
        }
        Ok(())
    }
}
