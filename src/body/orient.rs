//! Finds what a scan does not declare: its units, its up axis and the direction it faces,
//! from the body's shape alone.
//!
//! - Up: along the height axis one end is one piece (the head) and the other two (the feet);
//!   along the arm span both ends are alike (a hand each).
//! - Front: the torso is wider than deep, so the front axis is the horizontal axis of smaller
//!   extent at mid-height; its sign is where the feet stick out from the shins.
//! - Units: the one of m, dm, cm, mm and in that makes the height 1.0 to 2.2 m.

use glam::Vec3;
use serde::Serialize;

use super::slice::{self, Plane};
use crate::error::Mismatch;
use crate::space::{Axis, SignedAxis, Units};

/// How each value was decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Source {
    /// Found from the mesh.
    Guessed,
    /// Given by a flag.
    Given,
}

/// The scan's units and axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Orientation {
    /// The file's up axis.
    pub up: SignedAxis,
    /// How `up` was decided.
    pub up_source: Source,
    /// The file's axis the body faces.
    pub front: SignedAxis,
    /// How `front` was decided.
    pub front_source: Source,
    /// The file's length unit.
    pub units: Units,
    /// How `units` was decided.
    pub units_source: Source,
    /// Height along `up`, in file units.
    pub height_file_units: f32,
}

/// What the user fixed with flags.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Given {
    /// `--up`.
    pub up: Option<SignedAxis>,
    /// `--front`.
    pub front: Option<SignedAxis>,
    /// `--units`.
    pub units: Option<Units>,
}

/// The body's surface for orientation: positions (file units), welded ids and triangles.
#[derive(Debug, Clone, Copy)]
pub struct Surface<'a> {
    /// Positions, file units and axes.
    pub positions: &'a [Vec3],
    /// Welded representative per vertex.
    pub weld: &'a [u32],
    /// The body's triangles.
    pub triangles: &'a [[u32; 3]],
}

impl Surface<'_> {
    /// The contours of sections across `axis` at each value, as (girth, min, max) in 3D.
    fn contours(&self, axis: Axis, values: &[f32]) -> Vec<Vec<(f32, Vec3, Vec3)>> {
        let (a, b) = axis.others();
        let planes: Vec<Plane> = values
            .iter()
            .map(|v| Plane { origin: axis.unit() * *v, normal: axis.unit(), u: a.unit(), v: b.unit() })
            .collect();
        slice::sections(self.positions, self.weld, self.triangles, &planes)
            .iter()
            .map(|s| s.contours.iter().map(|c| (c.girth, s.plane.to_3d(c.min), s.plane.to_3d(c.max))).collect())
            .collect()
    }

    /// The bounding boxes of the sections across `up` at these fractions of the height.
    fn band_boxes(&self, up: SignedAxis, lo: f32, height: f32, fractions: &[f32]) -> Vec<Option<(Vec3, Vec3)>> {
        let values: Vec<f32> =
            fractions.iter().map(|f| if up.negative { -(lo + f * height) } else { lo + f * height }).collect();
        self.contours(up.axis, &values)
            .iter()
            .map(|cs| bounds(&cs.iter().flat_map(|(_, a, b)| [*a, *b]).collect::<Vec<_>>()))
            .collect()
    }
}

/// Finds the up axis: the axis whose one end is one piece (the head) and other end two
/// pieces of like size (the feet). `None` when no axis shows that.
pub fn find_up(surface: &Surface<'_>, body_points: &[Vec3]) -> Option<SignedAxis> {
    let (min, max) = bounds(body_points)?;
    let extent = max - min;
    let mut best: Option<(f32, SignedAxis)> = None;
    for axis in [Axis::X, Axis::Y, Axis::Z] {
        let len = axis.of(extent);
        let (a, b) = axis.others();
        if len <= 0.0 || len < 0.5 * a.of(extent).max(b.of(extent)) {
            continue;
        }
        let ends = surface.contours(axis, &[axis.of(min) + 0.03 * len, axis.of(max) - 0.03 * len]);
        let count = |mut c: Vec<(f32, Vec3, Vec3)>| {
            c.sort_by(|x, y| y.0.total_cmp(&x.0));
            let big: Vec<f32> = c.iter().map(|x| x.0).filter(|g| *g > 0.02 * len).collect();
            match big.as_slice() {
                [g] if *g > 0.0 => 1,
                [g0, g1] if *g1 > 0.5 * *g0 => 2,
                _ => 0,
            }
        };
        let mut ends = ends.into_iter();
        let low = count(ends.next().unwrap_or_default());
        let high = count(ends.next().unwrap_or_default());
        let up = match (low, high) {
            (2, 1) => SignedAxis { axis, negative: false },
            (1, 2) => SignedAxis { axis, negative: true },
            _ => continue,
        };
        if best.is_none_or(|(l, _)| len > l) {
            best = Some((len, up));
        }
    }
    best.map(|(_, up)| up)
}

