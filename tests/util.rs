//! Shared helpers: paths, running the binary, the corpus and the interop clients.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The crate root.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The `bvh2gltf` binary, run from the crate root.
pub fn bin() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_bvh2gltf"));
    cmd.current_dir(root());
    cmd
}

/// Runs the binary with `args` and returns its output.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run bvh2gltf")
}

/// The real-world corpus, from `BVH2GLTF_CORPUS`. Prints a notice and returns `None` when it
/// is not set; panics when it is set to a folder that does not exist.
pub fn corpus(test: &str) -> Option<PathBuf> {
    match std::env::var_os("BVH2GLTF_CORPUS") {
        Some(dir) => {
            let dir = PathBuf::from(dir);
            assert!(dir.join("motions").is_dir(), "BVH2GLTF_CORPUS={} has no motions/ folder", dir.display());
            Some(dir)
        }
        None => {
            println!("SKIPPED {test}: BVH2GLTF_CORPUS is not set, so the corpus tests did not run");
            None
        }
    }
}

/// Every corpus motion, sorted by name.
pub fn corpus_motions(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("motions"))
        .expect("read corpus motions")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    files.sort();
    files
}

/// True when the interop clients must be present: on CI, or when the test script asks.
fn interop_required() -> bool {
    std::env::var_os("CI").is_some_and(|v| v == "true") || std::env::var_os("BVH2GLTF_REQUIRE_INTEROP").is_some()
}

/// Runs a Node script of `interop/` and returns its standard output. When the npm packages
/// are not installed: panics if they are required, else prints a notice and returns `None`.
pub fn node(test: &str, script: &str, args: &[&str]) -> Option<String> {
    let dir = root().join("interop");
    if !dir.join("node_modules/three").is_dir() {
        let why = "interop/node_modules is missing (run `npm ci --prefix interop`)";
        assert!(!interop_required(), "{test}: {why}");
        println!("SKIPPED {test}: {why}");
        return None;
    }
    let out = Command::new("node").arg(script).args(args).current_dir(&dir).output().expect("run node");
    assert!(out.status.success(), "node {script} {args:?} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    Some(String::from_utf8(out.stdout).expect("utf-8 output"))
}

/// Runs `interop/blender_skin.py` with the Python that has `bpy` (`BVH2GLTF_BLENDER_PYTHON`,
/// which `scripts/test` sets) and returns its JSON. Without it: panics if required, else
/// prints a notice and returns `None`.
pub fn blender(test: &str, args: &[&str]) -> Option<serde_json::Value> {
    let Some(python) = std::env::var_os("BVH2GLTF_BLENDER_PYTHON") else {
        let why = "BVH2GLTF_BLENDER_PYTHON is not set (scripts/test installs bpy and sets it)";
        assert!(!interop_required(), "{test}: {why}");
        println!("SKIPPED {test}: {why}");
        return None;
    };
    let out = Command::new(python)
        .arg(root().join("interop/blender_skin.py"))
        .args(args)
        .output()
        .expect("run Blender's Python");
    assert!(out.status.success(), "blender_skin.py {args:?} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find_map(|l| l.strip_prefix("BLENDER_JSON ")).expect("Blender printed no result");
    Some(serde_json::from_str(line).expect("Blender's JSON"))
}

/// Asserts `|a - b| <= eps`, printing both values and the difference.
#[macro_export]
macro_rules! assert_close {
    ($a:expr, $b:expr, $eps:expr) => {
        $crate::assert_close!($a, $b, $eps, "")
    };
    ($a:expr, $b:expr, $eps:expr, $($msg:tt)+) => {{
        let (a, b, eps) = ($a as f64, $b as f64, $eps as f64);
        assert!((a - b).abs() <= eps, "{} vs {}: difference {} > {} {}", a, b, (a - b).abs(), eps, format_args!($($msg)+));
    }};
}
