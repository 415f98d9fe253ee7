//! Motion edits between the BVH as read and the bake: resampling to a fixed rate, planted
//! feet, and the reduction of the baked keys. The first two produce a new `Bvh` in the file's
//! own units and axes, so every later stage reads the edited motion as it would a file.

pub mod apart;
pub mod euler;
pub mod feet;
mod limbs;
pub mod reduce;
pub mod resample;

use serde::Serialize;

use crate::bake::Clip;
use crate::bvh::Bvh;
use crate::check::ChannelKeys;

pub use reduce::ReductionReport;

/// What the motion stages did: the rate, the feet, the keys.
#[derive(Debug, Clone, Serialize)]
pub struct MotionReport {
    /// Frames of the BVH as read.
    pub frames_read: usize,
    /// Seconds per frame as read.
    pub frame_time_read_secs: f64,
    /// Frames of the written clip (the resampled ones with `--fps`).
    pub frames: usize,
    /// The rate asked for with `--fps`.
    pub fps: Option<f64>,
    /// The keyframe reduction (`--max-error-mm`), with the check's own measure of its error.
    pub reduction: Option<ReductionReport>,
    /// The feet: contacts, sliding, the floor, and what `--feet lock` changed.
    pub feet: Option<feet::FeetReport>,
    /// What `--legs apart` changed.
    pub legs: Option<apart::LegsReport>,
    /// Keys written per channel.
    pub keys: Vec<ChannelKeys>,
    /// Bytes of animation data written.
    pub animation_bytes: usize,
    /// Bytes the same clip takes with a key on every frame.
    pub full_rate_animation_bytes: usize,
}

impl MotionReport {
    /// The report of the motion as read, edited into `clip`; `full` is the clip before any
    /// reduction.
    pub fn new(read: &Bvh, fps: Option<f64>, full: &Clip, clip: &Clip, names: &[String]) -> MotionReport {
        let mut keys = Vec::new();
        for (track, name) in clip.tracks.iter().zip(names) {
            keys.push(ChannelKeys { node: name.clone(), path: "rotation", keys: track.rotations.len() });
            if let Some(t) = &track.translations {
                keys.push(ChannelKeys { node: name.clone(), path: "translation", keys: t.len() });
            }
        }
        MotionReport {
            frames_read: read.motion.frame_count(),
            frame_time_read_secs: read.motion.frame_time_secs,
            frames: clip.times_secs.len(),
            fps,
            reduction: None,
            feet: None,
            legs: None,
            keys,
            animation_bytes: animation_bytes(clip),
            full_rate_animation_bytes: animation_bytes(full),
        }
    }
}

/// The bytes a clip's animation data takes as written: each distinct set of key times once,
/// and every key's value.
pub fn animation_bytes(clip: &Clip) -> usize {
    let mut times = std::collections::BTreeSet::new();
    let mut bytes = 0;
    for track in &clip.tracks {
        bytes += track.rotations.len() * 16;
        times.insert(track.rotation_frames.clone());
        if let Some(t) = &track.translations {
            bytes += t.len() * 12;
            times.insert(track.translation_frames.clone());
        }
    }
    bytes + times.iter().map(|f| 4 * f.as_ref().map_or(clip.times_secs.len(), Vec::len)).sum::<usize>()
}
