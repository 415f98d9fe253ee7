//! Lifting off the skin the garment vertices that no weights keep out of the body: where the body
//! folds over its own skin in a pose (behind a knee bent far), a vertex that rides its skin is
//! carried into the fold. Moved out at rest away from the skin it was matched to ([`outward`]), by
//! as far as the fold reaches, it rides its skin that much further out and clears it; the cloth
//! around it rises with it ([`apply`]), and no face of the garment turns more than 35 degrees from
//! its fitted way (`smooth_swells`): a swell, not a lump or a fold. The move is kept only where it
//! takes the vertex out of the body at more of the dressing poses than before and at none fewer,
//! and stretches its edges no further in motion (a lifted vertex lies further from the joints it
//! bends about); where another part of the body comes over the skin (one thigh into the other)
//! lifting does not clear it, and the garment is left as it was fitted. A garment kept out by
//! clusters (`dress::clusters`) is not lifted: finer than a lift is high, it shows each lifted
//! patch as a lump once the joint under it bends.

use std::collections::BinaryHeap;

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

/// The garment's normal is lifted along where it is within 60 degrees of its skin's.
const ALONG_COS: f32 = 0.5;

/// The slope a lift is eased into its surroundings by (`apply`): about 27 degrees.
const EASE: f32 = 0.5;

/// The least eased lift made, metres: the foot of the swell.
const LEAST_EASED_M: f32 = 1e-4;

/// The cosine of the most a lift may turn a face of the garment from its fitted way
/// (35 degrees): a swell eased at [`EASE`] turns its faces by some 27 degrees; a face turned
/// further is the side of a lump, or folded over.
const MOST_TURN_COS: f32 = 0.819;

/// How much of its lift a vertex keeps at each step of lowering a face that turns too far,
/// and how many steps it is lowered by before it is not lifted at all.
const LOWER: f32 = 0.7;
const LOWERINGS: usize = 32;

/// How far to lift those of `still_inside` (garment vertices outside the body at rest that
/// their weights leave inside it at some of `poses`, with whether they are at each) that
/// lifting takes out at more poses, keeps out at every pose it was out at, and stretches no
/// further along the garment's edges (`neighbours`): the vertices, ascending, with how far
/// each is to be moved along [`outward`] (its garment normal `normals`) from `positions`
/// (scene space, rest).
#[allow(clippy::too_many_arguments)]
pub fn lift(
    positions: &[Vec3],
    normals: &[Vec3],
    neighbours: &[Vec<u32>],
    weights: &garment::GarmentWeights,
    body: &BodySurface<'_>,
    proxy: &Proxy,
    poses: &[Vec<Mat4>],
    still_inside: &[(usize, Vec<bool>)],
    stature_m: f32,
) -> Vec<(usize, f32)> {
    // Those with a way out, each with it.
    let candidates: Vec<(usize, Vec3, &[bool])> = still_inside
        .iter()
        .filter_map(|(v, flags)| Some((*v, outward(positions[*v], normals[*v], weights, body, *v)?, flags.as_slice())))
        .collect();
    let lifted: Vec<usize> = candidates.iter().map(|c| c.0).collect();
    let directions: Vec<Vec3> = candidates.iter().map(|c| c.1).collect();
    let before: Vec<&[bool]> = candidates.iter().map(|c| c.2).collect();
    if lifted.is_empty() {
        return Vec::new();
    }
    let most = MOST_FRACTION * stature_m;
    let depth = depths(positions, weights, &lifted, &before, proxy, poses, most);
    // Lifts of one to three times the depth (and the margin), at most [`MOST_FRACTION`], of
    // those a lift may take out; every lift of every vertex at a pose in one inside test.
    let active: Vec<(usize, [f32; LIFTS])> = (0..lifted.len())
        .filter_map(|i| {
            let d = depth[i]?;
            Some((i, std::array::from_fn(|t| ((d * DEPTH_FACTOR + MARGIN_M) * (t + 1) as f32).min(most))))
        })
        .collect();
    let at_rest: &[Vec3] = positions;
    let lifted_to = |i: usize, amount: f32| at_rest[lifted[i]] + directions[i] * amount;
    let after: Vec<Vec<bool>> = poses
        .iter()
        .zip(&proxy.posed)
        .map(|(skinning, surface)| {
            let points: Vec<Vec3> = active
                .par_iter()
                .flat_map_iter(|(i, amounts)| {
                    amounts.iter().map(|a| weights.influences[lifted[*i]].skin_point(lifted_to(*i, *a), skinning))
                })
                .collect();
            points_inside_by_parity(surface, &proxy.triangles, &points)
        })
        .collect();
    // Each vertex takes the least lift that leaves it inside at the fewest poses, if fewer
    // than now, and outside wherever it is outside now, and stretches its edges no further.
    let stretch = |v: usize, p: Vec3| {
        super::edge_stretch(at_rest, &weights.influences, &neighbours[v], p, weights.influences[v], poses)
    };
    active
        .par_iter()
        .enumerate()
        .filter_map(|(a, (i, amounts))| {
            let v = lifted[*i];
            let mut best = (before[*i].iter().filter(|f| **f).count(), 0.0);
            let mut unlifted = None;
            for (t, amount) in amounts.iter().enumerate() {
                let flags = || after.iter().map(|pose| pose[a * LIFTS + t]);
                let newly_in = flags().zip(before[*i]).any(|(now, was)| now && !was);
                let count = flags().filter(|f| *f).count();
                if best.0 == 0 || newly_in || count >= best.0 {
                    continue;
                }
                let unlifted = *unlifted.get_or_insert_with(|| stretch(v, at_rest[v]));
                if stretch(v, lifted_to(*i, *amount)) <= f32::max(unlifted, STRETCH_FLOOR) {
                    best = (count, *amount);
                }
            }
            (best.1 > 0.0).then_some((v, best.1))
        })
        .collect()
}

