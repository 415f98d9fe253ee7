//! `--feet lock`: planted feet held in place (the paper's sliding feet, left as future work).
//!
//! Contacts are found from the motion as the body would play it ([`contact`]): the foot is
//! planted while its ankle or the ball of the foot is slow and low. While it is planted, the
//! foot keeps its own pitch and roll and the heading it had when the contact began (a planted
//! foot does not spin), and is moved: by the offset that holds the part of the sole on the
//! floor still (so it rolls from heel to toe about the points that touch instead of sliding)
//! and sets the lowest point of the sole on y = 0. The turn and the offset ease in and out
//! over [`BLEND_SECS`] either side of a contact (smoothstep), so nothing pops.
//!
//! The leg then reaches the moved ankle by an analytic two-bone IK on hip-knee-ankle, the
//! knee staying in the plane of its original bend. Where the ankle is out of the leg's reach
//! the root is lowered just enough (the largest need over a window, then smoothed) before the
//! IK. Nothing else changes: the spine, arms and head keep their rotations, so the upper
//! body's bones keep their directions. The edit is written back into the BVH's own channels
//! (file axes and units), so every later stage reads it as a captured motion.

use glam::{Quat, Vec2, Vec3, Vec4};
use serde::Serialize;

use crate::bvh::pose;
use crate::bvh::{Bvh, Channel, JointId};
use crate::error::Mismatch;
use crate::expect::Expected;
use crate::fit::{map, Fit, Role};
use crate::skin::Influences;

use super::limbs::{cover_and_ease, legs, write_turns, Leg, Played};

pub mod contact;

pub use contact::{Sliding, Sole};

/// How long a foot takes to ease onto and off its planted place, seconds.
pub const BLEND_SECS: f64 = 0.12;

/// How far above the body's lowest point a vertex may lie to count as sole, metres.
pub const SOLE_HEIGHT_M: f32 = 0.03;

/// One foot's contacts and sliding.
#[derive(Debug, Clone, Serialize)]
pub struct FootReport {
    /// The foot's BVH joint.
    pub joint: String,
    /// Contacts found.
    pub contacts: usize,
    /// Frames in contact.
    pub contact_frames: usize,
    /// The sole while planted, as the BVH plays.
    pub before: Sliding,
    /// The sole while planted, locked (absent when the feet were not locked).
    pub after: Option<Sliding>,
}

/// The feet: contacts, sliding before and after, the floor found, what the lock changed.
#[derive(Debug, Clone, Serialize)]
pub struct FeetReport {
    /// True when the feet were locked.
    pub locked: bool,
    /// Left foot, right foot.
    pub feet: Vec<FootReport>,
    /// The motion's floor: the lowest sole point's height in contact, the mean over every
    /// contact frame of both feet (negative: the body sinks into the ground), metres.
    pub floor_offset_m: f32,
    /// The largest drop of the root the lock needed for a leg to reach, metres.
    pub root_lowered_m: f32,
    /// The 95th percentile, over frames and the bones above the hips, of the angle by which
    /// the lock turned a bone, degrees.
    pub upper_body_turn_p95_deg: f32,
}

/// Each foot's sole: the body's vertices within [`SOLE_HEIGHT_M`] of its lowest point that
/// the foot and the joints below it carry whole; at most 1000 a foot, evenly taken.
pub fn soles(bvh: &Bvh, fit: &Fit, positions: &[Vec3], influences: &[Influences]) -> [Sole; 2] {
    let lowest = positions.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    let feet = [Role::LeftFoot, Role::RightFoot].map(|r| fit.mapping.get(r));
    let mut soles = [Sole::default(), Sole::default()];
    for (p, inf) in positions.iter().zip(influences) {
        if p.y > lowest + SOLE_HEIGHT_M {
            continue;
        }
        for (sole, foot) in soles.iter_mut().zip(feet) {
            let Some(foot) = foot else { continue };
            // Only vertices the foot carries whole: a vertex partly on the shin, or on a
            // helper piece weighted elsewhere, does not move with the sole.
            let on_foot: f32 = inf
                .joints()
                .into_iter()
                .zip(inf.weights())
                .filter(|(j, _)| map::is_ancestor(bvh, foot, JointId(*j)))
                .map(|(_, w)| w)
                .sum();
            if on_foot >= 0.99 {
                sole.points.push(*p);
                sole.influences.push(*inf);
            }
        }
    }
    for sole in &mut soles {
        let step = sole.points.len().div_ceil(1000).max(1);
        sole.points = sole.points.iter().step_by(step).copied().collect();
        sole.influences = sole.influences.iter().step_by(step).copied().collect();
    }
    soles
}

