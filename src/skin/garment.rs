//! Garment weights from the body's: each garment vertex takes the weights of the closest
//! point on the body's surface, interpolated over that triangle, where the match is
//! trustworthy (close enough, normals agreeing); the rest are filled in from the trusted
//! ones over the garment's own surface, as in Abdrashitov, Raichstat, Monsen and Hill 2023,
//! "Robust Skin Weights Transfer via Weight Inpainting" (SIGGRAPH Asia Technical
//! Communications): there by solving a Laplace equation with the trusted weights as
//! boundary values, here by its relaxation: each filled vertex starts from the nearest
//! trusted one along the garment's edges, then repeatedly takes the mean of its neighbours
//! while the trusted ones stay fixed.

use std::collections::VecDeque;

use glam::Vec3;
use rayon::prelude::*;

use super::Influences;
use crate::bins::Bins;
pub use crate::closest::Closest;
use crate::closest::{bounds, TriangleTree};

/// How far from the body a garment vertex may be and still be matched directly, as a
/// fraction of stature (4%: about 7 cm on an adult, a loose trouser leg).
pub const MATCH_DISTANCE: f32 = 0.04;
/// The least |cos| of the angle between the garment's and the body's normals for a direct
/// match (60 degrees; the absolute value, since cloth is often one-sided and either way
/// round).
pub const MATCH_NORMAL_COS: f32 = 0.5;
/// Rounds of relaxation over the filled vertices.
pub const FILL_ROUNDS: usize = 200;

/// Fewer filled vertices than this are relaxed on one thread.
const FEW_FREE: usize = 4096;

/// The body's surface as the garment takes its weights from it, scene space.
pub struct BodySurface<'a> {
    /// The body's vertices.
    pub positions: &'a [Vec3],
    /// The body's own triangles (the measured piece).
    pub triangles: &'a [[u32; 3]],
    /// Per body vertex, its influences.
    pub influences: &'a [Influences],
}

/// A garment's weights and how they were found.
#[derive(Debug, Clone)]
pub struct GarmentWeights {
    /// Per garment vertex.
    pub influences: Vec<Influences>,
    /// Per garment vertex, whether it took its weights directly from the body.
    pub matched: Vec<bool>,
    /// Per garment vertex, the closest point of the body within reach.
    pub closest: Vec<Option<Closest>>,
}

impl GarmentWeights {
    /// Vertices matched directly.
    pub fn matched_count(&self) -> usize {
        self.matched.iter().filter(|m| **m).count()
    }
}

/// The body's influences at a point of one of its triangles: the corners' weights blended
/// by the barycentric coordinates, the four largest kept.
pub fn influences_at(body: &BodySurface<'_>, closest: &Closest) -> Influences {
    let corners = body.triangles[closest.triangle as usize];
    blend(corners.iter().zip(closest.bary.to_array()).map(|(&v, w)| (body.influences[v as usize], w)))
}

/// The weighted sum of several vertices' influences, the four largest kept.
pub fn blend(parts: impl IntoIterator<Item = (Influences, f32)>) -> Influences {
    // Each thread's list of (joint, weight) pairs, cleared and used again rather than
    // allocated per blend: a garment's smoothing blends every vertex.
    // (Taken out while in use: a blend within `parts` would start a list of its own.)
    thread_local! {
        static PAIRS: std::cell::Cell<Vec<(u16, f32)>> = const { std::cell::Cell::new(Vec::new()) };
    }
    let mut pairs = PAIRS.take();
    pairs.clear();
    for (inf, w) in parts {
        inf.add_to(&mut pairs, w);
    }
    let blended = Influences::top_four(pairs.iter().copied());
    PAIRS.set(pairs);
    blended
}

/// Area-weighted vertex normals of a triangle mesh.
pub fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        let n = (b - a).cross(c - a);
        for &v in t {
            normals[v as usize] += n;
        }
    }
    normals.iter().map(|n| n.normalize_or_zero()).collect()
}

/// Weighs a garment (scene space, `stature_m` the body's) from the body's surface.
pub fn weigh(body: &BodySurface<'_>, positions: &[Vec3], triangles: &[[u32; 3]], stature_m: f32) -> GarmentWeights {
    let limit = MATCH_DISTANCE * stature_m;
    // Only the body's triangles within reach of the garment can be matched.
    let (lo, hi) = bounds(positions.iter().copied());
    // The normals (one pass over the triangles each) beside the tree, which leaves a thread
    // idle part of the time.
    let (tree, (body_normals, garment_normals)) = rayon::join(
        || TriangleTree::within(body.positions, body.triangles, lo - limit, hi + limit),
        || (vertex_normals(body.positions, body.triangles), vertex_normals(positions, triangles)),
    );
    // Per vertex: the closest body point within reach (for the fall-back too), and whether
    // the normals agree there.
    let found: Vec<Option<(Closest, bool)>> = tree
        .closest_each(positions, limit)
        .into_par_iter()
        .zip(&garment_normals)
        .map(|(c, &n)| {
            let c = c?;
            let corners = body.triangles[c.triangle as usize];
            let body_normal = corners
                .iter()
                .zip(c.bary.to_array())
                .fold(Vec3::ZERO, |acc, (&v, w)| acc + w * body_normals[v as usize])
                .normalize_or_zero();
            Some((c, body_normal.dot(n).abs() >= MATCH_NORMAL_COS))
        })
        .collect();
    let matched: Vec<bool> = found.par_iter().map(|f| f.is_some_and(|f| f.1)).collect();
    let mut influences: Vec<Influences> = found
        .par_iter()
        .zip(&matched)
        .map(|(f, &m)| match f {
            Some((c, _)) if m => influences_at(body, c),
            _ => Influences::NONE,
        })
        .collect();
    fill(&mut influences, &matched, positions, triangles, body);
    GarmentWeights { influences, matched, closest: found.iter().map(|f| f.map(|f| f.0)).collect() }
}

