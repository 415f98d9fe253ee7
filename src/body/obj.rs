//! The OBJ adapter: `tobj` reads the file; this module keeps the file's own vertex order,
//! attaches the path to every error and checks what `tobj` does not.
//!
//! Takes an OBJ file; returns a `BodyMesh` in the file's own units and axes.

#![warn(clippy::indexing_slicing)]

mod chunker;

use std::io::Cursor;
use std::path::Path;

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use chunker::{first_face, read_some, Chunker, Elements, BLOCK, CHUNK_MARK};

use super::refs::{self, ScanFolder};
use super::{BodyMesh, Group};
use crate::error::{Error, Result};

/// Reads an OBJ file: triangles, quads and n-gons (fanned), negative indices, optional UVs
/// and normals, `o`/`g` groups and an `mtllib` with a `map_Kd` texture.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, [`Error::Obj`] when `tobj` rejects it,
/// [`Error::Mesh`] when it parses but holds no usable triangles or non-finite positions.
pub fn read(path: &Path) -> Result<BodyMesh> {
    read_split_from(path, SPLIT_BYTES)
}

/// Files at least this large are parsed in two passes side by side (16 MiB: a scan of some
/// 200k vertices).
const SPLIT_BYTES: u64 = 16 << 20;

/// The share of a large file's element lines (from its first face to its end, by bytes) that
/// the first of the two passes takes: that pass also waits for the one that reads the `v`
/// lines in order, so it takes fewer faces.
const FIRST_PASS_SHARE: u64 = 4;

/// [`read`], splitting files of `split_bytes` or more.
fn read_split_from(path: &Path, split_bytes: u64) -> Result<BodyMesh> {
    let io = |source| Error::Io { path: path.into(), source };
    let open = || std::fs::File::open(path).map_err(io);
    let size = std::fs::metadata(path).map_err(io)?.len();
    let split = if size >= split_bytes { first_face(open()?).map_err(io)? } else { None };
    // tobj's parse and the pass for the file's own `v` order read the file side by side. A
    // large file's faces are parsed in two passes, each given every other line and its share
    // of the faces: tobj's parse is mostly the faces'. Each reader reads in blocks of its own.
    let (loaded, v_order) = match split {
        None => {
            let (first, second) = (open()?, open()?);
            rayon::join(move || load(first, path, Elements::All), move || v_lines(second))
        }
        Some(first_face) => {
            let at = first_face + (size - first_face) / FIRST_PASS_SHARE;
            let (first, second, third) = (open()?, open()?, open()?);
            // The first pass and the `v` lines on one thread, the second on another.
            let ((before, v_order), from) = rayon::join(
                move || rayon::join(move || load(first, path, Elements::Before(at)), move || v_lines(third)),
                move || load(second, path, Elements::From(at)),
            );
            (joined(before, from, path), v_order)
        }
    };
    let (models, materials, warnings) = match loaded {
        Ok(ok) => ok,
        Err(source) => {
            let bytes = std::fs::read(path).map_err(io)?;
            return Err(Error::Obj { path: path.into(), line: locate(&bytes, source), source });
        }
    };
    assemble(models, materials, warnings, v_order.map_err(io)?, path)
}

/// The two passes' models, the first's before the second's, with the first's materials and
/// warnings (the second reads the same libraries); of two errors, the one at the earlier
/// line of the file at `path`.
fn joined(
    before: std::result::Result<Loaded, tobj::LoadError>,
    from: std::result::Result<Loaded, tobj::LoadError>,
    path: &Path,
) -> std::result::Result<Loaded, tobj::LoadError> {
    match (before, from) {
        (Ok((mut models, materials, warnings)), Ok((mut more, _, _))) => {
            // `tobj` ends every pass with a model of the faces since the last group line,
            // none or not: the file's last one is the first pass's if it has faces (then the
            // second's ends with none), else the second's.
            let empty = |m: Option<&tobj::Model>| m.is_some_and(|m| m.mesh.indices.is_empty());
            if empty(models.last()) {
                models.pop();
            } else if empty(more.last()) {
                more.pop();
            }
            models.extend(more);
            Ok((models, materials, warnings))
        }
        (Err(e), Ok(_)) | (Ok(_), Err(e)) => Err(e),
        (Err(a), Err(b)) => {
            let bytes = std::fs::read(path).unwrap_or_default();
            let line = |e: tobj::LoadError| locate(&bytes, e).unwrap_or(usize::MAX);
            Err(if line(b) < line(a) { b } else { a })
        }
    }
}

