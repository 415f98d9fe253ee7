//! `--legs apart` (the default): the legs kept from passing through each other.
//!
//! A motion captured on one body and played on another with fuller legs can swing one leg
//! through the other: the actor's legs passed close, the body's are wider (a narrow walk,
//! where each foot lands near the line of the other). Nothing in linear blend skinning can
//! keep the skin, or a garment on it, out of the other leg then; only the motion can.
//!
//! Each leg is a chain of spheres along its bones (thigh, shank and, with a toes joint, the
//! foot), [`SAMPLES`] a bone, each as wide as the body and its garments reach towards the
//! other leg there at rest. At every frame the two chains' overlap beyond their overlap at
//! rest (where the thighs meet at the crotch) is found; where there is any, both legs turn
//! out at the hip, in the plane of the leg and the hips, by the smallest angle (in steps of
//! [`STEP_DEG`], up to [`MAX_SPREAD_DEG`]) that removes it, the feet keeping their world
//! rotation so the soles stay as they were. The angle is the largest need within
//! [`BLEND_SECS`] either side, then its mean over the same window (as the feet's drop): it
//! covers every need and eases in and out. Nothing else moves. The edit is written into the
//! BVH's own channels, so the later stages read it as a captured motion.

use glam::{Quat, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::bvh::pose;
use crate::bvh::{Bvh, JointId};
use crate::expect::Expected;
use crate::fit::Fit;

use super::feet::{legs, smooth_drop, write_turns, Leg, Played};

/// Spheres along each bone.
pub const SAMPLES: usize = 12;

/// The largest turn out of each leg, degrees.
pub const MAX_SPREAD_DEG: f32 = 12.0;

/// The steps the turn is searched in, degrees.
pub const STEP_DEG: f32 = 0.25;

/// How long a turn takes to ease in and out, seconds.
pub const BLEND_SECS: f64 = 0.15;

/// A point counts towards a bone's reach towards the other leg when the direction from the
/// bone to it is within this angle of the direction to the other leg (its cosine: 30 degrees).
const MEDIAL_COS: f32 = 0.866;

/// A sphere reaches as far towards the other leg as this share of its slice's points: the
/// farthest few are a fold or a garment's seam, not the leg.
const REACH_QUANTILE: f32 = 0.9;

/// The top part of the thigh left out, as a share of its bone: the inner thighs press
/// together whenever the legs close, in the capture as on the body.
const THIGH_FREE: f32 = 0.4;

/// Points farther than this from every leg bone are not the legs', metres.
const MAX_REACH_M: f32 = 0.3;

/// What the edit did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct LegsReport {
    /// Frames where the legs were turned out.
    pub frames_turned: usize,
    /// The largest turn out of each leg, degrees.
    pub max_turn_deg: f32,
    /// The legs' largest overlap beyond that at rest, as the motion was, millimetres.
    pub overlap_before_mm: f32,
    /// The same after the edit (more than 0 only where the largest turn is not enough).
    pub overlap_after_mm: f32,
}

/// One bone of a leg as spheres: from joint `from` towards `to`, each sphere's radius.
#[derive(Debug, Clone)]
struct Bone {
    from: JointId,
    to: JointId,
    radius: [f32; SAMPLES],
    /// The foot: carried along by the ankle without turning (its world rotation is kept).
    carried: bool,
}

/// Both legs as chains of spheres.
#[derive(Debug, Clone)]
pub struct LegShapes {
    legs: [Leg; 2],
    bones: [Vec<Bone>; 2],
    /// Per pair of spheres (left after left, right within), their overlap at rest.
    allowed: Vec<f32>,
}

/// Where sample `k` of a bone lies along it, 0 at `from` and 1 at `to`.
fn along(k: usize) -> f32 {
    (k as f32 + 0.5) / SAMPLES as f32
}

/// The bones of a leg, from hip to toes.
fn bones_of(leg: &Leg) -> Vec<(JointId, JointId, bool)> {
    let mut bones = vec![(leg.up, leg.lower, false), (leg.lower, leg.foot, false)];
    if let Some(toes) = leg.toes {
        bones.push((leg.foot, toes, true));
    }
    bones
}

