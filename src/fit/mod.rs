//! Skeleton coincidence (DESIGN §3, the paper's §1.2 and Fig. 6-8): the BVH's drive
//! skeleton, brought into scene space, its bones scaled to the body's lengths and turned onto
//! the body's bones, walking from the root down.
//!
//! Takes a `Bvh` (file units and axes) and the measured body joints (scene space); returns
//! a `Fit`: per joint the scaled offset and bind rotation whose forward kinematics puts the
//! drive joints on the body joints, the axis change from the BVH to the scene, and a report.

use std::collections::BTreeMap;

use glam::{Mat3, Quat, Vec3};
use serde::Serialize;

use crate::bvh::analyze::{self, PositionReading};
use crate::bvh::pose::{self, Transform};
use crate::bvh::{Bvh, JointId};
use crate::space::SignedAxis;

pub mod map;

pub use map::{Mapping, Role};

/// One bone's line in the coincidence report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoneReport {
    /// The BVH joint at the bone's end.
    pub joint: String,
    /// Its role, when it has one.
    pub role: Option<Role>,
    /// Length of the drive bone (parent to joint) in the BVH, metres after the BVH's own
    /// scale.
    pub drive_length_m: f32,
    /// Length of the bone after length coincidence, metres.
    pub body_length_m: f32,
    /// The angle pose coincidence turned the parent's bones by, degrees.
    pub turned_deg: f32,
    /// Distance from the body joint after coincidence, metres (roles only).
    pub residual_m: Option<f32>,
}

/// The coincided skeleton: the bind pose of the drive skeleton, in scene space.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// `scene_from_bvh`: the rotation that takes the BVH's axes to the scene's.
    pub scene_from_bvh: Quat,
    /// Per joint, the scale applied to its OFFSET and position channels (length coincidence).
    pub scale: Vec<f32>,
    /// Per joint, its bind translation in its parent's frame: `scale * scene_from_bvh * OFFSET`.
    pub offset: Vec<Vec3>,
    /// Per joint, its bind rotation in its parent's frame (`B_j`).
    pub bind_rotation: Vec<Quat>,
    /// Per joint, `world_from_joint` in the bind pose.
    pub bind_world: Vec<Transform>,
    /// How the root's translation channels become scene translations: scale, then shift.
    pub root_scale: f32,
    /// Added to the scaled root translation (recentres the first frame and sets the floor).
    pub root_shift: Vec3,
    /// How position channels are read.
    pub reading: PositionReading,
    /// The role mapping.
    pub mapping: Mapping,
    /// A line per joint.
    pub bones: Vec<BoneReport>,
}

/// The rotation taking `from` to `to` (unit or not) by the shortest arc.
fn arc(from: Vec3, to: Vec3) -> Quat {
    if from.length_squared() < 1e-20 || to.length_squared() < 1e-20 {
        return Quat::IDENTITY;
    }
    Quat::from_rotation_arc(from.normalize(), to.normalize())
}

/// The rotation that takes `a1` onto `b1` exactly and turns `a2` as close to `b2` as a twist
/// about `b1` allows: the best fit for a joint with a main child and a side-to-side pair.
fn arc_with_twist(a1: Vec3, b1: Vec3, a2: Vec3, b2: Vec3) -> Quat {
    let first = arc(a1, b1);
    let axis = b1.normalize_or_zero();
    let project = |v: Vec3| v - axis * v.dot(axis);
    let (p, q) = (project(first * a2), project(b2));
    if p.length_squared() < 1e-12 || q.length_squared() < 1e-12 {
        return first;
    }
    let angle = p.cross(q).dot(axis).atan2(p.dot(q));
    Quat::from_axis_angle(axis, angle) * first
}