/// The frames a foot is in contact: its ankle or the ball of its foot planted.
fn contacts(ankle: JointId, ball: Option<JointId>, played: &Played, dt: f64) -> Vec<bool> {
    let heel = contact::planted(&played.track(ankle), dt);
    match ball {
        Some(b) => heel.iter().zip(contact::planted(&played.track(b), dt)).map(|(h, b)| *h || b).collect(),
        None => heel,
    }
}

/// A foot's contact frames and, per frame, how the lock moves it: `x, y, z` the offset of
/// the ankle, `w` the turn about the vertical through the ankle, radians (all zero when
/// free).
///
/// In contact the foot's heading is held as it was when the contact began (a planted foot
/// does not spin), and the offset holds the touching part of the sole still: each frame it
/// moves the foot back by the mean step across the floor of the sole points that touch
/// (within [`contact::TOUCH_M`] of the lowest) in that frame and the one before, so the foot
/// rolls from heel to toe about the points on the floor instead of sliding; and it sets the
/// lowest sole point on y = 0.
fn foot_offsets(leg: &Leg, sole: &Sole, played: &Played, dt: f64) -> (Vec<bool>, Vec<Vec4>) {
    let n = played.positions.len();
    let contact = contacts(leg.foot, leg.toes, played, dt);
    let mut offset = vec![Vec4::ZERO; n];
    if sole.points.is_empty() {
        return (contact, offset);
    }
    let heading = |f: usize| {
        let forward = played.skinning[f][leg.foot.index()].transform_vector3(Vec3::Z);
        forward.x.atan2(forward.z)
    };
    let mut across = Vec2::ZERO;
    let mut previous: Option<(Vec<Vec3>, f32)> = None;
    let mut held = 0.0f32;
    for f in 0..n {
        if !contact[f] {
            (previous, across) = (None, Vec2::ZERO);
            continue;
        }
        if previous.is_none() {
            held = heading(f);
        }
        let turn = wrap_angle(held - heading(f));
        let ankle = played.positions[f][leg.foot.index()];
        let spin = Quat::from_rotation_y(turn);
        let posed: Vec<Vec3> = sole.posed(&played.skinning[f]).iter().map(|p| ankle + spin * (*p - ankle)).collect();
        let lowest = posed.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
        if let Some((before, low_before)) = &previous {
            let steps: Vec<Vec2> = posed
                .iter()
                .zip(before)
                .filter(|(p, b)| p.y <= lowest + contact::TOUCH_M && b.y <= low_before + contact::TOUCH_M)
                .map(|(p, b)| Vec2::new(p.x - b.x, p.z - b.z))
                .collect();
            if !steps.is_empty() {
                across -= steps.iter().copied().sum::<Vec2>() / steps.len() as f32;
            }
        }
        offset[f] = Vec4::new(across.x, -lowest, across.y, turn);
        previous = Some((posed, lowest));
    }
    (contact.clone(), blend(&contact, &offset, (BLEND_SECS / dt).round().max(1.0) as usize))
}

/// An angle brought within half a turn of 0.
fn wrap_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    a - tau * (a / tau).round()
}

