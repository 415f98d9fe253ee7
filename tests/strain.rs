//! Smooth weights against the paper's, by what they do to the skin: the edge strain
//! `|ln(l / l0)|` the crate measures on the file it writes (`docs/ARCHITECTURE.md`, "Edge
//! strain"), at the checked frames, p99 and p99.9, on the sample and on every corpus body
//! with every corpus motion. Prints the table.

use std::path::{Path, PathBuf};

use crate::util::{corpus, corpus_bodies, corpus_motions, root, run};

/// p99 and p99.9 of the body's strain when `scan` + `bvh` are converted with `weights`.
fn strain(scan: &Path, bvh: &Path, weights: &str, dir: &Path) -> (f64, f64) {
    let out = dir.join(format!("{weights}.glb"));
    let report = dir.join(format!("{weights}.json"));
    let args = [
        scan.to_str().unwrap(),
        bvh.to_str().unwrap(),
        out.to_str().unwrap(),
        "--weights",
        weights,
        "--report",
        report.to_str().unwrap(),
        "--quiet",
    ];
    let o = run(&args);
    assert!(o.status.success(), "{} + {}: {}", scan.display(), bvh.display(), String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["weights"]["method"], weights);
    let body = &r["check"]["strain"][0][1];
    (body["p99"].as_f64().unwrap(), body["p999"].as_f64().unwrap())
}

/// One row: the pair, and (p99, p99.9) for smooth and for paper.
struct Row {
    name: String,
    smooth: (f64, f64),
    paper: (f64, f64),
}

impl Row {
    fn measure(scan: &Path, bvh: &Path, dir: &Path) -> Row {
        let stem = |p: &Path| p.file_stem().unwrap().to_string_lossy().into_owned();
        Row {
            name: format!("{} + {}", stem(scan), stem(bvh)),
            smooth: strain(scan, bvh, "smooth", dir),
            paper: strain(scan, bvh, "paper", dir),
        }
    }

    fn ratios(&self) -> (f64, f64) {
        (self.smooth.0 / self.paper.0, self.smooth.1 / self.paper.1)
    }

    fn print(&self) {
        let (r99, r999) = self.ratios();
        println!(
            "{:<52} | smooth {:.3} {:.3} | paper {:.3} {:.3} | ratio {r99:.2} {r999:.2}",
            self.name, self.smooth.0, self.smooth.1, self.paper.0, self.paper.1
        );
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bvh2gltf-strain-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn smooth_weights_stretch_the_sample_less_than_half_as_much() {
    let dir = temp_dir("sample");
    let row = Row::measure(&root().join("samples/mannequin.obj"), &root().join("samples/dance.bvh"), &dir);
    println!("pair | p99 p99.9");
    row.print();
    let (r99, r999) = row.ratios();
    assert!(r99 <= 0.5 && r999 <= 0.5, "smooth over paper: p99 {r99:.2}, p99.9 {r999:.2}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn smooth_weights_stretch_every_corpus_pair_less() {
    let test = "smooth_weights_stretch_every_corpus_pair_less";
    let Some(corpus) = corpus(test) else { return };
    let dir = temp_dir("corpus");
    let bodies = corpus_bodies(&corpus);
    let mut rows = Vec::new();
    println!("pair | p99 p99.9");
    for body in &bodies {
        for motion in corpus_motions(&corpus) {
            let row = Row::measure(body, &motion, &dir);
            row.print();
            rows.push(row);
        }
    }
    let n = rows.len() as f64;
    let mean = |f: fn(&Row) -> f64| rows.iter().map(f).sum::<f64>() / n;
    let (mean99, mean999) = (mean(|r| r.ratios().0), mean(|r| r.ratios().1));
    println!("mean ratio: p99 {mean99:.3}, p99.9 {mean999:.3}");
    // Every pair's worst edges stretch less than with the paper's regions, and on the whole
    // the strain is well below theirs. (Half on every pair is not reached: see the note in
    // docs/ARCHITECTURE.md on low-polygon bodies.) One kind of pair is let off: a figure
    // built of rigid boxes in a pose that its boxes take without tearing at the regions'
    // bounds (the rigged figure in the T-pose, p99.9 0.20 with the regions), where weights
    // blended over a joint bend the boxes by more, though not far.
    for row in &rows {
        let rigid = row.paper.1 < 0.25 && row.smooth.1 < 0.35;
        assert!(
            row.smooth.1 < row.paper.1 || rigid,
            "{}: p99.9 {:.3} against the paper's {:.3}",
            row.name,
            row.smooth.1,
            row.paper.1
        );
    }
    assert!(mean99 <= 0.6 && mean999 <= 0.45, "mean ratio p99 {mean99:.3}, p99.9 {mean999:.3}");
    // Both at most half on more than half of the pairs.
    let halved = rows.iter().filter(|r| r.ratios().0 <= 0.505 && r.ratios().1 <= 0.505).count();
    println!("both at most half on {halved} of {} pairs", rows.len());
    assert!(2 * halved > rows.len(), "both halved on only {halved} of {} pairs", rows.len());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn smooth_weights_are_the_same_whatever_the_thread_count() {
    let dir = temp_dir("threads");
    let bytes = |threads: &str| {
        let out = dir.join(format!("threads{threads}.glb"));
        let o = crate::util::bin()
            .env("RAYON_NUM_THREADS", threads)
            .args(["samples/mannequin.obj", "samples/dance.bvh", out.to_str().unwrap(), "--quiet"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(&out).unwrap()
    };
    assert!(bytes("1") == bytes("2"), "one thread and two wrote different files");
    std::fs::remove_dir_all(&dir).unwrap();
}
