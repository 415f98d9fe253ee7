//! `--legs apart` (the default): the legs kept from passing through each other, and the
//! hands from sinking into the hips.
//!
//! A motion captured on one body and played on another with fuller legs can swing one leg
//! through the other: the actor's legs passed close, the body's are wider (a narrow walk,
//! where each foot lands near the line of the other). Arms hanging at the sides of wider
//! hips put the hands into them the same way. Nothing in linear blend skinning can keep the
//! skin, or a garment on it, out of the other limb then; only the motion can.
//!
//! Each limb is a chain of spheres along its bones, [`SAMPLES`] a bone, each as wide as the
//! body and its garments reach towards the other limb there at rest: the legs (thigh, shank
//! and, with a toes joint, the foot) towards each other, and each forearm and hand towards
//! the thigh below it, and that thigh towards the shoulder. At every frame the overlap of
//! two chains beyond their overlap at rest (where the thighs meet at the crotch) is found;
//! where there is any, both legs turn out at the hip, in the plane of the leg and the hips,
//! by the smallest angle (in steps of [`STEP_DEG`], up to [`MAX_SPREAD_DEG`]) that removes
//! it, the feet keeping their world rotation so the soles stay as they were. Then, with the
//! legs so turned, each arm turns out at the shoulder the same way, off its thigh. Each
//! angle is the largest need within [`BLEND_SECS`] either side, then its mean over the same
//! window (as the feet's drop): it covers every need and eases in and out. Nothing else
//! moves. The edit is written into the BVH's own channels, so the later stages read it as a
//! captured motion.

use glam::{Quat, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::bvh::pose;
use crate::bvh::{Bvh, JointId};
use crate::expect::Expected;
use crate::fit::{Fit, Role};

use super::limbs::{cover_and_ease, legs, write_turns, Leg, Played};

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
    /// Frames where an arm was turned out, off its own thigh.
    pub arm_frames_turned: usize,
    /// The largest turn out of an arm, degrees.
    pub arm_max_turn_deg: f32,
}

/// Spheres along a bone, from joint `from` towards `to`, each sphere's radius (0 for a
/// slice left out).
#[derive(Debug, Clone)]
struct Bone {
    from: JointId,
    to: JointId,
    radius: [f32; SAMPLES],
    /// The foot: carried along by the ankle without turning (its world rotation is kept).
    carried: bool,
}

/// A limb as spheres along its bones, and how it turns out: about `pivot` (a hip or a
/// shoulder), in the plane of the line from it to `end` and the line `out` (from the second
/// joint to the first).
#[derive(Debug, Clone)]
struct Chain {
    pivot: JointId,
    end: JointId,
    out: (JointId, JointId),
    bones: Vec<Bone>,
}

/// Two chains kept apart, and their overlap at rest, each sphere of the first against each
/// of the second (first after first, second within).
#[derive(Debug, Clone)]
struct Pair {
    chains: [Chain; 2],
    allowed: Vec<f32>,
}

/// The limbs kept apart: the legs against each other, and each forearm and hand against
/// its own thigh (a hand that would sink into the hip).
#[derive(Debug, Clone)]
pub struct LimbShapes {
    legs: [Leg; 2],
    pair: Pair,
    /// Per side, the arm against its thigh; the thigh moves with the legs' turn.
    arms: Vec<Pair>,
}

/// Where sample `k` of a bone lies along it, 0 at `from` and 1 at `to`.
fn along(k: usize) -> f32 {
    (k as f32 + 0.5) / SAMPLES as f32
}

/// A bone to measure: its joints, the line it reaches along (across the bone, from the first
/// joint towards the second at rest: the limb's own root towards the other limb's), the share
/// of it left out from its start, whether it is carried.
type Wanted = (JointId, JointId, (JointId, JointId), f32, bool);

