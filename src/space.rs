//! Units and axes: the one module that names, scales or flips them.
//!
//! Scene space is metres, right-handed, +Y up, the body facing +Z (glTF's front), feet on
//! y = 0. Input files keep their own units and axes until they pass through here.

use std::fmt;

use glam::{Mat3, Quat, Vec3};
use serde::Serialize;

/// A coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// The file's x axis.
    X,
    /// The file's y axis.
    Y,
    /// The file's z axis.
    Z,
}

impl Axis {
    /// The unit vector along this axis.
    pub fn unit(self) -> Vec3 {
        match self {
            Axis::X => Vec3::X,
            Axis::Y => Vec3::Y,
            Axis::Z => Vec3::Z,
        }
    }

    /// The component of `v` along this axis.
    pub fn of(self, v: Vec3) -> f32 {
        match self {
            Axis::X => v.x,
            Axis::Y => v.y,
            Axis::Z => v.z,
        }
    }

    /// The other two axes, in cyclic order (`x` gives `y, z`).
    pub fn others(self) -> (Axis, Axis) {
        match self {
            Axis::X => (Axis::Y, Axis::Z),
            Axis::Y => (Axis::Z, Axis::X),
            Axis::Z => (Axis::X, Axis::Y),
        }
    }

    /// Lower-case name: `x`, `y` or `z`.
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

/// An axis with a sign, such as `+y` or `-z`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SignedAxis {
    /// The axis.
    pub axis: Axis,
    /// True for the negative direction.
    pub negative: bool,
}

impl SignedAxis {
    /// `+y`: the scene's up.
    pub const POS_Y: SignedAxis = SignedAxis { axis: Axis::Y, negative: false };

    /// The axis closest in direction to `v`, or `None` for a zero or non-finite vector.
    pub fn nearest(v: Vec3) -> Option<SignedAxis> {
        if !v.is_finite() || v.length_squared() == 0.0 {
            return None;
        }
        let a = v.abs();
        let axis = if a.x >= a.y && a.x >= a.z {
            Axis::X
        } else if a.y >= a.z {
            Axis::Y
        } else {
            Axis::Z
        };
        Some(SignedAxis { axis, negative: axis.of(v) < 0.0 })
    }

    /// The unit vector of this direction.
    pub fn unit(self) -> Vec3 {
        if self.negative {
            -self.axis.unit()
        } else {
            self.axis.unit()
        }
    }

    /// The signed component of `v` along this direction.
    pub fn of(self, v: Vec3) -> f32 {
        self.unit().dot(v)
    }
}

impl std::str::FromStr for SignedAxis {
    type Err = String;

    /// Reads `+y`, `-z`, `y` (positive), in any case.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.trim().to_ascii_lowercase();
        let (negative, name) = match lower.as_bytes().first() {
            Some(b'-') => (true, &lower[1..]),
            Some(b'+') => (false, &lower[1..]),
            _ => (false, lower.as_str()),
        };
        let axis = match name {
            "x" => Axis::X,
            "y" => Axis::Y,
            "z" => Axis::Z,
            _ => return Err(format!("expected an axis such as +y or -z, found {s:?}")),
        };
        Ok(SignedAxis { axis, negative })
    }
}

impl fmt::Display for SignedAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}", if self.negative { '-' } else { '+' }, self.axis.name())
    }
}

impl Serialize for SignedAxis {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

/// A length unit of a scan file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Units {
    /// Metres.
    #[serde(rename = "m")]
    Metres,
    /// Decimetres (MakeHuman).
    #[serde(rename = "dm")]
    Decimetres,
    /// Centimetres.
    #[serde(rename = "cm")]
    Centimetres,
    /// Millimetres.
    #[serde(rename = "mm")]
    Millimetres,
    /// Inches.
    #[serde(rename = "in")]
    Inches,
}

