//! Skeleton coincidence (DESIGN §3, the paper's §1.2 and Fig. 6-8): the BVH's drive
//! skeleton, brought into scene space, its bones scaled to the body's lengths and turned onto
//! the body's bones, walking from the root down.
//!
//! Takes a `Bvh` (file units and axes) and the measured body joints (scene space); returns
//! a `Fit`: per joint the scaled offset and bind rotation whose forward kinematics puts the
//! drive joints on the body joints, the axis change from the BVH to the scene, and a report.

use glam::{Quat, Vec3};
use serde::Serialize;

use crate::body::joint::Skeleton;
use crate::bvh::analyze::{self, PositionReading};
use crate::bvh::pose::{self, Transform};
use crate::bvh::{Bvh, JointId};
use crate::error::Mismatch;
use crate::space::{AxisChange, SignedAxis};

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
    /// The change from the BVH's axes to the scene's.
    pub scene_from_bvh: AxisChange,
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

/// What every step of the coincidence reads: the BVH, its roles and the body.
struct Inputs<'a> {
    bvh: &'a Bvh,
    mapping: &'a Mapping,
    body: &'a Skeleton,
    /// Per BVH joint, the role it plays.
    role_of: Vec<Option<Role>>,
}

impl Inputs<'_> {
    fn joint(&self, role: Role) -> Result<JointId, Mismatch> {
        self.mapping.get(role).ok_or_else(|| Mismatch::new(format!("a BVH joint for {}", role.body_joint()), "none"))
    }

    fn body_at(&self, role: Role) -> Vec3 {
        self.body.get(role.body_joint())
    }
}

/// Coincides the drive skeleton with the body, in named steps: the axes, the bone lengths,
/// the pose (the bind pose), the root's motion, and the report.
///
/// # Errors
/// A [`Mismatch`] naming what was missing (a role without a joint) or what the BVH's rest
/// pose does not allow (legs together, or one above the other).
pub fn fit(bvh: &Bvh, mapping: Mapping, body: &Skeleton) -> Result<Fit, Mismatch> {
    let inputs = Inputs {
        bvh,
        mapping: &mapping,
        body,
        role_of: (0..bvh.joints.len()).map(|i| mapping.role_of(JointId(i as u16))).collect(),
    };
    let reading = analyze::position_reading(bvh).reading;
    let (rest_file, _) = analyze::rest_points(bvh);
    let (up, _) = analyze::up_axis(bvh);
    let scene_from_bvh = axes(&inputs, &rest_file, up)?;
    let rest: Vec<Vec3> = rest_file.iter().map(|p| scene_from_bvh.vector(*p)).collect();
    let overall = overall_scale(&inputs, up);
    let scale = lengths(&inputs, &rest, overall);
    let offset: Vec<Vec3> =
        bvh.joints.iter().zip(&scale).map(|(joint, k)| *k * scene_from_bvh.vector(joint.offset)).collect();
    let bind = pose(&inputs, &offset)?;
    let (root_scale, root_shift) = root_motion(&inputs, scene_from_bvh, &rest, reading, overall)?;
    let bones = report(&inputs, &offset, &bind, overall);
    Ok(Fit {
        scene_from_bvh,
        scale,
        offset,
        bind_rotation: bind.rotation,
        bind_world: bind.world,
        root_scale,
        root_shift,
        reading,
        mapping,
        bones,
    })
}

/// Axes: the BVH's up becomes +Y, its left (right hip to left hip) +X.
fn axes(inputs: &Inputs<'_>, rest_file: &[Vec3], up: SignedAxis) -> Result<AxisChange, Mismatch> {
    let lhip = rest_file[inputs.joint(Role::LeftUpperLeg)?.index()];
    let rhip = rest_file[inputs.joint(Role::RightUpperLeg)?.index()];
    let side = lhip - rhip;
    let left = SignedAxis::nearest(side - up.unit() * up.unit().dot(side))
        .ok_or(Mismatch::new("the left and right legs apart in the BVH's rest pose", "them together"))?;
    if left.axis == up.axis {
        return Err(Mismatch::new("the BVH's legs side by side", "them one above the other"));
    }
    Ok(AxisChange::from_up_left(up.unit(), left.unit()))
}