/// Parses OBJ bytes; `path` names the file in errors and anchors `mtllib` and textures.
///
/// # Errors
/// As [`read`].
pub fn parse(bytes: &[u8], path: &Path) -> Result<BodyMesh> {
    let (models, materials, warnings) = load(Cursor::new(bytes), path, Elements::All).map_err(|source| Error::Obj {
        path: path.into(),
        line: locate(bytes, source),
        source,
    })?;
    let v_order = v_lines(bytes).map_err(|source| Error::Io { path: path.into(), source })?;
    assemble(models, materials, warnings, v_order, path)
}

type Loaded = (Vec<tobj::Model>, std::result::Result<Vec<tobj::Material>, tobj::LoadError>, Vec<String>);

/// The largest material library read, bytes (16 MiB: real ones are a few kilobytes).
const MAX_MTL_BYTES: u64 = 16 << 20;

fn load(reader: impl std::io::Read, path: &Path, elements: Elements) -> std::result::Result<Loaded, tobj::LoadError> {
    load_in_pieces(reader, path, elements, FACES_PER_CHUNK)
}

/// [`load`], with a group line every `faces_per_chunk` faces.
fn load_in_pieces(
    reader: impl std::io::Read,
    path: &Path,
    elements: Elements,
    faces_per_chunk: usize,
) -> std::result::Result<Loaded, tobj::LoadError> {
    let folder = ScanFolder::of(path);
    let options = tobj::LoadOptions { triangulate: true, single_index: false, ..Default::default() };
    let mut chunked = Chunker::new(reader, faces_per_chunk, elements);
    let warnings = std::cell::RefCell::new(Vec::new());
    let (models, materials) =
        tobj::load_obj_buf(&mut chunked, &options, |mtl| load_mtl(&folder, path, mtl, &warnings))?;
    Ok((models, materials, warnings.into_inner()))
}

/// Reads a material library the OBJ names, resolved inside the scan's folder, and resolves
/// each material's `map_Kd` (its file name after any options) the same way, against the
/// library's own folder. What cannot be resolved is a warning and no texture.
fn load_mtl(
    folder: &ScanFolder,
    obj: &Path,
    reference: &Path,
    warnings: &std::cell::RefCell<Vec<String>>,
) -> tobj::MTLLoadResult {
    let warn = |w: String| warnings.borrow_mut().push(w);
    let reference_text = reference.to_string_lossy();
    let read = folder.resolve(obj, &reference_text).and_then(|p| Ok((refs::read_limited(&p, MAX_MTL_BYTES)?, p)));
    let (bytes, mtl_path) = match read {
        Ok(ok) => ok,
        Err(why) => {
            warn(format!("material library {reference_text:?} not read: {why}"));
            return Err(tobj::LoadError::OpenFileFailed);
        }
    };
    let mut result = super::mtl::materials(&String::from_utf8_lossy(&bytes));
    let Ok((materials, _)) = &mut result else { return result };
    for m in materials.iter_mut() {
        let Some(args) = m.diffuse_texture.take() else { continue };
        let Some(file) = super::mtl::texture_file(&args) else {
            warn(format!("texture \"map_Kd {args}\" names no file; no texture"));
            continue;
        };
        match folder.resolve(&mtl_path, file) {
            Ok(p) => m.diffuse_texture = Some(p.to_string_lossy().into_owned()),
            Err(why) => warn(format!("texture {file:?} not read: {why}; no texture")),
        }
    }
    result
}

/// Faces per piece that `tobj` holds in its own (wide) form at once.
const FACES_PER_CHUNK: usize = 1 << 16;

/// Positions of a `tobj` model searched in one run, each run trying the line after its last.
const GUESSED_RUN: usize = 4096;

