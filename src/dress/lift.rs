//! Lifting off the skin the garment vertices that no weights keep out of the body: where the
//! body folds over its own skin in a pose (the front of an ankle as the foot points, the
//! crease of a bent toe), a vertex that rides its skin is carried into the fold. Moved out at
//! rest along the normal of the skin it was matched to, by as far as the fold reaches, it
//! rides its skin that much further out and clears it. The move is kept only where it takes
//! the vertex out of the body at more of the dressing poses than before and at none fewer,
//! and stretches its edges no further in motion (a lifted vertex lies further from the
//! joints it bends about); where another part of the body comes over the skin (one thigh
//! into the other) lifting does not clear it, and the garment is left as it was fitted.

use glam::{Mat4, Vec3};
use rayon::prelude::*;

use super::proxy::Proxy;
use crate::check::points_inside_by_parity;
use crate::closest::{bounds, TriangleTree};
use crate::skin::garment::{self, BodySurface};

/// The furthest a vertex is lifted, as a fraction of stature (about 1.7 cm on an adult).
pub const MOST_FRACTION: f32 = 0.01;

/// How much further than the depth it lies at a vertex is lifted, as a factor and a least
/// margin in metres: the fold's surface is not parallel to the skin under the vertex.
const DEPTH_FACTOR: f32 = 1.25;
const MARGIN_M: f32 = 1e-3;

/// The lifts tried: one to this many times the depth.
const LIFTS: usize = 3;

/// A lift may stretch a vertex's edges up to this strain, or as far as they stretch unlifted.
const STRETCH_FLOOR: f32 = 0.25;

/// Lifts those of `candidates` (garment vertices outside the body at rest that their weights
/// leave inside it at some of `poses`) that lifting takes out at more poses, keeps out at
/// every pose it was out at, and stretches no further along the garment's `triangles`
/// (welded by `weld`). Moves `positions` (scene space, rest; every copy of a position alike)
/// and returns how many positions moved.
#[allow(clippy::too_many_arguments)]
pub fn lift(
    positions: &mut [Vec3],
    weld: &[u32],
    triangles: &[[u32; 3]],
    weights: &garment::GarmentWeights,
    body: &BodySurface<'_>,
    proxy: &Proxy,
    poses: &[Vec<Mat4>],
    candidates: &[usize],
    stature_m: f32,
) -> usize {
    let rep = |v: usize| weld.get(v).map_or(v, |r| *r as usize);
    let normals: Vec<Option<Vec3>> = (0..positions.len()).map(|v| outward(positions[v], weights, body, v)).collect();
    let lifted: Vec<usize> = candidates.iter().copied().filter(|&v| rep(v) == v && normals[v].is_some()).collect();
    if lifted.is_empty() {
        return 0;
    }
    let most = MOST_FRACTION * stature_m;
    let posed: Vec<Vec<Vec3>> = poses.iter().map(|s| proxy.posed(s)).collect();
    let before = inside_at(positions, weights, &lifted, proxy, poses, &posed);
    let depth = depths(positions, weights, &lifted, &before, proxy, poses, &posed, most);
    // Lifts of one to four times the depth (and the margin), at most [`MOST_FRACTION`]: each
    // vertex takes the least that leaves it inside at the fewest poses, if fewer than now,
    // and outside wherever it is outside now.
    let welded: Vec<[u32; 3]> = triangles.iter().map(|t| t.map(|v| rep(v as usize) as u32)).collect();
    let neighbours = garment::neighbours(positions.len(), &welded);
    let inside_count = |flags: &[bool]| flags.iter().filter(|f| **f).count();
    let mut best: Vec<(usize, f32)> = before.iter().map(|b| (inside_count(b), 0.0)).collect();
    // Each trial only for those still inside somewhere; the strain only for those it helps.
    let mut stretch_before: Vec<Option<f32>> = vec![None; lifted.len()];
    let mut active: Vec<usize> = (0..lifted.len()).collect();
    for times in 1..=LIFTS {
        let vertices: Vec<usize> = active.iter().map(|&i| lifted[i]).collect();
        let amount: Vec<f32> =
            active.iter().map(|&i| ((depth[i] * DEPTH_FACTOR + MARGIN_M) * times as f32).min(most)).collect();
        let trial = moved(positions, &vertices, &amount, &normals);
        let after = inside_at(&trial, weights, &vertices, proxy, poses, &posed);
        let better: Vec<usize> = (0..active.len())
            .filter(|&a| {
                let i = active[a];
                let newly_in = (0..poses.len()).any(|k| !before[i][k] && after[a][k]);
                !newly_in && inside_count(&after[a]) < best[i].0
            })
            .collect();
        let unknown: Vec<usize> = better.iter().map(|&a| active[a]).filter(|&i| stretch_before[i].is_none()).collect();
        let unlifted =
            stretch(positions, weights, &unknown.iter().map(|&i| lifted[i]).collect::<Vec<_>>(), &neighbours, poses);
        for (&i, st) in unknown.iter().zip(unlifted) {
            stretch_before[i] = Some(st);
        }
        let lifted_stretch =
            stretch(&trial, weights, &better.iter().map(|&a| vertices[a]).collect::<Vec<_>>(), &neighbours, poses);
        for (&a, st) in better.iter().zip(lifted_stretch) {
            let i = active[a];
            if st <= stretch_before[i].unwrap_or(0.0).max(STRETCH_FLOOR) {
                best[i] = (inside_count(&after[a]), amount[a]);
            }
        }
        active.retain(|&i| best[i].0 > 0);
        if active.is_empty() {
            break;
        }
    }
    // Per position, how far it is lifted; every copy of it as far.
    let mut amount = vec![0.0f32; positions.len()];
    for (&v, (_, a)) in lifted.iter().zip(&best) {
        amount[v] = *a;
    }
    let mut count = 0;
    for (v, p) in positions.iter_mut().enumerate() {
        let r = rep(v);
        if let (true, Some(n)) = (amount[r] > 0.0, normals[r]) {
            *p += n * amount[r];
            count += 1;
        }
    }
    count
}