/// Lifts `positions` (scene space, rest) by `chosen` (per vertex, metres; every copy of a
/// position, `weld`, alike) along [`outward`] (the garment's own `normals`, turned away from
/// the skin), each lift eased into its surroundings: a vertex a distance `d` along the garment's edges
/// (`neighbours` of each representative) from one lifted by `h` is lifted by at least
/// `h - EASE * d`, so that a lifted patch is a swell of the cloth rather than a step (on a
/// garment finer than the lift is high, a step is a lump). A vertex eased but not chosen is
/// left where it is if the easing puts it inside the body (`proxy`) at rest or at one of
/// `poses`. The lifts then come down where they turn a face of the garment (`triangles`,
/// between representatives) more than 35 degrees from its fitted way (`smooth_swells`):
/// lifts that vary from vertex to vertex, or an easing the body stopped, would make lumps and
/// folds of the cloth. Returns how many positions moved.
#[allow(clippy::too_many_arguments)]
pub fn apply(
    chosen: &[f32],
    positions: &mut [Vec3],
    normals: &[Vec3],
    weld: &[u32],
    neighbours: &[Vec<u32>],
    triangles: &[[u32; 3]],
    weights: &garment::GarmentWeights,
    body: &BodySurface<'_>,
    proxy: &Proxy,
    poses: &[Vec<Mat4>],
) -> usize {
    let rep = |v: usize| weld.get(v).map_or(v, |r| *r as usize);
    let directions: Vec<Option<Vec3>> =
        (0..positions.len()).map(|v| outward(positions[v], normals[rep(v)], weights, body, rep(v))).collect();
    // The swell: the largest lift less the slope's fall, nearest first (a max-plus Dijkstra).
    let mut amounts: Vec<f32> = chosen.to_vec();
    let mut heap: BinaryHeap<(u32, u32)> = (0..positions.len())
        .filter(|&v| rep(v) == v && amounts[v] > 0.0 && directions[v].is_some())
        .map(|v| (amounts[v].to_bits(), v as u32))
        .collect();
    while let Some((bits, v)) = heap.pop() {
        let (h, v) = (f32::from_bits(bits), v as usize);
        if h < amounts[v] {
            continue;
        }
        for &n in &neighbours[v] {
            let n = n as usize;
            let eased = h - EASE * positions[v].distance(positions[n]);
            if eased > amounts[n].max(LEAST_EASED_M) && directions[n].is_some() {
                amounts[n] = eased;
                heap.push((eased.to_bits(), n as u32));
            }
        }
    }
    for v in 0..positions.len() {
        amounts[v] = amounts[rep(v)];
    }
    // The eased that the easing puts inside, at rest or at a pose, stay as fitted.
    let lifted_to = |v: usize, amounts: &[f32]| positions[v] + directions[v].unwrap_or(Vec3::ZERO) * amounts[v];
    let eased: Vec<usize> = (0..positions.len()).filter(|&v| amounts[v] > chosen[v]).collect();
    let mut inside = vec![false; eased.len()];
    let at: Vec<Vec3> = eased.iter().map(|&v| lifted_to(v, &amounts)).collect();
    let tests = std::iter::once((None, proxy.positions.as_slice()))
        .chain(poses.iter().map(Some).zip(proxy.posed.iter().map(Vec::as_slice)));
    for (skinning, surface) in tests {
        let points: Vec<Vec3> = match skinning {
            None => at.clone(),
            Some(skinning) => {
                eased.iter().zip(&at).map(|(&v, p)| weights.influences[v].skin_point(*p, skinning)).collect()
            }
        };
        for (inside, now) in inside.iter_mut().zip(points_inside_by_parity(surface, &proxy.triangles, &points)) {
            *inside |= now;
        }
    }
    for (&v, inside) in eased.iter().zip(inside) {
        if inside {
            amounts[v] = chosen[v];
        }
    }
    smooth_swells(&mut amounts, positions, &directions, triangles);
    for v in 0..positions.len() {
        amounts[v] = amounts[rep(v)];
    }
    let mut moved = 0;
    for v in 0..positions.len() {
        if amounts[v] > 0.0 {
            if let Some(n) = directions[v] {
                positions[v] += n * amounts[v];
                moved += 1;
            }
        }
    }
    moved
}

