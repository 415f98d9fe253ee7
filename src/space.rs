//! Units and axes: the one module that names, scales or flips them.
//!
//! Scene space is metres, right-handed, +Y up, the body facing +Z (glTF's front), feet on
//! y = 0. Input files keep their own units and axes until they pass through here.

use std::fmt;

use glam::Vec3;

pub use crate::bvh::Axis;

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
}
