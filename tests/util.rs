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
    corpus_files(dir, "motions", "bvh")
}

/// Every corpus body given as OBJ, sorted by name.
pub fn corpus_bodies(dir: &Path) -> Vec<PathBuf> {
    corpus_files(dir, "bodies", "obj")
}

fn corpus_files(dir: &Path, folder: &str, ext: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join(folder))
        .unwrap_or_else(|e| panic!("read corpus {folder}: {e}"))
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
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

/// `samples/mannequin.obj` with a UV per vertex, naming `mtllib` and using material `skin`.
pub fn textured_mannequin(mtllib: &str) -> String {
    let obj = std::fs::read_to_string(root().join("samples/mannequin.obj")).unwrap();
    let mut text = format!("mtllib {mtllib}\nusemtl skin\n");
    let mut vt = String::new();
    for line in obj.lines() {
        if let Some(rest) = line.strip_prefix("v ") {
            let p: Vec<f32> = rest.split_whitespace().map(|w| w.parse().unwrap()).collect();
            vt.push_str(&format!("vt {} {}\n", 0.5 + p[0] * 0.5, p[1] / 1.8));
            text.push_str(line);
            text.push('\n');
        }
    }
    text.push_str(&vt);
    for line in obj.lines().filter(|l| l.starts_with("f ")) {
        let idx: Vec<&str> = line.split_whitespace().skip(1).collect();
        text.push_str(&format!("f {}\n", idx.iter().map(|i| format!("{i}/{i}")).collect::<Vec<_>>().join(" ")));
    }
    text
}

/// A 2 x 2 RGB PNG, written by hand: signature, IHDR, one stored-deflate IDAT, IEND.
pub fn tiny_png() -> Vec<u8> {
    png_with(2, 2, &[])
}

/// A PNG whose header says `width` x `height` (its pixels are 2 x 2 whatever it says), with
/// extra chunks `(kind, data)` before the image data.
pub fn png_with(width: u32, height: u32, extra: &[(&[u8], &[u8])]) -> Vec<u8> {
    fn crc(bytes: &[u8]) -> u32 {
        let mut c = 0xffff_ffffu32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
            }
        }
        !c
    }
    fn chunk(out: &mut Vec<u8>, kind: &[u8], data: &[u8]) {
        out.extend((data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend(&body);
        out.extend(crc(&body).to_be_bytes());
    }
    let raw: Vec<u8> = [[0u8, 200, 150, 120, 180, 130, 100], [0, 160, 110, 90, 220, 170, 140]].concat();
    let adler = {
        let (mut a, mut b) = (1u32, 0u32);
        for &x in &raw {
            a = (a + u32::from(x)) % 65521;
            b = (b + a) % 65521;
        }
        (b << 16) | a
    };
    let mut zlib = vec![0x78, 0x01, 0x01];
    zlib.extend((raw.len() as u16).to_le_bytes());
    zlib.extend((!(raw.len() as u16)).to_le_bytes());
    zlib.extend(&raw);
    zlib.extend(adler.to_be_bytes());
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = width.to_be_bytes().to_vec();
    ihdr.extend(height.to_be_bytes());
    ihdr.extend([8, 2, 0, 0, 0]);
    chunk(&mut png, b"IHDR", &ihdr);
    for (kind, data) in extra {
        chunk(&mut png, kind, data);
    }
    chunk(&mut png, b"IDAT", &zlib);
    chunk(&mut png, b"IEND", &[]);
    png
}