/// Lowers the lifts (`amounts` along `directions`, of representatives) until no face of
/// `triangles` turns more than the cosine [`MOST_TURN_COS`] from its fitted way: at each step,
/// the highest corner of every face that turns further comes down by [`LOWER`], and after
/// [`LOWERINGS`] steps all the way.
fn smooth_swells(amounts: &mut [f32], positions: &[Vec3], directions: &[Option<Vec3>], triangles: &[[u32; 3]]) {
    let faces: Vec<[u32; 3]> =
        triangles.iter().filter(|t| t.iter().any(|&v| amounts[v as usize] > 0.0)).copied().collect();
    let normal = |t: &[u32; 3], amounts: Option<&[f32]>| {
        let at = |v: u32| {
            let v = v as usize;
            positions[v] + directions[v].unwrap_or(Vec3::ZERO) * amounts.map_or(0.0, |a| a[v])
        };
        (at(t[1]) - at(t[0])).cross(at(t[2]) - at(t[0]))
    };
    let fitted: Vec<Vec3> = faces.iter().map(|t| normal(t, None)).collect();
    for step in 0.. {
        let mut lower: Vec<usize> = faces
            .iter()
            .zip(&fitted)
            .filter(|(t, fitted)| {
                let lifted = normal(t, Some(amounts));
                fitted.dot(lifted) < MOST_TURN_COS * fitted.length() * lifted.length()
            })
            .map(|(t, _)| t.iter().map(|&v| v as usize).max_by(|a, b| amounts[*a].total_cmp(&amounts[*b])).unwrap_or(0))
            .collect();
        if lower.is_empty() {
            return;
        }
        lower.sort_unstable();
        lower.dedup();
        for v in lower {
            let lowered = amounts[v] * LOWER;
            amounts[v] = if step < LOWERINGS && lowered >= LEAST_EASED_M { lowered } else { 0.0 };
        }
    }
}

