//! A joint's local rotation written back into its BVH rotation channels: the inverse of
//! [`crate::bvh::pose::local_rotation`], for the motion edits that produce a new BVH.

use glam::{EulerRot, Quat};

use crate::bvh::{Axis, Channel, Joint};

/// The Euler order of a joint whose rotation channels are three distinct axes, in listed
/// order (`Zrotation Xrotation Yrotation` is `ZXY`: `Rz * Rx * Ry`).
pub fn order(channels: &[Channel]) -> Option<EulerRot> {
    let axes: Vec<Axis> = channels
        .iter()
        .filter_map(|c| match c {
            Channel::Rotation(a) => Some(*a),
            Channel::Position(_) => None,
        })
        .collect();
    use Axis::{X, Y, Z};
    match axes.as_slice() {
        [X, Y, Z] => Some(EulerRot::XYZ),
        [X, Z, Y] => Some(EulerRot::XZY),
        [Y, X, Z] => Some(EulerRot::YXZ),
        [Y, Z, X] => Some(EulerRot::YZX),
        [Z, X, Y] => Some(EulerRot::ZXY),
        [Z, Y, X] => Some(EulerRot::ZYX),
        _ => None,
    }
}

/// `a` moved by whole turns to lie within half a turn of `near`, degrees.
fn wrap_near(a: f32, near: f32) -> f32 {
    a - 360.0 * ((a - near) / 360.0).round()
}

/// Writes `q` into `joint`'s rotation channels within `values` (the joint's own values, in
/// its CHANNELS order), choosing of the two Euler solutions, and of the angles a whole turn
/// apart, the one nearest the values already there, so that edited frames stay continuous.
/// Returns false, leaving `values` alone, when the joint's rotation channels are not three
/// distinct axes (such a joint cannot hold every rotation).
pub fn set_rotation(joint: &Joint, values: &mut [f32], q: Quat) -> bool {
    let Some(order) = order(&joint.channels) else { return false };
    let slots: Vec<usize> =
        joint.channels.iter().enumerate().filter(|(_, c)| matches!(c, Channel::Rotation(_))).map(|(i, _)| i).collect();
    let near: Vec<f32> = slots.iter().map(|&i| values.get(i).copied().unwrap_or(0.0)).collect();
    let (a, b, c) = q.normalize().to_euler(order);
    let first = [a.to_degrees(), b.to_degrees(), c.to_degrees()];
    // The other solution of a Tait-Bryan decomposition: the first and last angles half a
    // turn on, the middle one mirrored about a quarter turn.
    let second = [first[0] + 180.0, 180.0 - first[1], first[2] + 180.0];
    let fit = |angles: [f32; 3]| -> ([f32; 3], f32) {
        let wrapped = [wrap_near(angles[0], near[0]), wrap_near(angles[1], near[1]), wrap_near(angles[2], near[2])];
        let distance = wrapped.iter().zip(&near).map(|(w, n)| (w - n).abs()).sum();
        (wrapped, distance)
    };
    let same = |angles: [f32; 3]| {
        let r = Quat::from_euler(order, angles[0].to_radians(), angles[1].to_radians(), angles[2].to_radians());
        r.dot(q).abs() > 1.0 - 1e-5
    };
    let (one, d1) = fit(first);
    let (two, d2) = fit(second);
    let best = if d2 < d1 && same(second) { two } else { one };
    for (slot, angle) in slots.iter().zip(best) {
        if let Some(v) = values.get_mut(*slot) {
            *v = angle;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::pose::local_rotation;
    use glam::Vec3;

    fn joint(channels: Vec<Channel>) -> Joint {
        Joint { name: "j".into(), parent: None, offset: Vec3::ZERO, channels, first_channel: 0, line: 1 }
    }

    /// Every order of three distinct axes, with a position channel among them: the written
    /// angles give back the rotation, near the angles that were there.
    #[test]
    fn written_angles_give_back_the_rotation() {
        let axes = [Axis::X, Axis::Y, Axis::Z];
        for a in axes {
            for b in axes {
                for c in axes {
                    if a == b || b == c || a == c {
                        continue;
                    }
                    let channels = vec![
                        Channel::Rotation(a),
                        Channel::Position(Axis::Y),
                        Channel::Rotation(b),
                        Channel::Rotation(c),
                    ];
                    let j = joint(channels.clone());
                    for start in [
                        [10.0, 0.0, 20.0, -30.0],
                        [350.0, 5.0, 170.0, -200.0],
                        [0.0, 0.0, 95.0, 0.0],
                        [-20.0, 1.0, -120.0, 40.0],
                    ] {
                        let q = local_rotation(&channels, &start) * Quat::from_rotation_y(0.05);
                        let mut values = start;
                        assert!(set_rotation(&j, &mut values, q));
                        let back = local_rotation(&channels, &values);
                        assert!(back.dot(q).abs() > 1.0 - 1e-6, "{channels:?} {start:?} -> {values:?}");
                        assert_eq!(values[1], start[1], "the position channel is left alone");
                        // Away from the gimbal (middle angle at a quarter turn), the nearest
                        // solution is the one a small turn away.
                        if wrap_near(start[2], 0.0).abs() < 80.0 {
                            for k in [0, 2, 3] {
                                assert!((values[k] - start[k]).abs() < 10.0, "{start:?} -> {values:?}");
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn a_joint_with_fewer_rotation_axes_is_refused() {
        let j = joint(vec![Channel::Rotation(Axis::X)]);
        let mut values = [5.0];
        assert!(!set_rotation(&j, &mut values, Quat::from_rotation_y(0.3)));
        assert_eq!(values, [5.0]);
    }
}
