//! Measured joints against the corpus's ground truth: hip, knee, ankle, shoulder, elbow and
//! wrist, as a percentage of stature. Prints the table; requires a mean of at most 2% and no
//! joint past 4% per body.

use std::path::Path;

use bvh2gltf::scan::survey;

use crate::util::corpus;

/// Our joint, and the ground truth's name for it (`L`/`R` filled in per side).
const CMU: [(&str, &str); 6] = [
    ("UpperLeg", "{S}UpLeg"),
    ("LowerLeg", "{S}Leg"),
    ("Foot", "{S}Foot"),
    ("UpperArm", "{S}Arm"),
    ("LowerArm", "{S}ForeArm"),
    ("Hand", "{S}Hand"),
];

/// The rigged figure's unnamed joints by skin index: (ours, left index, right index), from its
/// tree (root 0; arms 5-7-9 and 6-8-10; legs 11-13-15 and 12-14-16; +x is its left).
const FIGURE: [(&str, usize, usize); 6] = [
    ("UpperLeg", 11, 12),
    ("LowerLeg", 13, 14),
    ("Foot", 15, 16),
    ("UpperArm", 5, 6),
    ("LowerArm", 7, 8),
    ("Hand", 9, 10),
];

fn vec3(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    [a[0].as_f64().unwrap(), a[1].as_f64().unwrap(), a[2].as_f64().unwrap()]
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// Compares and prints; returns (mean %, max %).
fn table(name: &str, body: &Path, truth: &[(String, [f64; 3])]) -> (f64, f64) {
    let (_, s) = survey(body, Default::default()).unwrap_or_else(|e| panic!("{e}"));
    let scale = f64::from(s.units.metres());
    let stature = f64::from(s.stature_m);
    println!("{name}: stature {stature:.3} m, pose {:?}", s.pose);
    println!("  {:<16} {:>9}", "joint", "% stature");
    let mut errors = Vec::new();
    for (joint, want) in truth {
        let at = bvh2gltf::body::joint::BodyJoint::from_name(joint).unwrap_or_else(|| panic!("no joint {joint}"));
        let got = s.joints_file[&at].to_array().map(f64::from);
        let e = 100.0 * distance(got, *want) * scale / stature;
        println!("  {joint:<16} {e:>9.2}");
        errors.push(e);
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let max = errors.iter().copied().fold(0.0, f64::max);
    println!("  mean {mean:.2}%, max {max:.2}% (limits 2% and 4%)");
    (mean, max)
}

#[test]
fn makehuman_joints_match_the_cmu_rig() {
    let Some(dir) = corpus("makehuman_joints_match_the_cmu_rig") else { return };
    let text =
        std::fs::read_to_string(dir.join("ground_truth/makehuman_cmu_mb_joints_on_hm08_base_derived.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut truth = Vec::new();
    for (side, s) in [("left", "Left"), ("right", "Right")] {
        for (ours, theirs) in CMU {
            truth.push((format!("{side}{ours}"), vec3(&json["bones"][theirs.replace("{S}", s)]["head"])));
        }
    }
    let (mean, max) = table("makehuman_hm08_base.obj", &dir.join("bodies/makehuman_hm08_base.obj"), &truth);
    assert!(mean <= 2.0 && max <= 4.0, "mean {mean:.2}%, max {max:.2}%");
}

#[test]
fn rigged_figure_joints_match_its_skin() {
    let Some(dir) = corpus("rigged_figure_joints_match_its_skin") else { return };
    let text = std::fs::read_to_string(dir.join("ground_truth/rigged_figure_bind_joints_derived.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let joint = |i: usize| vec3(&json["joints"][i]["position"]);
    let mut truth = Vec::new();
    for (ours, l, r) in FIGURE {
        truth.push((format!("left{ours}"), joint(l)));
        truth.push((format!("right{ours}"), joint(r)));
    }
    let (mean, max) =
        table("rigged_figure_bindpose_derived.obj", &dir.join("bodies/rigged_figure_bindpose_derived.obj"), &truth);
    assert!(mean <= 2.0 && max <= 4.0, "mean {mean:.2}%, max {max:.2}%");
}
