//! `--fps N`: the motion resampled to N frames a second from the BVH's own frames, the
//! rotations by slerp and the translations linearly, written as a new BVH motion so every
//! later stage (the bake, the check's expectation, the garments' poses) reads it as it would
//! a file captured at that rate.

use crate::bvh::pose::local_rotation;
use crate::bvh::{Bvh, Motion};
use crate::error::Mismatch;

use super::euler;

/// The frame times of a motion of `duration_secs` at `fps`: from 0, one every `1 / fps`
/// seconds, the last at or before the end (a fixed rate, so the final fraction of a frame
/// interval is not stretched to fit).
pub fn frame_count(duration_secs: f64, fps: f64) -> usize {
    (duration_secs * fps + 1e-6).floor() as usize + 1
}

/// The motion at `fps` frames a second.
///
/// # Errors
/// A [`Mismatch`] when `fps` is not a positive, finite rate of at most 1000.
pub fn resample(bvh: &Bvh, fps: f64) -> Result<Bvh, Mismatch> {
    if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
        return Err(Mismatch::new("--fps from above 0 to 1000 frames a second", format!("{fps}")));
    }
    let motion = &bvh.motion;
    let (n, dt) = (motion.frame_count(), motion.frame_time_secs);
    let count = frame_count(motion.duration_secs(), fps);
    let mut values = Vec::with_capacity(count * motion.channel_count);
    for k in 0..count {
        let s = (k as f64 / fps / dt).min(n.saturating_sub(1) as f64);
        // A time on (or a rounding away from) an original frame takes that frame as it is.
        let s = if (s - s.round()).abs() < 1e-6 { s.round() } else { s };
        let i = (s.floor() as usize).min(n.saturating_sub(2));
        let u = (s - i as f64) as f32;
        let a = motion.frame(i).unwrap_or(&[]);
        let b = motion.frame((i + 1).min(n - 1)).unwrap_or(a);
        if u == 0.0 || n < 2 {
            values.extend_from_slice(a);
            continue;
        }
        let start = values.len();
        values.extend(a.iter().zip(b).map(|(x, y)| x + (y - x) * u));
        for joint in &bvh.joints {
            if euler::order(&joint.channels).is_none() {
                // One or two rotation axes: each angle turns about a fixed axis, and a
                // linear angle is the slerp.
                continue;
            }
            let qa = local_rotation(&joint.channels, joint.values(a));
            let mut qb = local_rotation(&joint.channels, joint.values(b));
            if qa.dot(qb) < 0.0 {
                qb = -qb;
            }
            let range = start + joint.first_channel..start + joint.first_channel + joint.channels.len();
            euler::set_rotation(joint, &mut values[range], qa.slerp(qb, u));
        }
    }
    Ok(Bvh {
        motion: Motion {
            frame_time_secs: 1.0 / fps,
            declared_frames: count as u64,
            channel_count: motion.channel_count,
            values,
        },
        ..bvh.clone()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::parse_str;

    const ONE: &str = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\nJOINT Knee\n{\nOFFSET 0 -10 0\nCHANNELS 1 Xrotation\nEnd Site\n{\nOFFSET 0 -10 0\n}\n}\n}\nMOTION\n";

    #[test]
    fn a_120_fps_motion_at_30_keeps_every_fourth_frame_and_interpolates_between() {
        let frames: String = (0..9)
            .map(|f| format!("{} 0 0 {} {} 0 {}\n", f as f32, 10.0 * f as f32, 5.0 * f as f32, 2.0 * f as f32))
            .collect();
        let bvh = parse_str(&format!("{ONE}Frames: 9\nFrame Time: 0.0083333333\n{frames}")).unwrap();
        let at30 = resample(&bvh, 30.0).unwrap();
        assert_eq!(at30.motion.frame_count(), 3);
        assert_eq!(at30.motion.frame(1).unwrap(), bvh.motion.frame(4).unwrap());
        let at50 = resample(&bvh, 50.0).unwrap();
        // 0.02 s is frame 2.4 of the original: the translation and the knee's single angle
        // linearly, the root's rotation by slerp.
        let f = at50.motion.frame(1).unwrap();
        assert!((f[0] - 2.4).abs() < 1e-3 && (f[6] - 4.8).abs() < 1e-3, "{f:?}");
        let (a, b) = (bvh.motion.frame(2).unwrap(), bvh.motion.frame(3).unwrap());
        let root = &bvh.joints[0];
        let want =
            local_rotation(&root.channels, root.values(a)).slerp(local_rotation(&root.channels, root.values(b)), 0.4);
        assert!(local_rotation(&root.channels, root.values(f)).dot(want).abs() > 1.0 - 1e-6);
        assert!(resample(&bvh, 0.0).is_err() && resample(&bvh, f64::NAN).is_err());
    }
}
