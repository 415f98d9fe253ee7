//! The glTF 2.0 writer (DESIGN §5): a skinned mesh, its joint nodes in the bind pose and one
//! animation, as `.glb` (one file) or `.gltf` with a `.bin` beside it.
//!
//! Takes an `Asset` in scene space; assembles a `gltf_json::Root` with `Root::push`,
//! validates it with gltf-json's own `Validate`, and writes atomically. The document is
//! byte-deterministic: nothing here iterates a hash map.

use std::path::Path;

use glam::{Mat4, Quat, Vec2, Vec3};
use gltf_json as json;
use json::validation::{Checked::Valid, USize64};
use json::Index;

use crate::bake::Clip;
use crate::error::{Error, Result};

mod buffers;

use buffers::BinBuilder;

/// A joint node.
#[derive(Debug, Clone, PartialEq)]
pub struct JointNode {
    /// Name, as in the BVH.
    pub name: String,
    /// Parent joint (index into [`Asset::joints`]), `None` for a root.
    pub parent: Option<usize>,
    /// Bind translation in the parent's frame, metres.
    pub translation: Vec3,
    /// Bind rotation in the parent's frame.
    pub rotation: Quat,
    /// The inverse bind matrix, `joint_from_model` in the bind pose. Invariant: an affine
    /// matrix whose last row is exactly `0 0 0 1`.
    pub joint_from_model: Mat4,
}

/// Everything the file holds, in scene space (metres, +Y up, facing +Z).
#[derive(Debug, Clone, PartialEq)]
pub struct Asset {
    /// Vertex positions. Invariant: finite.
    pub positions: Vec<Vec3>,
    /// Unit normals, one per vertex.
    pub normals: Vec<Vec3>,
    /// Texture coordinates, one per vertex, or empty.
    pub uvs: Vec<Vec2>,
    /// Triangles, counter-clockwise from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex joint indices into `joints`.
    pub skin_joints: Vec<[u16; 4]>,
    /// Per-vertex weights; each sums to 1.
    pub skin_weights: Vec<[f32; 4]>,
    /// The joints, parents before children.
    pub joints: Vec<JointNode>,
    /// The animation, with one track per joint.
    pub clip: Clip,
    /// The animation's name (the BVH file's stem).
    pub clip_name: String,
    /// The base-colour texture, as file bytes and MIME type.
    pub texture: Option<(Vec<u8>, String)>,
    /// The mesh's name.
    pub mesh_name: String,
}

/// Output container.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// One binary `.glb`.
    Glb,
    /// `.gltf` JSON with a `.bin` beside it.
    Gltf,
}

impl Format {
    /// `.gltf` for a path ending in `.gltf`, `.glb` otherwise.
    pub fn for_path(path: &Path) -> Format {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("gltf") => Format::Gltf,
            _ => Format::Glb,
        }
    }
}

fn accessor(
    view: Index<json::buffer::View>,
    count: usize,
    component: json::accessor::ComponentType,
    type_: json::accessor::Type,
    min_max: Option<(serde_json::Value, serde_json::Value)>,
) -> json::Accessor {
    let (min, max) = min_max.map_or((None, None), |(a, b)| (Some(a), Some(b)));
    json::Accessor {
        buffer_view: Some(view),
        byte_offset: None,
        count: USize64::from(count),
        component_type: Valid(json::accessor::GenericComponentType(component)),
        extensions: None,
        extras: Default::default(),
        type_: Valid(type_),
        min,
        max,
        name: None,
        normalized: false,
        sparse: None,
    }
}