/// The offsets eased in before each contact and out after it, over `frames` frames.
fn blend(contact: &[bool], offset: &[Vec4], frames: usize) -> Vec<Vec4> {
    let n = contact.len();
    let mut out = offset.to_vec();
    let smooth = |u: f32| u * u * (3.0 - 2.0 * u);
    for range in contact::runs(contact) {
        for d in 1..=frames {
            let weight = smooth(1.0 - d as f32 / (frames + 1) as f32);
            for (edge, f) in [(range.start, range.start.checked_sub(d)), (range.end - 1, Some(range.end - 1 + d))] {
                if let Some(f) = f.filter(|f| *f < n && !contact[*f]) {
                    if weight * offset[edge].length() > out[f].length() {
                        out[f] = weight * offset[edge];
                    }
                }
            }
        }
    }
    out
}

/// The knee of a two-bone chain from `hip` reaching `target`, with bone lengths `upper` and
/// `lower`, in the plane through the hip, the target and `pole` (the side the knee bends to).
fn knee(hip: Vec3, target: Vec3, upper: f32, lower: f32, pole: Vec3) -> Vec3 {
    let to = target - hip;
    let reach = to.length().clamp((upper - lower).abs() + 1e-5, upper + lower - 1e-5);
    let axis = to.normalize_or(Vec3::NEG_Y);
    let side = (pole - axis * pole.dot(axis)).normalize_or(axis.any_orthonormal_vector());
    let along = (upper * upper - lower * lower + reach * reach) / (2.0 * reach);
    let across = (upper * upper - along * along).max(0.0).sqrt();
    hip + axis * along + side * across
}

/// How far the root must drop for the ankle at `target` to be within `length` of the hip.
fn drop_needed(hip: Vec3, target: Vec3, length: f32) -> f32 {
    let v = target - hip;
    let flat = v.x * v.x + v.z * v.z;
    if flat >= length * length {
        return -v.y;
    }
    (-v.y - (length * length - flat).sqrt()).max(0.0)
}

/// The motion with its feet locked, and the report of the feet before and after.
///
/// # Errors
/// A [`Mismatch`] when a leg joint has not three rotation channels (it cannot hold the IK's
/// rotations).
pub fn lock(expected: &Expected<'_>, bvh: &Bvh, fit: &Fit, soles: &[Sole; 2]) -> Result<Bvh, Mismatch> {
    let legs = legs(bvh, fit)?;
    let dt = bvh.motion.frame_time_secs;
    let played = Played::new(expected);
    let n = played.positions.len();
    let offsets: Vec<Vec<Vec4>> =
        legs.iter().zip(soles).map(|(leg, sole)| foot_offsets(leg, sole, &played, dt).1).collect();
    let length = |leg: &Leg, f: usize| {
        let p = &played.positions[f];
        p[leg.up.index()].distance(p[leg.lower.index()]) + p[leg.lower.index()].distance(p[leg.foot.index()])
    };
    let need: Vec<f32> = (0..n)
        .map(|f| {
            legs.iter()
                .zip(&offsets)
                .map(|(leg, o)| {
                    let p = &played.positions[f];
                    // At most a quarter of the leg: a target far out of reach is left short
                    // rather than folding the body down to it.
                    let reach = 0.999 * length(leg, f);
                    drop_needed(p[leg.up.index()], p[leg.foot.index()] + o[f].truncate(), reach).min(0.25 * reach)
                })
                .fold(0.0, f32::max)
        })
        .collect();
    let drop = cover_and_ease(&need, (BLEND_SECS / dt).round().max(1.0) as usize);
    let mut edited = bvh.clone();
    let c = fit.scene_from_bvh.rotation;
    let root = bvh.roots().next();
    let mut world = Vec::new();
    for f in 0..n {
        let start = f * bvh.motion.channel_count;
        let frame = &mut edited.motion.values[start..start + bvh.motion.channel_count];
        pose::world_transforms(bvh, Some(frame), fit.reading, &mut world);
        let down = Vec3::new(0.0, -drop[f], 0.0);
        let mut turns: Vec<Option<Quat>> = vec![None; bvh.joints.len()];
        let mut holds: Vec<Option<Quat>> = vec![None; bvh.joints.len()];
        for (leg, o) in legs.iter().zip(&offsets) {
            if o[f] == Vec4::ZERO && drop[f] == 0.0 {
                continue;
            }
            holds[leg.foot.index()] = Some(c.inverse() * Quat::from_rotation_y(o[f].w) * c);
            let p = &played.positions[f];
            let (hip, old_knee, ankle) =
                (p[leg.up.index()] + down, p[leg.lower.index()] + down, p[leg.foot.index()] + down);
            let target = p[leg.foot.index()] + o[f].truncate();
            let (upper, lower) = (hip.distance(old_knee), old_knee.distance(ankle));
            let bend = old_knee - hip;
            let along = (ankle - hip).normalize_or_zero();
            // The side the knee bends to; a straight leg bends the way its foot points.
            let mut pole = bend - along * bend.dot(along);
            if pole.length() < 1e-3 * upper {
                pole = played.skinning[f][leg.foot.index()].transform_vector3(Vec3::Z);
            }
            let new_knee = knee(hip, target, upper, lower, pole);
            let first =
                Quat::from_rotation_arc(bend.normalize_or(Vec3::NEG_Y), (new_knee - hip).normalize_or(Vec3::NEG_Y));
            let moved_ankle = hip + first * (ankle - hip);
            let second = Quat::from_rotation_arc(
                (moved_ankle - new_knee).normalize_or(Vec3::NEG_Y),
                (target - new_knee).normalize_or(Vec3::NEG_Y),
            );
            turns[leg.up.index()] = Some(c.inverse() * first * c);
            turns[leg.lower.index()] = Some(c.inverse() * second * c);
        }
        write_turns(bvh, &world, &turns, &holds, frame);
        if let (Some(r), true) = (root, drop[f] > 0.0) {
            move_root(bvh, r, fit, frame, c.inverse() * down);
        }
    }
    Ok(edited)
}