impl LimbShapes {
    /// The limbs of `bvh` coincided by `fit`, shaped by `points` (scene space, the bind pose:
    /// the body's own vertices and its garments'); `None` when the motion has no two legs
    /// whose joints can be turned.
    pub fn measure(bvh: &Bvh, fit: &Fit, points: &[&[Vec3]]) -> Option<LimbShapes> {
        let legs = legs(bvh, fit).ok()?;
        let rest = |j: JointId| fit.bind_world[j.index()].translation;
        let children = bvh.children();
        let leg_bones = |side: usize| -> Vec<Wanted> {
            let (leg, other) = (legs[side], (legs[side].up, legs[1 - side].up));
            let mut b = vec![(leg.up, leg.lower, other, THIGH_FREE, false), (leg.lower, leg.foot, other, 0.0, false)];
            b.extend(leg.toes.map(|t| (leg.foot, t, other, 0.0, true)));
            b
        };
        // The arms: forearm and hand (to the hand's first child) against the thigh below the
        // shoulder; each with its shoulder and the other shoulder.
        let arm = |side: usize, [lower, hand, shoulder, other]: [Role; 4]| {
            let get = |r: Role| fit.mapping.get(r);
            let (lower, hand, shoulder, other) = (get(lower)?, get(hand)?, get(shoulder)?, get(other)?);
            let leg = legs[side];
            let mut bones: Vec<Wanted> = vec![(lower, hand, (shoulder, leg.up), 0.0, false)];
            bones.extend(children[hand.index()].first().map(|&f| (hand, f, (shoulder, leg.up), 0.0, false)));
            let thigh: Vec<Wanted> = vec![(leg.up, leg.lower, (leg.up, shoulder), 0.0, false)];
            Some((bones, thigh, shoulder, other))
        };
        let arms: Vec<_> = [
            arm(0, [Role::LeftLowerArm, Role::LeftHand, Role::LeftUpperArm, Role::RightUpperArm]),
            arm(1, [Role::RightLowerArm, Role::RightHand, Role::RightUpperArm, Role::LeftUpperArm]),
        ]
        .into_iter()
        .flatten()
        .collect();
        let mut wanted: Vec<Wanted> = leg_bones(0).into_iter().chain(leg_bones(1)).collect();
        for (bones, thigh, _, _) in &arms {
            wanted.extend(bones.iter().chain(thigh).copied());
        }
        let reach = reach_of(&bones_besides(fit, &wanted), &rest, &wanted, points);
        let mut radii = reach.into_iter();
        let mut chain = |bones: &[Wanted], pivot: JointId, end: JointId, out: (JointId, JointId)| Chain {
            pivot,
            end,
            out,
            bones: bones
                .iter()
                .map(|&(from, to, _, free, carried)| {
                    let mut radius = filled(radii.next().unwrap_or([0.0; SAMPLES]));
                    for (k, r) in radius.iter_mut().enumerate() {
                        if along(k) < free {
                            *r = 0.0;
                        }
                    }
                    Bone { from, to, radius, carried }
                })
                .collect(),
        };
        let (l, r) = (legs[0], legs[1]);
        let pair = Pair {
            chains: [
                chain(&leg_bones(0), l.up, l.foot, (l.up, r.up)),
                chain(&leg_bones(1), r.up, r.foot, (r.up, l.up)),
            ],
            allowed: Vec::new(),
        };
        // In the order their reach was measured in.
        let arms: Vec<Pair> = arms
            .iter()
            .map(|(bones, thigh, shoulder, other)| {
                let (hand, leg) = (bones[0].1, thigh[0].0);
                let arm = chain(bones, *shoulder, hand, (*shoulder, *other));
                Pair { chains: [arm, chain(thigh, leg, leg, (leg, leg))], allowed: Vec::new() }
            })
            .collect();
        let mut shapes = LimbShapes { legs, pair, arms };
        for p in std::iter::once(&mut shapes.pair).chain(&mut shapes.arms) {
            let spheres = p.spheres(&|j| rest(j), [None, None]);
            p.allowed = overlaps(&spheres, None).collect();
        }
        Some(shapes)
    }
}

