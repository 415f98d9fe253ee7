//! Forward kinematics of a BVH frame, in file units and axes.
//!
//! A joint's local rotation is the product of its rotation channels in the order listed, with
//! column vectors: `Zrotation Xrotation Yrotation` is `Rz * Rx * Ry`. Degrees in the file,
//! radians here. Its local translation is its OFFSET with the position channels applied as the
//! file's `PositionReading` says. `world_from_joint = world_from_parent * parent_from_joint`.

use glam::{Quat, Vec3};

use super::{Axis, Bvh, Channel, Joint, PositionReading};

/// A rigid transform: rotate, then translate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Translation, in file units.
    pub translation: Vec3,
    /// Unit rotation.
    pub rotation: Quat,
}

impl Transform {
    /// The identity.
    pub const IDENTITY: Transform = Transform { translation: Vec3::ZERO, rotation: Quat::IDENTITY };

    /// `self * other`: applies `other` first.
    pub fn mul(&self, other: &Transform) -> Transform {
        Transform {
            translation: self.translation + self.rotation * other.translation,
            rotation: self.rotation * other.rotation,
        }
    }

    /// Maps a point.
    pub fn apply(&self, point: Vec3) -> Vec3 {
        self.translation + self.rotation * point
    }
}

/// The local rotation of a joint from its channel values (degrees), as the product of the
/// rotation channels in the order listed.
///
/// ```
/// use bvh2gltf::bvh::{pose::local_rotation, Axis, Channel};
/// use glam::{EulerRot, Quat};
/// let order = [Channel::Rotation(Axis::Z), Channel::Rotation(Axis::X), Channel::Rotation(Axis::Y)];
/// let q = local_rotation(&order, &[30.0, -45.0, 60.0]);
/// let glam = Quat::from_euler(EulerRot::ZXY, 30f32.to_radians(), -45f32.to_radians(), 60f32.to_radians());
/// assert!(q.abs_diff_eq(glam, 1e-6));
/// ```
pub fn local_rotation(channels: &[Channel], values_deg: &[f32]) -> Quat {
    let mut rotation = Quat::IDENTITY;
    for (channel, &value) in channels.iter().zip(values_deg) {
        if let Channel::Rotation(axis) = channel {
            let angle = value.to_radians();
            rotation *= match axis {
                Axis::X => Quat::from_rotation_x(angle),
                Axis::Y => Quat::from_rotation_y(angle),
                Axis::Z => Quat::from_rotation_z(angle),
            };
        }
    }
    rotation
}

/// The local translation of a joint (`parent_from_joint`'s translation) from its values.
pub fn local_translation(joint: &Joint, values: &[f32], reading: PositionReading) -> Vec3 {
    let mut t = joint.offset;
    for (channel, &value) in joint.channels.iter().zip(values) {
        if let Channel::Position(axis) = channel {
            let unit = axis.unit();
            match reading {
                PositionReading::Displacement => t += unit * value,
                PositionReading::Absolute => t = t - unit * axis.of(t) + unit * value,
            }
        }
    }
    t
}

/// `parent_from_joint` of one joint in one frame.
pub fn local_transform(joint: &Joint, frame: &[f32], reading: PositionReading) -> Transform {
    let values = joint.values(frame);
    Transform {
        translation: local_translation(joint, values, reading),
        rotation: local_rotation(&joint.channels, values),
    }
}

/// `world_from_joint` of every joint in one frame, written into `out` (cleared first).
/// `frame` is one frame's values; `None` poses the rest pose (every channel zero, OFFSETs
/// as written).
pub fn world_transforms(bvh: &Bvh, frame: Option<&[f32]>, reading: PositionReading, out: &mut Vec<Transform>) {
    out.clear();
    for joint in &bvh.joints {
        let local = match frame {
            Some(values) => local_transform(joint, values, reading),
            None => Transform { translation: joint.offset, rotation: Quat::IDENTITY },
        };
        let world = match joint.parent.and_then(|p| out.get(p.index())) {
            Some(parent) => parent.mul(&local),
            None => local,
        };
        out.push(world);
    }
}

