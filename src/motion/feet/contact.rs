//! Foot contacts found from the motion, and the sliding of the soles while they last.
//!
//! A joint (the ankle, and the ball of the foot where the BVH has a toe joint) is planted
//! while it is slow and low. Slow: its speed in the scene below [`ENTER_SPEED`]; it lifts
//! again above [`LEAVE_SPEED`]. Low: its height above the lowest it comes within
//! [`FLOOR_WINDOW_SECS`] either side (the local floor, so a capture floor that tilts or
//! drifts still counts) below [`ENTER_HEIGHT`], lifting above [`LEAVE_HEIGHT`]. The two
//! thresholds of each make the hysteresis: between them a joint keeps its state. Contacts
//! shorter than [`MIN_CONTACT_SECS`] are dropped and gaps shorter than it closed, so a contact
//! does not flicker.

use glam::{Mat4, Vec2, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::skin::Influences;

/// Speed under which a joint may plant, metres a second.
pub const ENTER_SPEED: f32 = 0.25;
/// Speed over which a planted joint lifts, metres a second.
pub const LEAVE_SPEED: f32 = 0.5;
/// Height over the local floor under which a joint may plant, metres.
pub const ENTER_HEIGHT: f32 = 0.04;
/// Height over the local floor over which a planted joint lifts, metres.
pub const LEAVE_HEIGHT: f32 = 0.07;
/// Half the window the local floor is the lowest height in, seconds.
pub const FLOOR_WINDOW_SECS: f64 = 1.0;
/// The shortest contact, and the shortest gap between two, seconds.
pub const MIN_CONTACT_SECS: f64 = 0.05;
/// How far above a foot's lowest sole point a sole point still touches, metres.
pub const TOUCH_M: f32 = 0.01;

/// Planted frames of one joint from its positions, `dt` seconds apart.
pub fn planted(positions: &[Vec3], dt: f64) -> Vec<bool> {
    let n = positions.len();
    let window = (FLOOR_WINDOW_SECS / dt).round() as usize;
    let speed = |f: usize| {
        let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
        if b == a {
            0.0
        } else {
            positions[a].distance(positions[b]) / ((b - a) as f64 * dt) as f32
        }
    };
    let mut state = false;
    let mut out = Vec::with_capacity(n);
    for f in 0..n {
        let floor = positions[f.saturating_sub(window)..(f + window + 1).min(n)]
            .iter()
            .map(|p| p.y)
            .fold(f32::INFINITY, f32::min);
        let (h, v) = (positions[f].y - floor, speed(f));
        state = if state { v <= LEAVE_SPEED && h <= LEAVE_HEIGHT } else { v < ENTER_SPEED && h < ENTER_HEIGHT };
        out.push(state);
    }
    let shortest = (MIN_CONTACT_SECS / dt).ceil() as usize;
    close_runs(&mut out, false, shortest);
    close_runs(&mut out, true, shortest);
    out
}

/// Runs of `value` shorter than `shortest` between runs of the other value, turned over.
fn close_runs(flags: &mut [bool], value: bool, shortest: usize) {
    let n = flags.len();
    let mut f = 0;
    while f < n {
        if flags[f] != value {
            f += 1;
            continue;
        }
        let start = f;
        while f < n && flags[f] == value {
            f += 1;
        }
        // A gap (value false) is closed only between two contacts; a short contact anywhere.
        let inside = start > 0 && f < n;
        if f - start < shortest && (value || inside) {
            flags[start..f].iter_mut().for_each(|x| *x = !value);
        }
    }
}

/// The runs of true in `flags`, as `start..end`.
pub fn runs(flags: &[bool]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut f = 0;
    while f < flags.len() {
        if flags[f] {
            let start = f;
            while f < flags.len() && flags[f] {
                f += 1;
            }
            out.push(start..f);
        } else {
            f += 1;
        }
    }
    out
}

/// A foot's sole: vertices of the body at the bottom of the foot, with their weights.
#[derive(Debug, Clone, Default)]
pub struct Sole {
    /// Bind positions, scene space.
    pub points: Vec<Vec3>,
    /// Their influences.
    pub influences: Vec<Influences>,
}

impl Sole {
    /// The sole's points skinned by `skinning`.
    pub fn posed(&self, skinning: &[Mat4]) -> Vec<Vec3> {
        self.points.iter().zip(&self.influences).map(|(p, i)| i.skin_point(*p, skinning)).collect()
    }
}

/// How a foot's sole moves while it is planted.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Sliding {
    /// Distance the touching sole points slide over every contact, summed over frames
    /// (each frame's mean over the points touching), metres.
    pub total_m: f32,
    /// Mean horizontal speed of touching sole points, metres a second.
    pub mean_speed_m_s: f32,
    /// The 95th percentile of that speed.
    pub p95_speed_m_s: f32,
    /// The largest distance of the lowest sole point from y = 0 in contact, metres.
    pub worst_height_m: f32,
    /// The lowest sole point's mean height in contact, metres.
    pub mean_height_m: f32,
    /// The lowest sole point's height at the first and the last contact frame, metres.
    pub first_height_m: f32,
    /// As `first_height_m`, at the last contact frame.
    pub last_height_m: f32,
}

