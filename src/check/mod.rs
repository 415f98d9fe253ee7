//! The reference skinner (DESIGN §6): an independent reader of a written glTF file.
//!
//! It reads the file through the `gltf` crate alone, never through the exporter's types or
//! the baker's math, samples the animation by the glTF rules (LINEAR: translations lerped,
//! rotations slerped; times clamped to the first and last key) and skins every vertex with
//! its joints and inverse bind matrices. A second opinion: it shares no code with what wrote
//! the file but `glam`.

use std::path::{Path, PathBuf};

use glam::{Mat4, Quat, Vec3, Vec4};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};

/// Largest distance allowed between a vertex skinned in the bind pose and the vertex as
/// stored, and between the file's deformation and the pipeline's, metres (0.1 mm: f32
/// rounding over a body-sized scene is a few micrometres, so this is a bug, not noise).
pub const TOLERANCE_M: f32 = 1e-4;

/// How far a vertex's weights may sum from 1 (the validator's 2e-7 per non-zero weight).
const WEIGHT_SUM_TOLERANCE: f32 = 2e-7 * 4.0;

#[derive(Debug, Clone)]
struct NodeTrs {
    parent: Option<usize>,
    translation: Vec3,
    rotation: Quat,
    scale: Vec3,
    matrix: Option<Mat4>,
}

#[derive(Debug, Clone)]
enum Values {
    Translation(Vec<Vec3>),
    Rotation(Vec<Quat>),
    Scale(Vec<Vec3>),
}

#[derive(Debug, Clone)]
struct Channel {
    node: usize,
    times: Vec<f32>,
    values: Values,
    step: bool,
}

/// A skinned mesh read back from a file.
#[derive(Debug, Clone)]
pub struct Model {
    /// The file.
    pub path: PathBuf,
    /// Vertex positions as stored.
    pub positions: Vec<Vec3>,
    joints: Vec<[u16; 4]>,
    weights: Vec<[f32; 4]>,
    skin_nodes: Vec<usize>,
    inverse_bind: Vec<Mat4>,
    nodes: Vec<NodeTrs>,
    channels: Vec<Channel>,
    /// Animation length, seconds.
    pub duration_secs: f32,
}

/// What the file's own data says, without the pipeline's expectations.
#[derive(Debug, Clone, Serialize)]
pub struct FileReport {
    /// Vertices of the skinned primitive.
    pub vertices: usize,
    /// Joints of its skin.
    pub joints: usize,
    /// Largest |sum of weights - 1| over vertices.
    pub max_weight_sum_error: f32,
    /// Largest distance between a vertex skinned in the rest pose of the nodes and the
    /// vertex as stored, metres.
    pub bind_pose_error_m: f32,
    /// Whether every inverse bind matrix is invertible and every value finite.
    pub finite_and_invertible: bool,
    /// Animation length, seconds.
    pub duration_secs: f32,
}

fn bad(path: &Path, what: impl Into<String>) -> Error {
    Error::Body { path: path.into(), problem: what.into() }
}

