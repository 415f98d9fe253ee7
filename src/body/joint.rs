//! The body skeleton's joints, named as the glTF VRM humanoid names them, and the skeleton
//! itself: one position per joint, in scene space.

use glam::Vec3;
use serde::Serialize;

/// Declares [`BodyJoint`], its list and its names from one table, so that the three cannot
/// drift apart.
macro_rules! body_joints {
    ($($variant:ident = $name:literal),* $(,)?) => {
        /// A joint of the measured body skeleton. Serialised with its VRM name
        /// (`leftUpperArm`).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
        pub enum BodyJoint {
            $(
                #[doc = concat!("`", $name, "`")]
                #[serde(rename = $name)]
                $variant,
            )*
        }

        impl BodyJoint {
            /// Every joint, parents before children.
            pub const ALL: [BodyJoint; [$($name),*].len()] = [$(BodyJoint::$variant),*];

            /// The VRM name, as the JSON reports write it: `leftUpperArm`.
            pub fn name(self) -> &'static str {
                match self {
                    $(BodyJoint::$variant => $name,)*
                }
            }
        }
    };
}

body_joints! {
    Hips = "hips",
    Spine = "spine",
    Chest = "chest",
    Neck = "neck",
    Head = "head",
    HeadTop = "headTop",
    LeftShoulder = "leftShoulder",
    LeftUpperArm = "leftUpperArm",
    LeftLowerArm = "leftLowerArm",
    LeftHand = "leftHand",
    LeftHandTip = "leftHandTip",
    RightShoulder = "rightShoulder",
    RightUpperArm = "rightUpperArm",
    RightLowerArm = "rightLowerArm",
    RightHand = "rightHand",
    RightHandTip = "rightHandTip",
    LeftUpperLeg = "leftUpperLeg",
    LeftLowerLeg = "leftLowerLeg",
    LeftFoot = "leftFoot",
    LeftToes = "leftToes",
    LeftToeTip = "leftToeTip",
    RightUpperLeg = "rightUpperLeg",
    RightLowerLeg = "rightLowerLeg",
    RightFoot = "rightFoot",
    RightToes = "rightToes",
    RightToeTip = "rightToeTip",
}

/// The body's sides: left is the body's own left, +X in scene space.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The body's left (+X).
    Left,
    /// The body's right (-X).
    Right,
}

impl Side {
    /// Both sides, left first.
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// +1 for the left (+X), -1 for the right.
    pub fn sign(self) -> f32 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

/// The joints of one arm, from the clavicle out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArmJoints {
    /// Clavicle base.
    pub shoulder: BodyJoint,
    /// Glenohumeral joint.
    pub upper_arm: BodyJoint,
    /// Elbow.
    pub lower_arm: BodyJoint,
    /// Wrist.
    pub hand: BodyJoint,
    /// Fingertip end.
    pub tip: BodyJoint,
}

/// The joints of one leg, from the hip down.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LegJoints {
    /// Hip joint.
    pub upper_leg: BodyJoint,
    /// Knee.
    pub lower_leg: BodyJoint,
    /// Ankle.
    pub foot: BodyJoint,
    /// Ball of the foot.
    pub toes: BodyJoint,
    /// Toe end.
    pub tip: BodyJoint,
}

impl BodyJoint {
    /// The index of this joint in [`BodyJoint::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The joint's parent in the body skeleton; `None` for the hips.
    pub fn parent(self) -> Option<BodyJoint> {
        use BodyJoint::*;
        Some(match self {
            Hips => return None,
            Spine | LeftUpperLeg | RightUpperLeg => Hips,
            Chest => Spine,
            Neck | LeftShoulder | RightShoulder => Chest,
            Head => Neck,
            HeadTop => Head,
            LeftUpperArm => LeftShoulder,
            LeftLowerArm => LeftUpperArm,
            LeftHand => LeftLowerArm,
            LeftHandTip => LeftHand,
            RightUpperArm => RightShoulder,
            RightLowerArm => RightUpperArm,
            RightHand => RightLowerArm,
            RightHandTip => RightHand,
            LeftLowerLeg => LeftUpperLeg,
            LeftFoot => LeftLowerLeg,
            LeftToes => LeftFoot,
            LeftToeTip => LeftToes,
            RightLowerLeg => RightUpperLeg,
            RightFoot => RightLowerLeg,
            RightToes => RightFoot,
            RightToeTip => RightToes,
        })
    }

    /// The joint with this VRM name.
    pub fn from_name(name: &str) -> Option<BodyJoint> {
        BodyJoint::ALL.into_iter().find(|j| j.name() == name)
    }

    /// The joints of one arm.
    pub fn arm(side: Side) -> ArmJoints {
        use BodyJoint::*;
        match side {
            Side::Left => ArmJoints {
                shoulder: LeftShoulder,
                upper_arm: LeftUpperArm,
                lower_arm: LeftLowerArm,
                hand: LeftHand,
                tip: LeftHandTip,
            },
            Side::Right => ArmJoints {
                shoulder: RightShoulder,
                upper_arm: RightUpperArm,
                lower_arm: RightLowerArm,
                hand: RightHand,
                tip: RightHandTip,
            },
        }
    }

    /// The joints of one leg.
    pub fn leg(side: Side) -> LegJoints {
        use BodyJoint::*;
        match side {
            Side::Left => LegJoints {
                upper_leg: LeftUpperLeg,
                lower_leg: LeftLowerLeg,
                foot: LeftFoot,
                toes: LeftToes,
                tip: LeftToeTip,
            },
            Side::Right => LegJoints {
                upper_leg: RightUpperLeg,
                lower_leg: RightLowerLeg,
                foot: RightFoot,
                toes: RightToes,
                tip: RightToeTip,
            },
        }
    }
}

impl std::fmt::Display for BodyJoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The body skeleton: every joint's position, scene space (metres, +Y up, facing +Z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Skeleton {
    positions: [Vec3; BodyJoint::ALL.len()],
}

impl Default for Skeleton {
    fn default() -> Self {
        Skeleton { positions: [Vec3::ZERO; BodyJoint::ALL.len()] }
    }
}

impl Skeleton {
    /// Where `joint` is.
    pub fn get(&self, joint: BodyJoint) -> Vec3 {
        self.positions[joint.index()]
    }

    /// Places `joint`.
    pub fn set(&mut self, joint: BodyJoint, at: Vec3) {
        self.positions[joint.index()] = at;
    }

    /// Every joint with its position, parents before children.
    pub fn iter(&self) -> impl Iterator<Item = (BodyJoint, Vec3)> + '_ {
        BodyJoint::ALL.into_iter().map(|j| (j, self.get(j)))
    }

    /// The height of the lowest joint.
    pub fn lowest_y(&self) -> f32 {
        self.positions.iter().map(|p| p.y).fold(f32::INFINITY, f32::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_parents_come_first() {
        for (i, j) in BodyJoint::ALL.into_iter().enumerate() {
            assert_eq!(j.index(), i);
            assert_eq!(BodyJoint::from_name(j.name()), Some(j));
            assert_eq!(serde_json::to_value(j).unwrap(), serde_json::json!(j.name()));
            if let Some(p) = j.parent() {
                assert!(p.index() < i, "{j}'s parent {p} comes after it");
            }
        }
        assert_eq!(BodyJoint::arm(Side::Right).upper_arm, BodyJoint::RightUpperArm);
        assert_eq!(BodyJoint::leg(Side::Left).toes, BodyJoint::LeftToes);
    }
}