/// The `wanted` bones, and besides them the trunk, the shoulders and the upper arms (by their
/// roles): the bones a point of the body may be nearer to instead (a point of the waist is
/// not the forearm's). The bones from the hips to the thighs are not among them: they run
/// through the top of the thighs, and would take its points.
fn bones_besides(fit: &Fit, wanted: &[Wanted]) -> Vec<(JointId, JointId)> {
    use Role::{
        Head, Hips, LeftLowerArm, LeftShoulder, LeftUpperArm, Neck, RightLowerArm, RightShoulder, RightUpperArm,
    };
    let mut bones: Vec<(JointId, JointId)> = wanted.iter().map(|&(from, to, ..)| (from, to)).collect();
    for (a, b) in [
        (Hips, Neck),
        (Neck, Head),
        (Neck, LeftShoulder),
        (LeftShoulder, LeftUpperArm),
        (LeftUpperArm, LeftLowerArm),
        (Neck, RightShoulder),
        (RightShoulder, RightUpperArm),
        (RightUpperArm, RightLowerArm),
    ] {
        if let (Some(a), Some(b)) = (fit.mapping.get(a), fit.mapping.get(b)) {
            if !bones.contains(&(a, b)) {
                bones.push((a, b));
            }
        }
    }
    bones
}

/// Per wanted bone, how far the points reach towards its joint at each slice: each point
/// is taken by its nearest of `bones` at rest, and counts for the wanted bones on that bone
/// whose direction it lies within [`MEDIAL_COS`] of.
fn reach_of(
    bones: &[(JointId, JointId)],
    rest: &dyn Fn(JointId) -> Vec3,
    wanted: &[Wanted],
    points: &[&[Vec3]],
) -> Vec<[f32; SAMPLES]> {
    let bones: Vec<(JointId, JointId)> =
        bones.iter().copied().filter(|&(p, j)| rest(p).distance(rest(j)) > 1e-3).collect();
    let lines: Vec<(Vec3, Vec3)> = bones.iter().map(|&(a, b)| (rest(a), rest(b))).collect();
    // Per wanted bone, its place among the skeleton's bones and the direction to its joint.
    let towards: Vec<(Option<usize>, Vec3)> = wanted
        .iter()
        .map(|&(from, to, (origin, target), _, _)| {
            let (a, b) = (rest(from), rest(to));
            let d = (b - a).normalize_or_zero();
            let v = rest(target) - rest(origin);
            (bones.iter().position(|&bone| bone == (from, to)), (v - d * v.dot(d)).normalize_or_zero())
        })
        .collect();
    let found: Vec<(usize, f32)> = points
        .par_iter()
        .flat_map(|p| p.par_iter())
        .flat_map_iter(|&p| {
            let nearest = lines
                .iter()
                .enumerate()
                .map(|(k, &(a, b))| {
                    let ab = b - a;
                    let t = (p - a).dot(ab) / ab.length_squared().max(1e-12);
                    (k, t, p.distance(a + ab * t.clamp(0.0, 1.0)))
                })
                .min_by(|x, y| x.2.total_cmp(&y.2));
            let mut out = Vec::new();
            if let Some((k, t, _)) = nearest.filter(|n| (0.0..1.0).contains(&n.1)) {
                let (a, b) = lines[k];
                let off = p - (a + (b - a) * t);
                let r = off.length();
                for (w, &(place, dir)) in towards.iter().enumerate() {
                    if place == Some(k) && r <= MAX_REACH_M && off.dot(dir) >= MEDIAL_COS * r {
                        out.push((w * SAMPLES + ((t * SAMPLES as f32) as usize).min(SAMPLES - 1), r));
                    }
                }
            }
            out
        })
        .collect();
    let mut slices = vec![Vec::new(); wanted.len() * SAMPLES];
    for (slice, r) in found {
        slices[slice].push(r);
    }
    slices.chunks_mut(SAMPLES).map(|bone| std::array::from_fn(|s| quantile(&mut bone[s]))).collect()
}

