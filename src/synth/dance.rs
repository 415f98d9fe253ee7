//! A procedural dance on a CMU-style humanoid skeleton (31 joints, centimetres, +Y up,
//! facing +Z, T-pose rest), written as BVH text.
//!
//! Every major joint and the root move: the hips bob, sway and turn while travelling on a
//! small loop, the legs step, the spine twists, the head nods and the arms swing from the
//! T-pose down to the sides and up again. Deterministic: the same arguments give the same
//! bytes.

use std::f32::consts::TAU;
use std::fmt::Write;

/// Offsets in centimetres of a 1.75 m person (the head's End Site is the crown), CMU
/// MotionBuilder names, with the depth in the tree; End Sites are entries named `End Site`.
const SKELETON: &[(&str, usize, [f32; 3])] = &[
    // (name, depth, offset)
    ("Hips", 0, [0.0, 0.0, 0.0]),
    ("LHipJoint", 1, [0.0, 0.0, 0.0]),
    ("LeftUpLeg", 2, [9.0, -7.0, 1.0]),
    ("LeftLeg", 3, [0.0, -42.0, 0.0]),
    ("LeftFoot", 4, [0.0, -41.0, 0.0]),
    ("LeftToeBase", 5, [0.0, -5.0, 12.0]),
    ("End Site", 6, [0.0, 0.0, 5.0]),
    ("RHipJoint", 1, [0.0, 0.0, 0.0]),
    ("RightUpLeg", 2, [-9.0, -7.0, 1.0]),
    ("RightLeg", 3, [0.0, -42.0, 0.0]),
    ("RightFoot", 4, [0.0, -41.0, 0.0]),
    ("RightToeBase", 5, [0.0, -5.0, 12.0]),
    ("End Site", 6, [0.0, 0.0, 5.0]),
    ("LowerBack", 1, [0.0, 2.0, -1.0]),
    ("Spine", 2, [0.0, 12.0, 0.0]),
    ("Spine1", 3, [0.0, 12.0, 0.0]),
    ("Neck", 4, [0.0, 14.0, -1.0]),
    ("Neck1", 5, [0.0, 5.0, 1.0]),
    ("Head", 6, [0.0, 5.0, 1.0]),
    ("End Site", 7, [0.0, 30.0, 0.0]),
    ("LeftShoulder", 4, [3.0, 10.0, 0.0]),
    ("LeftArm", 5, [15.0, 0.0, 0.0]),
    ("LeftForeArm", 6, [28.0, 0.0, 0.0]),
    ("LeftHand", 7, [25.0, 0.0, 0.0]),
    ("LeftFingerBase", 8, [5.0, 0.0, 0.0]),
    ("LeftHandIndex1", 9, [4.0, 0.0, 0.0]),
    ("End Site", 10, [4.0, 0.0, 0.0]),
    ("LThumb", 8, [2.0, 0.0, 1.5]),
    ("End Site", 9, [3.0, 0.0, 2.0]),
    ("RightShoulder", 4, [-3.0, 10.0, 0.0]),
    ("RightArm", 5, [-15.0, 0.0, 0.0]),
    ("RightForeArm", 6, [-28.0, 0.0, 0.0]),
    ("RightHand", 7, [-25.0, 0.0, 0.0]),
    ("RightFingerBase", 8, [-5.0, 0.0, 0.0]),
    ("RightHandIndex1", 9, [-4.0, 0.0, 0.0]),
    ("End Site", 10, [-4.0, 0.0, 0.0]),
    ("RThumb", 8, [-2.0, 0.0, 1.5]),
    ("End Site", 9, [-3.0, 0.0, 2.0]),
];

/// Height of the hips above the floor in the rest pose, centimetres.
const HIPS_HEIGHT_CM: f32 = 95.0;

/// The rotation order of each joint's channels. Most joints use `Z X Y`; the legs use
/// `Z Y X`, so one file mixes orders, as real CMU conversions do.
fn rotation_order(name: &str) -> [&'static str; 3] {
    if name.contains("Leg") || name.contains("Foot") {
        ["Zrotation", "Yrotation", "Xrotation"]
    } else {
        ["Zrotation", "Xrotation", "Yrotation"]
    }
}

