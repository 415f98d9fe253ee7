//! A whole conversion at scale: a generated 1M-vertex body with the longest corpus motion
//! (`$BVH2GLTF_CORPUS/motions/biovision_boxing_toes.bvh`; without the corpus a generated
//! 30-second dance). Prints each stage's time beside the time `tobj` alone takes to load the
//! same OBJ (the baseline, in the same run), and the peak heap beside the output's size.
//! `cargo bench --bench convert`. Both sides are the best of five rounds, each round loading
//! with `tobj` and then converting, so that the two meet the same load on the machine; each
//! conversion writes a new output file. Targets: the whole conversion within 3 times the
//! `tobj` load, the weights stage within half of it; peak heap within 3 times the output
//! file. After it, the motion stages once (`--feet lock --max-error-mm 1`), with the time of
//! locking the feet and of reducing the keys. Then the same body dressed in generated
//! trousers of 100k vertices (`BVH2GLTF_BENCH_GARMENT_VERTICES`), against `tobj` loading both
//! files, stage by stage with the peak heap as for the body: the same 3x time target.

// A benchmark stops at the first failure, with the reason.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use bvh2gltf::body::measure::Pose;
use bvh2gltf::convert::{convert_with_progress, Options};
use bvh2gltf::space::Frame;
use bvh2gltf::synth::body::{generate, to_obj, to_obj_named, trousers, Params};
use common::{LIVE, PEAK};

mod common;