/// Moves the root by `delta` (scene metres turned into file axes) through its position
/// channels.
fn move_root(bvh: &Bvh, root: JointId, fit: &Fit, frame: &mut [f32], delta_file_axes: Vec3) {
    let joint = bvh.joint(root);
    let delta = delta_file_axes / fit.root_scale.max(1e-9);
    for (k, channel) in joint.channels.iter().enumerate() {
        if let Channel::Position(axis) = channel {
            frame[joint.first_channel + k] += axis.of(delta);
        }
    }
}

/// The feet's report: contacts and sliding of the motion as read (`before`), and of the
/// locked motion when there is one.
pub fn report(
    before: &Expected<'_>,
    after: Option<&Expected<'_>>,
    bvh: &Bvh,
    fit: &Fit,
    soles: &[Sole; 2],
) -> Option<FeetReport> {
    let dt = bvh.motion.frame_time_secs;
    let feet = [Role::LeftFoot, Role::RightFoot].map(|r| fit.mapping.get(r));
    let played = Played::new(before);
    let locked = after.map(Played::new);
    let mut reports = Vec::new();
    for ((foot, sole), toes) in feet.iter().zip(soles).zip([Role::LeftToes, Role::RightToes]) {
        let foot = (*foot)?;
        let contact = contacts(foot, fit.mapping.get(toes), &played, dt);
        reports.push(FootReport {
            joint: bvh.joint(foot).name.clone(),
            contacts: contact::runs(&contact).len(),
            contact_frames: contact.iter().filter(|c| **c).count(),
            before: contact::sliding(sole, &played.skinning, &contact, dt),
            after: locked.as_ref().map(|l| contact::sliding(sole, &l.skinning, &contact, dt)),
        });
    }
    // The mean over both feet's contact frames.
    let frames: usize = reports.iter().map(|r| r.contact_frames).sum();
    let heights: f32 = reports.iter().map(|r| r.before.mean_height_m * r.contact_frames as f32).sum();
    let upper = upper_body_turn(bvh, fit, &played, locked.as_ref());
    let root_lowered_m = match (&locked, bvh.roots().next()) {
        (Some(l), Some(r)) => (0..played.positions.len())
            .map(|f| played.positions[f][r.index()].y - l.positions[f][r.index()].y)
            .fold(0.0, f32::max),
        _ => 0.0,
    };
    Some(FeetReport {
        locked: after.is_some(),
        feet: reports,
        floor_offset_m: if frames == 0 { 0.0 } else { heights / frames as f32 },
        root_lowered_m,
        upper_body_turn_p95_deg: upper,
    })
}