impl Pair {
    /// Both chains' spheres with joints at `at`, each turned about its pivot by its entry of
    /// `turns` (a carried bone moved with its start, without turning).
    fn spheres(&self, at: &dyn Fn(JointId) -> Vec3, turns: [Option<Quat>; 2]) -> [Vec<(Vec3, f32)>; 2] {
        [0, 1].map(|side| {
            let chain = &self.chains[side];
            let pivot = at(chain.pivot);
            let moved = |p: Vec3| turns[side].map_or(p, |q| pivot + q * (p - pivot));
            let mut out = Vec::with_capacity(chain.bones.len() * SAMPLES);
            for bone in &chain.bones {
                let (a, b) = (at(bone.from), at(bone.to));
                for (k, &r) in bone.radius.iter().enumerate() {
                    let p = a + (b - a) * along(k);
                    let p = if bone.carried { moved(a) + (p - a) } else { moved(p) };
                    out.push((p, r));
                }
            }
            out
        })
    }

    /// The largest overlap of the chains at joints `at`, those of `turning` turned out by
    /// `turn` radians, beyond their overlap at rest, metres (negative when they are apart).
    fn excess(&self, at: &dyn Fn(JointId) -> Vec3, turning: [bool; 2], turn: f32) -> f32 {
        let turns = if turn == 0.0 { [None, None] } else { self.turns(at, turning, turn) };
        let spheres = self.spheres(at, turns);
        overlaps(&spheres, Some(&self.allowed)).fold(f32::NEG_INFINITY, f32::max)
    }

    /// The turns out of the chains of `turning` by `angle` radians at joints `at` (scene
    /// space): about the pivot, in the plane of the pivot-to-end line and the `out` line.
    fn turns(&self, at: &dyn Fn(JointId) -> Vec3, turning: [bool; 2], angle: f32) -> [Option<Quat>; 2] {
        [0, 1].map(|side| {
            let chain = &self.chains[side];
            let out = at(chain.out.0) - at(chain.out.1);
            let limb = at(chain.end) - at(chain.pivot);
            let axis = limb.cross(out);
            (turning[side] && axis.length() > 1e-6 * limb.length() * out.length())
                .then(|| Quat::from_axis_angle(axis.normalize(), angle))
        })
    }