/// Assembles the document and its binary chunk.
///
/// # Errors
/// [`Error::Usage`] when gltf-json's validation finds the document invalid.
pub fn document(asset: &Asset, bin_uri: Option<String>) -> Result<(json::Root, Vec<u8>)> {
    use json::accessor::{ComponentType as C, Type as T};
    use json::buffer::Target;
    let mut root = json::Root {
        asset: json::Asset {
            generator: Some(format!("bvh2gltf {}", env!("CARGO_PKG_VERSION"))),
            version: "2.0".into(),
            copyright: None,
            extensions: None,
            extras: Default::default(),
            min_version: None,
        },
        ..Default::default()
    };
    let buffer = root.push(json::Buffer {
        byte_length: USize64(0),
        name: None,
        uri: bin_uri,
        extensions: None,
        extras: Default::default(),
    });
    let n = asset.positions.len();
    let keys: usize = asset
        .clip
        .tracks
        .iter()
        .map(|t| t.rotations.len() * 16 + t.translations.as_ref().map_or(0, |v| v.len() * 12))
        .sum();
    let estimate = n * (12 + 12 + 8 * usize::from(!asset.uvs.is_empty()) + 8 + 16)
        + asset.triangles.len() * 12
        + asset.joints.len() * 64
        + asset.clip.times_secs.len() * 4
        + keys
        + asset.texture.as_ref().map_or(0, |t| t.0.len())
        + 64 * 16;
    let mut bin = BinBuilder::with_capacity(buffer, estimate);

    // Mesh attributes.
    let (pmin, pmax) = asset
        .positions
        .iter()
        .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let pos_view = bin.floats(&mut root, asset.positions.iter().flat_map(|p| p.to_array()), Some(Target::ArrayBuffer));
    let pos = root.push(accessor(
        pos_view,
        asset.positions.len(),
        C::F32,
        T::Vec3,
        Some((serde_json::json!(pmin.to_array()), serde_json::json!(pmax.to_array()))),
    ));
    let nrm_view = bin.floats(&mut root, asset.normals.iter().flat_map(|p| p.to_array()), Some(Target::ArrayBuffer));
    let nrm = root.push(accessor(nrm_view, asset.normals.len(), C::F32, T::Vec3, None));
    let mut attributes = std::collections::BTreeMap::new();
    attributes.insert(Valid(json::mesh::Semantic::Positions), pos);
    attributes.insert(Valid(json::mesh::Semantic::Normals), nrm);
    if !asset.uvs.is_empty() {
        let view = bin.floats(&mut root, asset.uvs.iter().flat_map(|t| [t.x, 1.0 - t.y]), Some(Target::ArrayBuffer));
        let a = root.push(accessor(view, asset.uvs.len(), C::F32, T::Vec2, None));
        attributes.insert(Valid(json::mesh::Semantic::TexCoords(0)), a);
    }
    let wide = asset.joints.len() > 256;
    let joint_bytes: Vec<u8> = if wide {
        asset.skin_joints.iter().flatten().flat_map(|j| j.to_le_bytes()).collect()
    } else {
        asset.skin_joints.iter().flatten().map(|&j| j as u8).collect()
    };
    let j_view = bin.view(&mut root, joint_bytes, Some(Target::ArrayBuffer), None);
    let j_acc = root.push(accessor(j_view, asset.skin_joints.len(), if wide { C::U16 } else { C::U8 }, T::Vec4, None));
    attributes.insert(Valid(json::mesh::Semantic::Joints(0)), j_acc);
    let w_view = bin.floats(&mut root, asset.skin_weights.iter().flatten().copied(), Some(Target::ArrayBuffer));
    let w_acc = root.push(accessor(w_view, asset.skin_weights.len(), C::F32, T::Vec4, None));
    attributes.insert(Valid(json::mesh::Semantic::Weights(0)), w_acc);
    let indices: Vec<u8> = asset.triangles.iter().flatten().flat_map(|i| i.to_le_bytes()).collect();
    let i_view = bin.view(&mut root, indices, Some(Target::ElementArrayBuffer), None);
    let i_acc = root.push(accessor(i_view, asset.triangles.len() * 3, C::U32, T::Scalar, None));

    let material = asset.texture.as_ref().map(|(bytes, mime)| {
        let view = bin.view(&mut root, bytes.clone(), None, None);
        let image = root.push(json::Image {
            buffer_view: Some(view),
            mime_type: Some(json::image::MimeType(mime.clone())),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        });
        let texture = root.push(json::Texture {
            name: None,
            sampler: None,
            source: image,
            extensions: None,
            extras: Default::default(),
        });
        root.push(json::Material {
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_texture: Some(json::texture::Info {
                    index: texture,
                    tex_coord: 0,
                    extensions: None,
                    extras: Default::default(),
                }),
                metallic_factor: json::material::StrengthFactor(0.0),
                ..Default::default()
            },
            ..Default::default()
        })
    });
    let mesh = root.push(json::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some(asset.mesh_name.clone()),
        primitives: vec![json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(i_acc),
            material,
            mode: Valid(json::mesh::Mode::Triangles),
            targets: None,
        }],
        weights: None,
    });

    // Joint nodes: node 1 + j is joint j; node 0 is the skinned mesh at the scene root.
    let mesh_node =
        root.push(json::Node { mesh: Some(mesh), name: Some(asset.mesh_name.clone()), ..Default::default() });
    let joint_nodes: Vec<Index<json::Node>> = asset
        .joints
        .iter()
        .map(|j| {
            root.push(json::Node {
                name: Some(j.name.clone()),
                translation: Some(j.translation.to_array()),
                rotation: Some(json::scene::UnitQuaternion(j.rotation.normalize().to_array())),
                ..Default::default()
            })
        })
        .collect();
    for (k, j) in asset.joints.iter().enumerate() {
        if let Some(p) = j.parent {
            let child = joint_nodes[k];
            let node = &mut root.nodes[joint_nodes[p].value()];
            node.children.get_or_insert_with(Vec::new).push(child);
        }
    }
    let ibm_view = bin.floats(&mut root, asset.joints.iter().flat_map(|j| j.joint_from_model.to_cols_array()), None);
    let ibm_acc = root.push(accessor(ibm_view, asset.joints.len(), C::F32, T::Mat4, None));
    let roots: Vec<Index<json::Node>> =
        asset.joints.iter().zip(&joint_nodes).filter(|(j, _)| j.parent.is_none()).map(|(_, n)| *n).collect();
    let skin = root.push(json::Skin {
        extensions: None,
        extras: Default::default(),
        inverse_bind_matrices: Some(ibm_acc),
        joints: joint_nodes.clone(),
        name: None,
        skeleton: roots.first().copied(),
    });
    root.nodes[mesh_node.value()].skin = Some(skin);

    // The animation.
    let times = &asset.clip.times_secs;
    let t_view = bin.floats(&mut root, times.iter().copied(), None);
    let t_min = times.first().copied().unwrap_or(0.0);
    let t_max = times.last().copied().unwrap_or(0.0);
    let input = root.push(accessor(
        t_view,
        times.len(),
        C::F32,
        T::Scalar,
        Some((serde_json::json!([t_min]), serde_json::json!([t_max]))),
    ));
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for (k, track) in asset.clip.tracks.iter().enumerate() {
        let mut add = |root: &mut json::Root, bin: &mut BinBuilder, values: Vec<f32>, type_, count, path| {
            let view = bin.floats(root, values.into_iter(), None);
            let output = root.push(accessor(view, count, C::F32, type_, None));
            samplers.push(json::animation::Sampler {
                extensions: None,
                extras: Default::default(),
                input,
                interpolation: Valid(json::animation::Interpolation::Linear),
                output,
            });
            channels.push(json::animation::Channel {
                sampler: Index::new(samplers.len() as u32 - 1),
                target: json::animation::Target {
                    extensions: None,
                    extras: Default::default(),
                    node: joint_nodes[k],
                    path: Valid(path),
                },
                extensions: None,
                extras: Default::default(),
            });
        };
        let r: Vec<f32> = track.rotations.iter().flat_map(|q| q.to_array()).collect();
        add(&mut root, &mut bin, r, T::Vec4, track.rotations.len(), json::animation::Property::Rotation);
        if let Some(t) = &track.translations {
            let values: Vec<f32> = t.iter().flat_map(|v| v.to_array()).collect();
            add(&mut root, &mut bin, values, T::Vec3, t.len(), json::animation::Property::Translation);
        }
    }
    if !times.is_empty() {
        root.push(json::Animation {
            extensions: None,
            extras: Default::default(),
            channels,
            name: Some(asset.clip_name.clone()),
            samplers,
        });
    }
    let mut nodes = vec![mesh_node];
    nodes.extend(roots);
    let scene = root.push(json::Scene { extensions: None, extras: Default::default(), name: None, nodes });
    root.scene = Some(scene);
    let bytes = bin.finish(&mut root);

    let mut problems = Vec::new();
    json::validation::Validate::validate(&root, &root, json::Path::new, &mut |path, error| {
        problems.push(format!("{}: {error}", path()));
    });
    if let Some(first) = problems.first() {
        return Err(Error::Usage(format!("the glTF document is invalid: {first}")));
    }
    Ok((root, bytes))
}