/// The 95th percentile of the angle between each bone above the legs before and after.
fn upper_body_turn(bvh: &Bvh, fit: &Fit, before: &Played, after: Option<&Played>) -> f32 {
    let Some(after) = after else { return 0.0 };
    let legs: Vec<JointId> =
        [Role::LeftUpperLeg, Role::RightUpperLeg].iter().filter_map(|r| fit.mapping.get(*r)).collect();
    let mut angles = Vec::new();
    for (j, joint) in bvh.joints.iter().enumerate() {
        let Some(p) = joint.parent else { continue };
        if legs.iter().any(|l| map::is_ancestor(bvh, *l, JointId(j as u16))) {
            continue;
        }
        for (a, b) in before.positions.iter().zip(&after.positions) {
            let (u, v) = (a[j] - a[p.index()], b[j] - b[p.index()]);
            if u.length() > 1e-6 && v.length() > 1e-6 {
                angles.push(u.angle_between(v).to_degrees());
            }
        }
    }
    if angles.is_empty() {
        return 0.0;
    }
    angles.sort_by(f32::total_cmp);
    angles[(angles.len() - 1) * 95 / 100]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_knee_meets_both_bones_on_the_side_it_bends_to() {
        let (hip, target) = (Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.1, 0.1, 0.0));
        let k = knee(hip, target, 0.5, 0.45, Vec3::Z);
        assert!((k.distance(hip) - 0.5).abs() < 1e-5 && (k.distance(target) - 0.45).abs() < 1e-5, "{k}");
        assert!(k.z > 0.0, "{k}");
        // Out of reach: the leg straight towards the target.
        let far = knee(hip, Vec3::new(0.0, -1.0, 0.0), 0.5, 0.45, Vec3::Z);
        assert!(far.abs_diff_eq(Vec3::new(0.0, 0.5, 0.0), 1e-2), "{far}");
    }

    #[test]
    fn the_root_drops_just_enough_and_the_drop_covers_every_need_nearby() {
        assert!((drop_needed(Vec3::new(0.0, 1.0, 0.0), Vec3::ZERO, 0.9) - 0.1).abs() < 1e-6);
        assert_eq!(drop_needed(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.5, 0.0), 0.9), 0.0);
        let mut need = vec![0.0f32; 40];
        need[20] = 0.05;
        need[21] = 0.03;
        let drop = cover_and_ease(&need, 3);
        assert!(need.iter().zip(&drop).all(|(n, d)| d + 1e-7 >= *n), "{drop:?}");
        assert_eq!(drop[10], 0.0);
        assert!(drop[16] > 0.0 && drop[16] < drop[19], "eases in: {drop:?}");
    }

    #[test]
    fn an_offset_eases_in_before_a_contact_and_out_after_it() {
        let contact: Vec<bool> = (0..20).map(|f| (8..12).contains(&f)).collect();
        let offset: Vec<Vec4> =
            contact.iter().map(|c| if *c { Vec4::new(0.0, 0.1, 0.0, 0.0) } else { Vec4::ZERO }).collect();
        let out = blend(&contact, &offset, 3);
        let y: Vec<f32> = out.iter().map(|o| o.y).collect();
        assert_eq!(y[4], 0.0);
        assert!(y[5] > 0.0 && y[5] < y[6] && y[6] < y[7] && y[7] < 0.1, "{y:?}");
        assert!(y[12] > y[13] && y[13] > y[14] && y[15] == 0.0, "{y:?}");
        assert_eq!(y[9], 0.1);
    }
}
