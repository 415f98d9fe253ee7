//! The conversion end to end, through the real binary: the crate's check, the Khronos
//! glTF-Validator and three.js's GLTFLoader with CPU skinning, on the samples and (with
//! `BVH2GLTF_CORPUS`) on every corpus body with every corpus motion.

use std::path::{Path, PathBuf};

use crate::util::{corpus, corpus_bodies, corpus_motions, node, root, run, textured_mannequin, tiny_png};

/// three.js must place every vertex within this fraction of the bounding-box diagonal of
/// the crate's own skinning.
const THREE_AGREEMENT: f64 = 1e-5;

pub(crate) fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bvh2gltf-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Blender must place every vertex within this fraction of the bounding-box diagonal of the
/// crate's own skinning, at key times (it blends quaternions by normalised lerp between keys).
const BLENDER_AGREEMENT: f64 = 1e-4;

/// One line of the agreement table.
pub(crate) struct Row {
    check_mm: f64,
    validator: Option<(u64, u64)>,
    three: Option<f64>,
    blender: Option<f64>,
}

/// The largest distance between our skinning and a client's at each time, over every
/// skinned mesh (matched by name), as a fraction of the body's bounding-box diagonal.
fn worst_against(model: &bvh2gltf::check::Model, times: &[f32], client: &serde_json::Value) -> f64 {
    let theirs = client["meshes"].as_array().unwrap();
    assert_eq!(theirs.len(), model.primitives.len(), "skinned meshes");
    let mut worst = 0.0f64;
    for (k, &t) in times.iter().enumerate() {
        let ours = model.skin(Some(t));
        // The body, the first skinned mesh, sets the scale.
        let (lo, hi) =
            ours[0].iter().fold((glam::Vec3::INFINITY, glam::Vec3::NEG_INFINITY), |(a, b), p| (a.min(*p), b.max(*p)));
        let diagonal = f64::from((hi - lo).length());
        for (prim, ours) in model.primitives.iter().zip(&ours) {
            let mesh = theirs.iter().find(|m| m["name"] == prim.name.as_str());
            let mesh = mesh.unwrap_or_else(|| panic!("the client has no mesh {}", prim.name));
            let theirs = mesh["positions"][k].as_array().unwrap();
            assert_eq!(theirs.len(), ours.len() * 3, "{}", prim.name);
            for (i, p) in ours.iter().enumerate() {
                let d: f64 =
                    (0..3).map(|c| (f64::from(p[c]) - theirs[3 * i + c].as_f64().unwrap()).powi(2)).sum::<f64>().sqrt();
                worst = worst.max(d / diagonal);
            }
        }
    }
    worst
}

/// Converts, then verifies with the check, the validator and three.js.
fn convert_and_verify(test: &str, scan: &Path, bvh: &Path, out: &Path) -> Row {
    convert_and_verify_with(test, scan, bvh, out, &[]).0
}

/// [`convert_and_verify`] with more arguments (garments); also returns the report.
pub(crate) fn convert_and_verify_with(
    test: &str,
    scan: &Path,
    bvh: &Path,
    out: &Path,
    more: &[&str],
) -> (Row, serde_json::Value) {
    let report = out.with_extension("report.json");
    let mut args = vec![
        scan.to_str().unwrap(),
        bvh.to_str().unwrap(),
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ];
    args.push("--quiet");
    args.extend(more);
    let o = run(&args);
    assert!(o.status.success(), "{} + {}: {}", scan.display(), bvh.display(), String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["check"]["passed"], true, "{r:#}");
    let check_mm = r["check"]["max_difference_mm"].as_f64().unwrap();
    let validator = node(test, "validate.mjs", &[out.to_str().unwrap()]).map(|text| {
        let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
        assert_eq!((v["errors"].as_u64(), v["warnings"].as_u64()), (Some(0), Some(0)), "{v}");
        (v["errors"].as_u64().unwrap(), v["warnings"].as_u64().unwrap())
    });
    let model = bvh2gltf::check::read(out).unwrap();
    let d = model.duration_secs;
    let times = [0.0, d * 0.25, d * 0.5, d * 0.8, d];
    let list = times.iter().map(|t| format!("{t}")).collect::<Vec<_>>().join(",");
    let three = node(test, "three_skin.mjs", &[out.to_str().unwrap(), &list]).map(|text| {
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let worst = worst_against(&model, &times, &v);
        assert!(worst <= THREE_AGREEMENT, "three.js differs by {worst:e} of the diagonal");
        worst
    });
    // Blender at key times: the times of BVH frames spread over the motion.
    let keys = frame_times(&r);
    let key_list = keys.iter().map(|t| format!("{t}")).collect::<Vec<_>>().join(",");
    let blender = crate::util::blender(test, &[out.to_str().unwrap(), &key_list]).map(|v| {
        let worst = worst_against(&model, &keys, &v);
        assert!(worst <= BLENDER_AGREEMENT, "Blender differs by {worst:e} of the diagonal");
        worst
    });
    (Row { check_mm, validator, three, blender }, r)
}

