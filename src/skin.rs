//! Weights (DESIGN §4, the paper's §1.3 and Fig. 9): the skin split into regions bounded by
//! joints, and each vertex shared equally among the joints that influence it: `w = 1/n`.
//!
//! Takes the body in scene space with its measured parts and the coincided skeleton; returns
//! `SkinWeights`: up to four (joint, weight) pairs per vertex. A vertex within
//! `BLEND_FRACTION` of stature of a region's boundary is influenced by the joints on both
//! sides; pieces apart from the body take the weights of the nearest body vertex.

use std::collections::{BTreeMap, HashMap};

use glam::Vec3;

use crate::body::measure::Part;
use crate::bvh::{Bvh, JointId};
use crate::fit::{Fit, Role};

/// Half-width of the band around a region boundary where both regions' joints share a
/// vertex, as a fraction of stature (2%: about 3.5 cm on an adult).
pub const BLEND_FRACTION: f32 = 0.02;

/// Per-vertex influences. Invariant: `joints.len() == weights.len()` == the mesh's vertex
/// count; each `weights[i]` sums to 1 (each non-zero weight is `1/n`, `n <= 4`) and is sorted
/// descending; unused slots are (joint 0, weight 0).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SkinWeights {
    /// Joint indices (BVH joint ids).
    pub joints: Vec<[u16; 4]>,
    /// Weights.
    pub weights: Vec<[f32; 4]>,
    /// Vertices per region (the name of the region's first joint).
    pub regions: BTreeMap<String, usize>,
}

/// Where a vertex belongs: its joint, and the joint across the nearest boundary with the
/// distance to that boundary.
struct Region {
    joint: JointId,
    across: Option<(JointId, f32)>,
}

/// Distance along `a -> b` of `p`'s projection, as a fraction, and the distance to the line.
fn along(p: Vec3, a: Vec3, b: Vec3) -> (f32, f32) {
    let ab = b - a;
    let len2 = ab.length_squared().max(1e-12);
    let t = (p - a).dot(ab) / len2;
    let closest = a + ab * t.clamp(0.0, 1.0);
    (t, p.distance(closest))
}

/// Picks among consecutive chain segments `joints[k] -> joints[k+1]` the one nearest `p`;
/// the boundary is the plane at the shared joint.
fn on_chain(p: Vec3, chain: &[(JointId, Vec3)]) -> Region {
    let mut best: Option<(f32, usize, f32)> = None;
    for (k, pair) in chain.windows(2).enumerate() {
        let (t, d) = along(p, pair[0].1, pair[1].1);
        if best.is_none_or(|b| d < b.0) {
            best = Some((d, k, t));
        }
    }
    let Some((_, k, t)) = best else {
        return Region { joint: chain.first().map_or(JointId(0), |c| c.0), across: None };
    };
    let (a, b) = (chain[k].1, chain[k + 1].1);
    let len = a.distance(b);
    let joint = chain[k].0;
    // Distance to the start boundary (shared with the previous segment) and the end one.
    let to_start = t * len;
    let to_end = (1.0 - t) * len;
    let across = if k > 0 && to_start < to_end {
        Some((chain[k - 1].0, to_start.abs()))
    } else if k + 2 < chain.len() {
        Some((chain[k + 1].0, to_end.abs()))
    } else {
        None
    };
    Region { joint, across }
}

