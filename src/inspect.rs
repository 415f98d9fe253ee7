//! `bvh2gltf inspect`: a summary of a BVH file, and world positions at chosen frames.
//!
//! Takes a `Bvh`; returns a serialisable `Summary` in the file's own units and axes, so
//! that its positions can be compared joint by joint with other BVH readers.

use serde::Serialize;

use crate::bvh::analyze::{self, ReadingChoice, UpEvidence};
use crate::bvh::pose::{end_site_positions, world_transforms};
use crate::bvh::{Bvh, PositionReading};
use crate::error::Mismatch;

/// Which frames to pose.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum FrameSelection {
    /// None: the summary only.
    #[default]
    None,
    /// These 0-based frames, in this order.
    List(Vec<usize>),
    /// Every frame.
    All,
}

impl std::str::FromStr for FrameSelection {
    type Err = String;

    /// Reads `all`, or a comma-separated list of 0-based frames and `A-B` ranges: `0,10,20-25`.
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        if s.trim().eq_ignore_ascii_case("all") {
            return Ok(FrameSelection::All);
        }
        let number =
            |t: &str| t.trim().parse::<usize>().map_err(|_| format!("expected a frame number, found {:?}", t.trim()));
        let mut frames = Vec::new();
        for part in s.split(',') {
            match part.split_once('-') {
                Some((a, b)) => {
                    let (a, b) = (number(a)?, number(b)?);
                    if b < a {
                        return Err(format!("expected a range A-B with A <= B, found {:?}", part.trim()));
                    }
                    frames.extend(a..=b);
                }
                None => frames.push(number(part)?),
            }
        }
        Ok(FrameSelection::List(frames))
    }
}

/// A joint as the file declares it.
#[derive(Debug, Clone, Serialize)]
pub struct JointSummary {
    /// Name as written.
    pub name: String,
    /// Parent's name, `null` for a ROOT.
    pub parent: Option<String>,
    /// OFFSET, file units.
    pub offset: [f32; 3],
    /// CHANNELS in order, as BVH names them.
    pub channels: Vec<String>,
}

/// An End Site as the file declares it.
#[derive(Debug, Clone, Serialize)]
pub struct EndSiteSummary {
    /// The joint it hangs from.
    pub parent: String,
    /// OFFSET, file units.
    pub offset: [f32; 3],
}

/// World positions in one frame, file units and axes.
#[derive(Debug, Clone, Serialize)]
pub struct PoseSummary {
    /// 0-based frame.
    pub frame: usize,
    /// Every ROOT and JOINT by name, in file order.
    pub positions: serde_json::Map<String, serde_json::Value>,
    /// Every End Site, in the order of [`Summary::end_sites`].
    pub end_sites: Vec<[f32; 3]>,
}

/// What `inspect` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// ROOTs and JOINTs.
    pub joint_count: usize,
    /// End Sites.
    pub end_site_count: usize,
    /// Values per frame.
    pub channel_count: usize,
    /// Complete frames read.
    pub frame_count: usize,
    /// What the `Frames:` line says.
    pub declared_frame_count: u64,
    /// Seconds per frame.
    pub frame_time_secs: f64,
    /// Frames per second.
    pub frame_rate_hz: f64,
    /// From the first frame to the last, seconds.
    pub duration_secs: f64,
    /// The file's up axis, such as `+y`.
    pub up: String,
    /// How `up` was found.
    pub up_evidence: UpEvidence,
    /// Extent of the rest skeleton along `up`, file units.
    pub rest_height_file_units: f32,
    /// How position channels are read, and why.
    pub position_reading: ReadingChoice,
    /// Oddities the reader accepted.
    pub warnings: Vec<String>,
    /// The joints.
    pub joints: Vec<JointSummary>,
    /// The End Sites.
    pub end_sites: Vec<EndSiteSummary>,
    /// Posed frames, when asked for.
    pub poses: Vec<PoseSummary>,
}

