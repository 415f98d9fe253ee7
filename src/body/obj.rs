//! The OBJ adapter: `tobj` reads the file; this module keeps the file's own vertex order,
//! attaches the path to every error and checks what `tobj` does not.
//!
//! Takes an OBJ file; returns a [`BodyMesh`] in the file's own units and axes.

#![warn(clippy::indexing_slicing)]

use std::collections::HashMap;
use std::io::Cursor;
use std::path::Path;

use glam::{Vec2, Vec3};

use super::{BodyMesh, Group};
use crate::error::{Error, Result};

/// Reads an OBJ file: triangles, quads and n-gons (fanned), negative indices, optional UVs
/// and normals, `o`/`g` groups and an `mtllib` with a `map_Kd` texture.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, [`Error::Obj`] when `tobj` rejects it,
/// [`Error::Mesh`] when it parses but holds no usable triangles or non-finite positions.
pub fn read(path: &Path) -> Result<BodyMesh> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.into(), source })?;
    parse(&bytes, path)
}

/// Parses OBJ bytes; `path` names the file in errors and anchors `mtllib` and textures.
///
/// # Errors
/// As [`read`].
pub fn parse(bytes: &[u8], path: &Path) -> Result<BodyMesh> {
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let options = tobj::LoadOptions { triangulate: true, single_index: false, ..Default::default() };
    let (models, materials) =
        tobj::load_obj_buf(&mut Cursor::new(bytes), &options, |mtl| tobj::load_mtl(dir.join(mtl)))
            .map_err(|source| Error::Obj { path: path.into(), line: locate(bytes, source), source })?;
    let mut warnings = Vec::new();
    let texture = match materials {
        Ok(materials) => materials.iter().find_map(|m| m.diffuse_texture.as_ref()).map(|t| dir.join(t.trim())),
        Err(e) => {
            if bytes.windows(6).any(|w| w == b"mtllib") {
                warnings.push(format!("its material library could not be read ({e}); no texture"));
            }
            None
        }
    };

    // tobj numbers each group's vertices in order of first use; map them back to the order
    // of the file's `v` lines, by position. Within a group, vertices at the same position are
    // distinct `v` lines, taken in file order; a vertex shared by groups maps to one line.
    let file_positions = v_lines(bytes);
    let mut by_bits: HashMap<[u32; 3], Vec<u32>> = HashMap::with_capacity(file_positions.len());
    for (i, p) in file_positions.iter().enumerate() {
        by_bits.entry(bits(*p)).or_default().push(i as u32);
    }
    let mut positions = file_positions.clone();
    let mut used = vec![false; positions.len()];
    let mut mesh = BodyMesh { texture, warnings, ..BodyMesh::default() };
    for model in &models {
        let m = &model.mesh;
        let mut taken: HashMap<[u32; 3], usize> = HashMap::new();
        let local: Vec<u32> = m
            .positions
            .chunks_exact(3)
            .map(|c| {
                let p = Vec3::from_slice(c);
                let key = bits(p);
                let nth = taken.entry(key).or_insert(0);
                let slot = by_bits.get(&key).and_then(|v| v.get(*nth)).copied();
                *nth += 1;
                let index = slot.unwrap_or_else(|| {
                    positions.push(p);
                    used.push(false);
                    (positions.len() - 1) as u32
                });
                if let Some(u) = used.get_mut(index as usize) {
                    *u = true;
                }
                index
            })
            .collect();
        let first_triangle = mesh.triangles.len();
        let map = |i: u32| local.get(i as usize).copied().unwrap_or(u32::MAX);
        mesh.triangles.extend(m.indices.chunks_exact(3).map(|t| corners(t).map(map)));
        let uv_base = mesh.texcoords.len() as u32;
        mesh.texcoords.extend(m.texcoords.chunks_exact(2).map(Vec2::from_slice));
        if !m.texcoord_indices.is_empty() {
            mesh.triangle_texcoords.resize(first_triangle, [u32::MAX; 3]);
            mesh.triangle_texcoords.extend(m.texcoord_indices.chunks_exact(3).map(|t| corners(t).map(|i| i + uv_base)));
        }
        let n_base = mesh.normals.len() as u32;
        mesh.normals.extend(m.normals.chunks_exact(3).map(Vec3::from_slice));
        if !m.normal_indices.is_empty() {
            mesh.triangle_normals.resize(first_triangle, [u32::MAX; 3]);
            mesh.triangle_normals.extend(m.normal_indices.chunks_exact(3).map(|t| corners(t).map(|i| i + n_base)));
        }
        mesh.groups.push(Group {
            name: model.name.clone(),
            first_triangle,
            triangle_count: mesh.triangles.len() - first_triangle,
        });
    }
    if !mesh.triangle_texcoords.is_empty() {
        mesh.triangle_texcoords.resize(mesh.triangles.len(), [u32::MAX; 3]);
    }
    if !mesh.triangle_normals.is_empty() {
        mesh.triangle_normals.resize(mesh.triangles.len(), [u32::MAX; 3]);
    }
    mesh.unreferenced_vertices = used.iter().filter(|u| !**u).count();
    mesh.positions = positions;
    mesh.split_vertices = count_splits(&mesh);
    mesh.sanity_check(path)?;
    Ok(mesh)
}