/// Computes the weights of every vertex.
pub fn compute(bvh: &Bvh, fit: &Fit, positions: &[Vec3], parts: &[Option<Part>], stature_m: f32) -> SkinWeights {
    let at = |id: JointId| fit.bind_world[id.index()].translation;
    let role = |r: Role| fit.mapping.get(r);
    let chain_of = |roles: &[Role]| -> Vec<(JointId, Vec3)> {
        roles.iter().filter_map(|r| role(*r)).map(|j| (j, at(j))).collect()
    };
    // Limb chains end in a point past the last joint, so its region has an end.
    let tip = |chain: &mut Vec<(JointId, Vec3)>| {
        if let [.., a, b] = chain.as_slice() {
            let end = b.1 + (b.1 - a.1) * 0.6;
            chain.push((b.0, end));
        }
    };
    let limb = |roles: [Role; 4]| {
        let mut c = chain_of(&roles);
        tip(&mut c);
        c
    };
    let arms = [
        limb([Role::LeftShoulder, Role::LeftUpperArm, Role::LeftLowerArm, Role::LeftHand]),
        limb([Role::RightShoulder, Role::RightUpperArm, Role::RightLowerArm, Role::RightHand]),
    ];
    let legs = [
        limb([Role::LeftUpperLeg, Role::LeftLowerLeg, Role::LeftFoot, Role::LeftToes]),
        limb([Role::RightUpperLeg, Role::RightLowerLeg, Role::RightFoot, Role::RightToes]),
    ];
    // The spine: the joints from the hips up to the neck (or head), by height.
    let mut spine: Vec<(JointId, Vec3)> = Vec::new();
    if let (Some(hips), Some(top)) = (role(Role::Hips), role(Role::Neck).or(role(Role::Head))) {
        let mut j = top;
        loop {
            spine.push((j, at(j)));
            if j == hips {
                break;
            }
            match bvh.joint(j).parent {
                Some(p) => j = p,
                None => break,
            }
        }
        spine.reverse();
    }
    let head = role(Role::Head);
    let blend = BLEND_FRACTION * stature_m;

    let region_of = |p: Vec3, part: Part| -> Region {
        match part {
            Part::LeftArm => on_chain(p, &arms[0]),
            Part::RightArm => on_chain(p, &arms[1]),
            Part::LeftLeg => on_chain(p, &legs[0]),
            Part::RightLeg => on_chain(p, &legs[1]),
            Part::Head => {
                let neck = role(Role::Neck);
                match (head, neck) {
                    (Some(h), Some(n)) if p.y < at(h).y => Region { joint: n, across: Some((h, at(h).y - p.y)) },
                    (Some(h), n) => Region { joint: h, across: n.map(|n| (n, p.y - at(h).y)) },
                    _ => Region { joint: JointId(0), across: None },
                }
            }
            Part::Torso => {
                // The band between the highest spine joint at or below the vertex and the
                // next one up; the nearer of its two boundaries is the one shared.
                let k = spine.iter().rposition(|(_, q)| q.y <= p.y).unwrap_or(0);
                let joint = spine.get(k).map_or(JointId(0), |s| s.0);
                let lower = k.checked_sub(1).and_then(|i| spine.get(i)).map(|below| (below.0, p.y - spine[k].1.y));
                let upper = spine.get(k + 1).map(|above| (above.0, above.1.y - p.y));
                let across = match (lower, upper) {
                    (Some(l), Some(u)) => Some(if l.1 < u.1 { l } else { u }),
                    (l, u) => l.or(u),
                };
                Region { joint, across }
            }
        }
    };

    let mut weights = SkinWeights::default();
    let mut body_vertices: Vec<(Vec3, [u16; 4], [f32; 4])> = Vec::new();
    for (p, part) in positions.iter().zip(parts) {
        let (j, w) = match part {
            Some(part) => {
                let r = region_of(*p, *part);
                let pair = match r.across {
                    Some((other, d)) if d < blend && other != r.joint => {
                        let (a, b) = (r.joint.0.max(other.0), r.joint.0.min(other.0));
                        ([a, b, 0, 0], [0.5, 0.5, 0.0, 0.0])
                    }
                    _ => ([r.joint.0, 0, 0, 0], [1.0, 0.0, 0.0, 0.0]),
                };
                *weights.regions.entry(bvh.joint(r.joint).name.clone()).or_insert(0) += 1;
                body_vertices.push((*p, pair.0, pair.1));
                pair
            }
            None => ([0; 4], [0.0; 4]),
        };
        weights.joints.push(j);
        weights.weights.push(w);
    }
    // Everything else takes the weights of the nearest body vertex, found on a grid.
    let cell = 0.02 * stature_m.max(0.1);
    let key = |p: Vec3| ((p.x / cell).floor() as i32, (p.y / cell).floor() as i32, (p.z / cell).floor() as i32);
    let mut grid: HashMap<(i32, i32, i32), Vec<usize>> = HashMap::new();
    for (i, (p, _, _)) in body_vertices.iter().enumerate() {
        grid.entry(key(*p)).or_default().push(i);
    }
    for (i, part) in parts.iter().enumerate() {
        if part.is_some() || body_vertices.is_empty() {
            continue;
        }
        let p = positions[i];
        let (cx, cy, cz) = key(p);
        let mut best: Option<(f32, usize)> = None;
        for ring in 0i32..64 {
            for dx in -ring..=ring {
                for dy in -ring..=ring {
                    for dz in -ring..=ring {
                        if dx.abs().max(dy.abs()).max(dz.abs()) != ring {
                            continue;
                        }
                        for &k in grid.get(&(cx + dx, cy + dy, cz + dz)).map_or(&[][..], Vec::as_slice) {
                            let d = body_vertices[k].0.distance_squared(p);
                            if best.is_none_or(|b| d < b.0) {
                                best = Some((d, k));
                            }
                        }
                    }
                }
            }
            // A ring further out cannot hold anything nearer than the found one's distance.
            if best.is_some_and(|(d, _)| d.sqrt() < ring as f32 * cell) {
                break;
            }
        }
        let k = best.map_or(0, |b| b.1);
        weights.joints[i] = body_vertices[k].1;
        weights.weights[i] = body_vertices[k].2;
        *weights.regions.entry("(attached pieces)".into()).or_insert(0) += 1;
    }
    weights
}
