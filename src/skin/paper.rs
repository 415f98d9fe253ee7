//! The paper's weights (§1.3, Fig. 9): the skin split into regions bounded by planes at the
//! joints, each vertex on one joint, or shared equally (`w = 1/n`) by the two joints of a
//! boundary it lies within [`BLEND_FRACTION`] of stature of.

use glam::Vec3;

use super::chains::Chains;
use super::Influences;
use crate::body::measure::Part;
use crate::bvh::JointId;

/// Half-width of the band around a region boundary where both regions' joints share a
/// vertex, as a fraction of stature (2%: about 3.5 cm on an adult).
pub const BLEND_FRACTION: f32 = 0.02;

/// Where a vertex belongs: its joint, and the joint across the nearest boundary with the
/// distance to that boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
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

/// The head's region: the neck below the head joint, the head above it.
fn on_head(p: Vec3, chains: &Chains) -> Region {
    match (chains.head, chains.neck) {
        (Some(h), Some(n)) if p.y < h.1.y => Region { joint: n.0, across: Some((h.0, h.1.y - p.y)) },
        (Some(h), n) => Region { joint: h.0, across: n.map(|n| (n.0, p.y - h.1.y)) },
        _ => Region { joint: JointId(0), across: None },
    }
}

/// The torso's region: the band between the highest spine joint at or below the vertex and
/// the next one up; the nearer of its two boundaries is the one shared.
fn on_spine(p: Vec3, spine: &[(JointId, Vec3)]) -> Region {
    let k = spine.iter().rposition(|(_, q)| q.y <= p.y).unwrap_or(0);
    let joint = spine.get(k).map_or(JointId(0), |s| s.0);
    let base_y = spine.get(k).map_or(0.0, |s| s.1.y);
    let lower = k.checked_sub(1).and_then(|i| spine.get(i)).map(|below| (below.0, p.y - base_y));
    let upper = spine.get(k + 1).map(|above| (above.0, above.1.y - p.y));
    let across = match (lower, upper) {
        (Some(l), Some(u)) => Some(if l.1 < u.1 { l } else { u }),
        (l, u) => l.or(u),
    };
    Region { joint, across }
}

fn region_of(p: Vec3, part: Part, chains: &Chains) -> Region {
    match part {
        Part::LeftArm => on_chain(p, &chains.arms[0]),
        Part::RightArm => on_chain(p, &chains.arms[1]),
        Part::LeftLeg => on_chain(p, &chains.legs[0]),
        Part::RightLeg => on_chain(p, &chains.legs[1]),
        Part::Head => on_head(p, chains),
        Part::Torso => on_spine(p, &chains.spine),
    }
}

/// The region's joint alone, or both joints of the boundary in equal shares within the band.
fn shares(region: Region, blend_m: f32) -> Influences {
    match region.across {
        Some((other, d)) if d < blend_m && other != region.joint => Influences::halves(region.joint.0, other.0),
        _ => Influences::single(region.joint.0),
    }
}

/// Weights the vertices with a part; the others are left [`Influences::NONE`] for transfer.
pub fn weigh(chains: &Chains, positions: &[Vec3], parts: &[Option<Part>], stature_m: f32) -> Vec<Influences> {
    let blend_m = BLEND_FRACTION * stature_m;
    positions
        .iter()
        .zip(parts)
        .map(|(p, part)| part.map_or(Influences::NONE, |part| shares(region_of(*p, part, chains), blend_m)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight arm along +x: shoulder at 0, elbow at 0.3, wrist at 0.55, tip past it.
    fn arm() -> Vec<(JointId, Vec3)> {
        vec![
            (JointId(1), Vec3::ZERO),
            (JointId(2), Vec3::new(0.3, 0.0, 0.0)),
            (JointId(3), Vec3::new(0.55, 0.0, 0.0)),
            (JointId(3), Vec3::new(0.7, 0.0, 0.0)),
        ]
    }

    #[test]
    fn a_limb_vertex_is_rigid_inside_its_region_and_halved_at_a_boundary() {
        let blend = 0.035;
        let mid_upper = shares(on_chain(Vec3::new(0.15, 0.05, 0.0), &arm()), blend);
        assert_eq!(mid_upper, Influences::single(1));
        let at_elbow = shares(on_chain(Vec3::new(0.31, 0.05, 0.0), &arm()), blend);
        assert_eq!(at_elbow, Influences::halves(2, 1));
        assert_eq!(at_elbow.joints(), [2, 1, 0, 0]);
        let hand = shares(on_chain(Vec3::new(0.65, 0.0, 0.0), &arm()), blend);
        assert_eq!(hand, Influences::single(3));
        for inf in [mid_upper, at_elbow, hand] {
            assert!(inf.holds());
        }
    }

    #[test]
    fn a_torso_vertex_shares_with_the_nearer_spine_joint() {
        let spine = vec![(JointId(0), Vec3::new(0.0, 1.0, 0.0)), (JointId(4), Vec3::new(0.0, 1.3, 0.0))];
        let r = on_spine(Vec3::new(0.1, 1.35, 0.0), &spine);
        assert_eq!(r.joint, JointId(4));
        let r = on_spine(Vec3::new(0.1, 1.1, 0.0), &spine);
        assert_eq!(r.joint, JointId(0));
        assert_eq!(r.across.map(|a| a.0), Some(JointId(4)));
    }
}