/// The sliding of `sole` posed at each frame by `skinning`, over the frames of `contact`,
/// `dt` seconds apart: the sole points within [`TOUCH_M`] of the lowest at a frame and the
/// one before, and how far they move across the floor.
pub fn sliding(sole: &Sole, skinning: &[Vec<Mat4>], contact: &[bool], dt: f64) -> Sliding {
    let mut out = Sliding::default();
    let mut speeds = Vec::new();
    let mut previous: Option<Vec<Vec3>> = None;
    let mut first = None;
    let (mut sum, mut frames) = (0.0f32, 0usize);
    let posed: Vec<Option<Vec<Vec3>>> = contact
        .par_iter()
        .zip(skinning)
        .map(|(planted, skinning)| (*planted && !sole.points.is_empty()).then(|| sole.posed(skinning)))
        .collect();
    for posed in posed {
        let Some(posed) = posed else {
            previous = None;
            continue;
        };
        let lowest = posed.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
        out.worst_height_m = out.worst_height_m.max(lowest.abs());
        (sum, frames) = (sum + lowest, frames + 1);
        first.get_or_insert(lowest);
        out.last_height_m = lowest;
        if let Some(before) = &previous {
            let low_before = before.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
            let moved: Vec<f32> = posed
                .iter()
                .zip(before)
                .filter(|(p, b)| p.y <= lowest + TOUCH_M && b.y <= low_before + TOUCH_M)
                .map(|(p, b)| Vec2::new(p.x - b.x, p.z - b.z).length())
                .collect();
            if !moved.is_empty() {
                out.total_m += moved.iter().sum::<f32>() / moved.len() as f32;
                speeds.extend(moved.iter().map(|d| d / dt as f32));
            }
        }
        previous = Some(posed);
    }
    out.first_height_m = first.unwrap_or(0.0);
    out.mean_height_m = if frames == 0 { 0.0 } else { sum / frames as f32 };
    if !speeds.is_empty() {
        out.mean_speed_m_s = speeds.iter().sum::<f32>() / speeds.len() as f32;
        // The element a sort would put at the 95th percentile, without the sort.
        let rank = (speeds.len() - 1) * 95 / 100;
        out.p95_speed_m_s = *speeds.select_nth_unstable_by(rank, f32::total_cmp).1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A foot that steps: down and still, up and moving, down again; a one-frame twitch in
    /// the middle of a contact does not split it.
    #[test]
    fn a_step_plants_twice_and_a_twitch_does_not_split_a_contact() {
        let dt = 0.01;
        let mut positions = Vec::new();
        for f in 0..300 {
            let t = f as f32 * dt as f32;
            let swing = (100..200).contains(&f);
            let x = if f < 100 {
                0.0
            } else if swing {
                (t - 1.0) * 1.0
            } else {
                1.0
            };
            let y = if swing { 0.1 * ((t - 1.0) * std::f32::consts::PI).sin() } else { 0.0 };
            positions.push(Vec3::new(x, y, 0.0));
        }
        positions[50].x += 0.006; // 0.6 m/s for a frame either side
        let flags = planted(&positions, dt);
        let r = runs(&flags);
        assert_eq!(r.len(), 2, "{r:?}");
        assert!(r[0].start == 0 && (95..=102).contains(&r[0].end), "{r:?}");
        assert!((198..=206).contains(&r[1].start) && r[1].end == 300, "{r:?}");
    }
}