/// Per vertex of `vertices`, the largest strain `|ln(l / l0)|` of its edges (to
/// `neighbours`) over the poses, from `positions` at rest.
fn stretch(
    positions: &[Vec3],
    weights: &garment::GarmentWeights,
    vertices: &[usize],
    neighbours: &[Vec<u32>],
    poses: &[Vec<Mat4>],
) -> Vec<f32> {
    vertices
        .par_iter()
        .map(|&v| {
            let mut worst = 0.0f32;
            for skinning in poses {
                let at = |u: usize| weights.influences[u].skin_point(positions[u], skinning);
                let p = at(v);
                for &n in &neighbours[v] {
                    let n = n as usize;
                    let (l0, l) = (positions[v].distance(positions[n]), p.distance(at(n)));
                    if l0 > 0.0 && l > 0.0 {
                        worst = worst.max((l / l0).ln().abs());
                    }
                }
            }
            worst
        })
        .collect()
}

/// `positions` with each of `vertices` moved out along its normal by its `amount`.
fn moved(positions: &[Vec3], vertices: &[usize], amount: &[f32], normals: &[Option<Vec3>]) -> Vec<Vec3> {
    let mut out = positions.to_vec();
    for (&v, a) in vertices.iter().zip(amount) {
        out[v] += normals[v].unwrap_or(Vec3::ZERO) * *a;
    }
    out
}

/// How deep each of `vertices` lies in the body at worst over the poses it is inside at
/// (`inside`): its distance to the posed surface, at most `most`.
#[allow(clippy::too_many_arguments)]
fn depths(
    positions: &[Vec3],
    weights: &garment::GarmentWeights,
    vertices: &[usize],
    inside: &[Vec<bool>],
    proxy: &Proxy,
    poses: &[Vec<Mat4>],
    posed: &[Vec<Vec3>],
    most: f32,
) -> Vec<f32> {
    let mut depth = vec![0.0f32; vertices.len()];
    for (k, (skinning, surface)) in poses.iter().zip(posed).enumerate() {
        let at: Vec<usize> = (0..vertices.len()).filter(|&i| inside[i][k]).collect();
        if at.is_empty() {
            continue;
        }
        let points: Vec<Vec3> =
            at.iter().map(|&i| weights.influences[vertices[i]].skin_point(positions[vertices[i]], skinning)).collect();
        let (lo, hi) = bounds(points.iter().copied());
        let tree = TriangleTree::within(surface, &proxy.triangles, lo - most, hi + most);
        let found: Vec<f32> = points.par_iter().map(|p| tree.closest(*p, most).map_or(most, |c| c.distance)).collect();
        for (&i, d) in at.iter().zip(found) {
            depth[i] = depth[i].max(d);
        }
    }
    depth
}

