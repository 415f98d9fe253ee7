//! Damaged inputs of every reader end cleanly: OBJ, MTL and the check's glTF reader.
//!
//! A corpus of bad glTF files, built here from a small skinned triangle (so each differs
//! from a valid file in one way), must each fail `bvh2gltf check` with exit 2 and one line
//! naming the file. Then a mutation loop (the `proptest` crate, on stable Rust, with a fixed
//! seed so a failure reproduces, and shrinking so it is reported as the smallest damage that
//! breaks the reader) cuts and corrupts an OBJ with its MTL and a written GLB, and requires
//! `Ok` or an error whose message starts with the file's path: never a panic. See: #8.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};

use crate::util::{root, run};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bvh2gltf-damaged-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A triangle skinned to one joint, as a glTF document and its buffer.
fn skinned_triangle() -> (serde_json::Value, Vec<u8>) {
    let mut bin = Vec::new();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        bin.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }
    bin.extend([0u8; 12]); // JOINTS_0: joint 0 for every vertex
    for _ in 0..3 {
        bin.extend([1.0f32, 0.0, 0.0, 0.0].iter().flat_map(|x| x.to_le_bytes()));
    }
    bin.extend(glam::Mat4::IDENTITY.to_cols_array().iter().flat_map(|x| x.to_le_bytes()));
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 12},
            {"buffer": 0, "byteOffset": 48, "byteLength": 48},
            {"buffer": 0, "byteOffset": 96, "byteLength": 64}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5121, "count": 3, "type": "VEC4"},
            {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC4"},
            {"bufferView": 3, "componentType": 5126, "count": 1, "type": "MAT4"}
        ],
        "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 2}}]}],
        "nodes": [{"name": "tri", "mesh": 0, "skin": 0}, {"name": "root"}],
        "skins": [{"joints": [1], "inverseBindMatrices": 3}],
        "scenes": [{"nodes": [0, 1]}],
        "scene": 0
    });
    (doc, bin)
}

/// A GLB of `doc` and `bin`.
fn glb(doc: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let pad = |mut b: Vec<u8>, fill: u8| {
        while b.len() % 4 != 0 {
            b.push(fill);
        }
        b
    };
    let json = pad(serde_json::to_vec(doc).unwrap(), b' ');
    let bin = pad(bin.to_vec(), 0);
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&bin);
    out
}

/// Every bad file and the exact message `check` gives for it (after `bvh2gltf: error: PATH: `).
fn bad_gltf_files() -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let (doc, bin) = skinned_triangle();
    let good = glb(&doc, &bin);
    let edit = |f: &dyn Fn(&mut serde_json::Value, &mut Vec<u8>)| {
        let (mut d, mut b) = (doc.clone(), bin.clone());
        f(&mut d, &mut b);
        glb(&d, &b)
    };
    let mut wrong_chunk = good.clone();
    let json_len = u32::from_le_bytes(wrong_chunk[12..16].try_into().unwrap());
    wrong_chunk[12..16].copy_from_slice(&(json_len + 4000).to_le_bytes());
    vec![
        (
            "truncated.glb",
            good[..good.len() / 2].to_vec(),
            "expected the 976 bytes the GLB header declares, found 488",
        ),
        ("wrong_chunk_length.glb", wrong_chunk, "expected a readable glTF file, found JSON chunk length exceeds"),
        (
            "accessor_past_buffer.glb",
            edit(&|d, _| d["accessors"][0]["count"] = 30.into()),
            "expected POSITION that fits its buffer, found none in tri",
        ),
        (
            "nan_position.glb",
            edit(&|_, b| b[0..4].copy_from_slice(&f32::NAN.to_le_bytes())),
            "expected finite positions, found [NaN, 0, 0] at vertex 0 of tri",
        ),
        (
            "skin_without_joints.glb",
            edit(&|d, _| d["skins"][0]["joints"] = serde_json::json!([])),
            "expected a skin with joints, found none in the skin of tri",
        ),
        (
            "weights_not_summing_to_one.glb",
            edit(&|_, b| b[48..52].copy_from_slice(&0.5f32.to_le_bytes())),
            "expected weights summing to 1 (WEIGHTS_0), found [0.5, 0.0, 0.0, 0.0] at vertex 0 of tri",
        ),
        (
            "joint_past_the_skin.glb",
            edit(&|_, b| b[36] = 7),
            "expected joint indices within the skin (JOINTS_0), found [7, 0, 0, 0] at vertex 0 of tri, whose skin has 1",
        ),
        ("no_skin.glb", edit(&|d, _| d["nodes"][0].as_object_mut().unwrap().remove("skin").map(drop).unwrap_or(())), "expected a node with a mesh and a skin, found none"),
    ]
}