/// Fills the unmatched vertices from the matched ones over the garment's edges; a piece
/// with no matched vertex at all takes the body's weights at its vertices' closest points,
/// however far.
fn fill(
    influences: &mut [Influences],
    matched: &[bool],
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    body: &BodySurface<'_>,
) {
    let neighbours = neighbours(positions.len(), triangles);
    // Start from the nearest matched vertex in edges (breadth first, in vertex order).
    let mut queue: VecDeque<usize> = (0..positions.len()).filter(|&v| matched[v]).collect();
    let mut reached: Vec<bool> = matched.to_vec();
    while let Some(v) = queue.pop_front() {
        for &n in &neighbours[v] {
            if !reached[n as usize] {
                reached[n as usize] = true;
                influences[n as usize] = influences[v];
                queue.push_back(n as usize);
            }
        }
    }
    let unreached: Vec<usize> = (0..positions.len()).filter(|&v| !reached[v]).collect();
    if !unreached.is_empty() {
        // However far: the whole body's tree.
        let tree = TriangleTree::new(body.positions, body.triangles);
        for v in unreached {
            influences[v] =
                tree.closest(positions[v], f32::INFINITY).map_or(Influences::NONE, |c| influences_at(body, &c));
        }
    }
    // Relax: the filled vertices take their neighbours' mean, the matched ones hold.
    let free: Vec<usize> = (0..positions.len()).filter(|&v| !matched[v] && reached[v]).collect();
    if free.is_empty() {
        return;
    }
    // A few free vertices are relaxed on one thread: a round of them costs less than
    // sharing it out.
    let min_len = if free.len() < FEW_FREE { free.len() } else { 1 };
    for _ in 0..FILL_ROUNDS {
        let next: Vec<Influences> = free
            .par_iter()
            .with_min_len(min_len)
            .map(|&v| {
                let ns = &neighbours[v];
                if ns.is_empty() {
                    return influences[v];
                }
                let w = 1.0 / ns.len() as f32;
                blend(ns.iter().map(|&n| (influences[n as usize], w)))
            })
            .collect();
        for (&v, inf) in free.iter().zip(next) {
            influences[v] = inf;
        }
    }
}

/// Each vertex's neighbours along triangle edges, sorted and distinct.
pub fn neighbours(count: usize, triangles: &[[u32; 3]]) -> Vec<Vec<u32>> {
    // Counted out first (`Bins`), then each vertex's list sorted on all threads: no list
    // grows by doubling.
    let ends = Bins::new(count, |f| {
        for t in triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                f(b, a as usize);
                f(a, b as usize);
            }
        }
    });
    (0..count)
        .into_par_iter()
        .map(|v| {
            let mut n = ends.cell(v).to_vec();
            n.sort_unstable();
            n.dedup();
            n
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square of two triangles, its left half on joint 1 and its right on joint 2.
    fn square() -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<Influences>) {
        let positions = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        let influences =
            vec![Influences::single(1), Influences::single(2), Influences::single(2), Influences::single(1)];
        (positions, vec![[0, 1, 2], [0, 2, 3]], influences)
    }

    #[test]
    fn a_close_vertex_takes_the_interpolated_weights_and_a_far_one_is_filled() {
        let (bp, bt, bi) = square();
        let body = BodySurface { positions: &bp, triangles: &bt, influences: &bi };
        // A strip 1 cm over the square's plane: two vertices over it, two 5 m beyond it.
        let g = vec![
            Vec3::new(0.25, 0.5, 0.01),
            Vec3::new(0.75, 0.5, 0.01),
            Vec3::new(0.25, 5.5, 0.01),
            Vec3::new(0.75, 5.5, 0.01),
        ];
        let gt = vec![[0, 1, 3], [0, 3, 2]];
        let w = weigh(&body, &g, &gt, 1.0);
        assert_eq!(w.matched, vec![true, true, false, false]);
        let near = w.influences[0];
        assert_eq!(near.joints()[..2], [1, 2]);
        assert!((near.weights()[0] - 0.75).abs() < 1e-6, "{near:?}");
        for v in 2..4 {
            let sum: f32 = w.influences[v].weights().iter().sum();
            assert!((sum - 1.0).abs() < 1e-5 && w.influences[v].weights()[0] > 0.0);
        }
    }
}
