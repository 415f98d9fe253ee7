//! Connected components of a mesh, with coincident vertices welded, so that an unwelded
//! flat-shaded scan is one piece and eyes, teeth, hair and fragments are pieces of their own.

use glam::Vec3;

use super::BodyMesh;

/// The pieces of a mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Components {
    /// Per vertex of the mesh, its welded representative (the first vertex at its position).
    pub weld: Vec<u32>,
    /// Per vertex, the index of its piece in `pieces`; `u32::MAX` for a vertex no face uses.
    pub of_vertex: Vec<u32>,
    /// The pieces, largest (by bounding-box diagonal) first.
    pub pieces: Vec<Piece>,
}

/// One connected piece.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    /// Vertices in it.
    pub vertex_count: usize,
    /// Triangles in it.
    pub triangle_count: usize,
    /// Bounding box, file units.
    pub min: Vec3,
    /// Bounding box, file units.
    pub max: Vec3,
    /// The group (OBJ `o`/`g`) most of its triangles belong to, when the file has groups.
    pub group: Option<String>,
}

impl Piece {
    /// Length of the bounding-box diagonal.
    pub fn diagonal(&self) -> f32 {
        (self.max - self.min).length()
    }
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let up = parent[parent[i as usize] as usize];
        parent[i as usize] = up;
        i = up;
    }
    i
}

/// Welds coincident vertices (the reader's weld when it has one) and finds the connected
/// pieces.
// Long: weld, union-find and the per-piece summary share the same index tables.
pub fn find_components(mesh: &BodyMesh) -> Components {
    let n = mesh.positions.len();
    let weld = mesh.welded();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    for tri in &mesh.triangles {
        let a = find(&mut parent, weld[tri[0] as usize]);
        for &v in &tri[1..] {
            let b = find(&mut parent, weld[v as usize]);
            if a != b {
                parent[b as usize] = a;
            }
        }
    }
    let mut used = vec![false; n];
    for tri in &mesh.triangles {
        for &v in tri {
            used[v as usize] = true;
        }
    }
    // Per union-find root, its piece.
    let mut root_piece = vec![usize::MAX; n];
    let mut pieces: Vec<Piece> = Vec::new();
    let mut of_vertex = vec![u32::MAX; n];
    for v in 0..n {
        if !used[v] {
            continue;
        }
        let root = find(&mut parent, weld[v]) as usize;
        if root_piece[root] == usize::MAX {
            root_piece[root] = pieces.len();
        }
        let k = root_piece[root];
        if k == pieces.len() {
            let p = mesh.positions[v];
            pieces.push(Piece { vertex_count: 0, triangle_count: 0, min: p, max: p, group: None });
        }
        let piece = &mut pieces[k];
        piece.vertex_count += 1;
        piece.min = piece.min.min(mesh.positions[v]);
        piece.max = piece.max.max(mesh.positions[v]);
        of_vertex[v] = k as u32;
    }
    for tri in &mesh.triangles {
        pieces[of_vertex[tri[0] as usize] as usize].triangle_count += 1;
    }
    // Each piece's group: the one most of its triangles belong to, the first on a tie. A
    // group's triangles are counted per piece into `tally`, which is cleared behind them.
    let mut best: Vec<Option<(usize, usize)>> = vec![None; pieces.len()];
    let mut tally = vec![0usize; pieces.len()];
    let mut touched: Vec<usize> = Vec::new();
    for (g, group) in mesh.groups.iter().enumerate() {
        for tri in mesh.triangles.iter().skip(group.first_triangle).take(group.triangle_count) {
            let k = of_vertex[tri[0] as usize] as usize;
            if tally[k] == 0 {
                touched.push(k);
            }
            tally[k] += 1;
        }
        for k in touched.drain(..) {
            if best[k].is_none_or(|(count, _)| tally[k] > count) {
                best[k] = Some((tally[k], g));
            }
            tally[k] = 0;
        }
    }
    for (piece, best) in pieces.iter_mut().zip(&best) {
        piece.group = best.map(|(_, g)| mesh.groups[g].name.clone()).filter(|n| !n.is_empty());
    }
    // Largest first; the order is total, so the result does not depend on hashing.
    let mut order: Vec<usize> = (0..pieces.len()).collect();
    order.sort_by(|&a, &b| {
        pieces[b]
            .diagonal()
            .total_cmp(&pieces[a].diagonal())
            .then(pieces[b].vertex_count.cmp(&pieces[a].vertex_count))
            .then(a.cmp(&b))
    });
    let mut rank = vec![0u32; pieces.len()];
    for (r, &k) in order.iter().enumerate() {
        rank[k] = r as u32;
    }
    for c in &mut of_vertex {
        if *c != u32::MAX {
            *c = rank[*c as usize];
        }
    }
    let pieces = order.into_iter().map(|k| pieces[k].clone()).collect();
    Components { weld, of_vertex, pieces }
}
