//! What the motion edits share (`--feet lock` in `motion::feet`, `--legs apart` in
//! `motion::apart`): the legs' joints, the motion as the body plays it, a need covered and
//! eased over nearby frames, and turns written back into the BVH's own channels.

use glam::{Mat4, Quat, Vec3};
use rayon::prelude::*;

use super::euler;
use crate::bvh::pose::Transform;
use crate::bvh::{Bvh, Channel, JointId};
use crate::error::Mismatch;
use crate::expect::Expected;
use crate::fit::{Fit, Role};

/// The joints of one leg.
#[derive(Debug, Clone, Copy)]
pub(super) struct Leg {
    pub(super) up: JointId,
    pub(super) lower: JointId,
    pub(super) foot: JointId,
    pub(super) toes: Option<JointId>,
}

/// The legs of a mapping, left then right.
pub(super) fn legs(bvh: &Bvh, fit: &Fit) -> Result<[Leg; 2], Mismatch> {
    let get = |role: Role| fit.mapping.get(role).ok_or_else(|| Mismatch::new(format!("a joint for {role:?}"), "none"));
    let leg = |up, lower, foot, toes| -> Result<Leg, Mismatch> {
        let leg = Leg { up: get(up)?, lower: get(lower)?, foot: get(foot)?, toes: fit.mapping.get(toes) };
        for j in [leg.up, leg.lower, leg.foot] {
            let joint = bvh.joint(j);
            if euler::order(&joint.channels).is_none() {
                let found: Vec<String> = joint.channels.iter().map(Channel::to_string).collect();
                return Err(Mismatch::new(
                    format!("three rotation channels on every leg joint for --feet lock (line {})", joint.line),
                    format!("{} with {}", joint.name, found.join(" ")),
                ));
            }
        }
        Ok(leg)
    };
    Ok([
        leg(Role::LeftUpperLeg, Role::LeftLowerLeg, Role::LeftFoot, Role::LeftToes)?,
        leg(Role::RightUpperLeg, Role::RightLowerLeg, Role::RightFoot, Role::RightToes)?,
    ])
}

/// The motion as the body plays it, per frame.
pub(super) struct Played {
    /// `model_from_joint` translation per joint, scene.
    pub(super) positions: Vec<Vec<Vec3>>,
    /// Skinning matrices per joint.
    pub(super) skinning: Vec<Vec<Mat4>>,
}

impl Played {
    pub(super) fn new(expected: &Expected<'_>) -> Played {
        let (positions, skinning) = (0..expected.frame_count())
            .into_par_iter()
            .map(|f| {
                let (pose, skinning) = expected.pose_and_skinning(f);
                (pose.iter().map(|m| m.w_axis.truncate()).collect::<Vec<Vec3>>(), skinning)
            })
            .unzip();
        Played { positions, skinning }
    }

    pub(super) fn track(&self, j: JointId) -> Vec<Vec3> {
        self.positions.iter().map(|p| p[j.index()]).collect()
    }
}

/// The largest need within `frames` either side, then its mean over the same window: a
/// change (the root's drop for `--feet lock`, a limb's turn for `--legs apart`) that covers
/// every need nearby and eases in and out.
pub(super) fn cover_and_ease(need: &[f32], frames: usize) -> Vec<f32> {
    let n = need.len();
    let window = |f: usize| f.saturating_sub(frames)..(f + frames + 1).min(n);
    let peak: Vec<f32> = (0..n).map(|f| need[window(f)].iter().copied().fold(0.0, f32::max)).collect();
    (0..n).map(|f| peak[window(f)].iter().sum::<f32>() / window(f).len() as f32).collect()
}

/// Writes into `frame` the local rotations that turn each joint with a `turns` entry by it on
/// top of the rotation it inherits, and give each joint with a `holds` entry its world
/// rotation as it was, turned by that entry (file axes; `world` is the frame's world
/// transforms before the edit). Every other joint keeps its local rotation.
pub(super) fn write_turns(
    bvh: &Bvh,
    world: &[Transform],
    turns: &[Option<Quat>],
    holds: &[Option<Quat>],
    frame: &mut [f32],
) {
    let mut new_world: Vec<Quat> = Vec::with_capacity(bvh.joints.len());
    for (j, joint) in bvh.joints.iter().enumerate() {
        let parent_old = joint.parent.map_or(Quat::IDENTITY, |p| world[p.index()].rotation);
        let parent_new = joint.parent.map_or(Quat::IDENTITY, |p| new_world[p.index()]);
        let local = parent_old.inverse() * world[j].rotation;
        let inherited = parent_new * local;
        let wanted = match (turns[j], holds[j]) {
            (Some(turn), _) => turn * inherited,
            (None, Some(hold)) => hold * world[j].rotation,
            (None, None) => inherited,
        };
        new_world.push(wanted);
        if wanted != inherited {
            let range = joint.first_channel..joint.first_channel + joint.channels.len();
            euler::set_rotation(joint, &mut frame[range], (parent_new.inverse() * wanted).normalize());
        }
    }
}