/// Writes the asset to `path`: `.glb`, or `.gltf` with `<stem>.bin` beside it. Atomic: on
/// failure nothing is left at `path`.
///
/// # Errors
/// [`Error::Io`] when a file cannot be written, [`Error::Usage`] for an invalid document.
pub fn write(asset: &Asset, path: &Path, format: Format) -> Result<()> {
    match format {
        Format::Glb => {
            let (root, bin) = document(asset, None)?;
            let json =
                json::serialize::to_vec(&root).map_err(|e| Error::Usage(format!("could not write JSON: {e}")))?;
            let glb = gltf::binary::Glb {
                header: gltf::binary::Header { magic: *b"glTF", version: 2, length: 0 },
                json: std::borrow::Cow::Owned(pad(json, b' ')),
                bin: Some(std::borrow::Cow::Owned(bin)),
            };
            crate::atomic_write_with(path, |w| {
                glb.to_writer(w).map_err(|e| std::io::Error::other(format!("could not write GLB: {e}")))
            })
        }
        Format::Gltf => {
            let bin_path = path.with_extension("bin");
            let uri = bin_path.file_name().map(|n| n.to_string_lossy().into_owned());
            let (root, bin) = document(asset, uri)?;
            let json = json::serialize::to_vec_pretty(&root)
                .map_err(|e| Error::Usage(format!("could not write JSON: {e}")))?;
            crate::atomic_write(&bin_path, &bin)?;
            crate::atomic_write(path, &json).inspect_err(|_| {
                let _ = std::fs::remove_file(&bin_path);
            })
        }
    }
}

fn pad(mut bytes: Vec<u8>, with: u8) -> Vec<u8> {
    while bytes.len() % 4 != 0 {
        bytes.push(with);
    }
    bytes
}
