//! Mesh preparation for the writer: a read mesh (file units and axes, one index per
//! position, UV and normal) turned into a [`SkinnedMesh`] in scene space, with one glTF
//! vertex per distinct (position, UV, normal), normals where the file has none, and the
//! texture's bytes (`texture`: the file's, or the one a glTF scan holds, verified).
//!
//! Vertex `i` below the file's position count is the file's `i`-th `v` line, so per-position
//! data (weights, the check's expected positions) index the output directly; seam copies
//! follow after.

use std::collections::HashMap;
use std::path::Path;

use glam::{Vec2, Vec3};

use super::{SkinnedMesh, Texture};
use crate::body::BodyMesh;
use crate::skin::Influences;
use crate::space::Frame;

/// A glTF vertex: a file position with one UV and one normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Corner {
    /// Index into the file's positions.
    pub position: u32,
    /// Index into the file's UVs, `u32::MAX` for none.
    pub uv: u32,
    /// Index into the file's normals, `u32::MAX` for none.
    pub normal: u32,
}

/// One glTF vertex per distinct (position, UV, normal). Vertex `i < n` is the file's `i`-th
/// `v` line with the first UV and normal it is used with; seam copies follow after `n`.
pub fn split_vertices(mesh: &BodyMesh) -> (Vec<Corner>, Vec<[u32; 3]>) {
    let none = [u32::MAX; 3];
    let mut vertices: Vec<Corner> =
        (0..mesh.positions.len() as u32).map(|p| Corner { position: p, uv: u32::MAX, normal: u32::MAX }).collect();
    if mesh.triangle_texcoords.is_empty() && mesh.triangle_normals.is_empty() {
        // No UVs or normals: no seams, each position is one vertex.
        return (vertices, mesh.triangles.clone());
    }
    let mut first_set = vec![false; mesh.positions.len()];
    let mut copies: HashMap<Corner, u32> = HashMap::new();
    let triangles = mesh
        .triangles
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            let uv = mesh.triangle_texcoords.get(t).unwrap_or(&none);
            let nr = mesh.triangle_normals.get(t).unwrap_or(&none);
            [0, 1, 2].map(|k| {
                let corner = Corner { position: tri[k], uv: uv[k], normal: nr[k] };
                let p = tri[k] as usize;
                if !first_set[p] {
                    first_set[p] = true;
                    vertices[p] = corner;
                    tri[k]
                } else if vertices[p] == corner {
                    tri[k]
                } else {
                    *copies.entry(corner).or_insert_with(|| {
                        vertices.push(corner);
                        (vertices.len() - 1) as u32
                    })
                }
            })
        })
        .collect();
    (vertices, triangles)
}

/// The file's normals where it has them (in scene axes), else area-weighted normals of the
/// welded surface.
fn normals(
    mesh: &BodyMesh,
    frame: &Frame,
    vertices: &[Corner],
    positions: &[Vec3],
    triangles: &[[u32; 3]],
) -> Vec<Vec3> {
    if !mesh.normals.is_empty() {
        return vertices
            .iter()
            .map(|v| {
                mesh.normals.get(v.normal as usize).map_or(Vec3::Y, |n| frame.scene_direction(*n).normalize_or(Vec3::Y))
            })
            .collect();
    }
    // Accumulated per file position, so UV seams do not crease; a file that repeats a
    // position on purpose (flat shading) keeps its facets.
    let mut by_position = vec![Vec3::ZERO; mesh.positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            if let Some(acc) = vertices.get(i as usize).and_then(|v| by_position.get_mut(v.position as usize)) {
                *acc += n;
            }
        }
    }
    vertices.iter().map(|v| by_position.get(v.position as usize).map_or(Vec3::Y, |n| n.normalize_or(Vec3::Y))).collect()
}

/// The mesh's base-colour texture (its file's, or the one the file holds), read and
/// verified, or a warning saying why not.
pub fn texture(mesh: &BodyMesh, path: &Path, warnings: &mut Vec<String>) -> Option<Texture> {
    let image = match (&mesh.texture, &mesh.embedded_texture) {
        (Some(file), _) => crate::body::texture::load(file).map_err(|why| why.to_string()),
        (None, Some(bytes)) => crate::body::texture::verify(bytes.clone()),
        (None, None) => return None,
    };
    match image {
        Ok(image) => Some(Texture::from(image)),
        Err(why) => {
            warnings.push(format!("{}: texture not embedded: {why}", path.display()));
            None
        }
    }
}

/// The mesh as the writer takes it. `scene` holds the file's positions in scene space and
/// `influences` one entry per file position; `texture` is the base-colour image, already
/// read and verified.
pub fn prepare(
    name: String,
    mesh: &BodyMesh,
    frame: &Frame,
    scene: &[Vec3],
    influences: &[Influences],
    texture: Option<Texture>,
) -> SkinnedMesh {
    let (vertices, triangles) = split_vertices(mesh);
    let positions: Vec<Vec3> = vertices.iter().map(|v| scene[v.position as usize]).collect();
    let normals = normals(mesh, frame, &vertices, &positions, &triangles);
    let uvs: Vec<Vec2> = if mesh.texcoords.is_empty() {
        Vec::new()
    } else {
        vertices.iter().map(|v| mesh.texcoords.get(v.uv as usize).copied().unwrap_or(Vec2::ZERO)).collect()
    };
    let colours: Vec<[f32; 4]> = if mesh.colours.len() == mesh.positions.len() {
        vertices.iter().map(|v| mesh.colours[v.position as usize]).collect()
    } else {
        Vec::new()
    };
    let influences = vertices.iter().map(|v| influences[v.position as usize]).collect();
    SkinnedMesh { name, positions, normals, uvs, colours, triangles, influences, texture, base_colour: [1.0; 4] }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_uv_seam_adds_one_vertex_and_keeps_the_file_order() {
        // Two triangles sharing the edge 1-2; vertex 2 has a different UV in the second.
        let mesh = BodyMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)],
            triangles: vec![[0, 1, 2], [1, 3, 2]],
            texcoords: vec![Vec2::ZERO, Vec2::X, Vec2::Y, Vec2::ONE, Vec2::new(0.5, 0.5)],
            triangle_texcoords: vec![[0, 1, 2], [1, 3, 4]],
            ..BodyMesh::default()
        };
        let (vertices, triangles) = split_vertices(&mesh);
        assert_eq!(vertices.len(), 5);
        assert_eq!(vertices.iter().take(4).map(|v| v.position).collect::<Vec<_>>(), [0, 1, 2, 3]);
        assert_eq!(triangles, vec![[0, 1, 2], [1, 3, 4]]);
        assert_eq!((vertices[4].position, vertices[4].uv), (2, 4));
    }
}
