//! The same body from every scan format: each OBJ (the sample mannequin, and with
//! `BVH2GLTF_CORPUS` every corpus body) written here as ASCII PLY, binary PLY in both byte
//! orders, binary and ASCII STL and GLB, under an extension that says nothing (the format
//! is found from the content), measures with the same units, axes and pose and every joint
//! within 0.1% of stature of the OBJ's; each converts, passes the check, the validator and
//! three.js; vertex colours come out as `COLOR_0`. The sample trousers, read the same way
//! as a garment, dress the mannequin as their OBJ does.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use bvh2gltf::body::BodyMesh;
use bvh2gltf::scan::{survey, Survey};

use crate::convert::{convert_and_verify_with, dress_mannequin, print_row, temp_dir};
use crate::util::{corpus, corpus_bodies, root};

/// A colour per vertex from its position, so that it is not constant.
fn colour(mesh: &BodyMesh, v: usize) -> [u8; 3] {
    let p = mesh.positions[v];
    [(p.x.abs() * 97.0) as u8, (p.y.abs() * 53.0) as u8, (p.z.abs() * 31.0) as u8]
}

fn ply_ascii(mesh: &BodyMesh) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat ascii 1.0\ncomment written by the format test\nelement vertex {}\nproperty float x\n\
         property float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
         property float confidence\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.positions.len(),
        mesh.triangles.len()
    );
    for (v, p) in mesh.positions.iter().enumerate() {
        let [r, g, b] = colour(mesh, v);
        let _ = writeln!(out, "{} {} {} {r} {g} {b} 0.9", p.x, p.y, p.z);
    }
    for t in &mesh.triangles {
        let _ = writeln!(out, "3 {} {} {}", t[0], t[1], t[2]);
    }
    out.into_bytes()
}

fn ply_binary(mesh: &BodyMesh, big: bool) -> Vec<u8> {
    let order = if big { "binary_big_endian" } else { "binary_little_endian" };
    let mut out = format!(
        "ply\nformat {order} 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         property ushort quality\nelement face {}\nproperty list uchar uint vertex_index\nend_header\n",
        mesh.positions.len(),
        mesh.triangles.len()
    )
    .into_bytes();
    let f = |x: f32| if big { x.to_be_bytes() } else { x.to_le_bytes() };
    for p in &mesh.positions {
        out.extend(f(p.x).into_iter().chain(f(p.y)).chain(f(p.z)));
        out.extend(if big { 7u16.to_be_bytes() } else { 7u16.to_le_bytes() });
    }
    for t in &mesh.triangles {
        out.push(3);
        for i in t {
            out.extend(if big { i.to_be_bytes() } else { i.to_le_bytes() });
        }
    }
    out
}

fn stl_binary(mesh: &BodyMesh) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out.extend((mesh.triangles.len() as u32).to_le_bytes());
    for t in &mesh.triangles {
        out.extend([0f32; 3].iter().flat_map(|x| x.to_le_bytes()));
        for &i in t {
            out.extend(mesh.positions[i as usize].to_array().iter().flat_map(|x| x.to_le_bytes()));
        }
        out.extend([0u8, 0]);
    }
    out
}

fn stl_ascii(mesh: &BodyMesh) -> Vec<u8> {
    let mut out = String::from("solid scan\n");
    for t in &mesh.triangles {
        out.push_str("facet normal 0 0 0\nouter loop\n");
        for &i in t {
            let p = mesh.positions[i as usize];
            let _ = writeln!(out, "vertex {:e} {:e} {:e}", p.x, p.y, p.z);
        }
        out.push_str("endloop\nendfacet\n");
    }
    out.push_str("endsolid scan\n");
    out.into_bytes()
}