impl Units {
    /// Every unit, in the order they are tried.
    pub const ALL: [Units; 5] =
        [Units::Metres, Units::Decimetres, Units::Centimetres, Units::Millimetres, Units::Inches];

    /// Metres in one unit.
    pub fn metres(self) -> f32 {
        match self {
            Units::Metres => 1.0,
            Units::Decimetres => 0.1,
            Units::Centimetres => 0.01,
            Units::Millimetres => 0.001,
            Units::Inches => 0.0254,
        }
    }

    /// The short name: `m`, `dm`, `cm`, `mm` or `in`.
    pub fn name(self) -> &'static str {
        match self {
            Units::Metres => "m",
            Units::Decimetres => "dm",
            Units::Centimetres => "cm",
            Units::Millimetres => "mm",
            Units::Inches => "in",
        }
    }

    /// The unit in which a person `height` units tall stands 1.0 to 2.2 m. The units are
    /// more than 2.2 times apart, so at most one fits.
    pub fn for_height(height: f32) -> Option<Units> {
        Units::ALL.into_iter().find(|u| (1.0..=2.2).contains(&(height * u.metres())))
    }
}

impl std::str::FromStr for Units {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Units::ALL
            .into_iter()
            .find(|u| u.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| format!("expected m, dm, cm, mm or in, found {s:?}"))
    }
}

/// The map from a scan file's coordinates to scene space: `scene = scale * (rotation * file)
/// + translation`, a proper rotation (no mirroring), metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Rows are the file's directions that become scene +X, +Y (up) and +Z (front).
    pub rotation: Mat3,
    /// Metres per file unit.
    pub scale: f32,
    /// Scene-space translation applied after rotating and scaling.
    pub translation: Vec3,
}

impl Frame {
    /// Scene space itself: no rotation, metres, no translation.
    pub const IDENTITY: Frame = Frame { rotation: Mat3::IDENTITY, scale: 1.0, translation: Vec3::ZERO };

    /// The frame that turns `up` into +Y and `front` into +Z, scales `units` to metres, then
    /// puts the lowest point of `points` on y = 0 and the centre of their box on x = z = 0.
    ///
    /// # Panics
    /// Will panic in debug builds if `up` and `front` share an axis.
    pub fn new(up: SignedAxis, front: SignedAxis, units: Units, points: &[Vec3]) -> Frame {
        debug_assert_ne!(up.axis, front.axis);
        let (y, z) = (up.unit(), front.unit());
        let x = y.cross(z);
        let rotation = Mat3::from_cols(x, y, z).transpose();
        let mut frame = Frame { rotation, scale: units.metres(), translation: Vec3::ZERO };
        let (lo, hi) = points
            .iter()
            .map(|p| frame.scene_from_file(*p))
            .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| (lo.min(p), hi.max(p)));
        if lo.is_finite() && hi.is_finite() {
            let centre = (lo + hi) / 2.0;
            frame.translation = Vec3::new(-centre.x, -lo.y, -centre.z);
        }
        frame
    }

    /// A file point in scene space.
    pub fn scene_from_file(&self, p: Vec3) -> Vec3 {
        self.scale * (self.rotation * p) + self.translation
    }

    /// A file direction (a normal, say) in scene axes: rotated, not scaled or moved.
    pub fn scene_direction(&self, d: Vec3) -> Vec3 {
        self.rotation * d
    }

    /// A scene point in the file's coordinates and units.
    pub fn file_from_scene(&self, p: Vec3) -> Vec3 {
        self.rotation.transpose() * ((p - self.translation) / self.scale)
    }
}

/// A change of axes between two right-handed frames (a proper rotation, no scaling):
/// `target_from_source`. Vectors change as `C * v`; a rotation written in the source's axes
/// becomes `C * q * C^-1` in the target's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisChange {
    /// `target_from_source`. Invariant: unit length.
    pub rotation: Quat,
}

