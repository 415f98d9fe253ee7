//! Generated bodies, whose joints are known exactly, measured through an OBJ file in other
//! units and axes: every joint within 1% of stature, and units, axes and pose detected.

use std::path::Path;

use bvh2gltf::body::measure::Pose;
use bvh2gltf::body::obj;
use bvh2gltf::scan::survey_mesh;
use bvh2gltf::space::{Frame, SignedAxis, Units};
use bvh2gltf::synth::body::{generate, to_obj, Params};
use glam::Vec3;

struct Case {
    pose: Pose,
    stature_m: f32,
    girths: [f32; 3],
    arm_length: f32,
    inseam: f32,
    units: Units,
    up: &'static str,
    front: &'static str,
}

const CASES: [Case; 6] = [
    Case {
        pose: Pose::T,
        stature_m: 1.75,
        girths: [0.98, 0.82, 0.98],
        arm_length: 0.44,
        inseam: 0.47,
        units: Units::Metres,
        up: "+y",
        front: "+z",
    },
    Case {
        pose: Pose::A,
        stature_m: 1.60,
        girths: [0.86, 0.70, 0.94],
        arm_length: 0.43,
        inseam: 0.46,
        units: Units::Centimetres,
        up: "+z",
        front: "-y",
    },
    Case {
        pose: Pose::ArmsDown,
        stature_m: 1.92,
        girths: [1.10, 0.96, 1.06],
        arm_length: 0.45,
        inseam: 0.48,
        units: Units::Millimetres,
        up: "-y",
        front: "+x",
    },
    Case {
        pose: Pose::A,
        stature_m: 1.25,
        girths: [0.66, 0.58, 0.70],
        arm_length: 0.44,
        inseam: 0.45,
        units: Units::Inches,
        up: "+x",
        front: "+z",
    },
    Case {
        pose: Pose::T,
        stature_m: 2.05,
        girths: [1.05, 0.88, 1.02],
        arm_length: 0.44,
        inseam: 0.49,
        units: Units::Decimetres,
        up: "+y",
        front: "-z",
    },
    Case {
        pose: Pose::ArmsDown,
        stature_m: 1.68,
        girths: [0.92, 0.74, 1.00],
        arm_length: 0.42,
        inseam: 0.47,
        units: Units::Metres,
        up: "-z",
        front: "-x",
    },
];

#[test]
fn generated_bodies_measure_within_one_percent() {
    println!("{:<4} {:>6} {:<9} {:>4} {:>4} {:<16} {:>6}", "case", "m", "pose", "unit", "up", "worst joint", "%");
    let mut failures = Vec::new();
    for (n, c) in CASES.iter().enumerate() {
        let [chest, waist, hip] = c.girths;
        let params = Params {
            stature_m: c.stature_m,
            chest_girth_m: chest,
            waist_girth_m: waist,
            hip_girth_m: hip,
            arm_length: c.arm_length,
            inseam: c.inseam,
            pose: c.pose,
            vertices: 20_000,
        };
        let body = generate(&params);
        let up: SignedAxis = c.up.parse().unwrap();
        let front: SignedAxis = c.front.parse().unwrap();
        let rotation = Frame::new(up, front, c.units, &[]).rotation;
        let file = Frame { rotation, scale: c.units.metres(), translation: Vec3::ZERO };
        let text = to_obj(&body, &file);
        let path = Path::new("generated.obj");
        let mesh = obj::parse(text.as_bytes(), path).unwrap();
        let (b, s) = survey_mesh(&mesh, path, Default::default()).unwrap_or_else(|e| panic!("case {n}: {e}"));
        assert_eq!((s.units, s.up, s.front, s.pose), (c.units, up, front, c.pose), "case {n}");
        let (worst_name, worst) = body
            .joints
            .iter()
            .map(|(joint, truth)| {
                let got = b.frame.file_from_scene(b.skeleton.get(joint));
                let want = file.file_from_scene(truth);
                (joint.name(), 100.0 * got.distance(want) * c.units.metres() / c.stature_m)
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        println!(
            "{n:<4} {:>6.2} {:<9} {:>4} {:>4} {worst_name:<16} {worst:>6.2}",
            c.stature_m,
            format!("{:?}", c.pose),
            c.units.name(),
            c.up
        );
        if worst > 1.0 {
            failures.push(format!("case {n}: {worst_name} off by {worst:.2}% of stature"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
