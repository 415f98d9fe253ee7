//! Measuring against loading: generated bodies of 10k, 100k and 1M vertices, each written as
//! OBJ, then loaded by `tobj` alone (the baseline, in the same run), read by `body::obj`
//! (`tobj` plus keeping the file's vertex order) and measured (pieces, orientation, slicing,
//! joints). `cargo bench --bench measure`. Target: measuring costs less than the `tobj` load
//! and grows linearly with the vertex count.

// A benchmark stops at the first failure, with the reason.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::time::Instant;

use bvh2gltf::body::measure::Pose;
use bvh2gltf::body::obj;
use bvh2gltf::scan::survey_mesh;
use bvh2gltf::space::Frame;
use bvh2gltf::synth::body::{generate, to_obj, Params};

fn best_of<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..runs {
        let start = Instant::now();
        let out = f();
        best = best.min(start.elapsed().as_secs_f64() * 1e3);
        last = Some(out);
    }
    (best, last.unwrap())
}

fn main() {
    let tmp = std::env::temp_dir().join(format!("bvh2gltf-measure-bench-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    println!("threads: {}", rayon::current_num_threads());
    println!(
        "{:>9} {:>10} {:>12} {:>12} {:>12} {:>14} {:>12}",
        "vertices", "MB", "tobj ms", "read ms", "measure ms", "measure/tobj", "ns/vertex"
    );
    for target in [10_000usize, 100_000, 1_000_000] {
        let body = generate(&Params { pose: Pose::A, vertices: target, ..Params::default() });
        let path = tmp.join(format!("body_{target}.obj"));
        std::fs::write(&path, to_obj(&body, &Frame::IDENTITY)).unwrap();
        let runs = if target >= 1_000_000 { 3 } else { 7 };
        let options = tobj::LoadOptions { triangulate: true, ..Default::default() };
        let (tobj_ms, _) = best_of(runs, || tobj::load_obj(&path, &options).unwrap());
        let (read_ms, mesh) = best_of(runs, || obj::read(&path).unwrap());
        let (measure_ms, (_, survey)) =
            best_of(runs, || survey_mesh(&mesh, Path::new("bench.obj"), Default::default()).unwrap());
        assert!((1.7..1.8).contains(&survey.stature_m));
        let n = mesh.positions.len();
        let mb = std::fs::metadata(&path).map_or(0.0, |m| m.len() as f64 / 1e6);
        println!(
            "{n:>9} {mb:>10.1} {tobj_ms:>12.1} {read_ms:>12.1} {measure_ms:>12.1} {:>14.2} {:>12.0}",
            measure_ms / tobj_ms,
            measure_ms * 1e6 / n as f64
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
