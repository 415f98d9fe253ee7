//! Animation channels (DESIGN §5): per joint and frame, the BVH's local rotation in scene
//! axes, and the translation of the root and of joints with position channels, scaled as
//! the fit says.
//!
//! Takes the `Bvh` and the `Fit`; returns a `Clip` with one key per BVH frame, times
//! from 0, quaternions unit length and sign-continuous between frames.

use glam::{Quat, Vec3};

use crate::bvh::pose::{local_rotation, local_translation};
use crate::bvh::Bvh;
use crate::fit::Fit;

/// One joint's keys.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Local rotation per frame, scene axes.
    pub rotations: Vec<Quat>,
    /// Local translation per frame (the root, and joints with position channels).
    pub translations: Option<Vec<Vec3>>,
    /// The clip frames the rotation keys stand at, when a reduction kept only some
    /// (`None`: one key per frame).
    pub rotation_frames: Option<Vec<u32>>,
    /// The clip frames the translation keys stand at, as for rotations.
    pub translation_frames: Option<Vec<u32>>,
}

/// The animation: key times and a track per BVH joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    /// Seconds from 0, one per frame, strictly increasing.
    pub times_secs: Vec<f32>,
    /// Per BVH joint, in joint order.
    pub tracks: Vec<Track>,
}

/// Bakes every frame.
pub fn bake(bvh: &Bvh, fit: &Fit) -> Clip {
    let frames = bvh.motion.frame_count();
    let c = fit.scene_from_bvh;
    let times_secs = (0..frames).map(|f| (f as f64 * bvh.motion.frame_time_secs) as f32).collect();
    let tracks = bvh
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let mut rotations: Vec<Quat> = Vec::with_capacity(frames);
            let moves = joint.is_root() || joint.has_position_channels();
            let mut translations = moves.then(|| Vec::with_capacity(frames));
            for f in 0..frames {
                let values = joint.values(bvh.motion.frame(f).unwrap_or(&[]));
                let mut q = c.rotation(local_rotation(&joint.channels, values)).normalize();
                if rotations.last().is_some_and(|p| p.dot(q) < 0.0) {
                    q = -q;
                }
                rotations.push(q);
                if let Some(t) = translations.as_mut() {
                    let local = local_translation(joint, values, fit.reading);
                    t.push(if joint.is_root() { fit.root_translation(local) } else { fit.scale[j] * c.vector(local) });
                }
            }
            Track { rotations, translations, rotation_frames: None, translation_frames: None }
        })
        .collect();
    Clip { times_secs, tracks }
}
