//! Our weights against two peers on the same inputs (`cargo bench --bench peers`):
//!
//! - Blender's automatic weights (bone heat), the way a user rigs a scan: each corpus body
//!   is converted with each corpus motion, `interop/blender_autoweights.py` re-weights the
//!   file's body in Blender (Ctrl+P "With Automatic Weights" on the same fitted skeleton,
//!   so that only the weights differ) and exports it; both files are measured by the same
//!   `check` (edge strain at nine times spread over the motion). Needs
//!   `BVH2GLTF_BLENDER_PYTHON` (a Python with PyPI `bpy`; `scripts/test` makes one).
//! - An artist's weights: `rigged_figure.glb` carries its author's weights for the mesh of
//!   `rigged_figure_bindpose_derived.obj`. Our file's skeleton and motion move both: each
//!   vertex is skinned with the artist's weights through our joint matrices (each of the
//!   artist's joints taken as our joint nearest to it in the bind pose) and compared with
//!   our own deformation, mean and p95 over the frames, millimetres.
//!
//! Both need `BVH2GLTF_CORPUS`.

// A benchmark stops at the first failure, with the reason.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use bvh2gltf::check::{self, Model, StrainReport};
use bvh2gltf::convert::{convert, Options};
use glam::{Vec3, Vec4};

fn main() {
    let Some(corpus) = std::env::var_os("BVH2GLTF_CORPUS").map(PathBuf::from) else {
        println!("BVH2GLTF_CORPUS is not set: nothing to compare against");
        return;
    };
    let tmp = std::env::temp_dir().join(format!("bvh2gltf-peers-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    match std::env::var_os("BVH2GLTF_BLENDER_PYTHON") {
        Some(python) => against_blender(&corpus, Path::new(&python), &tmp),
        None => println!("BVH2GLTF_BLENDER_PYTHON is not set: Blender's automatic weights not compared"),
    }
    against_artist(&corpus, &tmp);
    let _ = std::fs::remove_dir_all(&tmp);
}

fn sorted_files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    files
}

fn stem(p: &Path) -> String {
    p.file_stem().unwrap().to_string_lossy().into_owned()
}

fn ours(scan: &Path, bvh: &Path, out: &Path) {
    ours_with(scan, bvh, out, bvh2gltf::skin::Method::Smooth);
}

fn ours_with(scan: &Path, bvh: &Path, out: &Path, weights: bvh2gltf::skin::Method) {
    convert(&Options { scan: scan.into(), bvh: bvh.into(), out: out.into(), weights, ..Options::default() }).unwrap();
}

fn body_strain(path: &Path) -> StrainReport {
    check::read(path).unwrap().check().strain.swap_remove(0).1
}

fn against_blender(corpus: &Path, python: &Path, tmp: &Path) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("interop/blender_autoweights.py");
    println!("edge strain (p99, p99.9) of the body, ours against Blender's automatic weights on the same skeleton");
    println!("{:<56} {:>15} {:>15}  verdict", "pair", "ours", "Blender");
    let (mut lower, mut compared) = (0, 0);
    for body in sorted_files(&corpus.join("bodies"), "obj") {
        for motion in sorted_files(&corpus.join("motions"), "bvh") {
            let name = format!("{} + {}", stem(&body), stem(&motion));
            let (mine, theirs) = (tmp.join("ours.glb"), tmp.join("blender.glb"));
            ours(&body, &motion, &mine);
            let _ = std::fs::remove_file(&theirs);
            let run = Command::new(python).arg(&script).arg(&mine).arg(&theirs).output().unwrap();
            let said = String::from_utf8_lossy(&run.stdout).into_owned() + &String::from_utf8_lossy(&run.stderr);
            let facts: serde_json::Value = said
                .lines()
                .find_map(|l| l.strip_prefix("BLENDER_AUTO "))
                .map(|j| serde_json::from_str(j).unwrap())
                .unwrap_or(serde_json::Value::Null);
            let a = body_strain(&mine);
            let fmt = |s: &StrainReport| format!("{:.3} {:.3}", s.p99, s.p999);
            let unweighted_bones = facts["bones_without_weights"].as_array().map_or(0, Vec::len);
            let unweighted_vertices = facts["vertices_without_weights"].as_u64().unwrap_or(0);
            let heat_failed = said.lines().filter(|l| l.contains("Bone Heat")).count();
            if !run.status.success() || !theirs.exists() || unweighted_vertices > 0 {
                println!(
                    "{name:<56} {:>15} {:>15}  Blender failed: {unweighted_vertices} of {} vertices and {unweighted_bones} of {} bones without weights{}",
                    fmt(&a),
                    "-",
                    facts["vertices"],
                    facts["deform_bones"],
                    if heat_failed > 0 { " (\"Bone Heat Weighting: failed\")" } else { "" }
                );
                continue;
            }
            let b = body_strain(&theirs);
            compared += 1;
            let ok = a.p99 < b.p99 && a.p999 < b.p999;
            lower += usize::from(ok);
            println!(
                "{name:<56} {:>15} {:>15}  {}{}",
                fmt(&a),
                fmt(&b),
                if ok { "ours lower" } else { "NOT lower" },
                if unweighted_bones > 0 {
                    format!(" ({unweighted_bones} bones left without weights by Blender)")
                } else {
                    String::new()
                }
            );
        }
    }
    println!("ours lower on {lower} of the {compared} pairs Blender weighted");
}

