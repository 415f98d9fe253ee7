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

/// How far from the body a garment vertex may be and still be matched directly, as a
/// fraction of stature (4%: about 7 cm on an adult, a loose trouser leg).
pub const MATCH_DISTANCE: f32 = 0.04;
/// The least |cos| of the angle between the garment's and the body's normals for a direct
/// match (60 degrees; the absolute value, since cloth is often one-sided and either way
/// round).
pub const MATCH_NORMAL_COS: f32 = 0.5;
/// Rounds of relaxation over the filled vertices.
pub const FILL_ROUNDS: usize = 200;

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

/// A point on the body: its triangle, barycentric coordinates and distance.
#[derive(Debug, Clone, Copy)]
pub struct Closest {
    /// Index into the body's triangles.
    pub triangle: u32,
    /// Barycentric coordinates on it.
    pub bary: Vec3,
    /// The closest point.
    pub point: Vec3,
    /// Distance to it.
    pub distance: f32,
}

/// The body's triangles on a uniform grid, for closest-point queries.
pub struct TriangleGrid<'a> {
    positions: &'a [Vec3],
    triangles: &'a [[u32; 3]],
    origin: Vec3,
    cell: f32,
    dims: [usize; 3],
    /// Per cell, its triangles.
    cells: Bins,
}

impl<'a> TriangleGrid<'a> {
    /// Bins every triangle into the cells its bounding box overlaps; about one triangle per
    /// cell the surface passes through.
    pub fn new(positions: &'a [Vec3], triangles: &'a [[u32; 3]]) -> Self {
        let (lo, hi) = triangles
            .iter()
            .flatten()
            .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), &v| {
                (lo.min(positions[v as usize]), hi.max(positions[v as usize]))
            });
        let (lo, hi) = if lo.x <= hi.x { (lo, hi) } else { (Vec3::ZERO, Vec3::ZERO) };
        let area: f32 = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| positions[v as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum();
        let extent = (hi - lo).max(Vec3::splat(1e-6));
        // A cell about as wide as two triangles, and no more than 2^24 cells.
        let cell = (2.0 * (area / triangles.len().max(1) as f32).sqrt())
            .max((extent.x * extent.y * extent.z / (1 << 24) as f32).cbrt())
            .max(1e-6);
        let dims = (extent / cell).to_array().map(|e| e as usize + 1);
        let coords = |p: Vec3| {
            let q = (p - lo) / cell;
            [0, 1, 2].map(|k| (q[k].max(0.0) as usize).min(dims[k] - 1))
        };
        let ranges: Vec<([usize; 3], [usize; 3])> = triangles
            .par_iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| positions[v as usize]);
                (coords(a.min(b).min(c)), coords(a.max(b).max(c)))
            })
            .collect();
        let cells = Bins::new(dims[0] * dims[1] * dims[2], |f| {
            for (t, (l, h)) in ranges.iter().enumerate() {
                for z in l[2]..=h[2] {
                    for y in l[1]..=h[1] {
                        for x in l[0]..=h[0] {
                            f(t as u32, grid_index(dims, [x, y, z]));
                        }
                    }
                }
            }
        });
        TriangleGrid { positions, triangles, origin: lo, cell, dims, cells }
    }

    /// The closest point of the surface to `p` no farther than `limit`, if any.
    pub fn closest(&self, p: Vec3, limit: f32) -> Option<Closest> {
        let q = (p - self.origin) / self.cell;
        let centre = [0, 1, 2].map(|k| q[k].floor() as i64);
        // No farther out than the limit allows, nor than the grid reaches.
        let cover = (0..3).map(|k| centre[k].abs().max((self.dims[k] as i64 - 1 - centre[k]).abs())).max().unwrap_or(0);
        let rings = ((limit / self.cell).ceil().min(1e9) as i64 + 1).min(cover + 1);
        let mut best: Option<Closest> = None;
        for ring in 0..=rings {
            for dz in -ring..=ring {
                for dy in -ring..=ring {
                    for dx in -ring..=ring {
                        if dx.abs().max(dy.abs()).max(dz.abs()) != ring {
                            continue;
                        }
                        let c = [centre[0] + dx, centre[1] + dy, centre[2] + dz];
                        if (0..3).any(|k| c[k] < 0 || c[k] >= self.dims[k] as i64) {
                            continue;
                        }
                        // A cell farther than the best so far (or the limit) holds nothing better.
                        let lo = self.origin + Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) * self.cell;
                        let gap = (lo - p).max(p - (lo + Vec3::splat(self.cell))).max(Vec3::ZERO).length();
                        if gap > best.map_or(limit, |b| b.distance) {
                            continue;
                        }
                        let i = grid_index(self.dims, c.map(|v| v as usize));
                        for &t in self.cells.cell(i) {
                            let [a, b, c] = self.triangles[t as usize].map(|v| self.positions[v as usize]);
                            let (point, bary) = closest_on_triangle(p, a, b, c);
                            let distance = point.distance(p);
                            if distance <= limit && best.is_none_or(|b| distance < b.distance) {
                                best = Some(Closest { triangle: t, bary, point, distance });
                            }
                        }
                    }
                }
            }
            // Anything in a farther ring is at least `ring` cells away.
            if best.is_some_and(|b| b.distance <= ring as f32 * self.cell) {
                break;
            }
        }
        best
    }
}

fn grid_index(dims: [usize; 3], c: [usize; 3]) -> usize {
    (c[2] * dims[1] + c[1]) * dims[0] + c[0]
}