/// Vertex `v`'s matched skin's normal, turned to the side the vertex lies on at rest; `None`
/// for a vertex not matched to the body.
fn outward(p: Vec3, weights: &garment::GarmentWeights, body: &BodySurface<'_>, v: usize) -> Option<Vec3> {
    let c = weights.closest[v].filter(|_| weights.matched[v])?;
    let [a, b, d] = body.triangles[c.triangle as usize].map(|k| body.positions[k as usize]);
    let n = (b - a).cross(d - a).normalize_or_zero();
    let n = if (p - c.point).dot(n) < 0.0 { -n } else { n };
    (n != Vec3::ZERO).then_some(n)
}

/// Per vertex of `vertices`, per pose, whether it lies inside the body (`proxy`, posed as
/// `posed`) with its weights, from `positions` at rest.
fn inside_at(
    positions: &[Vec3],
    weights: &garment::GarmentWeights,
    vertices: &[usize],
    proxy: &Proxy,
    poses: &[Vec<Mat4>],
    posed: &[Vec<Vec3>],
) -> Vec<Vec<bool>> {
    let mut out = vec![vec![false; poses.len()]; vertices.len()];
    for (k, (skinning, surface)) in poses.iter().zip(posed).enumerate() {
        let points: Vec<Vec3> =
            vertices.par_iter().map(|&v| weights.influences[v].skin_point(positions[v], skinning)).collect();
        for (o, inside) in out.iter_mut().zip(points_inside_by_parity(surface, &proxy.triangles, &points)) {
            o[k] = inside;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closest::Closest;
    use crate::skin::Influences;

    #[test]
    fn a_vertex_a_pose_carries_into_the_body_is_lifted_out_and_one_too_deep_is_not() {
        // A closed cube, 0 to 1 on each axis, on joint 0; its faces counter-clockwise seen
        // from outside.
        let positions: Vec<Vec3> =
            (0..8).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32)).collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let triangles: Vec<[u32; 3]> = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        let influences = vec![Influences::single(0); 8];
        let body = BodySurface { positions: &positions, triangles: &triangles, influences: &influences };
        // Two garment vertices 1 cm over the top face (z = 1, triangle 2), on joints 1 and 2,
        // which the pose moves 3 cm and 60 cm down: 2 cm and 59 cm into the cube.
        let mut garment = vec![Vec3::new(0.3, 0.3, 1.01), Vec3::new(0.6, 0.6, 1.01)];
        let closest = garment
            .iter()
            .map(|p| {
                let point = Vec3::new(p.x, p.y, 1.0);
                Some(Closest { triangle: 2, bary: Vec3::splat(1.0 / 3.0), point, distance: 0.01 })
            })
            .collect();
        let weights = garment::GarmentWeights {
            influences: vec![Influences::single(1), Influences::single(2)],
            matched: vec![true, true],
            closest,
        };
        let pose =
            vec![Mat4::IDENTITY, Mat4::from_translation(-0.03 * Vec3::Z), Mat4::from_translation(-0.6 * Vec3::Z)];
        let proxy = Proxy::new(&body);
        let rest = garment.clone();
        // Stature 10 m: lifts of up to 10 cm.
        let moved =
            lift(&mut garment, &[0, 1], &[], &weights, &body, &proxy, std::slice::from_ref(&pose), &[0, 1], 10.0);
        assert_eq!(moved, 1);
        assert!(garment[0].z > 1.03 && garment[0].z <= 1.11, "{}", garment[0]);
        assert_eq!((garment[0].x, garment[0].y), (rest[0].x, rest[0].y));
        assert_eq!(garment[1], rest[1]);
        let posed = weights.influences[0].skin_point(garment[0], &pose);
        assert!(!points_inside_by_parity(&positions, &triangles, &[posed])[0]);
    }
}