/// Builds the mesh from what `tobj` read and the file's `v` lines.
// Long: one pass over tobj's models that keeps the file's vertex order, its groups, UVs
// and normals together; the steps share the sorted position table.
fn assemble(
    models: Vec<tobj::Model>,
    materials: std::result::Result<Vec<tobj::Material>, tobj::LoadError>,
    mut warnings: Vec<String>,
    v_order: VLines,
    path: &Path,
) -> Result<BodyMesh> {
    let VLines { positions: file_positions, sorted, weld, alone, has_mtllib } = v_order;
    // Texture paths were resolved (inside the scan's folder) as the libraries were read.
    let texture = match materials {
        Ok(materials) => materials.iter().find_map(|m| m.diffuse_texture.as_ref()).map(std::path::PathBuf::from),
        Err(e) => {
            if has_mtllib && warnings.is_empty() {
                warnings.push(format!("its material library could not be read ({e}); no texture"));
            }
            None
        }
    };

    // tobj numbers each group's vertices in order of first use; map them back to the order
    // of the file's `v` lines, by position. Within a group, vertices at one position are
    // distinct `v` lines, taken in file order; a vertex shared by groups maps to one line.
    // Sorted keys and a binary search, rather than a hash map of lists: no allocation per
    // vertex.
    let mut positions = file_positions;
    let mut used = vec![false; positions.len()];
    let mut mesh = BodyMesh { texture, warnings, ..BodyMesh::default() };
    let mut taken: Vec<u32> = vec![0; sorted.len()];
    for model in &models {
        let m = &model.mesh;
        let mut touched: Vec<usize> = Vec::new();
        // The searches in parallel, each giving its line when one `v` line has that
        // position; taking lines in order among several at one position is the serial part.
        // Vertices are mostly first used in about the order of their lines, so the line after
        // the last one found is tried before a search.
        let (file, alone, sorted) = (positions.as_slice(), alone.as_slice(), sorted.as_slice());
        let found: Vec<Found> = m
            .positions
            .par_chunks(3 * GUESSED_RUN)
            .flat_map_iter(|run| {
                let mut next = usize::MAX;
                run.chunks_exact(3).map(move |c| {
                    let key = bits(Vec3::from_slice(c));
                    if alone.get(next).copied().unwrap_or(false) && file.get(next).is_some_and(|q| bits(*q) == key) {
                        next += 1;
                        return Found::Line((next - 1) as u32);
                    }
                    let first = sorted.partition_point(|(k, _)| *k < key);
                    let at = |i: usize| sorted.get(i).filter(|(k, _)| *k == key);
                    match (at(first), at(first + 1)) {
                        (None, _) => Found::Missing,
                        (Some((_, line)), None) => {
                            next = *line as usize + 1;
                            Found::Line(*line)
                        }
                        (Some(_), Some(_)) => Found::Several(first),
                    }
                })
            })
            .collect();
        let local: Vec<u32> = m
            .positions
            .chunks_exact(3)
            .zip(found)
            .map(|(c, found)| {
                let p = Vec3::from_slice(c);
                let slot = match found {
                    Found::Missing => None,
                    Found::Line(line) => Some(line),
                    Found::Several(first) => {
                        let nth = taken.get(first).copied().unwrap_or(0) as usize;
                        let hit = sorted.get(first + nth).filter(|(k, _)| *k == bits(p)).map(|(_, i)| *i);
                        if let Some(t) = taken.get_mut(first) {
                            *t += 1;
                            touched.push(first);
                        }
                        hit
                    }
                };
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
        for t in touched {
            if let Some(x) = taken.get_mut(t) {
                *x = 0;
            }
        }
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
        let count = mesh.triangles.len() - first_triangle;
        match (model.name.strip_prefix(CHUNK_MARK), mesh.groups.last_mut()) {
            // A piece cut by the chunker continues the group before it.
            (Some(_), Some(last)) => last.triangle_count += count,
            (piece, _) => mesh.groups.push(Group {
                name: piece.unwrap_or(&model.name).to_owned(),
                first_triangle,
                triangle_count: count,
            }),
        }
    }
    if !mesh.triangle_texcoords.is_empty() {
        mesh.triangle_texcoords.resize(mesh.triangles.len(), [u32::MAX; 3]);
    }
    if !mesh.triangle_normals.is_empty() {
        mesh.triangle_normals.resize(mesh.triangles.len(), [u32::MAX; 3]);
    }
    mesh.unreferenced_vertices = used.iter().filter(|u| !**u).count();
    // Positions `tobj` had that no `v` line has (none in a well-formed file) are not in it.
    mesh.weld = (weld.len() == positions.len()).then_some(weld);
    mesh.positions = positions;
    mesh.split_vertices = count_splits(&mesh);
    mesh.sanity_check(path)?;
    Ok(mesh)
}

/// Where a position of `tobj`'s is among the file's sorted `v` lines.
#[derive(Clone, Copy)]
enum Found {
    /// At no line's position.
    Missing,
    /// At this line's position alone.
    Line(u32),
    /// At the position of several lines, the first of them at this place in the sorted list.
    Several(usize),
}

/// The three indices of a triangle from a chunk of three.
fn corners(t: &[u32]) -> [u32; 3] {
    t.try_into().unwrap_or([u32::MAX; 3])
}

fn bits(p: Vec3) -> [u32; 3] {
    [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
}

/// The file's `v` lines and whether it names a material library.
struct VLines {
    /// Their positions, in order, read as `tobj` reads them.
    positions: Vec<Vec3>,
    /// Each position's bits beside its line's number, sorted.
    sorted: Vec<([u32; 3], u32)>,
    /// Per line, the first line at the same position, bit for bit.
    weld: Vec<u32>,
    /// Per line, whether no other line has its position.
    alone: Vec<bool>,
    has_mtllib: bool,
}

/// Reads the file's `v` lines, streamed, sorts them for [`assemble`]'s search and welds
/// them (done here, beside `tobj`'s parse, which takes longer). The file is read in blocks
/// and its lines found with `memchr`; only those that may be `v` or `mtllib` lines are looked
/// at further.
fn v_lines(mut reader: impl std::io::Read) -> std::io::Result<VLines> {
    let mut positions = Vec::new();
    let mut has_mtllib = false;
    let mut block: Vec<u8> = Vec::new();
    // The bytes of a line not yet complete, at the block's start.
    let mut pending = 0;
    loop {
        block.resize(pending + BLOCK, 0);
        let n = read_some(&mut reader, block.get_mut(pending..).unwrap_or_default())?;
        let end = pending + n;
        let filled = block.get(..end).unwrap_or_default();
        let complete = if n == 0 { end } else { memchr::memrchr(b'\n', filled).map_or(0, |i| i + 1) };
        for line in filled.get(..complete).unwrap_or_default().split(|b| *b == b'\n') {
            v_line(line, &mut positions, &mut has_mtllib);
        }
        if n == 0 {
            break;
        }
        block.copy_within(complete..end, 0);
        pending = end - complete;
    }
    let sorted: Vec<([u32; 3], u32)> =
        crate::weld::sorted_keys(&positions).into_par_iter().map(crate::weld::split_key).collect();
    let mut weld = vec![0u32; positions.len()];
    let mut alone = vec![false; positions.len()];
    for run in sorted.chunk_by(|a, b| a.0 == b.0) {
        for &(_, line) in run {
            if let (Some(w), Some(first)) = (weld.get_mut(line as usize), run.first()) {
                *w = first.1;
            }
            if let Some(a) = alone.get_mut(line as usize) {
                *a = run.len() == 1;
            }
        }
    }
    Ok(VLines { positions, sorted, weld, alone, has_mtllib })
}

/// Adds a `v` line's position to `positions` and notes an `mtllib` line; others (and lines
/// that are not UTF-8) are passed over.
fn v_line(line: &[u8], positions: &mut Vec<Vec3>, has_mtllib: &mut bool) {
    // Most lines are faces: passed over on their first byte past ASCII white space (what
    // `trim_start` passes over in ASCII).
    match line.iter().find(|b| !matches!(b, b' ' | b'\t' | b'\r' | b'\x0b' | b'\x0c')) {
        Some(b'v' | b'm') => {}
        Some(b) if b.is_ascii() => return,
        _ => {}
    }
    let Ok(text) = std::str::from_utf8(line) else { return };
    let trimmed = text.trim_start();
    if let Some(rest) = trimmed.strip_prefix("v ") {
        // As tobj reads them, non-finite values included (the sanity check names them).
        let mut it = rest.split_whitespace().map(|w| crate::bvh::parse::number(w).or_else(|| w.parse::<f32>().ok()));
        if let (Some(Some(x)), Some(Some(y)), Some(Some(z))) = (it.next(), it.next(), it.next()) {
            positions.push(Vec3::new(x, y, z));
        }
    } else if trimmed.starts_with("mtllib") {
        *has_mtllib = true;
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reader_welds_repeated_positions_as_the_sort_does() {
        let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 0 0\nv 0 0 1\nv 0 1 0\nf 1 2 3\nf 4 5 6\n";
        let mesh = parse(obj, Path::new("two.obj")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(mesh.weld.as_deref(), Some(&crate::weld::weld(&mesh.positions)[..]));
        assert_eq!(mesh.weld, Some(vec![0, 1, 2, 1, 4, 2]));
    }

    #[test]
    fn faces_in_any_order_keep_the_file_vertices_they_name() {
        // Unique positions used out of order, two lines at one position, and a second group
        // using some vertices again.
        let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 1 0 0\nv 2 2 0\nv 0 0 1\n\
                    f 4 2 3\nf 1 5 6\nf 7 3 1\ng other\nf 6 4 2\nf 5 7 1\n";
        let faces = [[4, 2, 3], [1, 5, 6], [7, 3, 1], [6, 4, 2], [5, 7, 1]];
        let mesh = parse(obj, Path::new("order.obj")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(mesh.positions.len(), 7);
        let named: Vec<[u32; 3]> = faces.iter().map(|f| f.map(|v| v - 1)).collect();
        // Lines 2 and 5 share a position; within a group each takes its own line in order.
        let at = |t: &[[u32; 3]]| t.iter().map(|t| t.map(|v| mesh.positions[v as usize])).collect::<Vec<_>>();
        assert_eq!(at(&mesh.triangles), at(&named));
        assert_eq!(mesh.triangles[0], [3, 1, 2]);
        assert_eq!(mesh.triangles[2], [6, 2, 0]);
    }

    /// A mesh's positions, each triangle's corners' positions and its groups (name, first
    /// triangle, count).
    type Parsed = (Vec<Vec3>, Vec<[Vec3; 3]>, Vec<(String, usize, usize)>);

    /// The mesh of `obj` read in pieces of two faces, in one pass or (`Some(at)`) in two
    /// split at byte `at`.
    fn read_in_pieces(obj: &[u8], at: Option<u64>) -> Parsed {
        let path = Path::new("pieces.obj");
        let pass = |elements| load_in_pieces(Cursor::new(obj), path, elements, 2);
        let loaded = match at {
            None => pass(Elements::All),
            Some(at) => joined(pass(Elements::Before(at)), pass(Elements::From(at)), path),
        };
        let (models, materials, warnings) = loaded.unwrap_or_else(|e| panic!("{e}"));
        let v_order = v_lines(obj).unwrap_or_else(|e| panic!("{e}"));
        let mesh = assemble(models, materials, warnings, v_order, path).unwrap_or_else(|e| panic!("{e}"));
        let corners = mesh.triangles.iter().map(|t| t.map(|v| mesh.positions[v as usize])).collect();
        let groups = mesh.groups.iter().map(|g| (g.name.clone(), g.first_triangle, g.triangle_count)).collect();
        (mesh.positions, corners, groups)
    }

    #[test]
    fn two_passes_split_anywhere_read_what_one_pass_reads() {
        // Faces before and after groups, a line element, relative indices, vertices between
        // faces: split at every byte, in a piece, between pieces and at a group's start.
        let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\nf -1 -2 -3\n\
                    g legs\nv 2 0 0\nv 2 1 0\nf 2 5 4\nf 5 6 4\nl 1 5\nf 1 2 6\n  f 3 4 5\n\
                    o arm\nv 3 0 0\nf 5 7 6\nf 7 6 4\ng legs\nf 1 3 7\n";
        let one = read_in_pieces(obj, None);
        assert_eq!(one.2.len(), 4, "{:?}", one.2);
        for at in 0..=obj.len() as u64 {
            assert_eq!(read_in_pieces(obj, Some(at)), one, "split at byte {at}");
        }
    }

    #[test]
    fn a_file_read_in_two_passes_is_the_file_read_in_one_and_fails_at_the_same_line() {
        let dir = std::env::temp_dir().join(format!("bvh2gltf-obj-split-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let (good, bad) = (dir.join("good.obj"), dir.join("bad.obj"));
        let mut obj = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\ng body\n");
        for k in 0..200 {
            obj.push_str(&format!("v {k} 1 1\nf 1 2 {}\n", k + 4));
        }
        std::fs::write(&good, &obj).unwrap_or_else(|e| panic!("{e}"));
        // A face naming a vertex past the last, near the end: in the second pass.
        std::fs::write(&bad, format!("{obj}f 1 2 999\nf 1 2 3\n")).unwrap_or_else(|e| panic!("{e}"));
        let (one, two) = (read_split_from(&good, u64::MAX), read_split_from(&good, 0));
        let (one, two) = (one.unwrap_or_else(|e| panic!("{e}")), two.unwrap_or_else(|e| panic!("{e}")));
        assert_eq!(one.triangles.len(), 200);
        assert_eq!((&one.positions, &one.triangles), (&two.positions, &two.triangles));
        assert_eq!(one.groups.len(), two.groups.len());
        let line = |e: Error| match e {
            Error::Obj { line, .. } => line,
            other => panic!("{other}"),
        };
        let fails = |split| read_split_from(&bad, split).err().map(line);
        assert_eq!(fails(u64::MAX), Some(Some(405)));
        assert_eq!(fails(0), Some(Some(405)));
        std::fs::remove_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    }
}