/// Reads a glTF or GLB file for skinning.
///
/// # Errors
/// [`Error::Body`] when the file cannot be imported or has no skinned primitive.
pub fn read(path: &Path) -> Result<Model> {
    let (doc, buffers, _) = gltf::import(path).map_err(|e| bad(path, format!("could not read glTF: {e}")))?;
    let get = |b: gltf::Buffer<'_>| buffers.get(b.index()).map(|d| &d.0[..]);
    let mesh_node = doc
        .nodes()
        .find(|n| n.skin().is_some() && n.mesh().is_some())
        .ok_or_else(|| bad(path, "expected a node with a mesh and a skin, found none"))?;
    let skin = mesh_node.skin().ok_or_else(|| bad(path, "no skin"))?;
    let primitive = mesh_node
        .mesh()
        .and_then(|m| m.primitives().next())
        .ok_or_else(|| bad(path, "expected a primitive, found none"))?;
    let reader = primitive.reader(get);
    let positions: Vec<Vec3> =
        reader.read_positions().ok_or_else(|| bad(path, "no POSITION"))?.map(Vec3::from_array).collect();
    let joints: Vec<[u16; 4]> = reader.read_joints(0).ok_or_else(|| bad(path, "no JOINTS_0"))?.into_u16().collect();
    let weights: Vec<[f32; 4]> = reader.read_weights(0).ok_or_else(|| bad(path, "no WEIGHTS_0"))?.into_f32().collect();
    let skin_reader = skin.reader(get);
    let inverse_bind: Vec<Mat4> = skin_reader
        .read_inverse_bind_matrices()
        .map(|m| m.map(|c| Mat4::from_cols_array_2d(&c)).collect())
        .unwrap_or_else(|| vec![Mat4::IDENTITY; skin.joints().count()]);
    let skin_nodes: Vec<usize> = skin.joints().map(|n| n.index()).collect();
    let mut nodes: Vec<NodeTrs> = doc
        .nodes()
        .map(|n| {
            let (matrix, (t, r, s)) = match n.transform() {
                gltf::scene::Transform::Matrix { matrix } => {
                    (Some(Mat4::from_cols_array_2d(&matrix)), ([0.0; 3], [0.0, 0.0, 0.0, 1.0], [1.0; 3]))
                }
                gltf::scene::Transform::Decomposed { translation, rotation, scale } => {
                    (None, (translation, rotation, scale))
                }
            };
            NodeTrs {
                parent: None,
                translation: Vec3::from_array(t),
                rotation: Quat::from_array(r),
                scale: Vec3::from_array(s),
                matrix,
            }
        })
        .collect();
    for n in doc.nodes() {
        for c in n.children() {
            if let Some(node) = nodes.get_mut(c.index()) {
                node.parent = Some(n.index());
            }
        }
    }
    let mut channels = Vec::new();
    let mut duration_secs = 0.0f32;
    if let Some(animation) = doc.animations().next() {
        for ch in animation.channels() {
            let r = ch.reader(get);
            let times: Vec<f32> = r.read_inputs().ok_or_else(|| bad(path, "animation without times"))?.collect();
            duration_secs = duration_secs.max(times.last().copied().unwrap_or(0.0));
            let values = match r.read_outputs().ok_or_else(|| bad(path, "animation without values"))? {
                gltf::animation::util::ReadOutputs::Translations(t) => {
                    Values::Translation(t.map(Vec3::from_array).collect())
                }
                gltf::animation::util::ReadOutputs::Rotations(q) => {
                    Values::Rotation(q.into_f32().map(Quat::from_array).collect())
                }
                gltf::animation::util::ReadOutputs::Scales(s) => Values::Scale(s.map(Vec3::from_array).collect()),
                gltf::animation::util::ReadOutputs::MorphTargetWeights(_) => continue,
            };
            let step = ch.sampler().interpolation() == gltf::animation::Interpolation::Step;
            channels.push(Channel { node: ch.target().node().index(), times, values, step });
        }
    }
    if joints.len() != positions.len() || weights.len() != positions.len() {
        return Err(bad(path, "expected JOINTS_0 and WEIGHTS_0 for every vertex"));
    }
    Ok(Model {
        path: path.into(),
        positions,
        joints,
        weights,
        skin_nodes,
        inverse_bind,
        nodes,
        channels,
        duration_secs,
    })
}

/// Samples keys at `t` by the glTF rules.
fn sample<T: Copy>(times: &[f32], values: &[T], t: f32, step: bool, mix: impl Fn(T, T, f32) -> T) -> Option<T> {
    let last = times.len().checked_sub(1)?;
    if t <= times[0] {
        return values.first().copied();
    }
    if t >= times[last] {
        return values.get(last).copied();
    }
    let k = times.partition_point(|&x| x <= t).saturating_sub(1);
    let (a, b) = (*values.get(k)?, *values.get(k + 1)?);
    if step {
        return Some(a);
    }
    let u = (t - times[k]) / (times[k + 1] - times[k]);
    Some(mix(a, b, u))
}

