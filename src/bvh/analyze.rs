//! What a BVH file does not declare, found from its data: how its position channels are
//! meant, its up axis and the standing height of its rest skeleton.

use glam::Vec3;
use serde::Serialize;

use super::pose::{end_site_positions, world_transforms};
use super::{Bvh, Channel, JointId};
use crate::space::SignedAxis;

/// How position channels combine with OFFSETs. Both readings occur in real files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PositionReading {
    /// Values are displacements added to the OFFSET (MakeHuman, three.js's BVHLoader). The
    /// default.
    Displacement,
    /// Values are the local translation and replace the OFFSET's components (Blender's
    /// importer reads every file this way).
    Absolute,
}

/// The reading chosen for a file and the evidence behind it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ReadingChoice {
    /// The reading used.
    pub reading: PositionReading,
    /// Non-root joints with position channels and a non-zero OFFSET whose first-frame values
    /// sit at their OFFSET (evidence for absolute).
    pub at_offset: usize,
    /// Such joints whose first-frame values sit near zero (evidence for displacement).
    pub near_zero: usize,
}

/// Decides the reading from the first frame. Only non-root joints with a non-zero OFFSET tell
/// the readings apart (roots usually have a zero OFFSET, and a root's first position is free).
/// A joint votes for absolute when its values are closer to its OFFSET than to zero; the
/// majority decides and a tie, or no evidence, means displacement.
pub fn position_reading(bvh: &Bvh) -> ReadingChoice {
    let mut choice = ReadingChoice { reading: PositionReading::Displacement, at_offset: 0, near_zero: 0 };
    let Some(frame) = bvh.motion.frame(0) else { return choice };
    for joint in bvh.joints.iter().filter(|j| !j.is_root() && j.has_position_channels()) {
        let mut to_offset = 0.0f32;
        let mut to_zero = 0.0f32;
        let mut offset_size = 0.0f32;
        for (k, channel) in joint.channels.iter().enumerate() {
            if let (Channel::Position(axis), Some(&v)) = (channel, frame.get(joint.first_channel + k)) {
                let o = axis.of(joint.offset);
                to_offset += (v - o).abs();
                to_zero += v.abs();
                offset_size += o.abs();
            }
        }
        if offset_size <= f32::EPSILON {
            continue;
        }
        if to_offset < to_zero {
            choice.at_offset += 1;
        } else {
            choice.near_zero += 1;
        }
    }
    if choice.at_offset > choice.near_zero {
        choice.reading = PositionReading::Absolute;
    }
    choice
}

/// Rest-pose (every channel zero) world positions of every joint and End Site.
pub fn rest_points(bvh: &Bvh) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut world = Vec::with_capacity(bvh.joints.len());
    world_transforms(bvh, None, PositionReading::Displacement, &mut world);
    let sites = end_site_positions(bvh, &world);
    (world.into_iter().map(|t| t.translation).collect(), sites)
}

/// How the up axis was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum UpEvidence {
    /// From the root to the joint named `head` (any case, any `prefix:`).
    HeadJoint,
    /// From the root towards the largest subtree under it (spine, arms and head outweigh one
    /// leg), for files with no joint named `head`.
    LargestSubtree,
    /// Nothing told: +y, the common case.
    Default,
}

/// Finds the file's up axis from the rest skeleton: the direction from the first ROOT to the
/// head, snapped to the nearest axis.
pub fn up_axis(bvh: &Bvh) -> (SignedAxis, UpEvidence) {
    let (joints, _) = rest_points(bvh);
    let Some(root) = bvh.roots().next() else { return (SignedAxis::POS_Y, UpEvidence::Default) };
    let root_pos = joints.get(root.index()).copied().unwrap_or(Vec3::ZERO);
    let head = bvh.joints.iter().position(|j| {
        let base = j.name.rsplit(':').next().unwrap_or(&j.name);
        base.eq_ignore_ascii_case("head")
    });
    if let Some(up) = head.and_then(|h| joints.get(h)).and_then(|&p| SignedAxis::nearest(p - root_pos)) {
        return (up, UpEvidence::HeadJoint);
    }
    if let Some(up) = largest_subtree_direction(bvh, root, &joints, root_pos).and_then(SignedAxis::nearest) {
        return (up, UpEvidence::LargestSubtree);
    }
    (SignedAxis::POS_Y, UpEvidence::Default)
}