/// Euler angles in degrees `(x, y, z)` of a joint at phase `p` (one turn per beat) and
/// time `t` in seconds.
fn angles(name: &str, p: f32, t: f32) -> [f32; 3] {
    let s = |k: f32, phase: f32| (k * p + phase).sin();
    let side = if name.starts_with('L') { 1.0 } else { -1.0 };
    let step = if name.starts_with('L') { 0.0 } else { TAU / 2.0 };
    let swell = (TAU * t / 4.0).sin(); // arms rise and fall over four seconds
    match name {
        "Hips" => [4.0 * s(2.0, 0.0), 25.0 * (TAU * t / 4.0).sin(), 6.0 * s(1.0, 0.0)],
        "LowerBack" | "Spine" | "Spine1" => [5.0 * s(2.0, 0.5), -8.0 * s(1.0, 0.0), -3.0 * s(1.0, 0.0)],
        "Neck" | "Neck1" => [6.0 * s(2.0, 1.0), 10.0 * s(1.0, 1.5), 0.0],
        "Head" => [10.0 * s(2.0, 1.0), 15.0 * s(1.0, 1.5), 5.0 * s(1.0, 0.0)],
        "LeftUpLeg" | "RightUpLeg" => [-30.0 * (s(1.0, step) * 0.5 + 0.5), 5.0 * side, 6.0 * side * s(1.0, step)],
        "LeftLeg" | "RightLeg" => [55.0 * (s(1.0, step + 0.8) * 0.5 + 0.5), 0.0, 0.0],
        "LeftFoot" | "RightFoot" => [-15.0 * s(1.0, step + 1.2), 0.0, 0.0],
        "LeftToeBase" | "RightToeBase" => [20.0 * (s(1.0, step + 2.0) * 0.5 + 0.5), 0.0, 0.0],
        "LeftShoulder" | "RightShoulder" => [0.0, 0.0, side * 10.0 * s(2.0, step)],
        "LeftArm" | "RightArm" => {
            [35.0 * s(1.0, step + TAU / 2.0), side * 20.0 * s(1.0, 0.3), -side * (45.0 - 35.0 * swell)]
        }
        "LeftForeArm" | "RightForeArm" => [0.0, -side * (40.0 + 30.0 * s(2.0, step)), 0.0],
        "LeftHand" | "RightHand" => [20.0 * s(2.0, 0.7), 0.0, side * 15.0 * s(2.0, 0.2)],
        "LeftFingerBase" | "RightFingerBase" | "LeftHandIndex1" | "RightHandIndex1" => {
            [0.0, 0.0, -side * 20.0 * (s(2.0, 0.0) * 0.5 + 0.5)]
        }
        "LThumb" | "RThumb" => [0.0, side * 15.0 * s(2.0, 0.4), 0.0],
        _ => [0.0, 0.0, 0.0],
    }
}

/// The root's position in centimetres at phase `p` and time `t`: a bob on every step and a
/// small loop across the floor.
fn root_position(p: f32, t: f32) -> [f32; 3] {
    let loop_phase = TAU * t / 5.0;
    [30.0 * loop_phase.sin(), HIPS_HEIGHT_CM - 3.0 * (2.0 * p).cos().abs(), 20.0 * (1.0 - loop_phase.cos())]
}

/// `samples/dance.bvh`: four seconds at 60 fps, 120 steps per minute.
pub fn sample() -> String {
    bvh(4.0, 60, 120.0)
}

/// Writes the dance as BVH text: `seconds` long at `fps` frames per second, with `bpm`
/// steps per minute.
pub fn bvh(seconds: f32, fps: u32, bpm: f32) -> String {
    let mut out = String::from("HIERARCHY\n");
    let mut depth_stack: Vec<usize> = Vec::new();
    for (i, &(name, depth, [x, y, z])) in SKELETON.iter().enumerate() {
        while depth_stack.last().is_some_and(|&d| d >= depth) {
            depth_stack.pop();
            let _ = writeln!(out, "{}}}", "\t".repeat(depth_stack.len()));
        }
        let pad = "\t".repeat(depth);
        if name == "End Site" {
            let _ = writeln!(out, "{pad}End Site\n{pad}{{\n{pad}\tOFFSET {x:.4} {y:.4} {z:.4}");
        } else {
            let keyword = if i == 0 { "ROOT" } else { "JOINT" };
            let [a, b, c] = rotation_order(name);
            let position = if i == 0 { "6 Xposition Yposition Zposition " } else { "3 " };
            let _ = writeln!(
                out,
                "{pad}{keyword} {name}\n{pad}{{\n{pad}\tOFFSET {x:.4} {y:.4} {z:.4}\n{pad}\tCHANNELS {position}{a} {b} {c}"
            );
        }
        depth_stack.push(depth);
    }
    while depth_stack.pop().is_some() {
        let _ = writeln!(out, "{}}}", "\t".repeat(depth_stack.len()));
    }
    let frames = (seconds * fps as f32).round() as usize;
    let frame_time = 1.0 / fps as f64;
    let _ = write!(out, "MOTION\nFrames: {frames}\nFrame Time: {frame_time:.7}\n");
    for f in 0..frames {
        let t = f as f32 / fps as f32;
        let p = TAU * bpm / 60.0 * t / 2.0;
        let mut line = String::new();
        for &(name, _, _) in SKELETON.iter().filter(|(n, _, _)| *n != "End Site") {
            if name == "Hips" {
                for v in root_position(p, t) {
                    let _ = write!(line, "{v:.4} ");
                }
            }
            let [ax, ay, az] = angles(name, p, t);
            for axis in rotation_order(name) {
                let v = match axis {
                    "Xrotation" => ax,
                    "Yrotation" => ay,
                    _ => az,
                };
                let _ = write!(line, "{v:.4} ");
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::parse_str;

    #[test]
    fn the_dance_is_a_valid_cmu_style_bvh() {
        let bvh = parse_str(&bvh(4.0, 60, 120.0)).unwrap();
        assert_eq!(bvh.joints.len(), 31);
        assert_eq!(bvh.end_sites.len(), 7);
        assert_eq!(bvh.motion.frame_count(), 240);
        assert!(bvh.warnings.is_empty());
        for name in ["Hips", "LeftUpLeg", "LeftToeBase", "Neck1", "Head", "LeftForeArm", "RightHand"] {
            assert!(bvh.find(name).is_some(), "{name}");
        }
    }
}