/// A GLB of the mesh with `COLOR_0`, `TEXCOORD_0` and an embedded base-colour PNG, its
/// positions moved by -t and its node moved by +t, so that the node transform must be
/// applied.
fn glb(mesh: &BodyMesh) -> Vec<u8> {
    let t = [0.25f32, 0.0, -0.5];
    let mut bin = Vec::new();
    for p in &mesh.positions {
        bin.extend([p.x - t[0], p.y - t[1], p.z - t[2]].iter().flat_map(|x| x.to_le_bytes()));
    }
    let colours_at = bin.len();
    for v in 0..mesh.positions.len() {
        let [r, g, b] = colour(mesh, v);
        bin.extend([r, g, b].iter().map(|c| f32::from(*c) / 255.0).chain([1.0]).flat_map(|x| x.to_le_bytes()));
    }
    let uvs_at = bin.len();
    for p in &mesh.positions {
        bin.extend([p.x.fract().abs(), p.y.fract().abs()].iter().flat_map(|x| x.to_le_bytes()));
    }
    let indices_at = bin.len();
    bin.extend(mesh.triangles.iter().flatten().flat_map(|i| i.to_le_bytes()));
    let image_at = bin.len();
    bin.extend(crate::util::tiny_png());
    let image_len = bin.len() - image_at;
    let (lo, hi) = mesh.positions.iter().fold(([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]), |(lo, hi), p| {
        let q = [p.x - t[0], p.y - t[1], p.z - t[2]];
        ([0, 1, 2].map(|k| lo[k].min(q[k])), [0, 1, 2].map(|k| hi[k].max(q[k])))
    });
    let n = mesh.positions.len();
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "translation": t}],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "COLOR_0": 1, "TEXCOORD_0": 3}, "indices": 2, "material": 0
        }]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0}],
        "images": [{"bufferView": 4, "mimeType": "image/png"}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": colours_at},
            {"buffer": 0, "byteOffset": colours_at, "byteLength": uvs_at - colours_at},
            {"buffer": 0, "byteOffset": indices_at, "byteLength": image_at - indices_at},
            {"buffer": 0, "byteOffset": uvs_at, "byteLength": indices_at - uvs_at},
            {"buffer": 0, "byteOffset": image_at, "byteLength": image_len}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC4"},
            {"bufferView": 2, "componentType": 5125, "count": mesh.triangles.len() * 3, "type": "SCALAR"},
            {"bufferView": 3, "componentType": 5126, "count": n, "type": "VEC2"}
        ]
    });
    let mut json = serde_json::to_vec(&doc).unwrap();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out
}

/// Every format of one OBJ, written into `dir`: (format name, path, whether it has colours).
fn write_formats(obj: &Path, dir: &Path) -> Vec<(&'static str, PathBuf, bool)> {
    let mesh = bvh2gltf::body::obj::read(obj).unwrap();
    let stem = obj.file_stem().unwrap().to_string_lossy().into_owned();
    let files: [(&str, Vec<u8>, bool); 6] = [
        ("ASCII PLY", ply_ascii(&mesh), true),
        ("binary PLY, little endian", ply_binary(&mesh, false), false),
        ("binary PLY, big endian", ply_binary(&mesh, true), false),
        ("binary STL", stl_binary(&mesh), false),
        ("ASCII STL", stl_ascii(&mesh), false),
        ("GLB", glb(&mesh), true),
    ];
    files
        .into_iter()
        .enumerate()
        .map(|(k, (name, bytes, colours))| {
            // An extension that names no format: the content decides.
            let path = dir.join(format!("{stem}-{k}.scan"));
            std::fs::write(&path, bytes).unwrap();
            (name, path, colours)
        })
        .collect()
}

/// The joint farthest between two surveys, and its distance, % of stature.
fn worst_joint(a: &Survey, b: &Survey) -> (String, f64) {
    let scale = f64::from(a.units.metres()) / f64::from(a.stature_m);
    a.joints_file
        .iter()
        .map(|(j, p)| (j.name().to_owned(), 100.0 * f64::from(p.distance(b.joints_file[j])) * scale))
        .fold((String::new(), 0.0), |w, x| if x.1 > w.1 { x } else { w })
}