/// Per vertex of `model`'s body, its position skinned at `time` with `influences` (joint of
/// the model's skin, weight).
fn skin_with(model: &Model, time: f32, influences: &[Vec<(usize, f32)>]) -> Vec<Vec3> {
    let matrices = &model.joint_matrices(Some(time))[model.primitives[0].skin];
    model.primitives[0]
        .positions
        .iter()
        .zip(influences)
        .map(|(p, inf)| {
            let v = Vec4::new(p.x, p.y, p.z, 1.0);
            inf.iter().map(|(j, w)| *w * (matrices[*j] * v)).sum::<Vec4>().truncate()
        })
        .collect()
}

/// The artist's weights of `rigged_figure.glb`, per vertex (its vertices are the derived
/// OBJ's, in order), normalised: the file's own sum to between 0.9 and 1.
fn artist_weights(glb: &Path) -> Vec<Vec<(usize, f32)>> {
    let (doc, buffers, _) = gltf::import(glb).unwrap();
    let primitive = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let joints: Vec<[u16; 4]> = reader.read_joints(0).unwrap().into_u16().collect();
    let weights: Vec<[f32; 4]> = reader.read_weights(0).unwrap().into_f32().collect();
    joints
        .iter()
        .zip(&weights)
        .map(|(j, w)| {
            let sum: f32 = w.iter().sum();
            (0..4).filter(|&k| w[k] > 0.0).map(|k| (usize::from(j[k]), w[k] / sum)).collect()
        })
        .collect()
}

fn against_artist(corpus: &Path, tmp: &Path) {
    let scan = corpus.join("bodies/rigged_figure_bindpose_derived.obj");
    let artist = artist_weights(&corpus.join("bodies/rigged_figure.glb"));
    let artist_rest = bvh2gltf::body::obj::read(&scan).unwrap().positions;
    let truth: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(corpus.join("ground_truth/rigged_figure_bind_joints_derived.json")).unwrap(),
    )
    .unwrap();
    let mut artist_joint_at = vec![Vec3::ZERO; truth["joints"].as_array().unwrap().len()];
    for j in truth["joints"].as_array().unwrap() {
        let p: Vec<f32> = j["position"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect();
        artist_joint_at[j["skin_index"].as_u64().unwrap() as usize] = Vec3::new(p[0], p[1], p[2]);
    }
    println!();
    println!("against the artist's weights of rigged_figure.glb, on our skeleton and motion (mm over every vertex and frame)");
    for motion in sorted_files(&corpus.join("motions"), "bvh") {
        let out = tmp.join("figure.glb");
        ours(&scan, &motion, &out);
        let model = check::read(&out).unwrap();
        let body = &model.primitives[0];
        // Our scene and the OBJ's frame differ by a shift at most: line the centroids up.
        let centroid = |p: &[Vec3]| p.iter().copied().sum::<Vec3>() / p.len() as f32;
        let shift = centroid(&body.positions) - centroid(&artist_rest);
        let our_joints = model.joint_positions(body.skin, None);
        let used: Vec<bool> = (0..our_joints.len())
            .map(|j| {
                body.joints
                    .iter()
                    .zip(&body.weights)
                    .any(|(js, ws)| (0..4).any(|k| usize::from(js[k]) == j && ws[k] > 0.0))
            })
            .collect();
        let to_ours: Vec<usize> = artist_joint_at
            .iter()
            .map(|p| {
                let p = *p + shift;
                (0..our_joints.len())
                    .filter(|&j| used[j])
                    .min_by(|&a, &b| our_joints[a].distance(p).total_cmp(&our_joints[b].distance(p)))
                    .unwrap()
            })
            .collect();
        let influences: Vec<Vec<(usize, f32)>> = body
            .positions
            .iter()
            .map(|p| {
                let k = (0..artist_rest.len())
                    .min_by(|&a, &b| {
                        (artist_rest[a] + shift).distance(*p).total_cmp(&(artist_rest[b] + shift).distance(*p))
                    })
                    .unwrap();
                artist[k].iter().map(|(j, w)| (to_ours[*j], *w)).collect()
            })
            .collect();
        // The same skeleton and motion with the paper's weights: how far the paper's is.
        let paper_out = tmp.join("figure_paper.glb");
        ours_with(&scan, &motion, &paper_out, bvh2gltf::skin::Method::Paper);
        let paper = check::read(&paper_out).unwrap();
        let (smooth, paper) = (from_artist(&model, &influences), from_artist(&paper, &influences));
        println!(
            "  {:<28} smooth: mean {:5.1} mm, p95 {:5.1} mm, max {:6.1} mm | paper: mean {:5.1} mm, p95 {:5.1} mm, max {:6.1} mm",
            stem(&motion),
            smooth.0,
            smooth.1,
            smooth.2,
            paper.0,
            paper.1,
            paper.2
        );
        println!(
            "  {:<28} (artist joints as ours: {})",
            "",
            to_ours.iter().map(|j| model.joint_name(body.skin, *j).unwrap_or_default()).collect::<Vec<_>>().join(" ")
        );
    }
}

/// Mean, p95 and largest distance (mm) between `model`'s deformation and the one the
/// artist's `influences` give through its joint matrices, every vertex at nine frames.
fn from_artist(model: &Model, influences: &[Vec<(usize, f32)>]) -> (f32, f32, f32) {
    let mut distances: Vec<f32> = Vec::new();
    let frames = 9;
    for f in 0..frames {
        let t = model.duration_secs * f as f32 / (frames - 1) as f32;
        let mine = &model.skin(Some(t))[0];
        let theirs = skin_with(model, t, influences);
        distances.extend(mine.iter().zip(&theirs).map(|(a, b)| a.distance(*b) * 1e3));
    }
    distances.sort_by(f32::total_cmp);
    let mean = distances.iter().sum::<f32>() / distances.len() as f32;
    let p95 = distances[(distances.len() as f32 * 0.95) as usize - 1];
    (mean, p95, distances.last().copied().unwrap_or(0.0))
}