/// Coincides the drive skeleton with the body.
///
/// # Errors
/// A sentence naming what was missing (a role without a body joint).
pub fn fit(bvh: &Bvh, mapping: Mapping, body: &BTreeMap<&str, Vec3>) -> Result<Fit, String> {
    let reading = analyze::position_reading(bvh).reading;
    let (rest_joints, _) = analyze::rest_points(bvh);
    let (up, _) = analyze::up_axis(bvh);
    let n = bvh.joints.len();
    let role_joint = |r: Role| mapping.get(r).ok_or_else(|| format!("no joint plays {}", r.body_joint()));
    let body_at =
        |r: Role| body.get(r.body_joint()).copied().ok_or_else(|| format!("the body has no {}", r.body_joint()));

    // Axes: the BVH's up becomes +Y, its left (right hip to left hip) +X.
    let lhip = rest_joints[role_joint(Role::LeftUpperLeg)?.index()];
    let rhip = rest_joints[role_joint(Role::RightUpperLeg)?.index()];
    let side = lhip - rhip;
    let left = SignedAxis::nearest(side - up.unit() * up.unit().dot(side))
        .ok_or("expected the left and right legs apart in the BVH's rest pose, found them together")?;
    if left.axis == up.axis {
        return Err("expected the BVH's legs side by side, found them one above the other".into());
    }
    let (x, y) = (left.unit(), up.unit());
    let z = x.cross(y);
    let scene_from_bvh = Quat::from_mat3(&Mat3::from_cols(x, y, z).transpose());
    let rest: Vec<Vec3> = rest_joints.iter().map(|p| scene_from_bvh * *p).collect();

    // Length coincidence: every joint between two role joints scales by the ratio of the
    // body's distance to the BVH's; joints below the last role keep their chain's scale.
    let overall = {
        let bvh_height = analyze::rest_height(bvh, up);
        let body_height = body.get("headTop").map_or(1.7, |p| p.y);
        if bvh_height > 0.0 {
            body_height / bvh_height
        } else {
            1.0
        }
    };
    let role_of: Vec<Option<Role>> = (0..n).map(|i| mapping.role_of(JointId(i as u16))).collect();
    let nearest_role_above = |mut j: JointId| -> Option<JointId> {
        while let Some(p) = bvh.joint(j).parent {
            if role_of[p.index()].is_some() {
                return Some(p);
            }
            j = p;
        }
        None
    };
    let mut scale = vec![overall; n];
    for (i, role) in role_of.iter().enumerate() {
        let (Some(role), Some(above)) = (role, nearest_role_above(JointId(i as u16))) else { continue };
        let (Some(above_role), Ok(to)) = (role_of[above.index()], body_at(*role)) else { continue };
        let Ok(from) = body_at(above_role) else { continue };
        let drive = rest[i].distance(rest[above.index()]);
        if drive > 1e-9 {
            let k = from.distance(to) / drive;
            let mut j = JointId(i as u16);
            while j != above {
                scale[j.index()] = k;
                j = bvh.joint(j).parent.unwrap_or(above);
            }
        }
    }
    // Below a role with no role beneath (fingers, toe ends, the head's children) and along
    // the spine above a branch: the parent's scale.
    // Whether a joint has a role joint below it, in one pass from the leaves up (children
    // come after their parents).
    let mut role_below = vec![false; n];
    for i in (0..n).rev() {
        if let Some(p) = bvh.joints[i].parent {
            role_below[p.index()] |= role_below[i] || role_of[i].is_some();
        }
    }
    for i in 0..n {
        if role_of[i].is_none() && !role_below[i] {
            if let Some(p) = bvh.joints[i].parent {
                scale[i] = scale[p.index()];
            }
        }
    }
    let offset: Vec<Vec3> =
        bvh.joints.iter().zip(&scale).map(|(joint, k)| *k * (scene_from_bvh * joint.offset)).collect();

    // The role targets below each joint: per child, the nearest role joint in its subtree,
    // the neck or head first (the spine leads, the arms hang off it).
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, joint) in bvh.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            children[p.index()].push(i);
        }
    }
    let target_below = |c: usize| -> Option<usize> {
        let mut best: Option<(u8, usize, usize)> = None;
        let mut stack = vec![(c, 0usize)];
        while let Some((k, depth)) = stack.pop() {
            if let Some(role) = role_of[k] {
                let rank = u8::from(!matches!(role, Role::Neck | Role::Head));
                if best.is_none_or(|b| (rank, depth) < (b.0, b.1)) {
                    best = Some((rank, depth, k));
                }
                continue;
            }
            stack.extend(children[k].iter().map(|&g| (g, depth + 1)));
        }
        best.map(|b| b.2)
    };

    // Pose coincidence, from the root down.
    let hips = role_joint(Role::Hips)?;
    let mut world: Vec<Transform> = vec![Transform::IDENTITY; n];
    let mut bind_rotation = vec![Quat::IDENTITY; n];
    let mut turned = vec![0.0f32; n];
    for i in 0..n {
        let parent = bvh.joints[i].parent.map(|p| world[p.index()]);
        let position = match parent {
            Some(p) => p.translation + p.rotation * offset[i],
            None => {
                // The root sits where the hips go, less the path from it down to the hips.
                let mut path = Vec3::ZERO;
                let mut j = hips;
                while let Some(p) = bvh.joint(j).parent {
                    path += offset[j.index()];
                    j = p;
                }
                body_at(Role::Hips)? - if j.index() == i { path } else { Vec3::ZERO }
            }
        };
        let parent_rotation = parent.map_or(Quat::IDENTITY, |p| p.rotation);
        // Directions from this joint to each child's target: in the rest pose (scaled), and on
        // the body.
        let mut pairs: Vec<(Vec3, Vec3, Role)> = Vec::new();
        for &c in &children[i] {
            let Some(t) = target_below(c) else { continue };
            let Some(role) = role_of[t] else { continue };
            let Ok(goal) = body_at(role) else { continue };
            let mut rest_vector = Vec3::ZERO;
            let mut k = t;
            while k != i {
                rest_vector += offset[k];
                k = bvh.joints[k].parent.map_or(i, JointId::index);
            }
            pairs.push((parent_rotation * rest_vector, goal - position, role));
        }
        let correction = match pairs.as_slice() {
            [] => Quat::IDENTITY,
            [(a, b, _)] => arc(*a, *b),
            many => {
                // Type I joints: the spine (or the first target) leads; a left-right pair fixes
                // the twist.
                let main = many.iter().find(|p| matches!(p.2, Role::Neck | Role::Head)).unwrap_or(&many[0]);
                let lefts: Vec<&(Vec3, Vec3, Role)> = many.iter().filter(|p| p.2.is_left()).collect();
                let rights: Vec<&(Vec3, Vec3, Role)> = many.iter().filter(|p| p.2.is_right()).collect();
                match (lefts.first(), rights.first()) {
                    (Some(l), Some(r)) => arc_with_twist(main.0, main.1, l.0 - r.0, l.1 - r.1),
                    _ => arc(main.0, main.1),
                }
            }
        };
        turned[i] = correction.angle_between(Quat::IDENTITY).to_degrees();
        let rotation = (correction * parent_rotation).normalize();
        bind_rotation[i] = (parent_rotation.inverse() * rotation).normalize();
        world[i] = Transform { translation: position, rotation };
    }

    // Root motion: scaled like the legs, recentred on the first frame, with the lowest joint
    // of the first frame on the body's lowest joint height.
    let root = bvh.roots().next().ok_or("the BVH has no root")?;
    // Hip to ankle, vertically: the legs' own scale, so a planted foot stays planted.
    let root_scale = {
        let ankles = [Role::LeftFoot, Role::RightFoot];
        let mut body_leg = 0.0;
        let mut bvh_leg = 0.0;
        for foot in ankles {
            body_leg += body_at(Role::Hips)?.y - body_at(foot)?.y;
            bvh_leg += rest[hips.index()].y - rest[role_joint(foot)?.index()].y;
        }
        if bvh_leg > 1e-9 && body_leg > 0.0 {
            body_leg / bvh_leg
        } else {
            overall
        }
    };
    let root_shift = match bvh.motion.frame(0) {
        Some(frame) => {
            let mut first = Vec::new();
            pose::world_transforms(bvh, Some(frame), reading, &mut first);
            let lowest = first.iter().map(|t| (scene_from_bvh * t.translation).y).fold(f32::INFINITY, f32::min);
            let root_first =
                scene_from_bvh * pose::local_translation(bvh.joint(root), root_values(bvh, root, frame), reading);
            let body_lowest = body.values().map(|p| p.y).fold(f32::INFINITY, f32::min);
            let root_height_above_lowest = root_first.y - lowest;
            Vec3::new(
                -root_scale * root_first.x,
                body_lowest + root_scale * root_height_above_lowest - root_scale * root_first.y,
                -root_scale * root_first.z,
            )
        }
        None => Vec3::ZERO,
    };

    let bones = (0..n)
        .map(|i| {
            let role = role_of[i];
            let drive = bvh.joints[i].offset.length() * overall;
            BoneReport {
                joint: bvh.joints[i].name.clone(),
                role,
                drive_length_m: drive,
                body_length_m: offset[i].length(),
                turned_deg: bvh.joints[i].parent.map_or(turned[i], |p| turned[p.index()]),
                residual_m: role.and_then(|r| body_at(r).ok()).map(|b| b.distance(world[i].translation)),
            }
        })
        .collect();
    Ok(Fit {
        scene_from_bvh,
        scale,
        offset,
        bind_rotation,
        bind_world: world,
        root_scale,
        root_shift,
        reading,
        mapping,
        bones,
    })
}

fn root_values<'a>(bvh: &Bvh, root: JointId, frame: &'a [f32]) -> &'a [f32] {
    let j = bvh.joint(root);
    frame.get(j.first_channel..j.first_channel + j.channels.len()).unwrap_or(&[])
}

impl Fit {
    /// The root's scene translation for its local (file) translation.
    pub fn root_translation(&self, local_file: Vec3) -> Vec3 {
        self.root_scale * (self.scene_from_bvh * local_file) + self.root_shift
    }
}
