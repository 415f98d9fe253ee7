//! The motion options: `--fps` resamples to a fixed rate, `--max-error-mm` drops keys within
//! a bound on the skin, `--feet lock` holds planted feet; and the joints against the skin.

use std::path::Path;

use serde_json::Value;

use crate::convert::{convert_and_verify_with, print_row, temp_dir};
use crate::util::{corpus, root, run};

/// Converts with `more` arguments and returns the report.
fn convert(scan: &Path, bvh: &Path, out: &Path, more: &[&str]) -> Value {
    let report = out.with_extension("json");
    let mut args = vec![scan.to_str().unwrap(), bvh.to_str().unwrap(), out.to_str().unwrap(), "--quiet", "--report"];
    args.push(report.to_str().unwrap());
    args.extend(more);
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap()
}

/// The BVH text `bvh` with each frame line (after `Frame Time`) made anew by `frame` from its
/// values; every other line as it was.
fn with_frames(bvh: &str, frame: impl Fn(Vec<&str>) -> String) -> String {
    let mut in_motion = false;
    let mut out = String::new();
    for line in bvh.lines() {
        if in_motion {
            out += &frame(line.split_whitespace().collect());
        } else {
            out += line;
            in_motion = line.starts_with("Frame Time");
        }
        out.push('\n');
    }
    out
}

/// Frames of a fixed-rate clip of `frames` frames `dt` apart at `fps`: one at 0 and one every
/// `1 / fps` seconds up to the end.
fn fixed_rate_frames(frames: usize, dt: f64, fps: f64) -> usize {
    let duration = (frames - 1) as f64 * dt;
    (duration * fps + 1e-6).floor() as usize + 1
}