/// How deep each of `vertices` lies in the body at worst over the poses it is inside at
/// (`inside`) less than `most` deep: its distance to the posed surface; `None` for one that
/// lies deeper at every such pose, which no lift of at most `most` takes out.
fn depths(
    positions: &[Vec3],
    weights: &garment::GarmentWeights,
    vertices: &[usize],
    inside: &[&[bool]],
    proxy: &Proxy,
    poses: &[Vec<Mat4>],
    most: f32,
) -> Vec<Option<f32>> {
    let mut depth: Vec<Option<f32>> = vec![None; vertices.len()];
    for (k, (skinning, surface)) in poses.iter().zip(&proxy.posed).enumerate() {
        let at: Vec<usize> = (0..vertices.len()).filter(|&i| inside[i][k]).collect();
        if at.is_empty() {
            continue;
        }
        let points: Vec<Vec3> =
            at.iter().map(|&i| weights.influences[vertices[i]].skin_point(positions[vertices[i]], skinning)).collect();
        let (lo, hi) = bounds(points.iter().copied());
        let tree = TriangleTree::within(surface, &proxy.triangles, lo - most, hi + most);
        for (&i, c) in at.iter().zip(tree.closest_each(&points, most)) {
            if let Some(c) = c {
                depth[i] = Some(depth[i].unwrap_or(0.0).max(c.distance));
            }
        }
    }
    depth
}

