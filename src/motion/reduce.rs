//! `--max-error-mm E`: keyframe reduction bounded by the skin. Frames are dropped while every
//! vertex of every skinned mesh stays within E of the full-rate deformation at every frame
//! time, with the glTF LINEAR rules the engines apply (translations lerped, rotations
//! slerped between the kept keys); a channel that never changes keeps one key.
//!
//! The bound is proved, not sampled. A skinned vertex is a convex combination of its joints'
//! rigid transforms of it, so its error is at most the largest error of those transforms at
//! that vertex. The error of a rigid transform, `|(M' - M) v|`, is a convex function of `v`,
//! so over a box it is largest at a corner. A joint's vertices stand for themselves, or, on a
//! dense scan, are put in cubes of [`CELL_M`] in the joint's own bind frame whose corners stand
//! for them: a bounded number of points per body whatever the scan's resolution. At each
//! frame the reduction poses those points with the full-rate and the reduced skeleton, and
//! takes the largest distance.
//!
//! Two greedy sweeps. The first is over frames: from a kept frame, the next is kept as far on
//! as every frame between stays within the bound with every channel interpolated, at most
//! [`MAX_STRETCH`] frames on. The second is per channel: each drops more of those keys while
//! the joints it moves stay within the bound, the other channels as they are kept (the
//! fingers of a still hand keep few keys where the arm needs many). Channels that keep the
//! same frames share one set of key times in the file. The bound is then measured again over
//! every frame with what is kept.

use std::collections::HashSet;

