//! The limb chains of the coincided skeleton, built once for every weighting method: each
//! arm and leg from its root joint out, with a point past the last joint so that its region
//! has an end, the spine from the hips up, and the neck and head.

use glam::Vec3;

use crate::bvh::{Bvh, JointId};
use crate::fit::{Fit, Role};

/// A chain: joints in order with their bind-pose positions (scene space).
pub type Chain = Vec<(JointId, Vec3)>;

/// How far past its last joint a limb chain ends, as a fraction of its last bone.
const TIP_FRACTION: f32 = 0.6;

/// The chains of a fitted skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct Chains {
    /// Left arm, right arm: clavicle, shoulder, elbow, wrist, and a point past the wrist
    /// (under the wrist's id).
    pub arms: [Chain; 2],
    /// Left leg, right leg: hip, knee, ankle, ball, and a point past the ball.
    pub legs: [Chain; 2],
    /// The joints from the hips up to the neck (or the head), in order.
    pub spine: Chain,
    /// The neck joint, when the BVH has one.
    pub neck: Option<(JointId, Vec3)>,
    /// The head joint, when the BVH has one.
    pub head: Option<(JointId, Vec3)>,
}

impl Chains {
    /// The chains of `fit`'s bind pose.
    pub fn new(bvh: &Bvh, fit: &Fit) -> Chains {
        let at = |id: JointId| fit.bind_world[id.index()].translation;
        let role = |r: Role| fit.mapping.get(r).map(|j| (j, at(j)));
        let limb = |roles: [Role; 4]| -> Chain {
            let mut chain: Chain = roles.iter().filter_map(|r| role(*r)).collect();
            if let [.., a, b] = chain.as_slice() {
                let end = b.1 + (b.1 - a.1) * TIP_FRACTION;
                chain.push((b.0, end));
            }
            chain
        };
        let arms = [
            limb([Role::LeftShoulder, Role::LeftUpperArm, Role::LeftLowerArm, Role::LeftHand]),
            limb([Role::RightShoulder, Role::RightUpperArm, Role::RightLowerArm, Role::RightHand]),
        ];
        let legs = [
            limb([Role::LeftUpperLeg, Role::LeftLowerLeg, Role::LeftFoot, Role::LeftToes]),
            limb([Role::RightUpperLeg, Role::RightLowerLeg, Role::RightFoot, Role::RightToes]),
        ];
        let mut spine: Chain = Vec::new();
        if let (Some(hips), Some(top)) =
            (fit.mapping.get(Role::Hips), fit.mapping.get(Role::Neck).or(fit.mapping.get(Role::Head)))
        {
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
        Chains { arms, legs, spine, neck: role(Role::Neck), head: role(Role::Head) }
    }
}