fn main() {
    let vertices: usize =
        std::env::var("BVH2GLTF_BENCH_VERTICES").ok().and_then(|v| v.parse().ok()).unwrap_or(1_000_000);
    let tmp = std::env::temp_dir().join(format!("bvh2gltf-convert-bench-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let scan = tmp.join("body.obj");
    let params = Params { pose: Pose::A, vertices, ..Params::default() };
    std::fs::write(&scan, to_obj(&generate(&params), &Frame::IDENTITY)).unwrap();
    let bvh: PathBuf = match std::env::var_os("BVH2GLTF_CORPUS") {
        Some(dir) => PathBuf::from(dir).join("motions/biovision_boxing_toes.bvh"),
        None => {
            println!("BVH2GLTF_CORPUS is not set: a generated 30 s dance stands in for the corpus motion");
            let p = tmp.join("dance.bvh");
            std::fs::write(&p, bvh2gltf::synth::dance::bvh(30.0, 100, 120.0)).unwrap();
            p
        }
    };
    let out = tmp.join("out.glb");
    let options = Options { scan: scan.clone(), bvh: bvh.clone(), out: out.clone(), ..Options::default() };
    let ((tobj_ms, tobj_peak), (total_ms, done, stage_peaks, base)) = rounds(&[&scan], &options);
    report(&scan, &bvh, &out, tobj_ms, tobj_peak, total_ms, &done, &stage_peaks, base);
    // The same body as binary PLY, read by the crate's reader.
    let ply = tmp.join("body.ply");
    std::fs::write(&ply, binary_ply(&generate(&params))).unwrap();
    let mut ply_ms = f64::INFINITY;
    for _ in 0..3 {
        let start = Instant::now();
        drop(bvh2gltf::body::read::read(&ply).unwrap());
        ply_ms = ply_ms.min(start.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "binary PLY of the same body read in {ply_ms:.1} ms, the OBJ through tobj in {tobj_ms:.1} ms: {:.2} x tobj \
         (target <= 1)",
        ply_ms / tobj_ms
    );
    // The motion stages on the same body and motion, once: feet locked and keys reduced to
    // 1 mm (the check then compares every frame time).
    let edited = Options { feet: bvh2gltf::convert::Feet::Lock, max_error_mm: Some(1.0), ..options.clone() };
    let start = Instant::now();
    let done = convert_with_progress(&edited, &mut |_| {}).unwrap();
    let stage = |name: &str| done.timings_ms.iter().find(|(s, _)| s == name).map_or(0.0, |t| t.1);
    let m = &done.report.motion;
    let r = m.reduction.as_ref().unwrap();
    println!(
        "--feet lock --max-error-mm 1: lock feet {:.1} ms ({:.2} x tobj), reduce keys {:.1} ms ({:.2} x tobj): {} of {} \
         frames kept, animation {} of {} bytes, bound {:.3} mm, checked {:.3} mm; whole run {:.1} ms",
        stage("lock feet"),
        stage("lock feet") / tobj_ms,
        stage("reduce keys"),
        stage("reduce keys") / tobj_ms,
        r.frames_kept,
        r.frames,
        m.animation_bytes,
        m.full_rate_animation_bytes,
        r.bound_mm,
        r.checked_mm.unwrap_or(f32::NAN),
        start.elapsed().as_secs_f64() * 1e3
    );
    let garment_vertices: usize =
        std::env::var("BVH2GLTF_BENCH_GARMENT_VERTICES").ok().and_then(|v| v.parse().ok()).unwrap_or(100_000);
    if garment_vertices > 0 {
        let garment = tmp.join("trousers.obj");
        std::fs::write(&garment, to_obj_named(&trousers(&params, garment_vertices), &Frame::IDENTITY, "trousers"))
            .unwrap();
        let dressed = Options { garments: vec![garment.clone()], ..options };
        let ((both_ms, both_peak), (dressed_ms, done, stage_peaks, base)) = rounds(&[&scan, &garment], &dressed);
        println!(
            "dressed in {} ({} garment vertices), against tobj loading both files:",
            garment.display(),
            done.report.garments[0].vertices
        );
        report(&scan, &bvh, &out, both_ms, both_peak, dressed_ms, &done, &stage_peaks, base);
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

/// A body as binary little-endian PLY.
fn binary_ply(body: &bvh2gltf::synth::body::Body) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        body.positions.len(),
        body.triangles.len()
    )
    .into_bytes();
    for p in &body.positions {
        out.extend(p.to_array().iter().flat_map(|x| x.to_le_bytes()));
    }
    for t in &body.triangles {
        out.push(3);
        out.extend(t.iter().flat_map(|i| i.to_le_bytes()));
    }
    out
}

/// (total ms, the conversion, each stage's peak, the heap before it)
type Run = (f64, bvh2gltf::convert::Conversion, Vec<(String, usize)>, usize);

/// Rounds of the baseline and the conversion in turn, so that both meet the same machine
/// (it is shared, and its load drifts over a run): each round loads all `files` through
/// `tobj`, then converts. Returns the best load (ms, and the peak heap above what was live
/// before it, bytes) and the best conversion, with that run's peaks.
fn rounds(files: &[&PathBuf], options: &Options) -> ((f64, usize), Run) {
    const ROUNDS: usize = 5;
    let load_options = tobj::LoadOptions { triangulate: true, ..Default::default() };
    let mut load = (f64::INFINITY, 0);
    let mut best: Option<Run> = None;
    for _ in 0..ROUNDS {
        let base = LIVE.load(Ordering::Relaxed);
        PEAK.store(base, Ordering::Relaxed);
        let start = Instant::now();
        for f in files {
            drop(tobj::load_obj(f, &load_options).unwrap());
        }
        let ms = start.elapsed().as_secs_f64() * 1e3;
        load = (load.0.min(ms), load.1.max(PEAK.load(Ordering::Relaxed) - base));
        let run = convert_once(options);
        if best.as_ref().is_none_or(|b| run.0 < b.0) {
            best = Some(run);
        }
    }
    (load, best.unwrap())
}

/// One conversion, timed, with the peak heap of each stage.
fn convert_once(options: &Options) -> Run {
    // Each run writes a new file, as a first conversion does: replacing the last run's
    // output would add the filesystem's freeing of it (some 50 ms for 71 MB here).
    let _ = std::fs::remove_file(&options.out);
    let base = LIVE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let start = Instant::now();
    // The peak of each stage, read when the next one starts.
    let mut stage_peaks: Vec<(String, usize)> = Vec::new();
    let mut current = String::from("start");
    let done = convert_with_progress(options, &mut |stage| {
        stage_peaks.push((
            std::mem::replace(&mut current, stage.to_owned()),
            PEAK.swap(LIVE.load(Ordering::Relaxed), Ordering::Relaxed),
        ));
    })
    .unwrap();
    stage_peaks.push((current, PEAK.load(Ordering::Relaxed)));
    (start.elapsed().as_secs_f64() * 1e3, done, stage_peaks, base)
}

#[allow(clippy::too_many_arguments)]
fn report(
    scan: &Path,
    bvh: &Path,
    out: &Path,
    tobj_ms: f64,
    tobj_peak: usize,
    total_ms: f64,
    done: &bvh2gltf::convert::Conversion,
    stage_peaks: &[(String, usize)],
    base: usize,
) {
    let peak = stage_peaks.iter().map(|(_, p)| *p).max().unwrap_or(0).saturating_sub(base);
    let out_bytes = std::fs::metadata(out).map_or(0, |m| m.len());
    let mb = |b: f64| b / 1e6;
    println!(
        "{} ({:.0} MB OBJ, {} vertices) + {} ({} frames), {} threads",
        scan.display(),
        mb(std::fs::metadata(scan).map_or(0, |m| m.len()) as f64),
        done.report.check.file.vertices,
        bvh.file_name().unwrap_or_default().to_string_lossy(),
        done.report.frames,
        rayon::current_num_threads()
    );
    println!("  {:<16} {:>10.1} ms   (baseline)", "tobj load", tobj_ms);
    for (stage, ms) in &done.timings_ms {
        let stage_peak = stage_peaks.iter().find(|(s, _)| s == stage).map_or(0, |(_, p)| p.saturating_sub(base));
        println!(
            "  {stage:<16} {ms:>10.1} ms   {:>5.2} x tobj   peak heap {:>6.0} MB",
            ms / tobj_ms,
            mb(stage_peak as f64)
        );
    }
    println!("  {:<16} {:>10.1} ms   {:>5.2} x tobj (target <= 3)", "whole conversion", total_ms, total_ms / tobj_ms);
    println!(
        "  peak heap {:.0} MB, output {:.0} MB: {:.2} x the output (target <= 3); tobj's load alone peaks at {:.0} MB ({:.2} x the output); check {:.4} mm",
        mb(peak as f64),
        mb(out_bytes as f64),
        peak as f64 / out_bytes.max(1) as f64,
        mb(tobj_peak as f64),
        tobj_peak as f64 / out_bytes.max(1) as f64,
        done.report.check.max_difference_mm
    );
}
