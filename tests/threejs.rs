//! World positions agree with three.js's BVHLoader (npm `three`, pinned in
//! `interop/package.json`) at a spread of frames: within 1e-4 of the rest skeleton's height.

use std::path::Path;

use bvh2gltf::bvh::{self, analyze};
use bvh2gltf::inspect::{summarize, FrameSelection};

use crate::util::{corpus, corpus_motions, node, root};

/// Largest allowed distance between the two readers, as a fraction of the skeleton height:
/// three.js keeps keyframes in `Float32Array`s, as we do, so the readers differ by rounding.
const AGREEMENT: f64 = 1e-4;

/// Compares one file and returns the worst distance as a fraction of the height.
fn compare(test: &str, path: &Path) -> Option<f64> {
    let bvh = bvh::read(path).unwrap_or_else(|e| panic!("{e}"));
    let n = bvh.motion.frame_count();
    // BVHLoader reads as many frames as the header declares.
    let n = n.min(usize::try_from(bvh.motion.declared_frames).unwrap_or(n));
    let mut frames: Vec<usize> = vec![0, 1, n / 7, n / 3, n / 2, 2 * n / 3, n - 1];
    frames.retain(|&f| f < n);
    frames.dedup();
    let list = frames.iter().map(ToString::to_string).collect::<Vec<_>>().join(",");
    let theirs = node(test, "bvh_positions.mjs", &[path.to_str().unwrap(), &list])?;
    let theirs: serde_json::Value = serde_json::from_str(&theirs).unwrap();
    let ours = summarize(&bvh, &FrameSelection::List(frames.clone()), None).unwrap();
    let height = f64::from(analyze::rest_height(&bvh, analyze::up_axis(&bvh).0));
    let mut worst = 0.0f64;
    for (k, pose) in ours.poses.iter().enumerate() {
        let their_positions = theirs["poses"][k]["positions"].as_object().unwrap();
        assert_eq!(their_positions.len(), pose.positions.len(), "{}: joint count", path.display());
        for (name, ours) in &pose.positions {
            let t = their_positions.get(name).unwrap_or_else(|| panic!("three.js has no joint {name}"));
            let d: f64 =
                (0..3).map(|i| (ours[i].as_f64().unwrap() - t[i].as_f64().unwrap()).powi(2)).sum::<f64>().sqrt();
            worst = worst.max(d / height);
        }
    }
    println!(
        "three.js agreement {}: frames {list}, worst {:.2e} of height {height:.3} (limit {AGREEMENT:e})",
        path.file_name().unwrap().to_string_lossy(),
        worst
    );
    Some(worst)
}

#[test]
fn sample_agrees_with_threejs() {
    let test = "sample_agrees_with_threejs";
    if let Some(worst) = compare(test, &root().join("samples/dance.bvh")) {
        assert!(worst <= AGREEMENT, "worst {worst:e}");
    }
}

#[test]
fn corpus_agrees_with_threejs() {
    let test = "corpus_agrees_with_threejs";
    let Some(dir) = corpus(test) else { return };
    for path in corpus_motions(&dir) {
        if let Some(worst) = compare(test, &path) {
            assert!(worst <= AGREEMENT, "{}: worst {worst:e}", path.display());
        }
    }
}