impl AxisChange {
    /// The change that takes the source's `up` to +Y and its `left` to +X, so that the
    /// source's front (`left x up`) becomes +Z. `up` and `left` must be unit and orthogonal.
    pub fn from_up_left(up: Vec3, left: Vec3) -> AxisChange {
        let front = left.cross(up);
        AxisChange { rotation: Quat::from_mat3(&Mat3::from_cols(left, up, front).transpose()) }
    }

    /// A source vector (or point about the shared origin) in the target's axes.
    pub fn vector(&self, v: Vec3) -> Vec3 {
        self.rotation * v
    }

    /// A rotation written in the source's axes, written in the target's.
    pub fn rotation(&self, q: Quat) -> Quat {
        self.rotation * q * self.rotation.inverse()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_axis_and_its_name() {
        let up = SignedAxis::nearest(Vec3::new(0.1, -0.2, 5.0)).unwrap();
        assert_eq!(up.to_string(), "+z");
        let down = SignedAxis::nearest(Vec3::new(0.0, -3.0, 1.0)).unwrap();
        assert_eq!(down.to_string(), "-y");
        assert_eq!(down.of(Vec3::new(0.0, -2.0, 0.0)), 2.0);
        assert_eq!(SignedAxis::nearest(Vec3::ZERO), None);
        assert_eq!("-Y".parse::<SignedAxis>(), Ok(down));
        assert_eq!("z".parse::<SignedAxis>(), Ok(up));
        assert!("w".parse::<SignedAxis>().is_err());
    }

    #[test]
    fn units_by_height() {
        assert_eq!(Units::for_height(1.75), Some(Units::Metres));
        assert_eq!(Units::for_height(16.9), Some(Units::Decimetres));
        assert_eq!(Units::for_height(175.0), Some(Units::Centimetres));
        assert_eq!(Units::for_height(1750.0), Some(Units::Millimetres));
        assert_eq!(Units::for_height(68.9), Some(Units::Inches));
        assert_eq!(Units::for_height(0.5), None);
        assert_eq!("CM".parse::<Units>(), Ok(Units::Centimetres));
    }

    #[test]
    fn frame_is_a_proper_rotation_and_inverts() {
        let up: SignedAxis = "+z".parse().unwrap();
        let front: SignedAxis = "-y".parse().unwrap();
        let points = [Vec3::new(0.0, 0.0, -80.0), Vec3::new(10.0, 5.0, 90.0)];
        let frame = Frame::new(up, front, Units::Centimetres, &points);
        assert!((frame.rotation.determinant() - 1.0).abs() < 1e-6);
        let scene = frame.scene_from_file(Vec3::new(10.0, 5.0, 90.0));
        assert!((scene.y - 1.7).abs() < 1e-6, "{scene}");
        // File -y is the front, so a point at file y = -5 lies at scene z > 0.
        let ahead = frame.scene_from_file(Vec3::new(5.0, -5.0, 0.0)) - frame.scene_from_file(Vec3::new(5.0, 0.0, 0.0));
        assert!(ahead.abs_diff_eq(Vec3::new(0.0, 0.0, 0.05), 1e-6), "{ahead}");
        let back = frame.file_from_scene(scene);
        assert!(back.abs_diff_eq(Vec3::new(10.0, 5.0, 90.0), 1e-4));
    }

    #[test]
    fn axis_change_takes_z_up_to_y_up() {
        let change = AxisChange::from_up_left(Vec3::Z, Vec3::X);
        assert!(change.vector(Vec3::Z).abs_diff_eq(Vec3::Y, 1e-6));
        assert!(change.vector(Vec3::X).abs_diff_eq(Vec3::X, 1e-6));
        // Front is left x up: -Y in the source.
        assert!(change.vector(-Vec3::Y).abs_diff_eq(Vec3::Z, 1e-6));
        // A turn about the source's up is a turn about the target's.
        let q = change.rotation(Quat::from_rotation_z(0.3));
        assert!(q.abs_diff_eq(Quat::from_rotation_y(0.3), 1e-6));
    }
}
