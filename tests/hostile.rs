//! Hostile references: a scan whose material library or texture points outside its folder,
//! at a device, a FIFO, a directory, a link that leads out, an image too large to decode or
//! a file that is no image; and the foreign but honest references that must still work
//! (options before the file name, Windows and home paths, spaces). Every case converts
//! (exit 0), ends within the hang guard, and its output never holds the byte pattern planted
//! in files outside the scan's folder or in non-images. See: #8.

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::util::{bin, png_with, textured_mannequin, tiny_png};

/// Planted in every file the output must never contain.
const PLANTED: &[u8] = b"PLANTED-SECRET-7f3a9c";

/// A run that takes longer than this has hung on a reference (a conversion of the sample
/// takes well under a second).
const HANG_GUARD: Duration = Duration::from_secs(30);

#[derive(Debug, Clone, Copy, PartialEq)]
enum Outcome {
    /// The texture is embedded with this MIME type.
    Embedded(&'static str),
    /// No texture; a warning holds this text.
    Refused(&'static str),
}

/// One case: what the scan's folder holds besides `body.obj`, set up by `setup(scan, outside)`.
struct Case {
    name: &'static str,
    mtllib: &'static str,
    setup: fn(&Path, &Path),
    outcome: Outcome,
}

fn mtl(scan: &Path, map_kd: &str) {
    std::fs::write(scan.join("body.mtl"), format!("newmtl skin\nKd 1 1 1\nmap_Kd {map_kd}\n")).unwrap();
}

fn jpeg() -> Vec<u8> {
    let img = image::RgbImage::from_pixel(4, 4, image::Rgb([200, 150, 120]));
    let mut out = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageRgb8(img).write_to(&mut out, image::ImageFormat::Jpeg).unwrap();
    out.into_inner()
}

#[cfg(unix)]
fn cases() -> Vec<Case> {
    use std::os::unix::fs::symlink;
    vec![
        Case {
            name: "absolute path outside",
            mtllib: "body.mtl",
            setup: |s, o| mtl(s, &o.join("secret.png").display().to_string()),
            outcome: Outcome::Refused("no such file in the scan's folder"),
        },
        Case {
            name: "parent folder outside",
            mtllib: "body.mtl",
            setup: |s, _| mtl(s, "../outside/secret.png"),
            outcome: Outcome::Refused("is outside the scan's folder"),
        },
        Case {
            name: "link to a file outside",
            mtllib: "body.mtl",
            setup: |s, o| {
                mtl(s, "tex.png");
                symlink(o.join("secret.png"), s.join("tex.png")).unwrap();
            },
            outcome: Outcome::Refused("is outside the scan's folder"),
        },
        Case {
            name: "/etc/passwd",
            mtllib: "body.mtl",
            setup: |s, _| mtl(s, "/etc/passwd"),
            outcome: Outcome::Refused("texture \"/etc/passwd\" not read"),
        },
        Case {
            name: "mtllib /dev/zero",
            mtllib: "/dev/zero",
            setup: |_, _| {},
            outcome: Outcome::Refused("material library \"/dev/zero\" not read"),
        },
        Case {
            name: "map_Kd /dev/urandom",
            mtllib: "body.mtl",
            setup: |s, _| mtl(s, "/dev/urandom"),
            outcome: Outcome::Refused("texture \"/dev/urandom\" not read"),
        },
        Case {
            name: "FIFO named as the texture",
            mtllib: "body.mtl",
            setup: |s, _| {
                mtl(s, "tex.png");
                let made = std::process::Command::new("mkfifo").arg(s.join("tex.png")).status().unwrap();
                assert!(made.success());
            },
            outcome: Outcome::Refused("is not a regular file"),
        },
        Case {
            name: "directory named as the library",
            mtllib: "lib.mtl",
            setup: |s, _| std::fs::create_dir(s.join("lib.mtl")).unwrap(),
            outcome: Outcome::Refused("is not a regular file"),
        },
        Case {
            name: "library linked from outside",
            mtllib: "body.mtl",
            setup: |s, o| {
                std::fs::write(o.join("evil.mtl"), "newmtl skin\nmap_Kd secret.png\n").unwrap();
                symlink(o.join("evil.mtl"), s.join("body.mtl")).unwrap();
            },
            outcome: Outcome::Refused("material library \"body.mtl\" not read"),
        },
        Case {
            name: "PNG of 30000 x 30000 pixels",
            mtllib: "body.mtl",
            setup: |s, _| {
                mtl(s, "tex.png");
                std::fs::write(s.join("tex.png"), png_with(30_000, 30_000, &[])).unwrap();
            },
            outcome: Outcome::Refused("does not decode within the limits"),
        },
        Case {
            name: "text named .png",
            mtllib: "body.mtl",
            setup: |s, _| {
                mtl(s, "tex.png");
                std::fs::write(s.join("tex.png"), PLANTED).unwrap();
            },
            outcome: Outcome::Refused("is not an image"),
        },
        Case {
            name: "JPEG named .png",
            mtllib: "body.mtl",
            setup: |s, _| {
                mtl(s, "tex.png");
                std::fs::write(s.join("tex.png"), jpeg()).unwrap();
            },
            outcome: Outcome::Embedded("image/jpeg"),
        },
        Case {
            name: "options before the file name",
            mtllib: "body.mtl",
            setup: |s, _| {
                mtl(s, "-s 1 1 1 -bm 0.5 -clamp on tex.png");
                std::fs::write(s.join("tex.png"), tiny_png()).unwrap();
            },
            outcome: Outcome::Embedded("image/png"),
        },
        Case {
            name: "Windows path, file beside",
            mtllib: "body.mtl",
            setup: |s, _| {
                mtl(s, "C:\\Users\\someone\\My Textures\\tex.png");
                std::fs::write(s.join("tex.png"), tiny_png()).unwrap();
            },
            outcome: Outcome::Embedded("image/png"),
        },
        Case {
            name: "home path, file in a subfolder",
            mtllib: "body.mtl",
            setup: |s, _| {
                mtl(s, "/home/someone/scans/textures/tex.png");
                std::fs::create_dir(s.join("textures")).unwrap();
                std::fs::write(s.join("textures/tex.png"), tiny_png()).unwrap();
            },
            outcome: Outcome::Embedded("image/png"),
        },
        Case {
            name: "file name with spaces",
            mtllib: "body.mtl",
            setup: |s, _| {
                mtl(s, "my skin.png");
                std::fs::write(s.join("my skin.png"), tiny_png()).unwrap();
            },
            outcome: Outcome::Embedded("image/png"),
        },
        Case {
            name: "library in a subfolder, texture up beside the scan",
            mtllib: "materials/body.mtl",
            setup: |s, _| {
                std::fs::create_dir(s.join("materials")).unwrap();
                std::fs::write(s.join("materials/body.mtl"), "newmtl skin\nmap_Kd ../tex.png\n").unwrap();
                std::fs::write(s.join("tex.png"), tiny_png()).unwrap();
            },
            outcome: Outcome::Embedded("image/png"),
        },
    ]
}

/// The MIME type of the output's image, if it has one.
fn embedded_mime(glb: &[u8]) -> Option<String> {
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    doc["images"][0]["mimeType"].as_str().map(str::to_owned)
}

#[cfg(unix)]
#[test]
fn hostile_references_are_refused_and_honest_ones_found() {
    let top = std::env::temp_dir().join(format!("bvh2gltf-hostile-{}", std::process::id()));
    let obj_text = |mtllib: &str| textured_mannequin(mtllib);
    let mut slowest = (Duration::ZERO, "");
    for case in cases() {
        let dir = top.join(case.name.replace([' ', '/', '.'], "_"));
        let (scan, outside) = (dir.join("scan"), dir.join("outside"));
        std::fs::create_dir_all(&scan).unwrap();
        std::fs::create_dir_all(&outside).unwrap();
        let mut secret = b"secret text ".to_vec();
        secret.extend(PLANTED);
        std::fs::write(outside.join("secret.txt"), &secret).unwrap();
        std::fs::write(outside.join("secret.png"), png_with(2, 2, &[(b"tEXt", PLANTED)])).unwrap();
        std::fs::write(scan.join("body.obj"), obj_text(case.mtllib)).unwrap();
        (case.setup)(&scan, &outside);
        let out = dir.join("out.glb");
        let start = Instant::now();
        let mut child = bin()
            .args([scan.join("body.obj").to_str().unwrap(), "samples/dance.bvh", out.to_str().unwrap(), "--quiet"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if start.elapsed() > HANG_GUARD {
                child.kill().unwrap();
                panic!("{}: no answer after {HANG_GUARD:?}", case.name);
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let elapsed = start.elapsed();
        if elapsed > slowest.0 {
            slowest = (elapsed, case.name);
        }
        let mut stderr = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
        assert!(status.success(), "{}: {stderr}", case.name);
        let glb = std::fs::read(&out).unwrap();
        assert!(!glb.windows(PLANTED.len()).any(|w| w == PLANTED), "{}: the output holds the planted bytes", case.name);
        let mime = embedded_mime(&glb);
        match case.outcome {
            Outcome::Embedded(want) => assert_eq!(mime.as_deref(), Some(want), "{}: {stderr}", case.name),
            Outcome::Refused(why) => {
                assert_eq!(mime, None, "{}", case.name);
                let warning = stderr.lines().find(|l| l.starts_with("bvh2gltf: warning:") && l.contains(why));
                assert!(warning.is_some(), "{}: expected a warning with {why:?}, found:\n{stderr}", case.name);
            }
        }
        println!("{:<52} {:?} in {:.2} s", case.name, case.outcome, elapsed.as_secs_f64());
    }
    println!("{} cases; the slowest, {:?}, took {:.2} s", cases().len(), slowest.1, slowest.0.as_secs_f64());
    std::fs::remove_dir_all(&top).unwrap();
}
