//! Parses and poses every frame of a large BVH, beside three.js's BVHLoader parsing the same
//! file in the same run, and reports the peak heap against the size of the frame data.
//!
//! `cargo bench --bench bvh_parse`. Inputs: the corpus's largest motion
//! (`$BVH2GLTF_CORPUS/motions/biovision_boxing_toes.bvh`, when set) and a generated file ten
//! times its size (its frames repeated). Without the corpus, the generated dance stands in.
//! Targets: at least 10 times faster than BVHLoader, peak heap within twice the frame data.

// A benchmark stops at the first failure, with the reason.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use bvh2gltf::bvh::{self, analyze, pose};
use common::{LIVE, PEAK};
use std::sync::atomic::Ordering;

mod common;

/// Parses and poses every frame; returns a checksum so nothing is optimised away.
fn parse_and_pose(path: &Path) -> f32 {
    let bvh = bvh::read(path).unwrap_or_else(|e| panic!("{e}"));
    let reading = analyze::position_reading(&bvh).reading;
    let mut world = Vec::with_capacity(bvh.joints.len());
    let mut sum = 0.0;
    for f in 0..bvh.motion.frame_count() {
        pose::world_transforms(&bvh, bvh.motion.frame(f), reading, &mut world);
        sum += world.last().map_or(0.0, |t| t.translation.x);
    }
    sum
}

fn time_ms(runs: usize, mut f: impl FnMut()) -> (f64, f64) {
    f(); // warm the page cache
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    (times[0], times[runs / 2])
}

fn bench(path: &Path, runs: usize) {
    let bvh = bvh::read(path).unwrap_or_else(|e| panic!("{e}"));
    let frame_data = bvh.motion.frame_count() * bvh.motion.channel_count * std::mem::size_of::<f32>();
    drop(bvh);
    let base = LIVE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    std::hint::black_box(parse_and_pose(path));
    let peak = PEAK.load(Ordering::Relaxed) - base;
    let (min_ms, median_ms) = time_ms(runs, || {
        std::hint::black_box(parse_and_pose(path));
    });
    let size_mb = std::fs::metadata(path).map_or(0.0, |m| m.len() as f64 / 1e6);
    println!("{} ({size_mb:.1} MB)", path.file_name().unwrap_or_default().to_string_lossy());
    println!("  bvh2gltf parse + pose every frame: min {min_ms:.1} ms, median {median_ms:.1} ms ({runs} runs)");
    println!(
        "  peak heap {:.2} MB = {:.2} x frame data ({:.2} MB; target <= 2)",
        peak as f64 / 1e6,
        peak as f64 / frame_data as f64,
        frame_data as f64 / 1e6
    );
    let interop = Path::new(env!("CARGO_MANIFEST_DIR")).join("interop");
    let three =
        Command::new("node").arg("bench_bvhloader.mjs").arg(path).arg(runs.to_string()).current_dir(&interop).output();
    match three {
        Ok(out) if out.status.success() => {
            let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
            let their_min = json["min_ms"].as_f64().unwrap_or(f64::NAN);
            let their_median = json["median_ms"].as_f64().unwrap_or(f64::NAN);
            println!("  three.js BVHLoader.parse:          min {their_min:.1} ms, median {their_median:.1} ms");
            println!(
                "  speed-up: {:.1}x on minima, {:.1}x on medians (target >= 10)",
                their_min / min_ms,
                their_median / median_ms
            );
        }
        Ok(out) => println!("  three.js baseline failed: {}", String::from_utf8_lossy(&out.stderr).trim()),
        Err(e) => println!("  three.js baseline not run (node: {e}); run `npm ci --prefix interop`"),
    }
}

/// Writes `source` with its frames repeated `times` times.
fn repeated(source: &str, times: usize, out: &Path) {
    let (head, frames) = source.split_at(source.find("Frame Time").expect("a MOTION section"));
    let (time_line, frames) = frames.split_at(frames.find('\n').map_or(frames.len(), |i| i + 1));
    let lines: Vec<&str> = frames.lines().filter(|l| !l.trim().is_empty()).collect();
    let head = head.rsplit_once("Frames:").map_or(head, |(h, _)| h);
    let mut text = format!("{head}Frames: {}\n{time_line}", lines.len() * times);
    for _ in 0..times {
        for l in &lines {
            text.push_str(l);
            text.push('\n');
        }
    }
    std::fs::write(out, text).expect("write generated BVH");
}

fn main() {
    let tmp = std::env::temp_dir().join(format!("bvh2gltf-bench-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).expect("temp dir");
    let corpus = std::env::var_os("BVH2GLTF_CORPUS").map(PathBuf::from);
    let base = match corpus {
        Some(dir) => dir.join("motions/biovision_boxing_toes.bvh"),
        None => {
            println!("BVH2GLTF_CORPUS is not set: benchmarking a generated dance instead of the corpus file");
            let p = tmp.join("dance_30s.bvh");
            std::fs::write(&p, bvh2gltf::synth::dance::bvh(30.0, 120, 120.0)).expect("write dance");
            p
        }
    };
    let text = std::fs::read_to_string(&base).unwrap_or_else(|e| panic!("{}: {e}", base.display()));
    let big = tmp.join("ten_times.bvh");
    repeated(&text, 10, &big);
    bench(&base, 9);
    bench(&big, 3);
    let _ = std::fs::remove_dir_all(&tmp);
}