use glam::{IVec3, Mat4, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::bake::Clip;
use crate::export::{JointNode, SkinnedMesh};

/// The cube size that stands for a dense scan's vertices, metres. The bound it gives is at
/// most the rotation error times the cube's diagonal above the vertices' own: 0.06 mm for a
/// tenth of a degree.
pub const CELL_M: f32 = 0.02;

/// The longest stretch between two kept frames: long enough that a still moment costs next to
/// nothing, short enough that the sweep stays linear in the frames.
pub const MAX_STRETCH: usize = 64;

/// What the reduction kept and what it proved.
#[derive(Debug, Clone, Serialize)]
pub struct ReductionReport {
    /// The bound asked for, millimetres.
    pub max_error_mm: f32,
    /// The proved bound of the kept keys over every vertex and frame time, millimetres.
    pub bound_mm: f32,
    /// The largest distance the check measured between the file and the full-rate
    /// deformation over every vertex and frame time, millimetres.
    pub checked_mm: Option<f32>,
    /// Frames of the full-rate clip.
    pub frames: usize,
    /// Frames the first, shared sweep kept (each channel keeps these or fewer).
    pub frames_kept: usize,
    /// Keys before (every frame on every channel).
    pub keys_before: usize,
    /// Keys written.
    pub keys_after: usize,
    /// Milliseconds the reduction took.
    pub time_ms: f64,
}

/// Per joint, the points (in its bind frame) that stand for every vertex it moves: its
/// vertices themselves, or the corners of the cubes they occupy where those are fewer.
fn stand_ins(joints: &[JointNode], meshes: &[SkinnedMesh]) -> Vec<Vec<Vec3>> {
    let mut vertices: Vec<Vec<Vec3>> = vec![Vec::new(); joints.len()];
    for mesh in meshes {
        for (p, inf) in mesh.positions.iter().zip(&mesh.influences) {
            for (j, w) in inf.joints().into_iter().zip(inf.weights()) {
                if w != 0.0 {
                    vertices[usize::from(j)].push(joints[usize::from(j)].joint_from_model.transform_point3(*p));
                }
            }
        }
    }
    vertices
        .into_iter()
        .map(|vertices| {
            let cells: HashSet<IVec3> = vertices.iter().map(|p| (*p / CELL_M).floor().as_ivec3()).collect();
            let corners: HashSet<IVec3> = cells
                .iter()
                .flat_map(|c| (0..8).map(move |k| *c + IVec3::new(k & 1, (k >> 1) & 1, (k >> 2) & 1)))
                .collect();
            let mut points: Vec<Vec3> = if corners.len() >= vertices.len() {
                vertices
            } else {
                corners.into_iter().map(|c| c.as_vec3() * CELL_M).collect()
            };
            // Farthest from the joint first: a turn moves them most, so a stretch that does
            // not fit is found out after a few points. Ties by position, for one order.
            points.sort_by(|a, b| {
                b.length_squared()
                    .total_cmp(&a.length_squared())
                    .then(a.to_array().partial_cmp(&b.to_array()).unwrap_or(std::cmp::Ordering::Equal))
            });
            points
        })
        .collect()
}

/// `model_from_joint` per joint, from each joint's local rotation and translation.
fn world(joints: &[JointNode], local: impl Fn(usize) -> Mat4) -> Vec<Mat4> {
    let mut out: Vec<Mat4> = Vec::with_capacity(joints.len());
    for (j, joint) in joints.iter().enumerate() {
        let m = local(j);
        out.push(joint.parent.map_or(m, |p| out[p] * m));
    }
    out
}

/// The pose at `f` of `clip` interpolated between its frames `a` and `b` (`a <= f <= b`).
fn between(joints: &[JointNode], clip: &Clip, a: usize, b: usize, f: usize) -> Vec<Mat4> {
    let u = if b > a { (f - a) as f32 / (b - a) as f32 } else { 0.0 };
    world(joints, |j| {
        let track = &clip.tracks[j];
        let rotation = track.rotations[a].slerp(track.rotations[b], u);
        let translation = track.translations.as_ref().map_or(joints[j].translation, |t| t[a].lerp(t[b], u));
        Mat4::from_rotation_translation(rotation, translation)
    })
}

/// The largest distance between two poses of the stand-in points.
fn distance(points: &[Vec<Vec3>], a: &[Mat4], b: &[Mat4]) -> f32 {
    points
        .par_iter()
        .zip(a)
        .zip(b)
        .map(|((p, a), b)| {
            p.iter().map(|p| a.transform_point3(*p).distance(b.transform_point3(*p))).fold(0.0, f32::max)
        })
        .reduce(|| 0.0, f32::max)
}

/// Keys in a clip.
fn keys(clip: &Clip) -> usize {
    clip.tracks.iter().map(|t| t.rotations.len() + t.translations.as_ref().map_or(0, Vec::len)).sum()
}

/// The kept frames of a channel: `frames`, or the first alone when the values never change.
fn channel_frames<T: Copy + PartialEq>(values: &[T], frames: &[u32]) -> Vec<u32> {
    if values.iter().all(|v| *v == values[0]) {
        vec![0]
    } else {
        frames.to_vec()
    }
}

/// Which keys each channel keeps, as frames of the full clip, and the poses they give.
struct Kept<'a> {
    full: &'a Clip,
    joints: &'a [JointNode],
    /// Per joint, the frames of its rotation keys.
    rotations: Vec<Vec<u32>>,
    /// Per joint, the frames of its translation keys, where it has a translation channel.
    translations: Vec<Option<Vec<u32>>>,
}

/// Where `f` falls between the kept `frames`: the keys around it and how far between.
fn around(frames: &[u32], f: usize) -> (usize, usize, f32) {
    let k = frames.partition_point(|&x| x as usize <= f).saturating_sub(1);
    let a = frames[k] as usize;
    match frames.get(k + 1) {
        Some(&b) if a < f => (a, b as usize, (f - a) as f32 / (b as usize - a) as f32),
        _ => (a, a, 0.0),
    }
}

/// A channel's interpolation at a frame: between frames `a` and `b`, `u` of the way.
type Span = (usize, usize, f32);