/// World positions of every End Site, given the joints' world transforms.
pub fn end_site_positions(bvh: &Bvh, world: &[Transform]) -> Vec<Vec3> {
    bvh.end_sites
        .iter()
        .map(|site| world.get(site.parent.index()).map_or(site.offset, |w| w.apply(site.offset)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::parse_str;
    use glam::Mat3;

    fn matrix(axis: Axis, deg: f32) -> Mat3 {
        let r = deg.to_radians();
        match axis {
            Axis::X => Mat3::from_rotation_x(r),
            Axis::Y => Mat3::from_rotation_y(r),
            Axis::Z => Mat3::from_rotation_z(r),
        }
    }

    /// Every order of three axes, and orders with two or repeated axes, over an angle grid:
    /// the rotation is the explicit matrix product in listed order.
    #[test]
    fn rotation_is_the_product_in_listed_order() {
        let axes = [Axis::X, Axis::Y, Axis::Z];
        let grid = [-170.0, -90.0, -33.3, 0.0, 12.5, 90.0, 179.0];
        for a in axes {
            for b in axes {
                for c in axes {
                    let channels = [Channel::Rotation(a), Channel::Rotation(b), Channel::Rotation(c)];
                    for &x in &grid {
                        for &y in &grid {
                            let z = x * 0.7 - y * 0.3;
                            let q = local_rotation(&channels, &[x, y, z]);
                            let want = matrix(a, x) * matrix(b, y) * matrix(c, z);
                            assert!(Mat3::from_quat(q).abs_diff_eq(want, 1e-5), "{channels:?} {x} {y} {z}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn position_channels_interleaved_with_rotations_are_skipped_by_rotation() {
        let channels = [Channel::Rotation(Axis::Z), Channel::Position(Axis::X), Channel::Rotation(Axis::X)];
        let q = local_rotation(&channels, &[90.0, 1000.0, 90.0]);
        let want = matrix(Axis::Z, 90.0) * matrix(Axis::X, 90.0);
        assert!(Mat3::from_quat(q).abs_diff_eq(want, 1e-6));
    }

    const ARM: &str = "HIERARCHY\nROOT Root\n{\nOFFSET 1 2 3\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\nJOINT Arm\n{\nOFFSET 0 10 0\nCHANNELS 4 Yposition Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 5 0 0\n}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 1\n";

    #[test]
    fn displacement_reading_adds_to_the_offset() {
        let bvh = parse_str(&format!("{ARM}10 20 30 90 0 0 1 0 0 0\n")).unwrap();
        let mut world = Vec::new();
        world_transforms(&bvh, bvh.motion.frame(0), PositionReading::Displacement, &mut world);
        // Root at offset + displacement, rotated 90 degrees about z.
        assert!(world[0].translation.abs_diff_eq(Vec3::new(11.0, 22.0, 33.0), 1e-5));
        // Arm: local (0, 11, 0) rotated by Rz(90) is (-11, 0, 0).
        assert!(world[1].translation.abs_diff_eq(Vec3::new(0.0, 22.0, 33.0), 1e-4));
        // End Site: (5, 0, 0) under the root's Rz(90) is (0, 5, 0).
        let sites = end_site_positions(&bvh, &world);
        assert!(sites[0].abs_diff_eq(Vec3::new(0.0, 27.0, 33.0), 1e-4));
    }

    #[test]
    fn absolute_reading_replaces_the_offset() {
        let bvh = parse_str(&format!("{ARM}10 20 30 0 0 0 7 0 0 0\n")).unwrap();
        let mut world = Vec::new();
        world_transforms(&bvh, bvh.motion.frame(0), PositionReading::Absolute, &mut world);
        assert!(world[0].translation.abs_diff_eq(Vec3::new(10.0, 20.0, 30.0), 1e-6));
        // Only y is replaced; x and z keep the OFFSET's values.
        assert!(world[1].translation.abs_diff_eq(Vec3::new(10.0, 27.0, 30.0), 1e-6));
    }

    #[test]
    fn rest_pose_stacks_offsets() {
        let bvh = parse_str(&format!("{ARM}10 20 30 90 0 0 1 0 0 0\n")).unwrap();
        let mut world = Vec::new();
        world_transforms(&bvh, None, PositionReading::Displacement, &mut world);
        assert_eq!(world[1].translation, Vec3::new(1.0, 12.0, 3.0));
        assert_eq!(end_site_positions(&bvh, &world)[0], Vec3::new(6.0, 12.0, 3.0));
    }
}