/// The way vertex `v` (at `p`, with the garment's own normal there `along`) is lifted: the
/// garment's normal, turned to the side of its matched skin the vertex lies on at rest, or
/// the skin's normal where the garment's is none or runs along the skin. The garment's
/// normal turns smoothly from vertex to vertex, where the skin's turns at each body
/// triangle's edge: lifted along the skin's, neighbours over two triangles would part.
/// `None` for a vertex not matched to the body.
pub fn outward(
    p: Vec3,
    along: Vec3,
    weights: &garment::GarmentWeights,
    body: &BodySurface<'_>,
    v: usize,
) -> Option<Vec3> {
    let c = weights.closest[v].filter(|_| weights.matched[v])?;
    let [a, b, d] = body.triangles[c.triangle as usize].map(|k| body.positions[k as usize]);
    let n = (b - a).cross(d - a).normalize_or_zero();
    let n = if (p - c.point).dot(n) < 0.0 { -n } else { n };
    let along = along.normalize_or_zero();
    let cos = along.dot(n);
    let n = if cos.abs() >= ALONG_COS { along * cos.signum() } else { n };
    (n != Vec3::ZERO).then_some(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closest::Closest;
    use crate::skin::Influences;

    /// A closed cube, 0 to 1 on each axis, on joint 0; its faces counter-clockwise seen from
    /// outside, triangle 2 on the top face (z = 1).
    fn cube() -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<Influences>) {
        let positions: Vec<Vec3> =
            (0..8).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32)).collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let triangles: Vec<[u32; 3]> = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        (positions, triangles, vec![Influences::single(0); 8])
    }

    /// Garment vertices at `garment` matched over the cube's top face, vertex `v` on joint
    /// `v + 1`.
    fn over_the_top(garment: &[Vec3]) -> garment::GarmentWeights {
        let closest = garment
            .iter()
            .map(|p| {
                let point = Vec3::new(p.x, p.y, 1.0);
                Some(Closest { triangle: 2, bary: Vec3::splat(1.0 / 3.0), point, distance: p.z - 1.0 })
            })
            .collect();
        garment::GarmentWeights {
            influences: (0..garment.len()).map(|v| Influences::single(v as u16 + 1)).collect(),
            matched: vec![true; garment.len()],
            closest,
        }
    }

    #[test]
    fn a_lift_is_eased_into_the_cloth_around_it_where_that_stays_out_of_the_body() {
        let (positions, triangles, influences) = cube();
        let body = BodySurface { positions: &positions, triangles: &triangles, influences: &influences };
        // A row of five vertices 1 cm apart, 1 cm over the top face; the first lifted 2 cm.
        let mut garment: Vec<Vec3> = (0..5).map(|i| Vec3::new(0.3 + 0.01 * i as f32, 0.5, 1.01)).collect();
        let weights = over_the_top(&garment);
        let neighbours: Vec<Vec<u32>> =
            (0..5u32).map(|v| [v.checked_sub(1), (v < 4).then_some(v + 1)].into_iter().flatten().collect()).collect();
        // The pose moves the fourth vertex's joint 1.75 cm down: eased, it would be inside.
        let mut pose = vec![Mat4::IDENTITY; 6];
        pose[4] = Mat4::from_translation(-0.0175 * Vec3::Z);
        let proxy = Proxy::new(&body, std::slice::from_ref(&pose));
        let moved = apply(
            &[0.02, 0.0, 0.0, 0.0, 0.0],
            &mut garment,
            &[Vec3::Z; 5],
            &[0, 1, 2, 3, 4],
            &neighbours,
            &[],
            &weights,
            &body,
            &proxy,
            std::slice::from_ref(&pose),
        );
        // Half a centimetre less a centimetre away; the fourth left where it was; the fifth
        // beyond the swell.
        let heights: Vec<f32> = garment.iter().map(|p| ((p.z - 1.01) * 1e4).round() / 1e4).collect();
        assert_eq!(heights, [0.02, 0.015, 0.01, 0.0, 0.0]);
        assert_eq!(moved, 3);
    }

    #[test]
    fn a_lift_that_makes_a_lump_is_lowered_and_a_swell_is_kept() {
        // A flat grid 1 cm apart, 9 x 5 vertices, its quads in two triangles; two patches of
        // one vertex each: 1.5 cm up (a spike) and 3 mm up (a swell).
        let at = |x: usize, y: usize| (y * 9 + x) as u32;
        let positions: Vec<Vec3> =
            (0..45).map(|v| Vec3::new(0.01 * (v % 9) as f32, 0.01 * (v / 9) as f32, 0.0)).collect();
        let triangles: Vec<[u32; 3]> = (0..4)
            .flat_map(|y| {
                (0..8).flat_map(move |x| {
                    [[at(x, y), at(x + 1, y), at(x + 1, y + 1)], [at(x, y), at(x + 1, y + 1), at(x, y + 1)]]
                })
            })
            .collect();
        let directions = vec![Some(Vec3::Z); positions.len()];
        let mut amounts = vec![0.0f32; positions.len()];
        let (spike, swell) = (at(2, 2) as usize, at(6, 2) as usize);
        (amounts[spike], amounts[swell]) = (0.015, 0.003);
        smooth_swells(&mut amounts, &positions, &directions, &triangles);
        // Lowered four times: 3.6 mm turns the steepest faces (rising across a diagonal, 1.4
        // in 1) by 27 degrees; 5.1 mm, once less, by 36.
        assert!((amounts[spike] - 0.015 * LOWER.powi(4)).abs() < 1e-6, "{}", amounts[spike]);
        assert_eq!(amounts[swell], 0.003);
        // No face turns more than 35 degrees.
        let lifted: Vec<Vec3> = positions.iter().zip(&amounts).map(|(p, a)| *p + Vec3::Z * *a).collect();
        for t in &triangles {
            let n = |p: &[Vec3]| (p[t[1] as usize] - p[t[0] as usize]).cross(p[t[2] as usize] - p[t[0] as usize]);
            assert!(n(&positions).angle_between(n(&lifted)).to_degrees() <= 35.0, "{t:?}");
        }
    }

    #[test]
    fn a_vertex_a_pose_carries_into_the_body_is_lifted_out_and_one_too_deep_is_not() {
        let (positions, triangles, influences) = cube();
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
        let proxy = Proxy::new(&body, std::slice::from_ref(&pose));
        // Stature 10 m: lifts of up to 10 cm.
        let lifts = lift(
            &garment,
            &[Vec3::ZERO; 2],
            &[Vec::new(), Vec::new()],
            &weights,
            &body,
            &proxy,
            std::slice::from_ref(&pose),
            &[(0, vec![true]), (1, vec![true])],
            10.0,
        );
        assert_eq!(lifts.len(), 1);
        let (v, amount) = lifts[0];
        assert_eq!(v, 0);
        assert!(amount > 0.02 && amount <= 0.1, "{amount}");
        assert_eq!(outward(garment[0], Vec3::ZERO, &weights, &body, 0), Some(Vec3::Z));
        garment[0] += Vec3::Z * amount;
        let posed = weights.influences[0].skin_point(garment[0], &pose);
        assert!(!points_inside_by_parity(&positions, &triangles, &[posed])[0]);
    }
}