/// The point of triangle `abc` closest to `p`, and its barycentric coordinates (Ericson,
/// "Real-Time Collision Detection", 5.1.5: by the Voronoi regions of the vertices, edges
/// and face).
pub fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Vec3) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Vec3::X);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Vec3::Y);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Vec3::new(1.0 - v, v, 0.0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Vec3::Z);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Vec3::new(1.0 - w, 0.0, w));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Vec3::new(0.0, 1.0 - w, w));
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (a + ab * v + ac * w, Vec3::new(1.0 - v - w, v, w))
}

/// The body's influences at a point of one of its triangles: the corners' weights blended
/// by the barycentric coordinates, the four largest kept.
pub fn influences_at(body: &BodySurface<'_>, closest: &Closest) -> Influences {
    let corners = body.triangles[closest.triangle as usize];
    blend(corners.iter().zip(closest.bary.to_array()).map(|(&v, w)| (body.influences[v as usize], w)))
}

/// The weighted sum of several vertices' influences, the four largest kept.
fn blend(parts: impl IntoIterator<Item = (Influences, f32)>) -> Influences {
    let mut pairs: Vec<(u16, f32)> = Vec::with_capacity(16);
    for (inf, w) in parts {
        for (j, x) in inf.joints().into_iter().zip(inf.weights()) {
            if x > 0.0 {
                match pairs.iter_mut().find(|p| p.0 == j) {
                    Some(p) => p.1 += w * x,
                    None => pairs.push((j, w * x)),
                }
            }
        }
    }
    Influences::top_four(pairs)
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
    let grid = TriangleGrid::new(body.positions, body.triangles);
    let body_normals = vertex_normals(body.positions, body.triangles);
    let garment_normals = vertex_normals(positions, triangles);
    let limit = MATCH_DISTANCE * stature_m;
    // Per vertex: the closest body point within reach (for the fall-back too), and whether
    // the normals agree there.
    let found: Vec<Option<(Closest, bool)>> = positions
        .par_iter()
        .zip(&garment_normals)
        .map(|(&p, &n)| {
            let c = grid.closest(p, limit)?;
            let corners = body.triangles[c.triangle as usize];
            let body_normal = corners
                .iter()
                .zip(c.bary.to_array())
                .fold(Vec3::ZERO, |acc, (&v, w)| acc + w * body_normals[v as usize])
                .normalize_or_zero();
            Some((c, body_normal.dot(n).abs() >= MATCH_NORMAL_COS))
        })
        .collect();
    let matched: Vec<bool> = found.iter().map(|f| f.is_some_and(|f| f.1)).collect();
    let mut influences: Vec<Influences> = found
        .iter()
        .zip(&matched)
        .map(|(f, &m)| match f {
            Some((c, _)) if m => influences_at(body, c),
            _ => Influences::NONE,
        })
        .collect();
    fill(&mut influences, &matched, positions, triangles, body, &grid);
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
    grid: &TriangleGrid<'_>,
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
    for v in (0..positions.len()).filter(|&v| !reached[v]) {
        influences[v] = grid.closest(positions[v], f32::INFINITY).map_or(Influences::NONE, |c| influences_at(body, &c));
    }
    // Relax: the filled vertices take their neighbours' mean, the matched ones hold.
    let free: Vec<usize> = (0..positions.len()).filter(|&v| !matched[v] && reached[v]).collect();
    if free.is_empty() {
        return;
    }
    for _ in 0..FILL_ROUNDS {
        let next: Vec<Influences> = free
            .par_iter()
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
    let mut out = vec![Vec::new(); count];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            out[a as usize].push(b);
            out[b as usize].push(a);
        }
    }
    for n in &mut out {
        n.sort_unstable();
        n.dedup();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_closest_point_of_a_triangle_is_in_the_right_region() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let (p, w) = closest_on_triangle(Vec3::new(0.25, 0.25, 1.0), a, b, c);
        assert!(p.distance(Vec3::new(0.25, 0.25, 0.0)) < 1e-6 && w.distance(Vec3::new(0.5, 0.25, 0.25)) < 1e-6);
        let (p, w) = closest_on_triangle(Vec3::new(2.0, -1.0, 0.0), a, b, c);
        assert_eq!((p, w), (b, Vec3::Y));
        let (p, _) = closest_on_triangle(Vec3::new(1.0, 1.0, 0.0), a, b, c);
        assert!(p.distance(Vec3::new(0.5, 0.5, 0.0)) < 1e-6);
    }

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

    #[test]
    fn the_grid_finds_what_a_full_search_finds() {
        // A zigzag strip of 200 triangles, queried from points around it.
        let positions: Vec<Vec3> =
            (0..102).map(|i| Vec3::new(i as f32 * 0.01, (i % 2) as f32 * 0.01, ((i * 7) % 5) as f32 * 0.002)).collect();
        let triangles: Vec<[u32; 3]> = (0..100).map(|i| [i, i + 1, i + 2]).collect();
        let grid = TriangleGrid::new(&positions, &triangles);
        for k in 0..50 {
            let p = Vec3::new(k as f32 * 0.021, 0.013 * (k % 3) as f32, 0.004 * (k % 4) as f32 - 0.006);
            let full = triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|v| positions[v as usize]);
                    closest_on_triangle(p, a, b, c).0.distance(p)
                })
                .fold(f32::INFINITY, f32::min);
            let got = grid.closest(p, 1.0).unwrap().distance;
            assert!((got - full).abs() < 1e-6, "{k}: {got} vs {full}");
        }
    }
}