/// Measures and converts every format of `obj` with `bvh`.
fn every_format_of(test: &str, obj: &Path, bvh: &Path, dir: &Path) {
    let (_, reference) = survey(obj, Default::default()).unwrap();
    for (name, path, colours) in write_formats(obj, dir) {
        let (_, s) = survey(&path, Default::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (joint, worst) = worst_joint(&reference, &s);
        println!(
            "{} as {name}: {} {} {} {:?}, worst joint {joint} {worst:.4}% of stature from the OBJ's",
            obj.file_name().unwrap().to_string_lossy(),
            s.units.name(),
            s.up,
            s.front,
            s.pose
        );
        assert_eq!((s.units, s.up, s.front, s.pose), (reference.units, reference.up, reference.front, reference.pose));
        // glTF says metres and +Y up: a body that measures otherwise is taken as measured,
        // and said so.
        let warned = s.warnings.iter().any(|w| w.starts_with("glTF is in metres"));
        let metres_y_up = s.units.name() == "m" && s.up.to_string() == "+y";
        assert_eq!(warned, name == "GLB" && !metres_y_up, "{name}: {:?}", s.warnings);
        assert!(worst <= 0.1, "{name}: {joint} is {worst:.3}% of stature from the OBJ's");
        let out = dir.join("out.glb");
        let (row, _) = convert_and_verify_with(test, &path, bvh, &out, &[]);
        print_row(&format!("  {name} -> .glb"), &row);
        let written = gltf::Gltf::open(&out).unwrap();
        let has_colour =
            written.meshes().flat_map(|m| m.primitives()).any(|p| p.get(&gltf::Semantic::Colors(0)).is_some());
        assert_eq!(has_colour, colours, "{name}: COLOR_0");
        std::fs::remove_file(&out).unwrap();
    }
}

#[test]
fn the_sample_reads_alike_from_every_format() {
    let dir = temp_dir("formats-sample");
    every_format_of("formats_sample", &root().join("samples/mannequin.obj"), &root().join("samples/dance.bvh"), &dir);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_corpus_body_reads_alike_from_every_format() {
    let test = "every_corpus_body_reads_alike_from_every_format";
    let Some(corpus) = corpus(test) else { return };
    let dir = temp_dir("formats-corpus");
    let bvh = corpus.join("motions/cmu_mb2010_walk_crlf.bvh");
    for body in corpus_bodies(&corpus) {
        every_format_of(test, &body, &bvh, &dir);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_garment_reads_alike_from_every_format() {
    // The sample trousers in every format dress the mannequin as the OBJ does: the garment
    // is named after its file, and matched, filled in, kept out and checked alike.
    let dir = temp_dir("formats-garment");
    let dress = |garment: &Path| {
        let report = dress_mannequin(root().join("samples/dance.bvh"), garment.to_path_buf(), dir.join("out.glb"));
        report.garments.into_iter().next().unwrap()
    };
    let obj = root().join("samples/trousers.obj");
    let reference = dress(&obj);
    for (name, path, _) in write_formats(&obj, &dir) {
        let g = dress(&path);
        let inside = g.inside.unwrap();
        println!(
            "trousers as {name}: {} vertices, {} matched, {} filled, {} lifted, inside {:.2}% at rest and {:.2}% at worst",
            g.vertices,
            g.matched,
            g.filled,
            g.lifted,
            100.0 * inside.rest,
            100.0 * inside.worst
        );
        assert_eq!(g.name, path.file_stem().unwrap().to_string_lossy(), "{name}");
        assert_eq!(
            (g.vertices, g.matched, g.filled),
            (reference.vertices, reference.matched, reference.filled),
            "{name}"
        );
        let (a, b) = (inside, reference.inside.unwrap());
        assert!((a.rest - b.rest).abs() < 1e-3 && (a.worst - b.worst).abs() < 1e-3, "{name}: {a:?} against {b:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