/// Finds the front once up is known: the horizontal axis of smaller extent at mid-height,
/// signed by where the feet reach past the shins.
pub fn find_front(surface: &Surface<'_>, body_points: &[Vec3], up: SignedAxis) -> Option<SignedAxis> {
    let heights: Vec<f32> = body_points.iter().map(|p| up.of(*p)).collect();
    let (lo, hi) = heights.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &h| (a.min(h), b.max(h)));
    let height = hi - lo;
    let (a, b) = up.axis.others();
    let boxes = surface.band_boxes(up, lo, height, &[0.5, 0.02, 0.13]);
    let [Some((mid_min, mid_max)), Some((foot_min, foot_max)), Some((shin_min, shin_max))] = boxes[..] else {
        return None;
    };
    let depth_axis = if a.of(mid_max - mid_min) < b.of(mid_max - mid_min) { a } else { b };
    let foot_centre = depth_axis.of(foot_min + foot_max) / 2.0;
    let shin_centre = depth_axis.of(shin_min + shin_max) / 2.0;
    Some(SignedAxis { axis: depth_axis, negative: foot_centre < shin_centre })
}

/// The bounding box of points, or `None` for none.
pub fn bounds(points: &[Vec3]) -> Option<(Vec3, Vec3)> {
    let first = *points.first()?;
    Some(points.iter().fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))))
}

/// Decides units, up and front, taking what is given. Errors say what was looked for.
///
/// # Errors
/// A [`Mismatch`] naming what was looked for and not found.
pub fn orient(surface: &Surface<'_>, body_points: &[Vec3], given: Given) -> Result<Orientation, Mismatch> {
    let (min, max) = bounds(body_points).ok_or(Mismatch::new("a body", "no vertices"))?;
    let extent = max - min;
    let longest = extent.max_element();
    let (up, up_source) = match given.up {
        Some(up) => (up, Source::Given),
        None => (
            find_up(surface, body_points).ok_or(Mismatch::new(
                "a standing human (a head at one end, two feet at the other)",
                "no axis with that shape",
            ))?,
            Source::Guessed,
        ),
    };
    let height = up.axis.of(extent);
    if height < 0.6 * longest {
        return Err(Mismatch::new(
            format!("a standing human along {up}"),
            format!(
                "a height of {height} that is only {:.0}% of the longest extent {longest}",
                100.0 * height / longest
            ),
        ));
    }
    let (front, front_source) = match given.front {
        Some(front) if front.axis == up.axis => {
            return Err(Mismatch::new(format!("a front axis across {up}"), front.to_string()))
        }
        Some(front) => (front, Source::Given),
        None => (
            find_front(surface, body_points, up)
                .ok_or(Mismatch::new("feet and a torso to tell the front", "too few vertices"))?,
            Source::Guessed,
        ),
    };
    let (units, units_source) = match given.units {
        Some(u) => (u, Source::Given),
        None => (
            Units::for_height(height).ok_or_else(|| {
                Mismatch::new(
                    "a person 1.0 to 2.2 m tall in m, dm, cm, mm or in",
                    format!("a height of {height} file units (use --units)"),
                )
            })?,
            Source::Guessed,
        ),
    };
    Ok(Orientation { up, up_source, front, front_source, units, units_source, height_file_units: height })
}
