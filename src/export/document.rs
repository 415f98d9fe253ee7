//! The `gltf_json::Root` of an asset, assembled with `Root::push`: each skinned mesh
//! (attributes, indices, material) on a node of its own at the scene root, the joint nodes in
//! the bind pose, one skin that every mesh shares, and the animation.

use std::collections::HashMap;

use glam::Vec3;
use gltf_json as json;
use json::accessor::{ComponentType as C, Type as T};
use json::buffer::Target;
use json::validation::{Checked::Valid, USize64};
use json::Index;

use super::buffers::{put_floats, BinBuilder};
use super::{Asset, SkinnedMesh};
use crate::error::{Error, Mismatch, Result};

fn accessor(
    view: Index<json::buffer::View>,
    count: usize,
    component: C,
    type_: T,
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

/// The binary chunk's size, estimated from the asset so that it is reserved once.
fn estimate_bytes(asset: &Asset) -> usize {
    let keys: usize = asset
        .clip
        .tracks
        .iter()
        .map(|t| t.rotations.len() * 20 + t.translations.as_ref().map_or(0, |v| v.len() * 16))
        .sum();
    let meshes: usize = asset
        .meshes
        .iter()
        .map(|m| {
            m.positions.len()
                * (12 + 12 + 8 * usize::from(!m.uvs.is_empty()) + 16 * usize::from(!m.colours.is_empty()) + 8 + 16)
                + m.triangles.len() * 12
                + m.texture.as_ref().map_or(0, |t| t.bytes.len())
        })
        .sum();
    meshes + asset.joints.len() * 64 + asset.clip.times_secs.len() * 4 + keys + 64 * 16
}

/// Assembles the document and its binary chunk.
///
/// # Errors
/// [`Error::Check`] when gltf-json's validation finds the document invalid (a fault of the
/// crate, never of the input).
pub fn document(asset: &Asset, bin_uri: Option<String>, path: &std::path::Path) -> Result<(json::Root, Vec<u8>)> {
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
    let mut bin = BinBuilder::with_capacity(buffer, estimate_bytes(asset));
    let wide_joints = asset.joints.len() > 256;
    let mesh_nodes: Vec<Index<json::Node>> = asset
        .meshes
        .iter()
        .map(|m| {
            let mesh = push_mesh(&mut root, &mut bin, m, wide_joints);
            root.push(json::Node { mesh: Some(mesh), name: Some(m.name.clone()), ..Default::default() })
        })
        .collect();
    let (joint_nodes, roots) = push_skeleton(&mut root, &mut bin, asset, &mesh_nodes);
    push_animation(&mut root, &mut bin, asset, &joint_nodes);
    let mut nodes = mesh_nodes;
    nodes.extend(roots);
    let scene = root.push(json::Scene { extensions: None, extras: Default::default(), name: None, nodes });
    root.scene = Some(scene);
    let bytes = bin.finish(&mut root);

    let mut first_problem = None;
    json::validation::Validate::validate(&root, &root, json::Path::new, &mut |at, error| {
        first_problem.get_or_insert_with(|| format!("{}: {error}", at()));
    });
    if let Some(problem) = first_problem {
        return Err(Error::Check { path: path.into(), problem: Mismatch::new("a valid glTF document", problem) });
    }
    Ok((root, bytes))
}

/// One skinned mesh: its attributes, indices and material.
fn push_mesh(root: &mut json::Root, bin: &mut BinBuilder, m: &SkinnedMesh, wide_joints: bool) -> Index<json::Mesh> {
    let (pmin, pmax) = m
        .positions
        .iter()
        .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let array = Some(Target::ArrayBuffer);
    let pos_view = bin.each(root, &m.positions, 12, array, |p, out| put_floats(out, &p.to_array()));
    let pos = root.push(accessor(
        pos_view,
        m.positions.len(),
        C::F32,
        T::Vec3,
        Some((serde_json::json!(pmin.to_array()), serde_json::json!(pmax.to_array()))),
    ));
    let nrm_view = bin.each(root, &m.normals, 12, array, |n, out| put_floats(out, &n.to_array()));
    let nrm = root.push(accessor(nrm_view, m.normals.len(), C::F32, T::Vec3, None));
    let mut attributes = std::collections::BTreeMap::new();
    attributes.insert(Valid(json::mesh::Semantic::Positions), pos);
    attributes.insert(Valid(json::mesh::Semantic::Normals), nrm);
    if !m.uvs.is_empty() {
        // glTF's V runs down the image; OBJ's up.
        let view = bin.each(root, &m.uvs, 8, array, |t, out| put_floats(out, &[t.x, 1.0 - t.y]));
        let a = root.push(accessor(view, m.uvs.len(), C::F32, T::Vec2, None));
        attributes.insert(Valid(json::mesh::Semantic::TexCoords(0)), a);
    }
    if !m.colours.is_empty() {
        let view = bin.each(root, &m.colours, 16, array, |c, out| put_floats(out, c));
        let a = root.push(accessor(view, m.colours.len(), C::F32, T::Vec4, None));
        attributes.insert(Valid(json::mesh::Semantic::Colors(0)), a);
    }
    let j_view = if wide_joints {
        bin.each(root, &m.influences, 8, array, |i, out| {
            for (out, j) in out.chunks_exact_mut(2).zip(i.joints()) {
                out.copy_from_slice(&j.to_le_bytes());
            }
        })
    } else {
        bin.each(root, &m.influences, 4, array, |i, out| {
            for (out, j) in out.iter_mut().zip(i.joints()) {
                *out = j as u8;
            }
        })
    };
    let j_acc =
        root.push(accessor(j_view, m.influences.len(), if wide_joints { C::U16 } else { C::U8 }, T::Vec4, None));
    attributes.insert(Valid(json::mesh::Semantic::Joints(0)), j_acc);
    let w_view = bin.each(root, &m.influences, 16, array, |i, out| put_floats(out, &i.weights()));
    let w_acc = root.push(accessor(w_view, m.influences.len(), C::F32, T::Vec4, None));
    attributes.insert(Valid(json::mesh::Semantic::Weights(0)), w_acc);
    let i_view = bin.each(root, &m.triangles, 12, Some(Target::ElementArrayBuffer), |t, out| {
        for (out, i) in out.chunks_exact_mut(4).zip(t) {
            out.copy_from_slice(&i.to_le_bytes());
        }
    });
    let i_acc = root.push(accessor(i_view, m.triangles.len() * 3, C::U32, T::Scalar, None));
    let material = Some(push_material(root, bin, m));
    root.push(json::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some(m.name.clone()),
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
    })
}

