//! Regression: the sample conversion gives the values recorded in `tests/data/`, within
//! 1e-6: `sample_fingerprint_paper.json` with `--weights paper`, recorded before the pipeline
//! was restructured (see: #7) and before the smooth weights came, so the paper's method is
//! shown to be reproduced exactly as it was; `sample_fingerprint_smooth.json` with the
//! default weights. Both were recorded again when the coincidence stopped handing a bone's
//! swing down its chain as a twist: the bind rotations (node transforms, inverse bind
//! matrices) changed, by up to 1.1e-5 and 0.021; the paper's weights did not.
//!
//! A fingerprint holds, for every array the file stores (positions, normals, joints,
//! weights, inverse bind matrices, node transforms, animation times and values), its length,
//! its sum and every 31st value. It is re-recorded with `BVH2GLTF_BLESS=1` only when a
//! change of the numbers is meant (a new weighting, say).

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::{json, Value};

use crate::util::{root, run};

/// Largest difference allowed between a recorded and a produced value (metres for
/// positions; the same absolute bound for weights, matrices and keys).
const RECORDED_TOLERANCE: f64 = 1e-6;

/// Every 31st value is kept (a prime, so no stride of the data lines up with it).
const STRIDE: usize = 31;

fn digest(values: &[f64]) -> Value {
    let sampled: Vec<f64> = values.iter().step_by(STRIDE).copied().collect();
    json!({ "len": values.len(), "sum": values.iter().sum::<f64>(), "sampled": sampled })
}

/// Every array of every skinned primitive, node and animation channel of `path`, digested.
fn fingerprint(path: &Path) -> BTreeMap<String, Value> {
    let (doc, buffers, _) = gltf::import(path).unwrap();
    let get = |b: gltf::Buffer<'_>| buffers.get(b.index()).map(|d| &d.0[..]);
    let mut out = BTreeMap::new();
    for mesh in doc.meshes() {
        for (p, prim) in mesh.primitives().enumerate() {
            let key = |what: &str| format!("mesh {} primitive {p} {what}", mesh.name().unwrap_or("?"));
            let r = prim.reader(get);
            let flat3 = |it: &mut dyn Iterator<Item = [f32; 3]>| it.flat_map(|v| v.map(f64::from)).collect::<Vec<_>>();
            out.insert(key("positions"), digest(&flat3(&mut r.read_positions().unwrap())));
            out.insert(key("normals"), digest(&flat3(&mut r.read_normals().unwrap())));
            let joints: Vec<f64> = r.read_joints(0).unwrap().into_u16().flat_map(|j| j.map(f64::from)).collect();
            out.insert(key("joints"), digest(&joints));
            let weights: Vec<f64> = r.read_weights(0).unwrap().into_f32().flat_map(|w| w.map(f64::from)).collect();
            out.insert(key("weights"), digest(&weights));
            let indices: Vec<f64> = r.read_indices().unwrap().into_u32().map(f64::from).collect();
            out.insert(key("indices"), digest(&indices));
        }
    }
    for skin in doc.skins() {
        let ibm: Vec<f64> = skin
            .reader(get)
            .read_inverse_bind_matrices()
            .unwrap()
            .flat_map(|m| m.into_iter().flatten().map(f64::from))
            .collect();
        out.insert(format!("skin {} inverse bind matrices", skin.index()), digest(&ibm));
    }
    let trs: Vec<f64> = doc
        .nodes()
        .flat_map(|n| {
            let (t, r, s) = n.transform().decomposed();
            t.into_iter().chain(r).chain(s).map(f64::from).collect::<Vec<_>>()
        })
        .collect();
    out.insert("node transforms".into(), digest(&trs));
    for animation in doc.animations() {
        let mut times = Vec::new();
        let mut values = Vec::new();
        for ch in animation.channels() {
            let r = ch.reader(get);
            times.extend(r.read_inputs().unwrap().map(f64::from));
            match r.read_outputs().unwrap() {
                gltf::animation::util::ReadOutputs::Translations(t) => values.extend(t.flat_map(|v| v.map(f64::from))),
                gltf::animation::util::ReadOutputs::Rotations(q) => {
                    values.extend(q.into_f32().flat_map(|v| v.map(f64::from)))
                }
                _ => {}
            }
        }
        out.insert("animation times".into(), digest(&times));
        out.insert("animation values".into(), digest(&values));
    }
    out
}

fn compare(name: &str, want: &Value, got: &Value) {
    assert_eq!(want["len"], got["len"], "{name}: length");
    let (w, g) = (want["sampled"].as_array().unwrap(), got["sampled"].as_array().unwrap());
    for (k, (a, b)) in w.iter().zip(g).enumerate() {
        let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
        assert!((a - b).abs() <= RECORDED_TOLERANCE, "{name}: value {} is {b}, recorded {a}", k * STRIDE);
    }
    // The sum covers the values between the samples; its bound grows with their number.
    let n = want["len"].as_f64().unwrap().max(1.0);
    let (a, b) = (want["sum"].as_f64().unwrap(), got["sum"].as_f64().unwrap());
    assert!((a - b).abs() <= RECORDED_TOLERANCE * n, "{name}: sum is {b}, recorded {a}");
}

#[test]
fn sample_conversion_gives_the_recorded_values() {
    for weights in ["paper", "smooth"] {
        check_against_record(weights);
    }
}

fn check_against_record(weights: &str) {
    let dir = std::env::temp_dir().join(format!("bvh2gltf-regression-{weights}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("sample.glb");
    let args = ["samples/mannequin.obj", "samples/dance.bvh", out.to_str().unwrap(), "--quiet", "--weights", weights];
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = fingerprint(&out);
    let recorded = root().join(format!("tests/data/sample_fingerprint_{weights}.json"));
    if std::env::var_os("BVH2GLTF_BLESS").is_some() {
        std::fs::write(&recorded, serde_json::to_string(&got).unwrap()).unwrap();
        println!("BLESSED {}", recorded.display());
    }
    let want: BTreeMap<String, Value> = serde_json::from_str(&std::fs::read_to_string(&recorded).unwrap()).unwrap();
    assert_eq!(want.keys().collect::<Vec<_>>(), got.keys().collect::<Vec<_>>(), "the file's arrays");
    for (name, w) in &want {
        compare(&format!("--weights {weights}: {name}"), w, &got[name]);
    }
    std::fs::remove_dir_all(&dir).ok();
}