/// `--fps 30`: every channel of the file has the key count of a 30 fps clip of the motion's
/// length; the check, the validator, three.js and Blender pass (on the 60 fps sample, and on
/// the corpus's 120 fps walk).
#[test]
fn fps_resamples_every_channel_to_the_rate() {
    let dir = temp_dir("fps");
    let mut cases = vec![(root().join("samples/mannequin.obj"), root().join("samples/dance.bvh"))];
    if let Some(c) = corpus("fps_resamples_every_channel_to_the_rate") {
        cases.push((c.join("bodies/makehuman_hm08_base.obj"), c.join("motions/cmu_mb2010_walk_crlf.bvh")));
    }
    for (scan, motion) in cases {
        let bvh = bvh2gltf::bvh::read(&motion).unwrap();
        let want = fixed_rate_frames(bvh.motion.frame_count(), bvh.motion.frame_time_secs, 30.0);
        let out = dir.join("fps.glb");
        let (row, report) = convert_and_verify_with("fps", &scan, &motion, &out, &["--fps", "30"]);
        print_row(&format!("{} at 30 fps", motion.file_name().unwrap().to_string_lossy()), &row);
        let keys = bvh2gltf::check::read(&out).unwrap().channel_keys();
        assert_eq!(keys.len(), report["motion"]["keys"].as_array().unwrap().len());
        for k in &keys {
            assert_eq!(k.keys, want, "{k:?}");
        }
        println!(
            "{}: {} frames at {:.0} fps, {} keys on every one of {} channels at 30 fps",
            motion.display(),
            bvh.motion.frame_count(),
            1.0 / bvh.motion.frame_time_secs,
            want,
            keys.len()
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The largest distance, over every vertex and every time in `times`, between two files'
/// deformations (as the reference skinner reads them), millimetres.
fn largest_difference_mm(a: &Path, b: &Path, times: &[f32]) -> f32 {
    let (a, b) = (bvh2gltf::check::read(a).unwrap(), bvh2gltf::check::read(b).unwrap());
    let mut worst = 0.0f32;
    for &t in times {
        for (p, q) in a.skin(Some(t)).iter().zip(b.skin(Some(t))) {
            for (x, y) in p.iter().zip(&q) {
                worst = worst.max(x.distance(*y));
            }
        }
    }
    worst * 1e3
}

/// `--max-error-mm E`: the reduced file, read back, deforms every vertex within E of the
/// full-rate file at every BVH frame time, and holds less animation data; the validator,
/// three.js and Blender agree with it as with any file.
#[test]
fn reduced_keys_keep_every_vertex_within_the_bound() {
    let dir = temp_dir("reduce");
    let mut cases = vec![(root().join("samples/mannequin.obj"), root().join("samples/dance.bvh"), "5")];
    if let Some(c) = corpus("reduced_keys_keep_every_vertex_within_the_bound") {
        for (motion, mm) in
            [("biovision_boxing_toes.bvh", "1"), ("cmu_max_131_01.bvh", "1"), ("cmu_max_131_01.bvh", "3")]
        {
            cases.push((c.join("bodies/makehuman_hm08_base.obj"), c.join("motions").join(motion), mm));
        }
    }
    for (k, (scan, motion, mm)) in cases.into_iter().enumerate() {
        let (full, reduced) = (dir.join("full.glb"), dir.join("reduced.glb"));
        let a = convert(&scan, &motion, &full, &[]);
        let b = if k == 0 {
            let (row, b) = convert_and_verify_with("reduce", &scan, &motion, &reduced, &["--max-error-mm", mm]);
            print_row("reduced keys", &row);
            b
        } else {
            convert(&scan, &motion, &reduced, &["--max-error-mm", mm])
        };
        let bound: f32 = mm.parse().unwrap();
        let (n, dt) = (a["frames"].as_u64().unwrap() as usize, a["frame_time_secs"].as_f64().unwrap());
        let times: Vec<f32> = (0..n).map(|f| (f as f64 * dt) as f32).collect();
        let worst = largest_difference_mm(&full, &reduced, &times);
        let (bytes, full_bytes) =
            (b["check"]["animation_bytes"].as_u64().unwrap(), a["check"]["animation_bytes"].as_u64().unwrap());
        let r = &b["motion"]["reduction"];
        println!(
            "{} at {mm} mm: {} of {} frames kept, animation data {bytes} of {full_bytes} bytes ({:.3}), proved bound \
             {:.3} mm, file against full-rate file {worst:.3} mm over {n} frame times, reduction {:.0} ms",
            motion.file_name().unwrap().to_string_lossy(),
            r["frames_kept"],
            r["frames"],
            bytes as f64 / full_bytes as f64,
            r["bound_mm"].as_f64().unwrap(),
            r["time_ms"].as_f64().unwrap()
        );
        assert!(worst <= bound, "{worst} mm");
        assert!(r["bound_mm"].as_f64().unwrap() <= f64::from(bound));
        assert!(b["check"]["passed"].as_bool().unwrap() && b["check"]["frames"].as_u64() == Some(n as u64));
        assert_eq!(bytes, b["motion"]["animation_bytes"].as_u64().unwrap(), "the file holds what the clip says");
        assert!(bytes < full_bytes, "{bytes} of {full_bytes}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The feet's figures of a report: sliding before and after over both feet, the worst mean
/// skate speed and sole height after (zero for an unlocked conversion).
fn feet(report: &Value) -> (f64, f64, f64, f64) {
    let feet = report["motion"]["feet"]["feet"].as_array().unwrap();
    let sum = |k: &str| feet.iter().filter_map(|f| f[k]["total_m"].as_f64()).sum::<f64>();
    let worst = |k: &str| feet.iter().filter_map(|f| f["after"][k].as_f64()).fold(0.0, f64::max);
    (sum("before"), sum("after"), worst("mean_speed_m_s"), worst("worst_height_m"))
}

/// `--feet lock` on the walks and the climb-like capture: the touching soles slide at most
/// 15% of what they slide unlocked, slower than 3 cm/s on average, on y = 0 within 1 cm,
/// with the upper body's bones turned less than a degree at p95; the file passes everywhere.
/// Without the flag the file is the same as with `--feet free`.
#[test]
fn locked_feet_stay_planted_on_the_floor() {
    let dir = temp_dir("feet");
    let mut cases = vec![(root().join("samples/mannequin.obj"), root().join("samples/dance.bvh"))];
    if let Some(c) = corpus("locked_feet_stay_planted_on_the_floor") {
        for body in ["makehuman_hm08_base.obj", "smpl_male_tpose.obj", "rigged_figure_bindpose_derived.obj"] {
            for motion in ["cmu_mb2010_walk_crlf.bvh", "cmu_max_131_01.bvh"] {
                cases.push((c.join("bodies").join(body), c.join("motions").join(motion)));
            }
        }
    }
    for (k, (scan, motion)) in cases.iter().enumerate() {
        let (free, locked) = (dir.join("free.glb"), dir.join("locked.glb"));
        let a = convert(scan, motion, &free, &[]);
        let b = if k < 2 {
            let (row, b) = convert_and_verify_with("feet", scan, motion, &locked, &["--feet", "lock"]);
            print_row("locked feet", &row);
            b
        } else {
            convert(scan, motion, &locked, &["--feet", "lock"])
        };
        let (before, after, speed, height) = feet(&b);
        let upper = b["motion"]["feet"]["upper_body_turn_p95_deg"].as_f64().unwrap();
        println!(
            "{} + {}: sliding {before:.3} m free, {after:.3} m locked ({:.2}); mean skate speed {:.1} cm/s; soles \
             within {:.1} mm of y = 0; floor offset {:+.3} m; root lowered {:.3} m; upper body p95 {upper:.2} deg",
            scan.file_name().unwrap().to_string_lossy(),
            motion.file_name().unwrap().to_string_lossy(),
            after / before,
            speed * 100.0,
            height * 1e3,
            b["motion"]["feet"]["floor_offset_m"].as_f64().unwrap(),
            b["motion"]["feet"]["root_lowered_m"].as_f64().unwrap(),
        );
        assert_eq!(feet(&a).0, before, "the same contacts and sliding before the lock");
        assert!(after <= 0.15 * before, "{after} of {before}");
        assert!(speed < 0.03 && height <= 0.01 && upper <= 1.0, "{speed} {height} {upper}");
        assert!(b["check"]["passed"].as_bool().unwrap());
    }
    let (default, free) = (dir.join("default.glb"), dir.join("free2.glb"));
    convert(&cases[0].0, &cases[0].1, &default, &[]);
    convert(&cases[0].0, &cases[0].1, &free, &["--feet", "free"]);
    assert!(std::fs::read(&free).unwrap() == std::fs::read(&default).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A leg joint with one rotation channel cannot hold the IK's rotations: `--feet lock` says
/// so, naming the joint and its line, and writes nothing.
#[test]
fn feet_lock_names_a_leg_joint_it_cannot_turn() {
    let dir = temp_dir("feet-bad");
    let dance = std::fs::read_to_string(root().join("samples/dance.bvh")).unwrap();
    let line = dance.lines().position(|l| l.trim() == "JOINT LeftLeg").unwrap() + 1;
    let mut lines: Vec<String> = dance.lines().map(str::to_owned).collect();
    let channels = lines[line + 2].trim().to_owned();
    assert!(channels.starts_with("CHANNELS 3"), "{channels}");
    lines[line + 2] = "CHANNELS 1 Xrotation".into();
    // The knee's last two values dropped from every frame line.
    let parsed = bvh2gltf::bvh::read(&root().join("samples/dance.bvh")).unwrap();
    let first = parsed.joint(parsed.find("LeftLeg").unwrap()).first_channel;
    let bvh = dir.join("one-axis-knee.bvh");
    let text = with_frames(&lines.join("\n"), |values| {
        let kept: Vec<&str> =
            values.iter().enumerate().filter(|(k, _)| *k != first + 1 && *k != first + 2).map(|(_, v)| *v).collect();
        kept.join(" ")
    });
    std::fs::write(&bvh, text).unwrap();
    let out = dir.join("out.glb");
    let o = run(&["samples/mannequin.obj", bvh.to_str().unwrap(), out.to_str().unwrap(), "--feet", "lock"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(&format!("line {line}")) && stderr.contains("LeftLeg with Xrotation"), "{stderr}");
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The sample's skeleton lies inside its skin at rest and through the whole dance.
#[test]
fn the_skeleton_lies_inside_the_skin() {
    let dir = temp_dir("inside");
    let r = convert(&root().join("samples/mannequin.obj"), &root().join("samples/dance.bvh"), &dir.join("o.glb"), &[]);
    let outside = &r["check"]["outside"];
    println!("outside at rest: {}; in motion: {}", outside["at_rest"], outside["frames"]);
    assert_eq!(outside["at_rest"].as_array().map(Vec::len), Some(0), "{outside}");
    assert_eq!(outside["frames"].as_array().map(Vec::len), Some(0), "{outside}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A motion that pushes joints through the skin says which, and when, in one warning line and
/// in the report (hm08's index fingers leave its hands as the walk swings them).
#[test]
fn joints_pushed_through_the_skin_are_named_with_their_frame() {
    let Some(c) = corpus("joints_pushed_through_the_skin_are_named_with_their_frame") else { return };
    let dir = temp_dir("outside");
    let (out, report) = (dir.join("o.glb"), dir.join("o.json"));
    let o = run(&[
        c.join("bodies/makehuman_hm08_base.obj").to_str().unwrap(),
        c.join("motions/cmu_mb2010_walk_crlf.bvh").to_str().unwrap(),
        out.to_str().unwrap(),
        "--quiet",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let frames = r["check"]["outside"]["frames"].as_array().unwrap();
    println!("{stderr}");
    assert!(!frames.is_empty());
    let warning: Vec<&str> = stderr.lines().filter(|l| l.contains("lie outside it in motion")).collect();
    assert_eq!(warning.len(), 1, "{stderr}");
    let first = &frames[0];
    let joint = first["joints"][0].as_str().unwrap();
    assert!(warning[0].contains(&format!("{joint} at frame {}", first["frame"])), "{}", warning[0]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A rate or a bound that is no number of the kind asked for is refused in one line, and
/// nothing is written.
#[test]
fn a_bad_rate_or_bound_is_refused() {
    let dir = temp_dir("motion-args");
    let out = dir.join("o.glb");
    for (args, says) in [
        (["--fps", "0"], "expected --fps from above 0 to 1000 frames a second, found 0"),
        (["--fps", "-3"], "expected --fps from above 0 to 1000 frames a second, found -3"),
        (["--max-error-mm", "-1"], "expected a length in millimetres above 0, found \"-1\""),
        (["--max-error-mm", "x"], "expected a length in millimetres above 0, found \"x\""),
    ] {
        let mut all = vec!["samples/mannequin.obj", "samples/dance.bvh", out.to_str().unwrap()];
        all.extend(args);
        let o = run(&all);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(!out.exists(), "{args:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A BVH that declares no frames has no motion to convert: a one-line refusal naming it,
/// exit 2, nothing written, with or without the motion options.
#[test]
fn a_motion_without_frames_is_refused() {
    let dir = temp_dir("no-frames");
    let dance = std::fs::read_to_string(root().join("samples/dance.bvh")).unwrap();
    let bvh = dir.join("still.bvh");
    std::fs::write(
        &bvh,
        format!("{}MOTION\nFrames: 0\nFrame Time: 0.0166667\n", &dance[..dance.find("MOTION").unwrap()]),
    )
    .unwrap();
    let out = dir.join("o.glb");
    for more in [&[][..], &["--feet", "lock", "--fps", "30", "--max-error-mm", "1"][..]] {
        let mut args = vec!["samples/mannequin.obj", bvh.to_str().unwrap(), out.to_str().unwrap()];
        args.extend(more);
        let o = run(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains("still.bvh: expected a motion of at least one frame, found no frames after MOTION"),
            "{stderr}"
        );
        assert!(!out.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The sample dance with both thighs turned 10 degrees in towards each other, so that the
/// legs cross: by default the legs are turned out just enough to stay apart (the report says
/// by how much, and the overlap left is none), the knees end up farther apart than with
/// `--legs free`, which leaves the motion as it is; both files pass the check. The dance as
/// it is needs no turn.
#[test]
fn crossing_legs_are_turned_apart() {
    let dir = temp_dir("legs");
    let sample = root().join("samples/dance.bvh");
    let parsed = bvh2gltf::bvh::read(&sample).unwrap();
    let z_of = |name: &str| {
        let joint = parsed.joint(parsed.find(name).unwrap());
        joint.first_channel + joint.channels.iter().position(|c| c.to_string() == "Zrotation").unwrap()
    };
    let (left, right) = (z_of("LeftUpLeg"), z_of("RightUpLeg"));
    let dance = std::fs::read_to_string(&sample).unwrap();
    let text = with_frames(&dance, |values| {
        let mut values: Vec<f64> = values.iter().map(|v| v.parse().unwrap()).collect();
        values[left] -= 10.0;
        values[right] += 10.0;
        values.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>().join(" ")
    });
    let crossed = dir.join("crossed.bvh");
    std::fs::write(&crossed, text).unwrap();
    let scan = root().join("samples/mannequin.obj");
    let (apart, free) = (dir.join("apart.glb"), dir.join("free.glb"));
    let a = convert(&scan, &crossed, &apart, &[]);
    let b = convert(&scan, &crossed, &free, &["--legs", "free"]);
    let legs = &a["motion"]["legs"];
    println!("crossed legs kept apart: {legs}");
    let figure = |k: &str| legs[k].as_f64().unwrap();
    assert!(figure("frames_turned") > 0.0 && figure("overlap_before_mm") > 20.0, "{legs}");
    assert!(figure("overlap_after_mm") <= 1.0 && figure("max_turn_deg") <= 12.0, "{legs}");
    assert!(b["motion"]["legs"].is_null(), "{}", b["motion"]["legs"]);
    assert!(a["check"]["passed"].as_bool().unwrap() && b["check"]["passed"].as_bool().unwrap());
    // The knees' closest approach over the motion, read back from each file.
    let closest_knees = |path: &Path| {
        let model = bvh2gltf::check::read(path).unwrap();
        let names: Vec<Option<String>> = (0..64).map(|j| model.joint_name(0, j)).collect();
        let at = |n: &str| names.iter().position(|x| x.as_deref() == Some(n)).unwrap();
        let (l, r) = (at("LeftLeg"), at("RightLeg"));
        (0..=40)
            .map(|k| {
                let p = model.joint_positions(0, Some(model.duration_secs * k as f32 / 40.0));
                p[l].distance(p[r])
            })
            .fold(f32::INFINITY, f32::min)
    };
    let (kept, crossing) = (closest_knees(&apart), closest_knees(&free));
    println!("knees at their closest: {:.1} cm apart, {:.1} cm as the motion has them", kept * 100.0, crossing * 100.0);
    assert!(kept > crossing + 0.02, "{kept} against {crossing}");
    let plain = convert(&scan, &sample, &dir.join("plain.glb"), &[]);
    assert_eq!(plain["motion"]["legs"]["frames_turned"].as_u64(), Some(0), "{}", plain["motion"]["legs"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A hip bone that the coincidence must swing round to reach the body's hip joint (the dance
/// with each thigh's OFFSET moved behind and above the hips, as a skeleton whose hips are
/// built otherwise than the body's) does not spin the legs: played in the BVH's own rest
/// pose (every rotation zero), each foot of the skin still points the way it points at rest,
/// within 5 degrees. The chain below the hip bone keeps the hips' twist. On the corpus's
/// MakeHuman skeleton in its T-pose, whose pelvis bones swing 32 degrees, the same.
#[test]
fn a_swung_hip_bone_leaves_the_feet_pointing_forward() {
    let dir = temp_dir("swung");
    let dance = std::fs::read_to_string(root().join("samples/dance.bvh")).unwrap();
    let moved = dance
        .replace("OFFSET 9.0000 -7.0000 1.0000", "OFFSET 4.0000 -2.0000 -9.0000")
        .replace("OFFSET -9.0000 -7.0000 1.0000", "OFFSET -4.0000 -2.0000 -9.0000");
    assert_ne!(moved, dance);
    let parsed = bvh2gltf::bvh::read(&root().join("samples/dance.bvh")).unwrap();
    let rotations: Vec<bool> =
        parsed.joints.iter().flat_map(|j| j.channels.iter().map(|c| c.to_string().ends_with("rotation"))).collect();
    let rest = with_frames(&moved, |values| {
        let zeroed = values.iter().zip(&rotations).map(|(v, &r)| if r { "0" } else { v });
        zeroed.collect::<Vec<_>>().join(" ")
    });
    let bvh = dir.join("swung.bvh");
    std::fs::write(&bvh, rest).unwrap();
    let mut cases = vec![(root().join("samples/mannequin.obj"), bvh, ["LeftFoot", "RightFoot"])];
    if let Some(c) = corpus("a_swung_hip_bone_leaves_the_feet_pointing_forward") {
        cases.push((
            c.join("bodies/makehuman_hm08_base.obj"),
            c.join("motions/makehuman_tpose.bvh"),
            ["foot.L", "foot.R"],
        ));
    }
    for (scan, motion, feet) in cases {
        let out = dir.join("swung.glb");
        let report = convert(&scan, &motion, &out, &[]);
        assert!(report["check"]["passed"].as_bool().unwrap());
        let model = bvh2gltf::check::read(&out).unwrap();
        let names: Vec<Option<String>> = (0..256).map(|j| model.joint_name(0, j)).collect();
        for foot in feet {
            let j = names.iter().position(|n| n.as_deref() == Some(foot)).unwrap();
            // How far the foot's joint matrix turns the forward axis about the vertical.
            let forward = model.joint_matrices(Some(0.0))[0][j].transform_vector3(glam::Vec3::Z);
            let turn = forward.x.atan2(forward.z).to_degrees();
            println!("{} + {}: {foot} turned {turn:.1} degrees about the vertical", scan.display(), motion.display());
            assert!(turn.abs() <= 5.0, "{foot}: {turn} degrees");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