/// Key times of four BVH frames from first to last, from the report's frame count and time.
fn frame_times(report: &serde_json::Value) -> Vec<f32> {
    let n = report["frames"].as_u64().unwrap_or(1).max(1) as usize;
    let dt = report["frame_time_secs"].as_f64().unwrap_or(0.0);
    let mut frames = vec![0, n / 3, 2 * n / 3, n - 1];
    frames.dedup();
    frames.into_iter().map(|f| (f as f64 * dt) as f32).collect()
}

pub(crate) fn print_row(name: &str, row: &Row) {
    let validator = row.validator.map_or("not run".into(), |(e, w)| format!("{e} errors, {w} warnings"));
    let three = row.three.map_or("not run".into(), |w| format!("{w:.1e}"));
    let blender = row.blender.map_or("not run".into(), |w| format!("{w:.1e}"));
    println!(
        "{name:<56} check {:.4} mm | validator {validator} | three.js {three} | Blender {blender} (of diagonal)",
        row.check_mm
    );
}

#[test]
fn samples_convert_and_play_alike_everywhere() {
    let dir = temp_dir("samples");
    for ext in ["glb", "gltf"] {
        let out = dir.join(format!("dancer.{ext}"));
        let row = convert_and_verify(
            "samples_convert",
            &root().join("samples/mannequin.obj"),
            &root().join("samples/dance.bvh"),
            &out,
        );
        print_row(&format!("mannequin.obj + dance.bvh -> .{ext}"), &row);
    }
    assert!(dir.join("dancer.bin").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_corpus_body_with_every_corpus_motion() {
    let test = "every_corpus_body_with_every_corpus_motion";
    let Some(corpus) = corpus(test) else { return };
    let dir = temp_dir("corpus");
    let bodies = corpus_bodies(&corpus);
    for body in &bodies {
        for motion in corpus_motions(&corpus) {
            let name = format!(
                "{} + {}",
                body.file_stem().unwrap().to_string_lossy(),
                motion.file_stem().unwrap().to_string_lossy()
            );
            let out = dir.join(format!("{}.glb", name.replace(" + ", "__")));
            let row = convert_and_verify(test, body, &motion, &out);
            print_row(&name, &row);
            std::fs::remove_file(&out).unwrap();
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn failed_conversions_leave_no_output_and_touch_no_input() {
    let dir = temp_dir("failures");
    let out = dir.join("out.glb");
    let cases: [(&str, &str, &str); 3] = [
        ("samples/mannequin.obj", "tests/data/not_a_humanoid.bvh", "expected a humanoid skeleton, found no joint for"),
        ("tests/bad/obj/cube.obj", "samples/dance.bvh", "expected a standing human"),
        ("samples/mannequin.obj", "samples/no_such.bvh", "samples/no_such.bvh: "),
    ];
    for (scan, bvh, message) in cases {
        let before = std::fs::read(root().join(scan)).ok();
        let o = run(&[scan, bvh, out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{scan} + {bvh}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.lines().next().unwrap_or("").contains(message), "{err}");
        assert!(!out.exists(), "{scan} + {bvh} left an output");
        assert_eq!(std::fs::read(root().join(scan)).ok(), before);
    }
    // The output may not be an input.
    let copy = dir.join("scan.obj");
    std::fs::copy(root().join("samples/mannequin.obj"), &copy).unwrap();
    let o = run(&[copy.to_str().unwrap(), "samples/dance.bvh", copy.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read(&copy).unwrap(), std::fs::read(root().join("samples/mannequin.obj")).unwrap());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "a temporary file was left behind");
    // A failure after the file is written (the report cannot be written) removes it too, and
    // the `.bin` of a `.gltf`. See: #8.
    for name in ["late.glb", "late.gltf"] {
        let late = dir.join(name);
        let report = dir.join("no such folder/report.json");
        let o = run(&[
            "samples/mannequin.obj",
            "samples/dance.bvh",
            late.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stderr).contains("report.json"));
        assert!(!late.exists() && !late.with_extension("bin").exists(), "{name} was left behind");
    }
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "a temporary file was left behind");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn check_subcommand_verifies_a_written_file() {
    let dir = temp_dir("check");
    let out = dir.join("dancer.glb");
    let o = run(&["samples/mannequin.obj", "samples/dance.bvh", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success());
    let o = run(&["check", out.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["joints"], 31);
    assert!(r["bind_pose_error_m"].as_f64().unwrap() < 1e-4);
    let o = run(&["check", "samples/mannequin.obj"]);
    assert_eq!(o.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A scan with UVs and a `map_Kd` texture keeps both: TEXCOORD_0 and the image embedded in
/// the GLB, still 0 errors and 0 warnings.
#[test]
fn uvs_and_texture_are_kept() {
    let dir = temp_dir("texture");
    std::fs::write(dir.join("body.obj"), textured_mannequin("body.mtl")).unwrap();
    std::fs::write(dir.join("body.mtl"), "newmtl skin\nKd 1 1 1\nmap_Kd skin.png\n").unwrap();
    std::fs::write(dir.join("skin.png"), tiny_png()).unwrap();
    let out = dir.join("textured.glb");
    let row =
        convert_and_verify("uvs_and_texture_are_kept", &dir.join("body.obj"), &root().join("samples/dance.bvh"), &out);
    print_row("textured mannequin + dance.bvh", &row);
    let (doc, _, images) = gltf::import(&out).unwrap();
    assert_eq!(images.len(), 1);
    assert_eq!((images[0].width, images[0].height), (2, 2));
    let primitive = doc.meshes().next().unwrap().primitives().next().unwrap();
    assert!(primitive.get(&gltf::Semantic::TexCoords(0)).is_some());
    assert!(primitive.material().pbr_metallic_roughness().base_color_texture().is_some());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Root motion is scaled with the legs: a planted foot slides over the floor no more in the
/// converted motion than in the BVH scaled to the body. Measured on the sample dance, and on
/// the corpus walk with every corpus body.
#[test]
fn planted_feet_slide_no_more_than_in_the_bvh() {
    let mut cases = vec![(root().join("samples/mannequin.obj"), root().join("samples/dance.bvh"))];
    if let Some(c) = corpus("planted_feet_slide_no_more_than_in_the_bvh") {
        for body in ["makehuman_hm08_base.obj", "smpl_male_tpose.obj", "rigged_figure_bindpose_derived.obj"] {
            cases.push((c.join("bodies").join(body), c.join("motions/cmu_mb2010_walk_crlf.bvh")));
        }
    }
    for (scan, motion) in cases {
        let bvh = bvh2gltf::bvh::read(&motion).unwrap();
        let (body, _) = bvh2gltf::scan::survey(&scan, Default::default()).unwrap();
        let mapping = bvh2gltf::fit::map::map(&bvh, &Default::default()).unwrap();
        let fit = bvh2gltf::fit::fit(&bvh, mapping, &body.skeleton).unwrap();
        let expected = bvh2gltf::expect::Expected::new(&bvh, &fit, body.skeleton.lowest_y());
        let mut slide = [0.0f32; 2];
        for foot in [bvh2gltf::fit::Role::LeftFoot, bvh2gltf::fit::Role::RightFoot] {
            let j = fit.mapping.get(foot).unwrap().index();
            let mut world = Vec::new();
            let mut ours = Vec::new();
            let mut theirs = Vec::new();
            for f in 0..bvh.motion.frame_count() {
                ours.push(expected.pose(f)[j].w_axis.truncate());
                bvh2gltf::bvh::pose::world_transforms(&bvh, bvh.motion.frame(f), fit.reading, &mut world);
                theirs.push(fit.root_scale * fit.scene_from_bvh.vector(world[j].translation));
            }
            // Planted: the BVH's foot, scaled to the body, moves slower than 0.3 m/s.
            let dt = bvh.motion.frame_time_secs as f32;
            let xz = |p: glam::Vec3| glam::Vec2::new(p.x, p.z);
            let planted = |k: usize| xz(theirs[k]).distance(xz(theirs[k - 1])) / dt < 0.3;
            for k in 1..theirs.len() {
                if planted(k) {
                    slide[0] += xz(ours[k]).distance(xz(ours[k - 1]));
                    slide[1] += xz(theirs[k]).distance(xz(theirs[k - 1]));
                }
            }
        }
        println!(
            "{} + {}: planted feet slide {:.3} m converted, {:.3} m in the BVH scaled to the body",
            scan.file_name().unwrap().to_string_lossy(),
            motion.file_name().unwrap().to_string_lossy(),
            slide[0],
            slide[1]
        );
        assert!(slide[0] <= slide[1] * 1.1 + 0.01, "{slide:?}");
    }
}

/// Names no convention knows are found by the tree's shape; `--map` overrides any role.
#[test]
fn map_file_names_what_the_names_do_not() {
    let dir = temp_dir("map");
    let dance = std::fs::read_to_string(root().join("samples/dance.bvh")).unwrap();
    let renamed = dance
        .replace("JOINT LeftArm\n", "JOINT BrasGauche\n")
        .replace("JOINT LeftForeArm\n", "JOINT AvantBrasGauche\n")
        .replace("JOINT LeftHand\n", "JOINT MainGauche\n");
    let bvh = dir.join("renamed.bvh");
    std::fs::write(&bvh, renamed).unwrap();
    let out = dir.join("out.glb");
    let report = dir.join("report.json");
    let convert = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "samples/mannequin.obj",
            bvh.to_str().unwrap(),
            out.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = run(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap()
    };
    let r = convert(&[]);
    assert_eq!(
        (&r["mapping"]["leftUpperArm"], &r["mapping"]["leftLowerArm"], &r["mapping"]["leftHand"]),
        (&"BrasGauche".into(), &"AvantBrasGauche".into(), &"MainGauche".into())
    );
    // Weights: smooth by default, the joints that hold skin by name, every vertex accounted
    // for once per table.
    let weights = &r["weights"];
    assert_eq!(weights["method"], "smooth");
    let per_joint = weights["vertices_per_joint"].as_object().unwrap();
    assert!(per_joint.contains_key("AvantBrasGauche") && per_joint.contains_key("RightForeArm"), "{per_joint:?}");
    let vertices = r["survey"]["mesh"]["vertices"].as_u64().unwrap();
    let total: u64 = per_joint.values().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(total, vertices);
    let histogram: u64 = weights["influences_per_vertex"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(histogram, vertices);
    assert_eq!(weights["transferred"], 0, "the mannequin is one piece");
    // The strain of the body's deformation, measured on the written file.
    let strain = &r["check"]["strain"][0][1];
    assert_eq!(strain["frames"], r["check"]["frames"]);
    assert!(strain["edges"].as_u64().unwrap() > vertices, "{strain}");
    let (p99, p999, max) =
        (strain["p99"].as_f64().unwrap(), strain["p999"].as_f64().unwrap(), strain["max"].as_f64().unwrap());
    assert!(0.0 < p99 && p99 <= p999 && p999 <= max, "{strain}");
    assert!(
        r["check"]["file"]["max_weight_sum_error"].as_f64().unwrap() <= f64::from(bvh2gltf::skin::WEIGHT_SUM_TOLERANCE)
    );
    let map = dir.join("map.toml");
    std::fs::write(&map, "leftHand = \"LeftFingerBase\"\n").unwrap();
    let r = convert(&["--map", map.to_str().unwrap()]);
    assert_eq!(r["mapping"]["leftHand"], "LeftFingerBase");
    let o = run(&[
        "samples/mannequin.obj",
        "tests/data/not_a_humanoid.bvh",
        out.to_str().unwrap(),
        "--map",
        map.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&o.stderr).lines().next().unwrap(),
        "bvh2gltf: error: tests/data/not_a_humanoid.bvh: expected a BVH joint named \"LeftFingerBase\" for \
         leftHand, as the map says, found none"
    );
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "leftElbowPit = \"X\"\n").unwrap();
    let o =
        run(&["samples/mannequin.obj", bvh.to_str().unwrap(), out.to_str().unwrap(), "--map", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("expected a role such as leftUpperArm, found \"leftElbowPit\""));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every frame checked, and the progress callback told of every stage.
#[test]
fn all_frames_check_and_every_stage_is_reported() {
    let dir = temp_dir("stages");
    let options = bvh2gltf::convert::Options {
        scan: root().join("samples/mannequin.obj"),
        bvh: root().join("samples/dance.bvh"),
        out: dir.join("out.glb"),
        check_frames: bvh2gltf::convert::CheckFrames::All,
        ..Default::default()
    };
    let mut stages = Vec::new();
    let done = bvh2gltf::convert::convert_with_progress(&options, &mut |s| stages.push(s.to_owned())).unwrap();
    assert_eq!(stages.len() as u64, bvh2gltf::convert::stage_count(&options), "{stages:?}");
    assert_eq!(done.timings_ms.len(), stages.len());
    assert_eq!(done.report.check.frames, 240);
    assert!(done.report.check.passed, "{:?}", done.report.check);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A garment's figures in a dressed conversion.
struct GarmentRow {
    name: String,
    /// Inside the body at rest, %.
    rest: f64,
    /// The worst increase inside the body, percentage points.
    increase: f64,
    /// The worst increase of the share inside beyond the skin under it, points.
    beyond_skin_increase: f64,
    /// Under its own skin at worst, %.
    under: f64,
    /// Garment strain p99.9 over the body's.
    ratio: f64,
    /// Positions lifted off the skin at rest.
    lifted: u64,
}

/// Per garment of the file `out` (its mesh named as in `report`), the most that any of its
/// faces turns from the garment's own file, degrees. Only the scan's units and place may
/// differ between the two (no turn of the axes: the corpus body faces +Z, Y up).
fn most_turns_degrees(out: &Path, report: &serde_json::Value) -> Vec<(String, f32)> {
    let model = bvh2gltf::check::read(out).unwrap();
    report["garments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| {
            let name = g["name"].as_str().unwrap();
            let fitted = bvh2gltf::body::read::read(Path::new(g["file"].as_str().unwrap())).unwrap();
            let written = model.primitives.iter().find(|p| p.name == name).unwrap();
            assert_eq!(written.triangles.len(), fitted.triangles.len(), "{name}: the file's triangles in its order");
            let normal = |p: &[glam::Vec3], t: &[u32; 3]| {
                (p[t[1] as usize] - p[t[0] as usize]).cross(p[t[2] as usize] - p[t[0] as usize])
            };
            let turn = fitted
                .triangles
                .iter()
                .zip(&written.triangles)
                .map(|(a, b)| (normal(&fitted.positions, a), normal(&written.positions, b)))
                .filter(|(a, b)| a.length() > 0.0 && b.length() > 0.0)
                .map(|(a, b)| a.angle_between(b).to_degrees())
                .fold(0.0f32, f32::max);
            (name.to_owned(), turn)
        })
        .collect()
}

fn garment_rows(report: &serde_json::Value) -> Vec<GarmentRow> {
    let strain = |name: &str| {
        report["check"]["strain"].as_array().unwrap().iter().find(|s| s[0] == name).unwrap()[1]["p999"]
            .as_f64()
            .unwrap()
    };
    let body = report["check"]["strain"][0][0].as_str().unwrap().to_owned();
    report["garments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| {
            let name = g["name"].as_str().unwrap().to_owned();
            assert_eq!(
                g["matched"].as_u64().unwrap() + g["filled"].as_u64().unwrap(),
                g["vertices"].as_u64().unwrap(),
                "{name}: every vertex is matched or filled"
            );
            let inside = |k: &str| 100.0 * g["inside"][k].as_f64().unwrap();
            let (rest, increase) = (inside("rest"), inside("worst") - inside("rest"));
            let beyond_skin_increase = inside("beyond_skin_worst") - inside("beyond_skin_rest");
            // What leaves its skin is part of what is inside.
            assert!(inside("beyond_skin_worst") <= inside("worst") && inside("beyond_skin_rest") <= rest, "{name}");
            let (under, ratio) = (100.0 * g["under_own_skin_worst"].as_f64().unwrap(), strain(&name) / strain(&body));
            let lifted = g["lifted"].as_u64().unwrap();
            assert!(lifted <= g["vertices"].as_u64().unwrap(), "{name}: {lifted} lifted");
            GarmentRow { name, rest, increase, beyond_skin_increase, under, ratio, lifted }
        })
        .collect()
}

fn print_garments(rows: &[GarmentRow]) {
    for GarmentRow { name, rest, increase, beyond_skin_increase, under, ratio, lifted } in rows {
        println!(
            "    {name:<40} inside {rest:.2}% at rest, +{increase:.2} points at worst (+{beyond_skin_increase:.2} beyond \
             the skin under it); under its own skin {under:.2}%; strain p99.9 {ratio:.2} x the body's; {lifted} lifted"
        );
    }
}

#[test]
fn the_dressed_sample_converts_and_plays_alike_everywhere() {
    let dir = temp_dir("dressed");
    let out = dir.join("dressed.glb");
    let trousers = root().join("samples/trousers.obj");
    let (row, report) = convert_and_verify_with(
        "dressed_sample",
        &root().join("samples/mannequin.obj"),
        &root().join("samples/dance.bvh"),
        &out,
        &["--garment", trousers.to_str().unwrap()],
    );
    print_row("mannequin.obj + trousers.obj + dance.bvh", &row);
    let names: Vec<&str> =
        report["check"]["mesh_difference_mm"].as_array().unwrap().iter().map(|m| m[0].as_str().unwrap()).collect();
    assert_eq!(names, ["mannequin", "trousers"]);
    let rows = garment_rows(&report);
    print_garments(&rows);
    let GarmentRow { increase, beyond_skin_increase, ratio, .. } = &rows[0];
    assert!(*increase <= 1.0, "the trousers go {increase:.2} points further into the body");
    assert!(*beyond_skin_increase <= *increase, "beyond the skin is part of inside");
    assert!(*ratio <= 1.2, "the trousers stretch {ratio:.2} times as much as the body");
    // The garment has its own node and material, named after its file.
    let json = bvh2gltf::check::read(&out).unwrap();
    assert_eq!(json.primitives.len(), 2);
    let gltf = gltf::Gltf::open(&out).unwrap();
    let materials: Vec<Option<&str>> = gltf.materials().map(|m| m.name()).collect();
    assert_eq!(materials, [Some("mannequin"), Some("trousers")]);
    let skins: Vec<usize> = gltf.nodes().filter_map(|n| n.skin().map(|s| s.index())).collect();
    assert_eq!(skins, [0, 0], "one skin for the body and the garment");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The mannequin dressed in `garment`, moved by `bvh`, written to `out`; its check passes.
pub(crate) fn dress_mannequin(bvh: PathBuf, garment: PathBuf, out: PathBuf) -> bvh2gltf::convert::Report {
    let named = garment.display().to_string();
    let options = bvh2gltf::convert::Options {
        scan: root().join("samples/mannequin.obj"),
        bvh,
        out,
        garments: vec![garment],
        ..Default::default()
    };
    let report = bvh2gltf::convert::convert_with_progress(&options, &mut |_| {}).unwrap().report;
    assert!(report.check.passed, "{named}");
    report
}

#[test]
fn a_fine_garment_keeps_its_fitted_shape_where_a_coarse_one_is_lifted() {
    // Boxing bends the mannequin's knees far enough that the sample trousers are lifted off
    // the skin behind them; the same trousers at 40,000 vertices would show each lifted patch
    // as a lump, and are left as fitted.
    use bvh2gltf::synth::body::{sample_params, to_obj_named, trousers};
    let Some(corpus) = corpus("a_fine_garment_keeps_its_fitted_shape_where_a_coarse_one_is_lifted") else { return };
    let dir = temp_dir("fine-unlifted");
    let fine = dir.join("fine.obj");
    let fitted = trousers(&sample_params(), 40_000);
    std::fs::write(&fine, to_obj_named(&fitted, &bvh2gltf::space::Frame::IDENTITY, "fine")).unwrap();
    let dressed = |garment: PathBuf| {
        let report = dress_mannequin(corpus.join("motions/biovision_boxing_toes.bvh"), garment, dir.join("out.glb"));
        let g = &report.garments[0];
        println!(
            "{} vertices: {} lifted, +{:.2} points inside at worst",
            g.vertices,
            g.lifted,
            g.inside.unwrap().increase_points()
        );
        g.lifted
    };
    assert!(dressed(root().join("samples/trousers.obj")) > 0);
    assert_eq!(dressed(fine), 0);
    // As written: the fitted positions, in the file's own order.
    let model = bvh2gltf::check::read(&dir.join("out.glb")).unwrap();
    let written = &model.primitives[1].positions;
    assert!(written.len() >= fitted.positions.len());
    // The scan's frame may move the whole scene; the shape is the same.
    let shift = written[0] - fitted.positions[0];
    let moved = fitted.positions.iter().zip(written).map(|(a, b)| (*a + shift).distance(*b)).fold(0.0f32, f32::max);
    assert!(moved < 1e-5, "a vertex moved {moved} m");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_fine_garment_is_kept_out_as_well_as_a_coarse_one() {
    // The sample trousers (8,059 vertices, kept out vertex by vertex) and the same trousers
    // at 40,000 vertices (kept out and smoothed by clusters of about five), on the mannequin
    // dancing: the fine ones go no further into the body, nor under their own skin.
    use bvh2gltf::synth::body::{sample_params, to_obj_named, trousers};
    let dir = temp_dir("fine-garment");
    let fine = dir.join("fine.obj");
    std::fs::write(&fine, to_obj_named(&trousers(&sample_params(), 40_000), &bvh2gltf::space::Frame::IDENTITY, "fine"))
        .unwrap();
    let dressed = |garment: PathBuf| {
        let report = dress_mannequin(root().join("samples/dance.bvh"), garment, dir.join("out.glb"));
        let g = &report.garments[0];
        let inside = g.inside.unwrap();
        let strain = |k: usize| report.check.strain[k].1.p999;
        println!(
            "{} vertices: +{:.2} points inside at worst (+{:.2} beyond the skin), under its own skin {:.2}%, strain \
             p99.9 {:.2} x the body's, {} reweighted, {} lifted",
            g.vertices,
            inside.increase_points(),
            inside.beyond_skin_increase_points(),
            100.0 * g.under_own_skin_worst,
            strain(1) / strain(0),
            g.reweighted,
            g.lifted
        );
        (g.vertices, inside, g.under_own_skin_worst, strain(1) / strain(0))
    };
    let (coarse_vertices, coarse, coarse_under, coarse_ratio) = dressed(root().join("samples/trousers.obj"));
    let (fine_vertices, fine_inside, fine_under, fine_ratio) = dressed(fine);
    assert!(
        coarse_vertices <= bvh2gltf::dress::clusters::SAMPLES && fine_vertices > 4 * bvh2gltf::dress::clusters::SAMPLES
    );
    assert!(fine_inside.increase_points() <= f32::max(1.0, coarse.increase_points() + 0.5), "{fine_inside:?}");
    assert!(fine_inside.beyond_skin_increase_points() <= coarse.beyond_skin_increase_points() + 0.5, "{fine_inside:?}");
    assert!(fine_under <= coarse_under + 0.005, "under its own skin: {fine_under} against {coarse_under}");
    // Smoothed at the clusters' scale, the fine one stretches at most 1.2 times as much as the
    // body, as a coarse one must (unsmoothed it stretched 1.23 times as much).
    println!("strain p99.9 over the body's: {fine_ratio:.2} fine, {coarse_ratio:.2} coarse");
    assert!(fine_ratio <= 1.2, "the fine trousers stretch {fine_ratio:.2} times as much as the body");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn makehuman_dressed_with_every_corpus_motion() {
    let test = "makehuman_dressed_with_every_corpus_motion";
    let Some(corpus) = corpus(test) else { return };
    let dir = temp_dir("corpus-dressed");
    let body = corpus.join("bodies/makehuman_hm08_base.obj");
    let trousers = corpus.join("garments/trousers_casualsuit04_on_hm08_derived.obj");
    let shoes = corpus.join("garments/shoes01_on_hm08_derived.obj");
    let (t, s) = (trousers.to_str().unwrap(), shoes.to_str().unwrap());
    let outfits: [(&str, Vec<&str>); 3] = [
        ("trousers", vec!["--garment", t]),
        ("shoes", vec!["--garment", s]),
        ("trousers and shoes", vec!["--garment", t, "--garment", s]),
    ];
    let (mut worst_under, mut worst_beyond) = (0.0f64, 0.0f64);
    for motion in corpus_motions(&corpus) {
        for (outfit, args) in &outfits {
            let name = format!("hm08 in {outfit} + {}", motion.file_stem().unwrap().to_string_lossy());
            let out = dir.join("dressed.glb");
            let (row, report) = convert_and_verify_with(test, &body, &motion, &out, args);
            print_row(&name, &row);
            let rows = garment_rows(&report);
            print_garments(&rows);
            // The walks' legs pass through each other as captured, and the boxing's hands sink
            // into the hips; kept apart, no garment goes more than a point further into the
            // body than at rest.
            for GarmentRow { name: garment, increase, .. } in &rows {
                assert!(*increase <= 1.0, "{name}: {garment} +{increase:.2} points inside at worst");
            }
            // Lifted or not, the cloth keeps its fitted shape: swells, no lumps or folds.
            for (garment, turn) in most_turns_degrees(&out, &report) {
                assert!(turn <= 35.5, "{name}: a face of {garment} turns {turn:.1} degrees from its fitted way");
            }
            worst_under = rows.iter().map(|r| r.under).fold(worst_under, f64::max);
            worst_beyond = rows.iter().map(|r| r.beyond_skin_increase).fold(worst_beyond, f64::max);
            std::fs::remove_file(&out).unwrap();
        }
    }
    println!("worst share of a garment under its own skin: {worst_under:.2}%");
    assert!(worst_under <= 2.0, "a garment passes under its own skin at {worst_under:.2}% of its vertices");
    // Inside the body where riding its skin would not be: what the garment's weights decide.
    println!("worst increase of a garment inside the body beyond the skin under it: {worst_beyond:.2} points");
    assert!(worst_beyond <= 1.0, "a garment leaves its skin for the body's inside at {worst_beyond:.2} more points");
    std::fs::remove_dir_all(&dir).unwrap();
}