/// The body's height over the BVH's rest height: the scale of joints no role measures.
fn overall_scale(inputs: &Inputs<'_>, up: SignedAxis) -> f32 {
    let bvh_height = analyze::rest_height(inputs.bvh, up);
    let body_height = inputs.body.get(crate::body::joint::BodyJoint::HeadTop).y;
    if bvh_height > 0.0 {
        body_height / bvh_height
    } else {
        1.0
    }
}

/// Length coincidence: every joint between two role joints scales by the ratio of the
/// body's distance to the BVH's; joints below the last role keep their chain's scale.
fn lengths(inputs: &Inputs<'_>, rest: &[Vec3], overall: f32) -> Vec<f32> {
    let (bvh, role_of) = (inputs.bvh, &inputs.role_of);
    let n = bvh.joints.len();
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
        let Some(above_role) = role_of[above.index()] else { continue };
        let (from, to) = (inputs.body_at(above_role), inputs.body_at(*role));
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
    // the spine above a branch: the parent's scale. Whether a joint has a role joint below
    // it, in one pass from the leaves up (children come after their parents).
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
    scale
}

/// The bind pose: per joint its world transform, its rotation in its parent's frame, and
/// the angle the coincidence turned it by.
struct Bind {
    world: Vec<Transform>,
    rotation: Vec<Quat>,
    turned_deg: Vec<f32>,
}

/// Pose coincidence, from the root down: each joint turned so that its children's bones
/// point at the body's joints (type II: one child; type I: the spine leads, a left-right
/// pair fixes the twist).
///
/// A type II joint turns by the shortest arc from where its bone points in the frame of the
/// nearest type I joint above it (or the root), not in its parent's: the chain from the hips
/// to a foot, or from the chest to a hand, keeps the twist of the hips or the chest. A short
/// bone aimed across the chain's line (MakeHuman's pelvis bone, from the hips out to the
/// hip joint) would otherwise hand the spin it takes to every bone below it, and the motion,
/// which plays the BVH's own rotations, would spin the leg back by as much: feet turned in.
fn pose(inputs: &Inputs<'_>, offset: &[Vec3]) -> Result<Bind, Mismatch> {
    let (bvh, role_of) = (inputs.bvh, &inputs.role_of);
    let n = bvh.joints.len();
    let children = bvh.children();
    // The role target below a child: the nearest role joint in its subtree, the neck or
    // head first (the spine leads, the arms hang off it).
    let target_below = |c: JointId| -> Option<usize> {
        let mut best: Option<(u8, usize, usize)> = None;
        let mut stack = vec![(c.index(), 0usize)];
        while let Some((k, depth)) = stack.pop() {
            if let Some(role) = role_of[k] {
                let rank = u8::from(!matches!(role, Role::Neck | Role::Head));
                if best.is_none_or(|b| (rank, depth) < (b.0, b.1)) {
                    best = Some((rank, depth, k));
                }
                continue;
            }
            stack.extend(children[k].iter().map(|g| (g.index(), depth + 1)));
        }
        best.map(|b| b.2)
    };
    let hips = inputs.joint(Role::Hips)?;
    let mut bind =
        Bind { world: vec![Transform::IDENTITY; n], rotation: vec![Quat::IDENTITY; n], turned_deg: vec![0.0; n] };
    // Per joint, the world rotation its children's bones are turned from.
    let mut reference = vec![Quat::IDENTITY; n];
    for i in 0..n {
        let parent = bvh.joints[i].parent.map(|p| bind.world[p.index()]);
        let from = bvh.joints[i].parent.map_or(Quat::IDENTITY, |p| reference[p.index()]);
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
                inputs.body_at(Role::Hips) - if j.index() == i { path } else { Vec3::ZERO }
            }
        };
        let parent_rotation = parent.map_or(Quat::IDENTITY, |p| p.rotation);
        // Directions from this joint to each child's target: in the rest pose (scaled), and on
        // the body.
        let mut pairs: Vec<(Vec3, Vec3, Role)> = Vec::new();
        for &c in &children[i] {
            let Some(t) = target_below(c) else { continue };
            let Some(role) = role_of[t] else { continue };
            let goal = inputs.body_at(role);
            let mut rest_vector = Vec3::ZERO;
            let mut k = t;
            while k != i {
                rest_vector += offset[k];
                k = bvh.joints[k].parent.map_or(i, JointId::index);
            }
            pairs.push((from * rest_vector, goal - position, role));
        }
        let correction = match pairs.as_slice() {
            [] => Quat::IDENTITY,
            [(a, b, _)] => arc(*a, *b),
            many => {
                let main = many.iter().find(|p| matches!(p.2, Role::Neck | Role::Head)).unwrap_or(&many[0]);
                let lefts: Vec<&(Vec3, Vec3, Role)> = many.iter().filter(|p| p.2.is_left()).collect();
                let rights: Vec<&(Vec3, Vec3, Role)> = many.iter().filter(|p| p.2.is_right()).collect();
                match (lefts.first(), rights.first()) {
                    (Some(l), Some(r)) => arc_with_twist(main.0, main.1, l.0 - r.0, l.1 - r.1),
                    _ => arc(main.0, main.1),
                }
            }
        };
        let rotation = if pairs.is_empty() { parent_rotation } else { (correction * from).normalize() };
        reference[i] = match (bvh.joints[i].parent, pairs.len()) {
            (Some(p), 0 | 1) => reference[p.index()],
            _ => rotation,
        };
        bind.turned_deg[i] = rotation.angle_between(parent_rotation).to_degrees();
        bind.rotation[i] = (parent_rotation.inverse() * rotation).normalize();
        bind.world[i] = Transform { translation: position, rotation };
    }
    Ok(bind)
}