impl LegShapes {
    /// The legs of `bvh` coincided by `fit`, shaped by `points` (scene space, the bind pose:
    /// the body's own vertices and its garments'); `None` when the motion has no two legs
    /// whose joints can be turned.
    pub fn measure(bvh: &Bvh, fit: &Fit, points: &[&[Vec3]]) -> Option<LegShapes> {
        let legs = legs(bvh, fit).ok()?;
        let rest = |j: JointId| fit.bind_world[j.index()].translation;
        // Every bone of both legs, with the direction towards the other leg across it.
        let mut all: Vec<(usize, Vec3, Vec3, Vec3)> = Vec::new();
        for (side, leg) in legs.iter().enumerate() {
            let towards = rest(legs[1 - side].up) - rest(leg.up);
            for (from, to, _) in bones_of(leg) {
                let (a, b) = (rest(from), rest(to));
                let d = (b - a).normalize_or_zero();
                let medial = (towards - d * towards.dot(d)).normalize_or_zero();
                all.push((side, a, b, medial));
            }
        }
        // The farthest point towards the other leg in each sphere's slice of its bone.
        // Each point's bone and slice, and how far it reaches there towards the other leg.
        let found: Vec<(usize, f32)> = points
            .par_iter()
            .flat_map(|p| p.par_iter())
            .filter_map(|&p| {
                let (k, t, _) = all
                    .iter()
                    .enumerate()
                    .map(|(k, &(_, a, b, _))| {
                        let ab = b - a;
                        let t = (p - a).dot(ab) / ab.length_squared().max(1e-12);
                        (k, t, p.distance(a + ab * t.clamp(0.0, 1.0)))
                    })
                    .min_by(|x, y| x.2.total_cmp(&y.2))?;
                let (_, a, b, medial) = all[k];
                let off = p - (a + (b - a) * t);
                let r = off.length();
                ((0.0..1.0).contains(&t) && r <= MAX_REACH_M && off.dot(medial) >= MEDIAL_COS * r)
                    .then(|| (k * SAMPLES + ((t * SAMPLES as f32) as usize).min(SAMPLES - 1), r))
            })
            .collect();
        let mut slices = vec![Vec::new(); all.len() * SAMPLES];
        for (slice, r) in found {
            slices[slice].push(r);
        }
        let reach: Vec<[f32; SAMPLES]> =
            slices.chunks_mut(SAMPLES).map(|bone| std::array::from_fn(|s| quantile(&mut bone[s]))).collect();
        let mut bones: [Vec<Bone>; 2] = [Vec::new(), Vec::new()];
        let mut at = 0;
        for (side, leg) in legs.iter().enumerate() {
            for (from, to, carried) in bones_of(leg) {
                bones[side].push(Bone { from, to, radius: filled(reach[at]), carried });
                at += 1;
            }
        }
        let mut shapes = LegShapes { legs, bones, allowed: Vec::new() };
        let spheres = shapes.spheres(&|j| rest(j), [None, None]);
        shapes.allowed = overlaps(&spheres, None).collect();
        Some(shapes)
    }

    /// Both legs' spheres with joints at `at`, each leg turned about its hip by its entry of
    /// `turns` (the foot carried by the ankle without turning).
    fn spheres(&self, at: &dyn Fn(JointId) -> Vec3, turns: [Option<Quat>; 2]) -> [Vec<(Vec3, f32)>; 2] {
        [0, 1].map(|side| {
            let hip = at(self.legs[side].up);
            let moved = |p: Vec3| turns[side].map_or(p, |q| hip + q * (p - hip));
            let ankle = at(self.legs[side].foot);
            let mut out = Vec::with_capacity(self.bones[side].len() * SAMPLES);
            for (i, bone) in self.bones[side].iter().enumerate() {
                let (a, b) = (at(bone.from), at(bone.to));
                for (k, &r) in bone.radius.iter().enumerate() {
                    // The top of the thigh meets the other at the crotch in any stance with
                    // the legs together; the skin there is not what crosses.
                    let r = if i == 0 && along(k) < THIGH_FREE { 0.0 } else { r };
                    let p = a + (b - a) * along(k);
                    let p = if bone.carried { moved(ankle) + (p - ankle) } else { moved(p) };
                    out.push((p, r));
                }
            }
            out
        })
    }

    /// The largest overlap of the legs at joints `at` turned out by `turn` radians, beyond
    /// their overlap at rest, metres (negative when they are apart).
    fn excess(&self, at: &dyn Fn(JointId) -> Vec3, turn: f32) -> f32 {
        let turns = if turn == 0.0 { [None, None] } else { self.turns(at, turn) };
        let spheres = self.spheres(at, turns);
        overlaps(&spheres, Some(&self.allowed)).fold(f32::NEG_INFINITY, f32::max)
    }

    /// The turns out of each leg by `angle` radians at joints `at` (scene space): about the
    /// hip, in the plane of the hip-to-ankle line and the line between the hips.
    fn turns(&self, at: &dyn Fn(JointId) -> Vec3, angle: f32) -> [Option<Quat>; 2] {
        let across = at(self.legs[0].up) - at(self.legs[1].up);
        [0, 1].map(|side| {
            let out = if side == 0 { across } else { -across };
            let leg = at(self.legs[side].foot) - at(self.legs[side].up);
            let axis = leg.cross(out);
            (axis.length() > 1e-6 * leg.length() * out.length()).then(|| Quat::from_axis_angle(axis.normalize(), angle))
        })
    }