impl Model {
    /// World matrices of every node at `time` (`None`: the nodes' rest transforms).
    fn world(&self, time: Option<f32>) -> Vec<Mat4> {
        let mut local: Vec<NodeTrs> = self.nodes.clone();
        if let Some(t) = time {
            for ch in &self.channels {
                let Some(node) = local.get_mut(ch.node) else { continue };
                match &ch.values {
                    Values::Translation(v) => {
                        if let Some(x) = sample(&ch.times, v, t, ch.step, |a, b, u| a.lerp(b, u)) {
                            node.translation = x;
                        }
                    }
                    Values::Rotation(v) => {
                        if let Some(x) = sample(&ch.times, v, t, ch.step, |a, b, u| a.slerp(b, u)) {
                            node.rotation = x.normalize();
                        }
                    }
                    Values::Scale(v) => {
                        if let Some(x) = sample(&ch.times, v, t, ch.step, |a, b, u| a.lerp(b, u)) {
                            node.scale = x;
                        }
                    }
                }
            }
        }
        let mut world: Vec<Option<Mat4>> = vec![None; local.len()];
        fn resolve(i: usize, local: &[NodeTrs], world: &mut [Option<Mat4>], depth: usize) -> Mat4 {
            if let Some(m) = world[i] {
                return m;
            }
            let n = &local[i];
            let own =
                n.matrix.unwrap_or_else(|| Mat4::from_scale_rotation_translation(n.scale, n.rotation, n.translation));
            let m = match n.parent {
                Some(p) if depth < local.len() => resolve(p, local, world, depth + 1) * own,
                _ => own,
            };
            world[i] = Some(m);
            m
        }
        (0..local.len()).map(|i| resolve(i, &local, &mut world, 0)).collect()
    }

    /// Every vertex skinned at `time` (`None`: the rest transforms of the nodes).
    pub fn skin(&self, time: Option<f32>) -> Vec<Vec3> {
        let world = self.world(time);
        let joint_matrices: Vec<Mat4> = self
            .skin_nodes
            .iter()
            .zip(&self.inverse_bind)
            .map(|(&n, ibm)| world.get(n).copied().unwrap_or(Mat4::IDENTITY) * *ibm)
            .collect();
        self.positions
            .par_iter()
            .zip(self.joints.par_iter().zip(&self.weights))
            .map(|(p, (j, w))| {
                let v = Vec4::new(p.x, p.y, p.z, 1.0);
                let mut out = Vec4::ZERO;
                for k in 0..4 {
                    if w[k] != 0.0 {
                        out += w[k] * (joint_matrices.get(j[k] as usize).copied().unwrap_or(Mat4::IDENTITY) * v);
                    }
                }
                out.truncate()
            })
            .collect()
    }

    /// The file's own checks: weights, inverse bind matrices, the bind pose.
    pub fn report(&self) -> FileReport {
        let max_weight_sum_error = self.weights.iter().map(|w| (w.iter().sum::<f32>() - 1.0).abs()).fold(0.0, f32::max);
        let rest = self.skin(None);
        let bind_pose_error_m = rest.iter().zip(&self.positions).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
        let finite_and_invertible = self.inverse_bind.iter().all(|m| m.is_finite() && m.determinant().abs() > 1e-12)
            && self.positions.iter().all(|p| p.is_finite());
        FileReport {
            vertices: self.positions.len(),
            joints: self.skin_nodes.len(),
            max_weight_sum_error,
            bind_pose_error_m,
            finite_and_invertible,
            duration_secs: self.duration_secs,
        }
    }
}

impl FileReport {
    /// One line: counts and the figures of the file's own checks.
    pub fn summary(&self) -> String {
        format!(
            "{} vertices, {} joints, {:.3} s; weight sums within {:.1e}; bind pose within {:.4} mm; matrices {}",
            self.vertices,
            self.joints,
            self.duration_secs,
            self.max_weight_sum_error,
            self.bind_pose_error_m * 1e3,
            if self.finite_and_invertible { "invertible" } else { "NOT invertible" }
        )
    }

    /// True when the file's own data holds: weights sum to 1, matrices invert, the bind pose
    /// reproduces the mesh within [`TOLERANCE_M`].
    pub fn passes(&self) -> bool {
        self.max_weight_sum_error <= WEIGHT_SUM_TOLERANCE
            && self.finite_and_invertible
            && self.bind_pose_error_m <= TOLERANCE_M
    }
}