#[test]
fn bad_gltf_files_fail_check_with_exit_2_and_one_line() {
    let dir = temp_dir("gltf");
    let (doc, bin) = skinned_triangle();
    let good = dir.join("good.glb");
    std::fs::write(&good, glb(&doc, &bin)).unwrap();
    let o = run(&["check", good.to_str().unwrap()]);
    assert!(o.status.success(), "the valid triangle: {}", String::from_utf8_lossy(&o.stderr));
    for (name, bytes, message) in bad_gltf_files() {
        let path = dir.join(name);
        std::fs::write(&path, &bytes).unwrap();
        let o = run(&["check", path.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{name}: {stderr}");
        let line = stderr.lines().next().unwrap();
        let prefix = format!("bvh2gltf: error: {}: {message}", path.display());
        assert!(line.starts_with(&prefix), "{name}:\n  {line}\n  expected it to start with\n  {prefix}");
        println!("{name}: {line}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A runner with a fixed seed and no persistence file, `cases` cases.
fn runner(cases: u32) -> TestRunner {
    TestRunner::new(Config {
        cases,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(0x6276_6832_676c_7466),
        ..Config::default()
    })
}

/// Damage to a file: a cut, then a few bytes overwritten, at fractions of its length.
fn damage() -> impl Strategy<Value = (Option<f64>, Vec<(f64, u8)>)> {
    let specials =
        prop::sample::select(vec![b'/', b' ', b'\n', b'-', b'.', b'0', b'9', b'e', 0u8, 0xff, b'"', b'{', b'}']);
    (
        prop::option::weighted(0.3, 0.0..1.0f64),
        prop::collection::vec((0.0..1.0f64, prop_oneof![any::<u8>(), specials]), 0..6),
    )
}

fn apply(bytes: &[u8], (cut, flips): &(Option<f64>, Vec<(f64, u8)>)) -> Vec<u8> {
    let mut out = bytes.to_vec();
    for (at, b) in flips {
        if !out.is_empty() {
            let i = ((*at * out.len() as f64) as usize).min(out.len() - 1);
            out[i] = *b;
        }
    }
    if let Some(c) = cut {
        out.truncate((*c * out.len() as f64) as usize);
    }
    out
}

/// The error must name the file first.
fn names_file(err: &bvh2gltf::Error, path: &Path) -> Result<(), TestCaseError> {
    let text = err.to_string();
    prop_assert!(text.starts_with(&path.display().to_string()), "{text}");
    prop_assert!(!text.contains('\n'), "{text}");
    Ok(())
}

#[test]
fn damaged_obj_and_mtl_end_cleanly() {
    let dir = temp_dir("obj");
    let obj: Vec<u8> =
        b"mtllib body.mtl\no body\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n\
usemtl skin\nf 1/1/1 2/2/1 3/3/1\nf 2/2/1 4/3/1 3/1/1\ng second\nf -1 -2 -3\n"
            .to_vec();
    let mtl: Vec<u8> = b"newmtl skin\nKd 1 1 1\nmap_Kd -s 1 1 1 tex.png\nnewmtl other\nKd 0.5 0.5 0.5\n".to_vec();
    std::fs::write(dir.join("tex.png"), crate::util::tiny_png()).unwrap();
    let path = dir.join("body.obj");
    let mut runner = runner(400);
    runner
        .run(&(damage(), damage()), |(obj_damage, mtl_damage)| {
            std::fs::write(dir.join("body.mtl"), apply(&mtl, &mtl_damage)).unwrap();
            match bvh2gltf::body::obj::parse(&apply(&obj, &obj_damage), &path) {
                Ok(mesh) => prop_assert!(mesh.positions.iter().all(|p| p.is_finite())),
                Err(e) => names_file(&e, &path)?,
            }
            Ok(())
        })
        .unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn damaged_glb_ends_cleanly_in_the_check_reader() {
    let dir = temp_dir("glb");
    let written = dir.join("sample.glb");
    let o = run(&["samples/mannequin.obj", "samples/dance.bvh", written.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success());
    let sample = std::fs::read(&written).unwrap();
    let (doc, bin) = skinned_triangle();
    let files = [("sample", sample), ("triangle", glb(&doc, &bin))];
    let path = dir.join("damaged.glb");
    for (name, bytes) in &files {
        // Half the damage lands in the header and JSON chunk, where the structure is.
        let json_end = 20 + u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        let mut runner = runner(if *name == "sample" { 150 } else { 400 });
        runner
            .run(&(damage(), any::<bool>()), |(d, in_json)| {
                let damaged = if in_json {
                    let mut head = apply(&bytes[..json_end], &d);
                    head.extend_from_slice(&bytes[json_end.min(bytes.len())..]);
                    head
                } else {
                    apply(bytes, &d)
                };
                std::fs::write(&path, &damaged).unwrap();
                match bvh2gltf::check::read(&path) {
                    Ok(model) => {
                        let _ = model.report();
                    }
                    Err(e) => names_file(&e, &path)?,
                }
                Ok(())
            })
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    let _ = root();
    std::fs::remove_dir_all(&dir).unwrap();
}