/// Root motion: scaled like the legs (hip to ankle, vertically, so a planted foot stays
/// planted), recentred on the first frame, with the lowest joint of the first frame on the
/// body's lowest joint height. Returns the scale and the shift.
fn root_motion(
    inputs: &Inputs<'_>,
    scene_from_bvh: AxisChange,
    rest: &[Vec3],
    reading: PositionReading,
    overall: f32,
) -> Result<(f32, Vec3), Mismatch> {
    let bvh = inputs.bvh;
    let root = bvh.roots().next().ok_or(Mismatch::new("a ROOT in the BVH", "none"))?;
    let hips = inputs.joint(Role::Hips)?;
    let mut body_leg = 0.0;
    let mut bvh_leg = 0.0;
    for foot in [Role::LeftFoot, Role::RightFoot] {
        body_leg += inputs.body_at(Role::Hips).y - inputs.body_at(foot).y;
        bvh_leg += rest[hips.index()].y - rest[inputs.joint(foot)?.index()].y;
    }
    let root_scale = if bvh_leg > 1e-9 && body_leg > 0.0 { body_leg / bvh_leg } else { overall };
    let Some(frame) = bvh.motion.frame(0) else { return Ok((root_scale, Vec3::ZERO)) };
    let mut first = Vec::new();
    pose::world_transforms(bvh, Some(frame), reading, &mut first);
    let lowest = first.iter().map(|t| scene_from_bvh.vector(t.translation).y).fold(f32::INFINITY, f32::min);
    let root_joint = bvh.joint(root);
    let root_first = scene_from_bvh.vector(pose::local_translation(root_joint, root_joint.values(frame), reading));
    let root_height_above_lowest = root_first.y - lowest;
    let shift = Vec3::new(
        -root_scale * root_first.x,
        inputs.body.lowest_y() + root_scale * root_height_above_lowest - root_scale * root_first.y,
        -root_scale * root_first.z,
    );
    Ok((root_scale, shift))
}

/// A line per joint: drive and body lengths, the angle turned, the residual.
fn report(inputs: &Inputs<'_>, offset: &[Vec3], bind: &Bind, overall: f32) -> Vec<BoneReport> {
    let joints = &inputs.bvh.joints;
    (0..joints.len())
        .map(|i| {
            let role = inputs.role_of[i];
            BoneReport {
                joint: joints[i].name.clone(),
                role,
                drive_length_m: joints[i].offset.length() * overall,
                body_length_m: offset[i].length(),
                turned_deg: joints[i].parent.map_or(bind.turned_deg[i], |p| bind.turned_deg[p.index()]),
                residual_m: role.map(|r| inputs.body_at(r).distance(bind.world[i].translation)),
            }
        })
        .collect()
}

impl Fit {
    /// The root's scene translation for its local (file) translation.
    pub fn root_translation(&self, local_file: Vec3) -> Vec3 {
        self.root_scale * self.scene_from_bvh.vector(local_file) + self.root_shift
    }
}