    /// The smallest turn out (radians) of the chains of `turning` that leaves no overlap
    /// beyond rest at joints `at`, with the overlap before: 0 when there is none; the one of
    /// least overlap when no turn up to the largest removes it.
    fn turn_needed(&self, at: &dyn Fn(JointId) -> Vec3, turning: [bool; 2]) -> (f32, f32) {
        let before = self.excess(at, turning, 0.0);
        if before <= 0.0 {
            return (0.0, before);
        }
        let steps = (MAX_SPREAD_DEG / STEP_DEG).round() as usize;
        let mut least = (0.0, before);
        for s in 1..=steps {
            let turn = (s as f32 * STEP_DEG).to_radians();
            let e = self.excess(at, turning, turn);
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

/// Each pair's overlap of the first chain's spheres with the second's (first after first,
/// second within), less its entry of `allowed` when given.
fn overlaps<'a>(spheres: &'a [Vec<(Vec3, f32)>; 2], allowed: Option<&'a [f32]>) -> impl Iterator<Item = f32> + 'a {
    let second = &spheres[1];
    spheres[0].iter().flat_map(move |&(p, r)| second.iter().map(move |&(q, s)| r + s - p.distance(q))).enumerate().map(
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

/// The motion with its legs kept apart and its hands off the thighs, and what the edit did;
/// `None` for the motion when nothing needed turning.
pub fn apart(expected: &Expected<'_>, bvh: &Bvh, fit: &Fit, shapes: &LimbShapes) -> (Option<Bvh>, LegsReport) {
    let played = Played::new(expected);
    let n = played.positions.len();
    let dt = bvh.motion.frame_time_secs;
    let window = (BLEND_SECS / dt).round().max(1.0) as usize;
    let both = [true, true];
    let needs: Vec<(f32, f32)> = (0..n)
        .into_par_iter()
        .map(|f| {
            let p = &played.positions[f];
            shapes.pair.turn_needed(&|j: JointId| p[j.index()], both)
        })
        .collect();
    let before = needs.iter().map(|n| n.1).fold(0.0, f32::max);
    let need: Vec<f32> = needs.iter().map(|n| n.0).collect();
    let turn = cover_and_ease(&need, window);
    // The joints with the legs turned: where the arms are kept off the thighs.
    let moved: Vec<Vec<Vec3>> = (0..n)
        .into_par_iter()
        .map(|f| {
            let p = &played.positions[f];
            let at = |j: JointId| p[j.index()];
            let mut q = p.clone();
            if turn[f] > 0.0 {
                for (leg, turn) in shapes.legs.iter().zip(shapes.pair.turns(&at, both, turn[f])) {
                    let Some(turn) = turn else { continue };
                    let hip = at(leg.up);
                    for j in [leg.lower, leg.foot] {
                        q[j.index()] = hip + turn * (at(j) - hip);
                    }
                    if let Some(t) = leg.toes {
                        // The foot keeps its world rotation: the toes move with the ankle.
                        q[t.index()] = q[leg.foot.index()] + (at(t) - at(leg.foot));
                    }
                }
            }
            q
        })
        .collect();
    let arm_turns: Vec<Vec<f32>> = shapes
        .arms
        .iter()
        .map(|pair| {
            let need: Vec<f32> =
                moved.par_iter().map(|q| pair.turn_needed(&|j: JointId| q[j.index()], [true, false]).0).collect();
            cover_and_ease(&need, window)
        })
        .collect();
    let turned = |t: &[f32]| t.iter().filter(|t| **t > 0.0).count();
    let largest = |t: &[f32]| t.iter().copied().fold(0.0, f32::max).to_degrees();
    let mut report = LegsReport {
        frames_turned: turned(&turn),
        max_turn_deg: largest(&turn),
        overlap_before_mm: before * 1e3,
        overlap_after_mm: 0.0,
        arm_frames_turned: (0..n).filter(|&f| arm_turns.iter().any(|t| t[f] > 0.0)).count(),
        arm_max_turn_deg: arm_turns.iter().map(|t| largest(t)).fold(0.0, f32::max),
    };
    if report.frames_turned == 0 && report.arm_frames_turned == 0 {
        return (None, report);
    }
    let mut edited = bvh.clone();
    let c = fit.scene_from_bvh.rotation;
    let mut world = Vec::new();
    let mut after = 0.0f32;
    for f in 0..n {
        let arms: Vec<f32> = arm_turns.iter().map(|t| t[f]).collect();
        if turn[f] == 0.0 && arms.iter().all(|t| *t == 0.0) {
            continue;
        }
        let p = &played.positions[f];
        let at = |j: JointId| p[j.index()];
        let start = f * bvh.motion.channel_count;
        let frame = &mut edited.motion.values[start..start + bvh.motion.channel_count];
        pose::world_transforms(bvh, Some(frame), fit.reading, &mut world);
        let mut turns: Vec<Option<Quat>> = vec![None; bvh.joints.len()];
        let mut holds: Vec<Option<Quat>> = vec![None; bvh.joints.len()];
        if turn[f] > 0.0 {
            after = after.max(shapes.pair.excess(&at, both, turn[f]));
            for (leg, q) in shapes.legs.iter().zip(shapes.pair.turns(&at, both, turn[f])) {
                if let Some(q) = q {
                    turns[leg.up.index()] = Some(c.inverse() * q * c);
                    holds[leg.foot.index()] = Some(Quat::IDENTITY);
                }
            }
        }
        for (pair, &t) in shapes.arms.iter().zip(&arms) {
            let q = &moved[f];
            if let (true, [Some(q), _]) = (t > 0.0, pair.turns(&|j: JointId| q[j.index()], [true, false], t)) {
                turns[pair.chains[0].pivot.index()] = Some(c.inverse() * q * c);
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