impl Kept<'_> {
    /// The pose at frame `f`, with channel `channel` (joint, translation or not) interpolated
    /// over `span` instead of its kept keys.
    fn pose(&self, f: usize, channel: Option<(usize, bool, Span)>) -> Vec<Mat4> {
        world(self.joints, |j| {
            let track = &self.full.tracks[j];
            let over = |translation: bool, frames: &[u32]| match channel {
                Some((c, t, span)) if c == j && t == translation => span,
                _ => around(frames, f),
            };
            let (a, b, u) = over(false, &self.rotations[j]);
            let rotation = track.rotations[a].slerp(track.rotations[b], u);
            let translation = match (&track.translations, &self.translations[j]) {
                (Some(t), Some(frames)) => {
                    let (a, b, u) = over(true, frames);
                    t[a].lerp(t[b], u)
                }
                _ => self.joints[j].translation,
            };
            Mat4::from_rotation_translation(rotation, translation)
        })
    }
}

/// Per joint, itself and every joint below it.
fn subtrees(joints: &[JointNode]) -> Vec<Vec<usize>> {
    let mut below: Vec<Vec<usize>> = (0..joints.len()).map(|j| vec![j]).collect();
    for j in (0..joints.len()).rev() {
        if let Some(p) = joints[j].parent {
            let mine = below[j].clone();
            below[p].extend(mine);
        }
    }
    below
}

/// The second pass, channel by channel: each drops more of the shared keys while the joints
/// it moves stay within `max_error_m` of the full pose (the other channels as they are kept).
fn thin_channels(kept: &mut Kept<'_>, points: &[Vec<Vec3>], poses: &[Vec<Mat4>], max_error_m: f32) {
    let max_sq = max_error_m * max_error_m;
    let below = subtrees(kept.joints);
    let channels: Vec<(usize, bool)> = (0..kept.joints.len())
        .flat_map(|j| std::iter::once((j, false)).chain(kept.translations[j].is_some().then_some((j, true))))
        .collect();
    for (j, translation) in channels {
        let keys =
            if translation { kept.translations[j].clone().unwrap_or_default() } else { kept.rotations[j].clone() };
        let fits = |kept: &Kept<'_>, a: usize, b: usize| {
            (a + 1..b).all(|f| {
                let span = (a, b, (f - a) as f32 / (b - a) as f32);
                let pose = kept.pose(f, Some((j, translation, span)));
                below[j].iter().all(|&k| {
                    points[k].iter().all(|p| {
                        pose[k].transform_point3(*p).distance_squared(poses[f][k].transform_point3(*p)) <= max_sq
                    })
                })
            })
        };
        let mut thinned = vec![keys[0]];
        let mut i = 0;
        while i + 1 < keys.len() {
            let mut k = i + 1;
            while k + 1 < keys.len()
                && (keys[k + 1] - keys[i]) as usize <= MAX_STRETCH
                && fits(kept, keys[i] as usize, keys[k + 1] as usize)
            {
                k += 1;
            }
            thinned.push(keys[k]);
            i = k;
        }
        // Its own keys need key times of their own: taken only where they cost less than the
        // shared keys, whose times the file holds anyway (a rotation key is 16 bytes, a
        // translation 12, a time 4).
        let value = if translation { 12 } else { 16 };
        if (value + 4) * thinned.len() >= value * keys.len() {
            continue;
        }
        if translation {
            kept.translations[j] = Some(thinned);
        } else {
            kept.rotations[j] = thinned;
        }
    }
}