/// The three indices of a triangle from a chunk of three.
fn corners(t: &[u32]) -> [u32; 3] {
    t.try_into().unwrap_or([u32::MAX; 3])
}

fn bits(p: Vec3) -> [u32; 3] {
    [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
}

/// The positions of the file's `v` lines, in order, read as `tobj` reads them.
fn v_lines(bytes: &[u8]) -> Vec<Vec3> {
    let text = String::from_utf8_lossy(bytes);
    text.lines()
        .filter_map(|l| l.trim_start().strip_prefix("v "))
        .filter_map(|rest| {
            let mut it = rest.split_whitespace().map(|w| w.parse::<f32>().ok());
            match (it.next().flatten(), it.next().flatten(), it.next().flatten()) {
                (Some(x), Some(y), Some(z)) => Some(Vec3::new(x, y, z)),
                _ => None,
            }
        })
        .collect()
}

/// How many more vertices a single-index mesh (one index per position, UV and normal) needs
/// than the file has positions: the UV and normal seams.
fn count_splits(mesh: &BodyMesh) -> usize {
    if mesh.triangle_texcoords.is_empty() && mesh.triangle_normals.is_empty() {
        return 0;
    }
    let mut seen = std::collections::HashSet::with_capacity(mesh.positions.len());
    let none = [u32::MAX; 3];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let uv = mesh.triangle_texcoords.get(t).unwrap_or(&none);
        let n = mesh.triangle_normals.get(t).unwrap_or(&none);
        for ((v, uv), n) in tri.iter().zip(uv).zip(n) {
            seen.insert((*v, *uv, *n));
        }
    }
    let referenced = mesh.positions.len() - mesh.unreferenced_vertices;
    seen.len().saturating_sub(referenced)
}

/// The first line of the file that explains a `tobj` error, where one can be found.
fn locate(bytes: &[u8], err: tobj::LoadError) -> Option<usize> {
    use tobj::LoadError as E;
    let text = String::from_utf8_lossy(bytes);
    let (mut v, mut vt, mut vn) = (0i64, 0i64, 0i64);
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let keyword = words.next().unwrap_or("");
        let numbers_ok = |words: std::str::SplitWhitespace<'_>, need: usize| {
            let parsed: Vec<bool> = words.map(|w| w.parse::<f32>().is_ok()).collect();
            parsed.len() >= need && parsed.iter().all(|ok| *ok)
        };
        match (keyword, err) {
            ("v", E::PositionParseError) if !numbers_ok(words.clone(), 3) => return Some(n + 1),
            ("vt", E::TexcoordParseError) if !numbers_ok(words.clone(), 1) => return Some(n + 1),
            ("vn", E::NormalParseError) if !numbers_ok(words.clone(), 3) => return Some(n + 1),
            (
                "f",
                E::FaceParseError
                | E::FaceVertexOutOfBounds
                | E::FaceTexCoordOutOfBounds
                | E::FaceNormalOutOfBounds
                | E::InvalidPolygon,
            ) => {
                let corners: Vec<&str> = words.collect();
                let bad_corner = corners.iter().any(|c| {
                    let parts: Vec<&str> = c.split('/').collect();
                    let check = |i: usize, count: i64| match parts.get(i) {
                        None | Some(&"") => i == 0,
                        Some(s) => s.parse::<i64>().map_or(true, |x| x == 0 || x > count || -x > count),
                    };
                    check(0, v) || (parts.len() > 1 && check(1, vt)) || (parts.len() > 2 && check(2, vn))
                });
                if bad_corner || corners.len() < 3 {
                    return Some(n + 1);
                }
            }
            _ => {}
        }
        match keyword {
            "v" => v += 1,
            "vt" => vt += 1,
            "vn" => vn += 1,
            _ => {}
        }
    }
    None
}