/// The mesh's own material, named after it: its base colour, times the embedded image where
/// it has one; not metallic.
fn push_material(root: &mut json::Root, bin: &mut BinBuilder, m: &SkinnedMesh) -> Index<json::Material> {
    let base_color_texture = m.texture.as_ref().map(|texture| {
        let view = bin.view(root, &texture.bytes, None, None);
        let image = root.push(json::Image {
            buffer_view: Some(view),
            mime_type: Some(json::image::MimeType(texture.mime_type.to_owned())),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        });
        let index = root.push(json::Texture {
            name: None,
            sampler: None,
            source: image,
            extensions: None,
            extras: Default::default(),
        });
        json::texture::Info { index, tex_coord: 0, extensions: None, extras: Default::default() }
    });
    root.push(json::Material {
        name: Some(m.name.clone()),
        pbr_metallic_roughness: json::material::PbrMetallicRoughness {
            base_color_factor: json::material::PbrBaseColorFactor(m.base_colour),
            base_color_texture,
            metallic_factor: json::material::StrengthFactor(0.0),
            ..Default::default()
        },
        ..Default::default()
    })
}

/// The joint nodes in the bind pose and the one skin every mesh node uses. Returns the joint
/// nodes (in joint order) and the root joints' nodes.
fn push_skeleton(
    root: &mut json::Root,
    bin: &mut BinBuilder,
    asset: &Asset,
    mesh_nodes: &[Index<json::Node>],
) -> (Vec<Index<json::Node>>, Vec<Index<json::Node>>) {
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
    let ibm: Vec<f32> = asset.joints.iter().flat_map(|j| j.joint_from_model.to_cols_array()).collect();
    let ibm_view = bin.floats(root, &ibm, None);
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
    for node in mesh_nodes {
        root.nodes[node.value()].skin = Some(skin);
    }
    (joint_nodes, roots)
}

/// The animation: one LINEAR sampler per channel. Channels with a key on every frame share
/// one time accessor; a reduced channel has its own, shared with any other channel that kept
/// the same frames.
fn push_animation(root: &mut json::Root, bin: &mut BinBuilder, asset: &Asset, joint_nodes: &[Index<json::Node>]) {
    let times = &asset.clip.times_secs;
    let mut inputs: HashMap<Option<Vec<u32>>, Index<json::Accessor>> = HashMap::new();
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for (k, track) in asset.clip.tracks.iter().enumerate() {
        let mut add = |root: &mut json::Root,
                       bin: &mut BinBuilder,
                       frames: &Option<Vec<u32>>,
                       values: Vec<f32>,
                       type_,
                       count,
                       path| {
            let input = *inputs.entry(frames.clone()).or_insert_with(|| {
                let key: Vec<f32> = match frames {
                    None => times.clone(),
                    Some(f) => f.iter().map(|&i| times[i as usize]).collect(),
                };
                let bounds = (
                    serde_json::json!([key.first().copied().unwrap_or(0.0)]),
                    serde_json::json!([key.last().copied().unwrap_or(0.0)]),
                );
                let view = bin.floats(root, &key, None);
                root.push(accessor(view, key.len(), C::F32, T::Scalar, Some(bounds)))
            });
            let view = bin.floats(root, &values, None);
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
        let (count, frames) = (track.rotations.len(), &track.rotation_frames);
        add(root, bin, frames, r, T::Vec4, count, json::animation::Property::Rotation);
        if let Some(t) = &track.translations {
            let values: Vec<f32> = t.iter().flat_map(|v| v.to_array()).collect();
            add(root, bin, &track.translation_frames, values, T::Vec3, t.len(), json::animation::Property::Translation);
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
}