/// The clip with frames dropped while every vertex of `meshes` stays within `max_error_m` of
/// `full`'s deformation at every frame time; a clip of fewer than three frames as it is.
pub fn reduce(full: &Clip, joints: &[JointNode], meshes: &[SkinnedMesh], max_error_m: f32) -> (Clip, ReductionReport) {
    let start = std::time::Instant::now();
    let n = full.times_secs.len();
    if n < 3 {
        // Nothing between two keys to drop.
        let report = ReductionReport {
            max_error_mm: max_error_m * 1e3,
            bound_mm: 0.0,
            checked_mm: None,
            frames: n,
            frames_kept: n,
            keys_before: keys(full),
            keys_after: keys(full),
            time_ms: 0.0,
        };
        return (full.clone(), report);
    }
    let points = stand_ins(joints, meshes);
    let poses: Vec<Vec<Mat4>> = (0..n).map(|f| between(joints, full, f, f, f)).collect();
    let max_sq = max_error_m * max_error_m;
    let fits = |a: usize, b: usize| {
        (a + 1..b).all(|f| {
            let pose = between(joints, full, a, b, f);
            points.par_iter().zip(&pose).zip(&poses[f]).all(|((p, m), full)| {
                p.iter().all(|p| m.transform_point3(*p).distance_squared(full.transform_point3(*p)) <= max_sq)
            })
        })
    };
    let mut frames = vec![0u32];
    let mut a = 0usize;
    while a + 1 < n {
        let mut b = a + 1;
        while b + 1 < n && b + 1 - a <= MAX_STRETCH && fits(a, b + 1) {
            b += 1;
        }
        frames.push(b as u32);
        a = b;
    }
    let mut kept = Kept {
        full,
        joints,
        rotations: full.tracks.iter().map(|t| channel_frames(&t.rotations, &frames)).collect(),
        translations: full.tracks.iter().map(|t| t.translations.as_ref().map(|v| channel_frames(v, &frames))).collect(),
    };
    thin_channels(&mut kept, &points, &poses, max_error_m);
    // The bound of what is kept, over every frame and joint.
    let bound = (0..n).map(|f| distance(&points, &kept.pose(f, None), &poses[f])).fold(0.0, f32::max);
    let mut clip = full.clone();
    for ((track, rotations), translations) in clip.tracks.iter_mut().zip(kept.rotations).zip(kept.translations) {
        track.rotations = rotations.iter().map(|&f| track.rotations[f as usize]).collect();
        track.rotation_frames = Some(rotations);
        if let (Some(t), Some(frames)) = (&mut track.translations, translations) {
            *t = frames.iter().map(|&f| t[f as usize]).collect();
            track.translation_frames = Some(frames);
        }
    }
    let report = ReductionReport {
        max_error_mm: max_error_m * 1e3,
        bound_mm: bound * 1e3,
        checked_mm: None,
        frames: n,
        frames_kept: frames.len(),
        keys_before: keys(full),
        keys_after: keys(&clip),
        time_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    (clip, report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::Track;
    use crate::skin::Influences;
    use glam::Quat;

    /// One joint turning about y: at a steady rate the middle frames go, where it turns back
    /// the turning frame stays, and the proved bound holds at the stand-in points.
    #[test]
    fn a_steady_turn_keeps_its_ends_and_a_turn_back_keeps_its_corner() {
        let joint = JointNode {
            name: "j".into(),
            parent: None,
            translation: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            joint_from_model: Mat4::IDENTITY,
        };
        let mesh = SkinnedMesh {
            positions: vec![Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 0.5, 0.0)],
            influences: vec![Influences::single(0); 2],
            ..SkinnedMesh::default()
        };
        let angles = [0.0f32, 0.1, 0.2, 0.3, 0.4, 0.3, 0.2];
        let clip = Clip {
            times_secs: (0..angles.len()).map(|f| f as f32 * 0.1).collect(),
            tracks: vec![Track {
                rotations: angles.iter().map(|a| Quat::from_rotation_y(*a)).collect(),
                translations: None,
                rotation_frames: None,
                translation_frames: None,
            }],
        };
        let (reduced, report) = reduce(&clip, &[joint], &[mesh], 1e-3);
        assert_eq!(reduced.tracks[0].rotation_frames.as_deref(), Some(&[0, 4, 6][..]));
        assert_eq!(report.frames_kept, 3);
        assert!(report.bound_mm <= 1.0, "{report:?}");
    }

    #[test]
    fn a_still_channel_keeps_one_key() {
        assert_eq!(channel_frames(&[1.0, 1.0, 1.0], &[0, 2]), vec![0]);
        assert_eq!(channel_frames(&[1.0, 2.0, 1.0], &[0, 2]), vec![0, 2]);
    }
}
