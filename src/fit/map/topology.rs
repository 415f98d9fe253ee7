//! Roles from the tree's shape, for BVH files whose names no convention knows.

use super::Role;
use crate::bvh::{Bvh, JointId};

/// Roles from the tree's shape, for names no convention knows: from the root, the first
/// branching joint with two chains going down is the hips; the chains down are the legs,
/// the chain up is the spine, which branches again where two chains leave sideways (the
/// arms) and one goes on up (neck and head). Left is the side the BVH's left would be on if
/// it faces where its feet point.
// One walk down the tree with closures over its child lists; split, each piece would take
// the same half-dozen arguments.
pub(super) fn by_topology(bvh: &Bvh) -> Vec<(Role, JointId)> {
    use crate::bvh::analyze;
    let (rest, sites) = analyze::rest_points(bvh);
    let up = analyze::up_axis(bvh).0.unit();
    let children: Vec<Vec<usize>> =
        bvh.children().into_iter().map(|c| c.into_iter().map(JointId::index).collect()).collect();
    // The farthest point of a subtree (joints and End Sites) along `dir`.
    let extreme = |root: usize, dir: glam::Vec3| -> glam::Vec3 {
        let mut best = rest[root];
        let mut stack = vec![root];
        while let Some(k) = stack.pop() {
            if rest[k].dot(dir) > best.dot(dir) {
                best = rest[k];
            }
            for (s, site) in bvh.end_sites.iter().enumerate() {
                if site.parent.index() == k && sites[s].dot(dir) > best.dot(dir) {
                    best = sites[s];
                }
            }
            stack.extend(&children[k]);
        }
        best
    };
    // The chain from `start` along the child whose subtree reaches farthest along `dir`,
    // skipping joints that sit on their parent.
    let chain = |start: usize, dir: glam::Vec3| -> Vec<usize> {
        let mut out = Vec::new();
        let mut k = start;
        loop {
            if bvh.joints[k].offset.length() > 1e-6 || out.is_empty() && bvh.joints[k].parent.is_none() {
                out.push(k);
            }
            let Some(&next) =
                children[k].iter().max_by(|a, b| extreme(**a, dir).dot(dir).total_cmp(&extreme(**b, dir).dot(dir)))
            else {
                return out;
            };
            k = next;
        }
    };
    let Some(root) = bvh.roots().next().map(JointId::index) else { return Vec::new() };
    let mut hips = root;
    while children[hips].len() == 1 {
        hips = children[hips][0];
    }
    let below = |c: usize| extreme(c, -up).dot(up) < rest[hips].dot(up);
    let downs: Vec<usize> = children[hips].iter().copied().filter(|&c| below(c)).collect();
    let Some(&spine_start) = children[hips].iter().find(|&&c| !below(c)) else { return Vec::new() };
    if downs.len() != 2 {
        return Vec::new();
    }
    let legs: Vec<Vec<usize>> = downs.iter().map(|&c| chain(c, -up)).collect();
    // Front: where the feet reach past the ankles; left = up x front.
    let toe_reach = |leg: &Vec<usize>| -> glam::Vec3 {
        let ankle = leg.get(2).or(leg.last()).map_or(glam::Vec3::ZERO, |&a| rest[a]);
        let tip = leg.last().map_or(ankle, |&l| extreme(l, -up));
        let d = tip - ankle;
        d - up * d.dot(up)
    };
    let front = (toe_reach(&legs[0]) + toe_reach(&legs[1])).normalize_or_zero();
    let left = up.cross(front);
    let (l, r) = if rest[downs[0]].dot(left) + extreme(downs[0], -up).dot(left)
        > rest[downs[1]].dot(left) + extreme(downs[1], -up).dot(left)
    {
        (&legs[0], &legs[1])
    } else {
        (&legs[1], &legs[0])
    };
    let mut out = vec![(Role::Hips, JointId(hips as u16))];
    for (leg, roles) in [
        (l, [Role::LeftUpperLeg, Role::LeftLowerLeg, Role::LeftFoot, Role::LeftToes]),
        (r, [Role::RightUpperLeg, Role::RightLowerLeg, Role::RightFoot, Role::RightToes]),
    ] {
        out.extend(leg.iter().zip(roles).map(|(&j, role)| (role, JointId(j as u16))));
    }
    // Up the spine to the joint where two chains leave sideways.
    let mut chest = spine_start;
    loop {
        let sideways = children[chest]
            .iter()
            .filter(|&&c| {
                let d = extreme(c, left) - rest[chest];
                let e = extreme(c, -left) - rest[chest];
                d.dot(left).abs().max(e.dot(left).abs()) > d.dot(up).abs().max(e.dot(up).abs())
            })
            .count();
        if sideways >= 2 || children[chest].is_empty() {
            break;
        }
        chest = *children[chest]
            .iter()
            .max_by(|a, b| extreme(**a, up).dot(up).total_cmp(&extreme(**b, up).dot(up)))
            .unwrap_or(&chest);
    }
    let side_of = |c: usize| (extreme(c, left) - rest[chest]).dot(left) + (extreme(c, -left) - rest[chest]).dot(left);
    let mut arms: Vec<usize> = children[chest].clone();
    arms.sort_by(|a, b| side_of(*b).total_cmp(&side_of(*a)));
    let neck = children[chest]
        .iter()
        .copied()
        .max_by(|a, b| (extreme(*a, up) - rest[chest]).dot(up).total_cmp(&(extreme(*b, up) - rest[chest]).dot(up)));
    if let (Some(&la), Some(&ra), Some(neck)) = (arms.first(), arms.last(), neck) {
        for (start, dir, roles) in [
            (la, left, [Role::LeftShoulder, Role::LeftUpperArm, Role::LeftLowerArm, Role::LeftHand]),
            (ra, -left, [Role::RightShoulder, Role::RightUpperArm, Role::RightLowerArm, Role::RightHand]),
        ] {
            let arm = chain(start, dir);
            // A first joint close to the spine is a clavicle.
            let span = arm.last().map_or(0.0, |&e| extreme(e, dir).distance(rest[chest]));
            let has_clavicle =
                arm.first().is_some_and(|&a| rest[a].distance(rest[chest]) < 0.3 * span) && arm.len() >= 4;
            let roles: &[Role] = if has_clavicle { &roles } else { &roles[1..] };
            out.extend(arm.iter().zip(roles).map(|(&j, role)| (*role, JointId(j as u16))));
        }
        let head_chain = chain(neck, up);
        if let Some(&n) = head_chain.first() {
            out.push((Role::Neck, JointId(n as u16)));
        }
        if let Some(&h) = head_chain.last() {
            out.push((Role::Head, JointId(h as u16)));
        }
    }
    out
}
