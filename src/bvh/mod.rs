//! The drive skeleton: a BVH file read faithfully (DESIGN §1).
//!
//! Takes a BVH file; returns a `Bvh`: the joint tree with OFFSETs and channels, End Sites,
//! and the motion as one `f32` per channel per frame. Everything here is in the file's own
//! units and axes, with Euler angles in degrees as written; `pose` turns a frame into world
//! transforms (radians inside) and `analyze` finds what the file does not declare (its up
//! axis, its height, how its position channels are meant).

use std::fmt;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

use glam::Vec3;

use crate::error::{Error, Result};
pub use crate::error::{ParseError, ParseErrorKind};

pub mod analyze;
mod lex;
pub(crate) mod parse;
pub mod pose;

pub use crate::space::Axis;
pub use analyze::PositionReading;
pub use parse::{parse_reader, parse_str};

/// Index of a joint in [`Bvh::joints`]. Joints are stored in file order, so a parent always
/// comes before its children.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
pub struct JointId(pub u16);

impl JointId {
    /// The index into [`Bvh::joints`].
    pub fn index(self) -> usize {
        usize::from(self.0)
    }
}

/// One channel of a joint, as named in its CHANNELS line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// `Xposition`, `Yposition`, `Zposition`: a length in file units.
    Position(Axis),
    /// `Xrotation`, `Yrotation`, `Zrotation`: an angle in degrees.
    Rotation(Axis),
}

impl Channel {
    /// Reads a channel name as BVH writes it (`Xrotation`); the case of the letters is not
    /// significant, as some exporters write `XROTATION` or `xrotation`.
    pub fn from_name(name: &str) -> Option<Channel> {
        let lower = name.to_ascii_lowercase();
        let (axis, kind) = lower.split_at_checked(1)?;
        let axis = match axis {
            "x" => Axis::X,
            "y" => Axis::Y,
            "z" => Axis::Z,
            _ => return None,
        };
        match kind {
            "position" => Some(Channel::Position(axis)),
            "rotation" => Some(Channel::Rotation(axis)),
            _ => None,
        }
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (axis, kind) = match self {
            Channel::Position(a) => (a, "position"),
            Channel::Rotation(a) => (a, "rotation"),
        };
        write!(f, "{}{kind}", axis.name().to_ascii_uppercase())
    }
}

/// A ROOT or JOINT of the hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// The name as written after ROOT or JOINT (may hold spaces, `:`, `.`, digits).
    pub name: String,
    /// `None` for a ROOT.
    pub parent: Option<JointId>,
    /// OFFSET from the parent joint, in file units and axes.
    pub offset: Vec3,
    /// The CHANNELS in the order listed.
    pub channels: Vec<Channel>,
    /// Index of this joint's first channel within a frame's values.
    pub first_channel: usize,
    /// The line of the ROOT or JOINT keyword.
    pub line: usize,
}

impl Joint {
    /// True for a ROOT.
    pub fn is_root(&self) -> bool {
        self.parent.is_none()
    }

    /// True when the joint has at least one position channel.
    pub fn has_position_channels(&self) -> bool {
        self.channels.iter().any(|c| matches!(c, Channel::Position(_)))
    }

    /// This joint's values within one frame's values, in its CHANNELS order (empty when the
    /// frame is too short, which a parsed `Bvh` never has).
    pub fn values<'a>(&self, frame: &'a [f32]) -> &'a [f32] {
        frame.get(self.first_channel..self.first_channel + self.channels.len()).unwrap_or(&[])
    }
}

/// An End Site: a leaf point with an OFFSET from its joint, and no channels.
#[derive(Debug, Clone, PartialEq)]
pub struct EndSite {
    /// The joint the End Site hangs from.
    pub parent: JointId,
    /// OFFSET from the parent joint, in file units and axes.
    pub offset: Vec3,
}

/// The MOTION section: one value per channel per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Seconds between frames, as written after `Frame Time:`. Invariant: finite and > 0.
    pub frame_time_secs: f64,
    /// The count written after `Frames:`, which real files do not always honour.
    pub declared_frames: u64,
    /// Channels per frame: the sum of every joint's channel count. Invariant: > 0.
    pub channel_count: usize,
    /// Frame-major values. Invariant: `values.len() == frame_count() * channel_count`, every
    /// value finite. Angles in degrees, lengths in file units.
    pub values: Vec<f32>,
}