/// Summarises a BVH file and poses the selected frames. `reading` overrides the detected
/// reading of position channels.
///
/// # Errors
/// A [`Mismatch`] when a selected frame is past the end of the motion.
pub fn summarize(bvh: &Bvh, frames: &FrameSelection, reading: Option<PositionReading>) -> Result<Summary, Mismatch> {
    let (up, up_evidence) = analyze::up_axis(bvh);
    let mut position_reading = analyze::position_reading(bvh);
    if let Some(r) = reading {
        position_reading.reading = r;
    }
    let frame_count = bvh.motion.frame_count();
    let selected: Vec<usize> = match frames {
        FrameSelection::None => Vec::new(),
        FrameSelection::All => (0..frame_count).collect(),
        FrameSelection::List(list) => list.clone(),
    };
    if let Some(&bad) = selected.iter().find(|&&f| f >= frame_count) {
        return Err(Mismatch::new(
            format!("frames 0 to {} (the motion has {frame_count})", frame_count.saturating_sub(1)),
            format!("frame {bad}"),
        ));
    }
    let name = |id: crate::bvh::JointId| bvh.joint(id).name.clone();
    let mut world = Vec::with_capacity(bvh.joints.len());
    let poses = selected
        .iter()
        .map(|&frame| {
            world_transforms(bvh, bvh.motion.frame(frame), position_reading.reading, &mut world);
            let positions = bvh
                .joints
                .iter()
                .zip(&world)
                .map(|(j, w)| (j.name.clone(), serde_json::json!(w.translation.to_array())))
                .collect();
            let end_sites = end_site_positions(bvh, &world).iter().map(|p| p.to_array()).collect();
            PoseSummary { frame, positions, end_sites }
        })
        .collect();
    Ok(Summary {
        joint_count: bvh.joints.len(),
        end_site_count: bvh.end_sites.len(),
        channel_count: bvh.motion.channel_count,
        frame_count,
        declared_frame_count: bvh.motion.declared_frames,
        frame_time_secs: bvh.motion.frame_time_secs,
        frame_rate_hz: 1.0 / bvh.motion.frame_time_secs,
        duration_secs: bvh.motion.duration_secs(),
        up: up.to_string(),
        up_evidence,
        rest_height_file_units: analyze::rest_height(bvh, up),
        position_reading,
        warnings: bvh.warnings.iter().map(ToString::to_string).collect(),
        joints: bvh
            .joints
            .iter()
            .map(|j| JointSummary {
                name: j.name.clone(),
                parent: j.parent.map(name),
                offset: j.offset.to_array(),
                channels: j.channels.iter().map(ToString::to_string).collect(),
            })
            .collect(),
        end_sites: bvh
            .end_sites
            .iter()
            .map(|s| EndSiteSummary { parent: name(s.parent), offset: s.offset.to_array() })
            .collect(),
        poses,
    })
}

impl Summary {
    /// A human-readable report: one line per fact, a table of joints.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let _ = writeln!(out, "joints:          {} ({} End Sites)", self.joint_count, self.end_site_count);
        let _ = writeln!(out, "channels:        {} per frame", self.channel_count);
        let _ = writeln!(out, "frames:          {} (header: {})", self.frame_count, self.declared_frame_count);
        let _ = writeln!(
            out,
            "frame time:      {} s ({:.3} fps), duration {:.3} s",
            self.frame_time_secs, self.frame_rate_hz, self.duration_secs
        );
        let _ = writeln!(out, "up axis:         {} ({:?})", self.up, self.up_evidence);
        let _ = writeln!(out, "rest height:     {:.4} file units", self.rest_height_file_units);
        let r = &self.position_reading;
        let _ = writeln!(
            out,
            "position reading: {:?} ({} joints at their OFFSET, {} near zero)",
            r.reading, r.at_offset, r.near_zero
        );
        let _ = writeln!(out, "\n{:<28} {:<22} {:>32}  channels", "joint", "parent", "offset");
        for j in &self.joints {
            let [x, y, z] = j.offset;
            let _ = writeln!(
                out,
                "{:<28} {:<22} {:>10.4} {:>10.4} {:>10.4}  {}",
                j.name,
                j.parent.as_deref().unwrap_or("-"),
                x,
                y,
                z,
                j.channels.join(" ")
            );
        }
        for p in &self.poses {
            let _ = writeln!(out, "\nframe {}", p.frame);
            for (name, v) in &p.positions {
                let _ = writeln!(out, "  {name:<28} {v}");
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_lists_and_ranges() {
        assert_eq!("0,10, 3-5".parse(), Ok(FrameSelection::List(vec![0, 10, 3, 4, 5])));
        assert_eq!("ALL".parse(), Ok(FrameSelection::All));
        assert_eq!("1,x".parse::<FrameSelection>(), Err("expected a frame number, found \"x\"".to_owned()));
        assert!("5-2".parse::<FrameSelection>().is_err());
    }
}
