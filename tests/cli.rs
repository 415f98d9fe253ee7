//! The binary: exit codes, text and JSON output of `inspect`.

use crate::util::run;

#[test]
fn inspect_prints_a_summary() {
    let out = run(&["inspect", "samples/dance.bvh"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("joints:          31 (7 End Sites)"), "{text}");
    assert!(text.contains("frames:          240 (header: 240)"), "{text}");
    assert!(text.contains("up axis:         +y"), "{text}");
}

#[test]
fn inspect_json_has_the_fixed_keys() {
    let out = run(&["inspect", "samples/dance.bvh", "--json", "--frames", "0,10,239"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["frame_count"], 240);
    assert!((json["frame_time_secs"].as_f64().unwrap() - 1.0 / 60.0).abs() < 1e-6);
    let poses = json["poses"].as_array().unwrap();
    assert_eq!(poses.iter().map(|p| p["frame"].as_u64().unwrap()).collect::<Vec<_>>(), [0, 10, 239]);
    let positions = poses[1]["positions"].as_object().unwrap();
    assert_eq!(positions.len(), 31);
    let hips = positions["Hips"].as_array().unwrap();
    assert_eq!(hips.len(), 3);
    // The root's position channels at frame 10 are its world position (zero OFFSET).
    let frame10: Vec<f64> = std::fs::read_to_string(crate::util::root().join("samples/dance.bvh"))
        .unwrap()
        .lines()
        .skip_while(|l| !l.starts_with("Frame Time"))
        .nth(11)
        .unwrap()
        .split_whitespace()
        .take(3)
        .map(|v| v.parse().unwrap())
        .collect();
    for (got, want) in hips.iter().zip(frame10) {
        crate::assert_close!(got.as_f64().unwrap(), want, 1e-4);
    }
}

#[test]
fn frame_out_of_range_is_exit_2_with_the_range() {
    let out = run(&["inspect", "samples/dance.bvh", "--frames", "0,240"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(
        err.lines().next().unwrap(),
        "bvh2gltf: error: samples/dance.bvh: expected frames 0 to 239 (the motion has 240), found frame 240"
    );
}

#[test]
fn missing_file_names_the_file() {
    let out = run(&["inspect", "samples/no_such.bvh"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.starts_with("bvh2gltf: error: samples/no_such.bvh: "), "{err}");
    // One line: what the system said is in it once, not repeated as a cause.
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn bad_usage_is_exit_2() {
    assert_eq!(run(&["samples/mannequin.obj", "samples/dance.bvh"]).status.code(), Some(2));
    assert_eq!(run(&["inspect"]).status.code(), Some(2));
    assert_eq!(run(&["inspect", "samples/dance.bvh", "--frames", "1-x"]).status.code(), Some(2));
}

/// A hand-made file whose non-root position channels sit at their OFFSETs in the first frame
/// is read as absolute translations; forcing the other reading moves the joint.
#[test]
fn absolute_position_channels_are_detected() {
    let file = "tests/data/absolute_positions.bvh";
    let json = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["inspect", file, "--json", "--frames", "1"];
        args.extend_from_slice(extra);
        let out = run(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let auto = json(&[]);
    assert_eq!(auto["position_reading"]["reading"], "absolute");
    assert_eq!(auto["position_reading"]["at_offset"], 2);
    // Frame 1: Spine's y channel is 12 (replaces the OFFSET's 10); the root is at y = 90.
    let spine = &auto["poses"][0]["positions"]["Spine"];
    assert_eq!(spine, &serde_json::json!([0.0, 102.0, 0.0]));
    let added = json(&["--position-reading", "displacement"]);
    assert_eq!(added["poses"][0]["positions"]["Spine"], serde_json::json!([0.0, 112.0, 0.0]));
}

/// `samples/dance.bvh` is exactly what the generator writes.
#[test]
fn committed_dance_sample_is_the_generators_output() {
    let committed = std::fs::read_to_string(crate::util::root().join("samples/dance.bvh")).unwrap();
    assert!(committed == bvh2gltf::synth::dance::sample(), "run `cargo run --example make_samples`");
}

/// The committed mannequin and its joint file are exactly what the generator writes.
#[test]
fn committed_mannequin_is_the_generators_output() {
    use bvh2gltf::synth::body;
    let b = body::generate(&body::sample_params());
    let root = crate::util::root();
    let obj = std::fs::read_to_string(root.join("samples/mannequin.obj")).unwrap();
    let joints = std::fs::read_to_string(root.join("samples/mannequin_joints.json")).unwrap();
    let fresh = body::to_obj(&b, &bvh2gltf::space::Frame::IDENTITY);
    assert!(obj == fresh && joints == body::joints_json(&b), "run `cargo run --release --example make_samples`");
    let trousers = std::fs::read_to_string(root.join("samples/trousers.obj")).unwrap();
    let fresh = body::to_obj_named(&body::sample_trousers(), &bvh2gltf::space::Frame::IDENTITY, "trousers");
    assert!(trousers == fresh, "run `cargo run --release --example make_samples`");
}

#[test]
fn measure_json_has_the_fixed_keys_and_finds_the_joints() {
    let out = run(&["measure", "samples/mannequin.obj", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (&json["units"], &json["up"], &json["front"], &json["pose"]),
        (&"m".into(), &"+y".into(), &"+z".into(), &"A".into())
    );
    crate::assert_close!(json["stature_m"].as_f64().unwrap(), 1.75, 0.005);
    let truth: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(crate::util::root().join("samples/mannequin_joints.json")).unwrap(),
    )
    .unwrap();
    let joints = json["joints_file"].as_object().unwrap();
    assert_eq!(joints.len(), 26);
    assert_eq!(json["joints"].as_object().unwrap().len(), 26);
    for (name, want) in truth["joints"].as_object().unwrap() {
        let got = &joints[name];
        let d: f64 = (0..3).map(|i| (got[i].as_f64().unwrap() - want[i].as_f64().unwrap()).powi(2)).sum::<f64>().sqrt();
        assert!(d <= 0.01 * 1.75, "{name}: {got} vs {want}");
    }
    // Every joint says what placed it.
    let sources = json["joint_sources"].as_object().unwrap();
    assert_eq!(sources.keys().collect::<Vec<_>>(), joints.keys().collect::<Vec<_>>());
    for (name, source) in sources {
        assert!(!source["rule"].as_str().unwrap().is_empty(), "{name}: {source}");
        assert!(!source["landmarks"].as_array().unwrap().is_empty(), "{name}: {source}");
    }
    assert!(sources["leftUpperLeg"]["landmarks"].as_array().unwrap().contains(&"crotch".into()));
}

#[test]
fn measure_writes_a_skeleton_and_nothing_on_failure() {
    let dir = std::env::temp_dir().join(format!("bvh2gltf-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("skeleton.obj");
    let out = run(&["measure", "samples/mannequin.obj", "--skeleton", good.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&good).unwrap();
    assert!(text.contains("o leftUpperArm") && text.lines().filter(|l| l.starts_with("l ")).count() == 25);
    let bad = dir.join("cube_skeleton.obj");
    let out = run(&["measure", "tests/bad/obj/cube.obj", "--skeleton", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(!bad.exists());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "a temporary file was left behind");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A standing body that the flags say has another up axis is not taken for a standing human.
#[test]
fn measure_rejects_a_body_lying_along_the_given_up() {
    let out = run(&["measure", "samples/mannequin.obj", "--up", "+z"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.starts_with(
            "bvh2gltf: error: samples/mannequin.obj: expected a standing human along +z, found a height of"
        ),
        "{err}"
    );
}

/// A garment in other units than the scan (the sample's trousers in centimetres) lies off the
/// body: the conversion says so, naming the file; the trousers as made draw no warning.
#[test]
fn a_garment_off_the_body_is_warned_of() {
    let dir = std::env::temp_dir().join(format!("bvh2gltf-cli-garment-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(crate::util::root().join("samples/trousers.obj")).unwrap();
    let in_cm: String = text
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(xyz) => {
                let v: Vec<f64> = xyz.split_whitespace().map(|c| c.parse::<f64>().unwrap() * 100.0).collect();
                format!("v {} {} {}\n", v[0], v[1], v[2])
            }
            None => format!("{l}\n"),
        })
        .collect();
    let garment = dir.join("trousers_cm.obj");
    std::fs::write(&garment, in_cm).unwrap();
    let convert = |garment: &str| {
        let out = dir.join("dressed.glb");
        let o = run(&[
            "samples/mannequin.obj",
            "samples/dance.bvh",
            out.to_str().unwrap(),
            "--garment",
            garment,
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stderr).unwrap()
    };
    let err = convert(garment.to_str().unwrap());
    let line = err.lines().find(|l| l.contains("lie on the body")).unwrap_or_else(|| panic!("no warning: {err}"));
    assert!(line.starts_with(&format!("bvh2gltf: warning: {}: only 0 of its ", garment.display())), "{line}");
    let err = convert("samples/trousers.obj");
    assert!(!err.contains("lie on the body"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Units given by a flag that make the body a doll are taken, with a warning that names the
/// units that make it a person; the right units draw none.
#[test]
fn given_units_that_make_no_person_are_warned_of() {
    let out = run(&["measure", "samples/mannequin.obj", "--units", "cm"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.lines().any(|l| {
            l
            == "bvh2gltf: warning: samples/mannequin.obj: with --units cm the body is 0.017 m tall; in m it would be a \
                person 1.0 to 2.2 m tall"
        }),
        "{err}"
    );
    let out = run(&["measure", "samples/mannequin.obj", "--units", "m"]);
    assert!(out.status.success() && !String::from_utf8_lossy(&out.stderr).contains("--units"));
}