impl Motion {
    /// The number of complete frames read.
    pub fn frame_count(&self) -> usize {
        self.values.len() / self.channel_count
    }

    /// The values of one frame, or `None` past the last frame.
    pub fn frame(&self, index: usize) -> Option<&[f32]> {
        let start = index.checked_mul(self.channel_count)?;
        self.values.get(start..start.checked_add(self.channel_count)?)
    }

    /// Playing time from the first frame to the last, in seconds.
    pub fn duration_secs(&self) -> f64 {
        self.frame_count().saturating_sub(1) as f64 * self.frame_time_secs
    }
}

/// Something odd in a file that the reader took in its stride.
#[derive(Debug, Clone, PartialEq)]
pub enum Warning {
    /// The `Frames:` count differs from the frame lines found; the complete lines are used.
    FrameCount {
        /// What the header says.
        declared: u64,
        /// Complete frame lines found.
        found: usize,
    },
    /// The file ends in the middle of a frame line, which is dropped.
    TruncatedFrame {
        /// The line of the incomplete frame.
        line: usize,
        /// Values on it.
        found: usize,
        /// Values a frame needs.
        expected: usize,
    },
    /// Two joints share a name; tools that look joints up by name will see only one.
    DuplicateName {
        /// The name.
        name: String,
        /// The line of the second joint of that name.
        line: usize,
    },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::FrameCount { declared, found } => write!(
                f,
                "the header declares {declared} frames but {found} complete frame lines follow; using {found}"
            ),
            Warning::TruncatedFrame { line, found, expected } => write!(
                f,
                "line {line}: the file ends inside a frame ({found} of {expected} values); that frame is dropped"
            ),
            Warning::DuplicateName { name, line } => {
                write!(f, "line {line}: a second joint is named {name:?}")
            }
        }
    }
}

/// A BVH file: the hierarchy (one or more ROOTs) and its motion, in file units and axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    /// Every ROOT and JOINT in file order (parents before children).
    pub joints: Vec<Joint>,
    /// Every End Site in file order.
    pub end_sites: Vec<EndSite>,
    /// The frames.
    pub motion: Motion,
    /// Oddities the reader accepted.
    pub warnings: Vec<Warning>,
}

impl Bvh {
    /// The joint of an id.
    ///
    /// # Panics
    /// Will panic if `id` does not come from this `Bvh`.
    pub fn joint(&self, id: JointId) -> &Joint {
        &self.joints[id.index()]
    }

    /// The ids of the ROOT joints.
    pub fn roots(&self) -> impl Iterator<Item = JointId> + '_ {
        self.joints.iter().enumerate().filter(|(_, j)| j.is_root()).map(|(i, _)| JointId(i as u16))
    }

    /// The first joint with this name.
    pub fn find(&self, name: &str) -> Option<JointId> {
        self.joints.iter().position(|j| j.name == name).map(|i| JointId(i as u16))
    }

    /// Per joint, its children in file order.
    pub fn children(&self) -> Vec<Vec<JointId>> {
        let mut children = vec![Vec::new(); self.joints.len()];
        for (i, joint) in self.joints.iter().enumerate() {
            if let Some(list) = joint.parent.and_then(|p| children.get_mut(p.index())) {
                list.push(JointId(i as u16));
            }
        }
        children
    }
}

/// Reads a BVH file. Errors carry the path and the line.
///
/// # Errors
/// [`Error::Io`] when the file cannot be opened, [`Error::Bvh`] when it is not a valid BVH.
pub fn read(path: &Path) -> Result<Bvh> {
    let file = File::open(path).map_err(|source| Error::Io { path: path.into(), source })?;
    let size = file.metadata().ok().map(|m| m.len());
    let reader: Box<dyn BufRead> = Box::new(BufReader::with_capacity(64 * 1024, file));
    parse_reader(reader, size).map_err(|e| Error::bvh(path, e))
}