    /// The smallest turn out (radians) that leaves no overlap beyond rest at joints `at`: 0
    /// when there is none; the one of least overlap when no turn up to the largest removes it.
    fn turn_needed(&self, at: &dyn Fn(JointId) -> Vec3) -> (f32, f32) {
        let before = self.excess(at, 0.0);
        if before <= 0.0 {
            return (0.0, before);
        }
        let steps = (MAX_SPREAD_DEG / STEP_DEG).round() as usize;
        let mut least = (0.0, before);
        for s in 1..=steps {
            let turn = (s as f32 * STEP_DEG).to_radians();
            let e = self.excess(at, turn);
            if e <= 0.0 {
                return (turn, before);
            }
            if e < least.1 {
                least = (turn, e);
            }
        }
        (least.0, before)
    }
}

/// Each pair's overlap of the left leg's spheres with the right's (left after left, right
/// within), less its entry of `allowed` when given.
fn overlaps<'a>(spheres: &'a [Vec<(Vec3, f32)>; 2], allowed: Option<&'a [f32]>) -> impl Iterator<Item = f32> + 'a {
    let right = &spheres[1];
    spheres[0].iter().flat_map(move |&(p, r)| right.iter().map(move |&(q, s)| r + s - p.distance(q))).enumerate().map(
        move |(k, o)| match allowed {
            Some(a) => o - a[k],
            None => o.max(0.0),
        },
    )
}

/// The [`REACH_QUANTILE`] of `reach` (0 for none).
fn quantile(reach: &mut [f32]) -> f32 {
    if reach.is_empty() {
        return 0.0;
    }
    reach.sort_unstable_by(f32::total_cmp);
    reach[((reach.len() - 1) as f32 * REACH_QUANTILE).round() as usize]
}

/// A bone's radii with the slices no point fell in taken from the nearest one that has one.
fn filled(radius: [f32; SAMPLES]) -> [f32; SAMPLES] {
    let known: Vec<usize> = (0..SAMPLES).filter(|&k| radius[k] > 0.0).collect();
    if known.is_empty() {
        return radius;
    }
    std::array::from_fn(|k| {
        let nearest = known.iter().min_by_key(|&&j| j.abs_diff(k)).copied().unwrap_or(k);
        radius[nearest]
    })
}

/// The motion with its legs kept apart, and what the edit did; `None` for the motion when
/// nothing needed turning.
pub fn apart(expected: &Expected<'_>, bvh: &Bvh, fit: &Fit, shapes: &LegShapes) -> (Option<Bvh>, LegsReport) {
    let played = Played::new(expected);
    let n = played.positions.len();
    let needs: Vec<(f32, f32)> = (0..n)
        .into_par_iter()
        .map(|f| {
            let p = &played.positions[f];
            shapes.turn_needed(&|j: JointId| p[j.index()])
        })
        .collect();
    let before = needs.iter().map(|n| n.1).fold(0.0, f32::max);
    let need: Vec<f32> = needs.iter().map(|n| n.0).collect();
    let dt = bvh.motion.frame_time_secs;
    let turn = smooth_drop(&need, (BLEND_SECS / dt).round().max(1.0) as usize);
    let mut report = LegsReport {
        frames_turned: turn.iter().filter(|t| **t > 0.0).count(),
        max_turn_deg: turn.iter().copied().fold(0.0, f32::max).to_degrees(),
        overlap_before_mm: before * 1e3,
        overlap_after_mm: 0.0,
    };
    if report.frames_turned == 0 {
        return (None, report);
    }
    let mut edited = bvh.clone();
    let c = fit.scene_from_bvh.rotation;
    let mut world = Vec::new();
    let mut after = 0.0f32;
    for (f, (&turn, p)) in turn.iter().zip(&played.positions).enumerate() {
        if turn == 0.0 {
            continue;
        }
        let at = |j: JointId| p[j.index()];
        after = after.max(shapes.excess(&at, turn));
        let start = f * bvh.motion.channel_count;
        let frame = &mut edited.motion.values[start..start + bvh.motion.channel_count];
        pose::world_transforms(bvh, Some(frame), fit.reading, &mut world);
        let mut turns: Vec<Option<Quat>> = vec![None; bvh.joints.len()];
        let mut holds: Vec<Option<Quat>> = vec![None; bvh.joints.len()];
        for (leg, q) in shapes.legs.iter().zip(shapes.turns(&at, turn)) {
            if let Some(q) = q {
                turns[leg.up.index()] = Some(c.inverse() * q * c);
                holds[leg.foot.index()] = Some(Quat::IDENTITY);
            }
        }
        write_turns(bvh, &world, &turns, &holds, frame);
    }
    report.overlap_after_mm = after.max(0.0) * 1e3;
    (Some(edited), report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_slice_takes_its_nearest_neighbours_radius() {
        let mut r = [0.0; SAMPLES];
        r[3] = 0.05;
        r[9] = 0.07;
        let f = filled(r);
        assert_eq!((f[0], f[5], f[7], f[11]), (0.05, 0.05, 0.07, 0.07));
        assert_eq!(filled([0.0; SAMPLES]), [0.0; SAMPLES]);
    }
}