fn largest_subtree_direction(bvh: &Bvh, root: JointId, joints: &[Vec3], root_pos: Vec3) -> Option<Vec3> {
    // The child of `root` that each joint descends from; parents precede children.
    let mut branch: Vec<Option<usize>> = vec![None; bvh.joints.len()];
    for (i, joint) in bvh.joints.iter().enumerate() {
        branch[i] = match joint.parent {
            Some(p) if p == root => Some(i),
            Some(p) => branch.get(p.index()).copied().flatten(),
            None => None,
        };
    }
    let mut sizes = std::collections::BTreeMap::<usize, (usize, Vec3)>::new();
    for (i, b) in branch.iter().enumerate() {
        if let (Some(b), Some(&p)) = (b, joints.get(i)) {
            let entry = sizes.entry(*b).or_insert((0, Vec3::ZERO));
            entry.0 += 1;
            entry.1 += p - root_pos;
        }
    }
    let (count, sum) = sizes.values().max_by_key(|(count, _)| *count)?;
    Some(*sum / *count as f32)
}

/// Extent of the rest skeleton (joints and End Sites) along `up`, in file units.
pub fn rest_height(bvh: &Bvh, up: SignedAxis) -> f32 {
    let (joints, sites) = rest_points(bvh);
    let (lo, hi) = joints
        .iter()
        .chain(&sites)
        .map(|&p| up.of(p))
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), h| (lo.min(h), hi.max(h)));
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::parse_str;

    fn skeleton(up: &str, head_name: &str, positions: &str) -> String {
        format!(
            "HIERARCHY\nROOT Hips\n{{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n\
             JOINT LeftUpLeg\n{{\nOFFSET 1 0 0\nCHANNELS 3 Xposition Yposition Zposition\n\
             End Site\n{{\nOFFSET 0 -9 0\n}}\n}}\n\
             JOINT Spine\n{{\nOFFSET {up}\nCHANNELS 3 Xposition Yposition Zposition\n\
             JOINT {head_name}\n{{\nOFFSET {up}\nCHANNELS 3 Xrotation Yrotation Zrotation\n\
             End Site\n{{\nOFFSET 0 0 0\n}}\n}}\n\
             JOINT LeftArm\n{{\nOFFSET 3 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n\
             End Site\n{{\nOFFSET 4 0 0\n}}\n}}\n}}\n}}\n\
             MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 {positions} 0 0 0 0 0 0\n"
        )
    }

    #[test]
    fn up_axis_from_the_head_joint_or_the_largest_subtree() {
        let bvh = parse_str(&skeleton("0 0 5", "mixamorig:Head", "0 0 0 0 0 0")).unwrap();
        assert_eq!(up_axis(&bvh), ("+z".parse().unwrap(), UpEvidence::HeadJoint));
        let bvh = parse_str(&skeleton("0 5 0", "Skull", "0 0 0 0 0 0")).unwrap();
        assert_eq!(up_axis(&bvh), ("+y".parse().unwrap(), UpEvidence::LargestSubtree));
        // From the foot at y = -9 to the head at y = 10.
        assert_eq!(rest_height(&bvh, SignedAxis::POS_Y), 19.0);
    }

    #[test]
    fn reading_follows_the_first_frame() {
        let at_offset = parse_str(&skeleton("0 5 0", "Head", "1 0 0 0 5 0")).unwrap();
        let choice = position_reading(&at_offset);
        assert_eq!((choice.reading, choice.at_offset, choice.near_zero), (PositionReading::Absolute, 2, 0));
        let near_zero = parse_str(&skeleton("0 5 0", "Head", "0.01 0 0 0 0.2 0")).unwrap();
        let choice = position_reading(&near_zero);
        assert_eq!((choice.reading, choice.at_offset, choice.near_zero), (PositionReading::Displacement, 0, 2));
    }
}
