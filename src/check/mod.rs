//! The reference skinner (DESIGN §6): an independent reader of a written glTF file.
//!
//! It reads the file through the `gltf` crate alone, never through the exporter's types or
//! the baker's math, samples the animation by the glTF rules (LINEAR: translations lerped,
//! rotations slerped; times clamped to the first and last key) and skins every vertex with
//! its joints and inverse bind matrices. A second opinion: it shares no code with what wrote
//! the file but `glam`.

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3, Vec4};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Mismatch, Result};

mod animation;
pub mod inside;
mod load;
pub mod strain;
pub mod under;

pub use inside::{points_inside, points_inside_by_parity, InsideReport};
pub use strain::{StrainMeter, StrainReport};

/// Largest distance allowed between a vertex skinned in the bind pose and the vertex as
/// stored, and between the file's deformation and the pipeline's, metres (0.1 mm: f32
/// rounding over a body-sized scene is a few micrometres, so this is a bug, not noise).
pub const TOLERANCE_M: f32 = 1e-4;

/// How far a vertex's weights may sum from 1 (the validator's 2e-7 per non-zero weight, for
/// four weights).
pub const WEIGHT_SUM_TOLERANCE: f32 = 2e-7 * 4.0;

/// One skinned primitive of a file.
#[derive(Debug, Clone)]
pub struct Primitive {
    /// `mesh name` or `mesh name #k` for a mesh's k-th primitive (from 0) after the first.
    pub name: String,
    /// Vertex positions as stored.
    pub positions: Vec<Vec3>,
    /// Triangles (empty for a primitive of another mode).
    pub triangles: Vec<[u32; 3]>,
    /// Joints per vertex (indices into its skin's joints).
    pub joints: Vec<[u16; 4]>,
    /// Weights per vertex.
    pub weights: Vec<[f32; 4]>,
    /// Index into the model's skins.
    pub skin: usize,
}

#[derive(Debug, Clone)]
struct SkinData {
    nodes: Vec<usize>,
    inverse_bind: Vec<Mat4>,
}

/// Every skinned mesh read back from a file, with its skeleton and animation.
#[derive(Debug, Clone)]
pub struct Model {
    /// The file.
    pub path: PathBuf,
    /// Every primitive of every mesh on a node with a skin, in node order.
    pub primitives: Vec<Primitive>,
    skins: Vec<SkinData>,
    nodes: Vec<animation::NodeTrs>,
    node_names: Vec<Option<String>>,
    channels: Vec<animation::Channel>,
    /// Animation length, seconds.
    pub duration_secs: f32,
    /// Bytes of the first animation's key times and values (each accessor once).
    pub animation_bytes: usize,
}

/// One animation channel's keys.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ChannelKeys {
    /// The target node's name.
    pub node: String,
    /// `rotation`, `translation` or `scale`.
    pub path: &'static str,
    /// Its keys.
    pub keys: usize,
}

/// What one primitive's own data says.
#[derive(Debug, Clone, Serialize)]
pub struct PrimitiveReport {
    /// The primitive, as [`Primitive::name`].
    pub name: String,
    /// Its vertices.
    pub vertices: usize,
    /// Joints of its skin.
    pub joints: usize,
    /// Largest |sum of weights - 1| over vertices.
    pub max_weight_sum_error: f32,
    /// Largest distance between a vertex skinned in the rest pose of the nodes and the
    /// vertex as stored, metres.
    pub bind_pose_error_m: f32,
    /// Whether every inverse bind matrix is finite and invertible (positions are known finite:
    /// `read` refuses others).
    pub finite_and_invertible: bool,
}

/// `check FILE`: the file's own checks and the strain of its deformation.
#[derive(Debug, Clone, Serialize)]
pub struct FileCheck {
    /// The file's own checks.
    #[serde(flatten)]
    pub report: FileReport,
    /// Per skinned primitive, the edge strain at [`SPREAD_TIMES`] times from the first key
    /// to the last.
    pub strain: Vec<(String, StrainReport)>,
}

/// How many times, evenly spread over the animation, `check FILE` measures the strain at.
pub const SPREAD_TIMES: usize = 9;

/// What the file's own data says, without the pipeline's expectations.
#[derive(Debug, Clone, Serialize)]
pub struct FileReport {
    /// Vertices of every skinned primitive.
    pub vertices: usize,
    /// Joints of the first skin.
    pub joints: usize,
    /// The largest weight-sum error of any primitive.
    pub max_weight_sum_error: f32,
    /// The largest bind-pose error of any primitive, metres.
    pub bind_pose_error_m: f32,
    /// Whether every primitive's matrices invert and values are finite.
    pub finite_and_invertible: bool,
    /// Animation length, seconds.
    pub duration_secs: f32,
    /// Each skinned primitive.
    pub primitives: Vec<PrimitiveReport>,
}

fn bad(path: &Path, expected: &'static str, found: impl Into<std::borrow::Cow<'static, str>>) -> Error {
    Error::Gltf { path: path.into(), problem: Mismatch::new(expected, found) }
}

/// Reads a glTF or GLB file for skinning: every skinned primitive, the nodes, and the first
/// animation.
///
/// # Errors
/// [`Error::Gltf`] when the file cannot be imported, has no skinned primitive, or a skinned
/// primitive breaks the glTF rules for one: positions, joints and weights for every vertex,
/// finite positions, weights that sum to 1, joint indices within a skin that has joints.
pub fn read(path: &Path) -> Result<Model> {
    let loaded = load::load(path)?;
    let doc = &loaded.document;
    let get = |b: gltf::Buffer<'_>| loaded.buffer(b.index());
    let skins: Vec<SkinData> = doc
        .skins()
        .map(|skin| SkinData {
            nodes: skin.joints().map(|n| n.index()).collect(),
            inverse_bind: skin
                .reader(get)
                .read_inverse_bind_matrices()
                .map(|m| m.map(|c| Mat4::from_cols_array_2d(&c)).collect())
                .unwrap_or_else(|| vec![Mat4::IDENTITY; skin.joints().count()]),
        })
        .collect();
    let mut primitives = Vec::new();
    for node in doc.nodes() {
        let (Some(mesh), Some(skin)) = (node.mesh(), node.skin()) else { continue };
        for (k, primitive) in mesh.primitives().enumerate() {
            let mesh_name = mesh.name().map_or_else(|| format!("mesh {}", mesh.index()), str::to_owned);
            let name = if k == 0 { mesh_name } else { format!("{mesh_name} #{k}") };
            let reader = primitive.reader(get);
            let missing = |what: &'static str| bad(path, what, format!("none in {name}"));
            // The four arrays read side by side. The reader gives none for an accessor that
            // does not fit its buffer, too.
            let vertices = primitive.get(&gltf::Semantic::Positions).map_or(0, |a| a.count());
            let ((positions, joints), (weights, triangles)) = rayon::join(
                || {
                    rayon::join(
                        || reader.read_positions().map(|p| p.map(Vec3::from_array).collect::<Vec<_>>()),
                        || reader.read_joints(0).map(|j| j.into_u16().collect::<Vec<_>>()),
                    )
                },
                || {
                    rayon::join(
                        || reader.read_weights(0).map(|w| w.into_f32().collect::<Vec<_>>()),
                        || triangles(&primitive, &reader, vertices),
                    )
                },
            );
            let positions = positions.ok_or_else(|| missing("POSITION that fits its buffer"))?;
            let joints = joints.ok_or_else(|| missing("JOINTS_0 that fits its buffer"))?;
            let weights = weights.ok_or_else(|| missing("WEIGHTS_0 that fits its buffer"))?;
            if joints.len() != positions.len() || weights.len() != positions.len() {
                return Err(bad(
                    path,
                    "JOINTS_0 and WEIGHTS_0 for every vertex",
                    format!("{} and {} for {} vertices in {name}", joints.len(), weights.len(), positions.len()),
                ));
            }
            // The glTF rules a skinned primitive must keep; a file that breaks them is not one
            // the check can judge.
            if let Some(i) = positions.par_iter().position_first(|p| !p.is_finite()) {
                return Err(bad(path, "finite positions", format!("{} at vertex {i} of {name}", positions[i])));
            }
            if let Some((i, w)) = weights.par_iter().enumerate().find_first(|(_, w)| {
                let sum: f32 = w.iter().sum();
                !w.iter().all(|x| x.is_finite() && *x >= 0.0) || (sum - 1.0).abs() > WEIGHT_SUM_TOLERANCE
            }) {
                return Err(bad(path, "weights summing to 1 (WEIGHTS_0)", format!("{w:?} at vertex {i} of {name}")));
            }
            let joint_count = skin.joints().count();
            if joint_count == 0 {
                return Err(bad(path, "a skin with joints", format!("none in the skin of {name}")));
            }
            if let Some((i, j)) =
                joints.par_iter().enumerate().find_first(|(_, j)| j.iter().any(|&k| usize::from(k) >= joint_count))
            {
                return Err(bad(
                    path,
                    "joint indices within the skin (JOINTS_0)",
                    format!("{j:?} at vertex {i} of {name}, whose skin has {joint_count}"),
                ));
            }
            let triangles = triangles
                .filter(|_| vertices == positions.len())
                .ok_or_else(|| bad(path, "triangle indices within the vertices", format!("others in {name}")))?;
            primitives.push(Primitive { name, positions, triangles, joints, weights, skin: skin.index() });
        }
    }
    if primitives.is_empty() {
        return Err(bad(path, "a node with a mesh and a skin", "none"));
    }
    let nodes = animation::read_nodes(doc);
    let node_names = doc.nodes().map(|n| n.name().map(str::to_owned)).collect();
    let (channels, duration_secs) = animation::read_animation(doc, get, path)?;
    let animation_bytes = animation::animation_bytes(doc);
    Ok(Model { path: path.into(), primitives, skins, nodes, node_names, channels, duration_secs, animation_bytes })
}

/// A triangles primitive's triangles (its indices, or its vertices in order); none for other
/// modes; `None` when an index is past the vertices.
fn triangles<'a, 's, F>(
    primitive: &gltf::Primitive<'_>,
    reader: &gltf::mesh::Reader<'a, 's, F>,
    vertices: usize,
) -> Option<Vec<[u32; 3]>>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    if primitive.mode() != gltf::mesh::Mode::Triangles {
        return Some(Vec::new());
    }
    let triangles = match reader.read_indices() {
        Some(indices) => in_threes(indices.into_u32()),
        None => in_threes(0..vertices as u32),
    };
    triangles.iter().flatten().all(|&i| (i as usize) < vertices).then_some(triangles)
}

/// Indices straight into triangles: a copy of a million-vertex body's indices as one flat
/// list would be a fifth of the file again at the check's peak.
fn in_threes(mut indices: impl Iterator<Item = u32>) -> Vec<[u32; 3]> {
    let mut triangles = Vec::with_capacity(indices.size_hint().0 / 3);
    while let (Some(a), Some(b), Some(c)) = (indices.next(), indices.next(), indices.next()) {
        triangles.push([a, b, c]);
    }
    triangles
}

impl Model {
    /// World matrices of every node at `time` (`None`: the nodes' rest transforms).
    fn world(&self, time: Option<f32>) -> Vec<Mat4> {
        animation::world(&self.nodes, &self.channels, time)
    }

    /// Per skin, per joint, the joint matrix at `time` (`None`: the rest transforms of the
    /// nodes): the joint node's world matrix times its inverse bind matrix.
    pub fn joint_matrices(&self, time: Option<f32>) -> Vec<Vec<Mat4>> {
        let world = self.world(time);
        self.skins
            .iter()
            .map(|s| {
                s.nodes
                    .iter()
                    .zip(&s.inverse_bind)
                    .map(|(&n, ibm)| world.get(n).copied().unwrap_or(Mat4::IDENTITY) * *ibm)
                    .collect()
            })
            .collect()
    }

    /// Where each joint of skin `skin` is at `time` (`None`: the rest transforms of the
    /// nodes), world space.
    pub fn joint_positions(&self, skin: usize, time: Option<f32>) -> Vec<Vec3> {
        let world = self.world(time);
        self.skins.get(skin).map_or_else(Vec::new, |s| {
            s.nodes.iter().map(|&n| world.get(n).map_or(Vec3::ZERO, |m| m.w_axis.truncate())).collect()
        })
    }

    /// The name of joint `joint` of skin `skin` (its node's name, or `node N`).
    pub fn joint_name(&self, skin: usize, joint: usize) -> Option<String> {
        let node = *self.skins.get(skin)?.nodes.get(joint)?;
        self.node_names.get(node)?.clone().or_else(|| Some(format!("node {node}")))
    }

    /// Every vertex of every primitive skinned at `time` (`None`: the rest transforms of
    /// the nodes), in [`Model::primitives`] order.
    pub fn skin(&self, time: Option<f32>) -> Vec<Vec<Vec3>> {
        let joint_matrices = self.joint_matrices(time);
        self.primitives
            .iter()
            .map(|prim| {
                let matrices = joint_matrices.get(prim.skin).map_or(&[][..], Vec::as_slice);
                prim.positions
                    .par_iter()
                    .zip(prim.joints.par_iter().zip(&prim.weights))
                    .map(|(p, (j, w))| {
                        let v = Vec4::new(p.x, p.y, p.z, 1.0);
                        let mut out = Vec4::ZERO;
                        for k in 0..4 {
                            if w[k] != 0.0 {
                                out += w[k] * (matrices.get(j[k] as usize).copied().unwrap_or(Mat4::IDENTITY) * v);
                            }
                        }
                        out.truncate()
                    })
                    .collect()
            })
            .collect()
    }

    /// The file's own checks and its strain at [`SPREAD_TIMES`] times over the animation.
    pub fn check(&self) -> FileCheck {
        let n = SPREAD_TIMES - 1;
        let times: Vec<f32> = (0..=n).map(|k| self.duration_secs * k as f32 / n as f32).collect();
        FileCheck { report: self.report(), strain: self.strain(&times) }
    }

    /// A strain meter per primitive, in [`Model::primitives`] order.
    pub fn strain_meters(&self) -> Vec<StrainMeter<'_>> {
        self.primitives.iter().map(|p| StrainMeter::new(&p.positions, &p.triangles)).collect()
    }

    /// The name of the joint that weighs most on vertex `vertex` of primitive `primitive`.
    pub fn region(&self, primitive: usize, vertex: usize) -> Option<String> {
        let prim = self.primitives.get(primitive)?;
        let (j, w) = (prim.joints.get(vertex)?, prim.weights.get(vertex)?);
        let k = (0..4).max_by(|a, b| w[*a].total_cmp(&w[*b]))?;
        self.joint_name(prim.skin, usize::from(j[k]))
    }

    /// Each primitive's strain (with its name) posed at each of `times_secs`.
    pub fn strain(&self, times_secs: &[f32]) -> Vec<(String, StrainReport)> {
        let mut meters = self.strain_meters();
        for &t in times_secs {
            for (meter, posed) in meters.iter_mut().zip(self.skin(Some(t))) {
                meter.add(&posed, t);
            }
        }
        self.reports(&meters)
    }

    /// The figures of `meters` (one per primitive), with the primitives' names.
    pub fn reports(&self, meters: &[StrainMeter<'_>]) -> Vec<(String, StrainReport)> {
        meters
            .iter()
            .enumerate()
            .map(|(k, m)| (self.primitives[k].name.clone(), m.report(|v| self.region(k, v))))
            .collect()
    }

    /// Per animation channel, its target and its key count.
    pub fn channel_keys(&self) -> Vec<ChannelKeys> {
        self.channels
            .iter()
            .map(|c| ChannelKeys {
                node: self.node_names.get(c.node).cloned().flatten().unwrap_or_else(|| format!("node {}", c.node)),
                path: c.path(),
                keys: c.times.len(),
            })
            .collect()
    }

    /// The file's own checks, per primitive: weights, inverse bind matrices, the bind pose.
    pub fn report(&self) -> FileReport {
        let rest = self.skin(None);
        let primitives: Vec<PrimitiveReport> = self
            .primitives
            .iter()
            .zip(&rest)
            .map(|(prim, rest)| {
                let skin = self.skins.get(prim.skin);
                let inverse_bind = skin.map_or(&[][..], |s| s.inverse_bind.as_slice());
                PrimitiveReport {
                    name: prim.name.clone(),
                    vertices: prim.positions.len(),
                    joints: skin.map_or(0, |s| s.nodes.len()),
                    max_weight_sum_error: prim
                        .weights
                        .iter()
                        .map(|w| (w.iter().sum::<f32>() - 1.0).abs())
                        .fold(0.0, f32::max),
                    bind_pose_error_m: rest
                        .iter()
                        .zip(&prim.positions)
                        .map(|(a, b)| a.distance(*b))
                        .fold(0.0, f32::max),
                    finite_and_invertible: inverse_bind.iter().all(|m| m.is_finite() && m.determinant().abs() > 1e-12),
                }
            })
            .collect();
        FileReport {
            vertices: primitives.iter().map(|p| p.vertices).sum(),
            joints: primitives.first().map_or(0, |p| p.joints),
            max_weight_sum_error: primitives.iter().map(|p| p.max_weight_sum_error).fold(0.0, f32::max),
            bind_pose_error_m: primitives.iter().map(|p| p.bind_pose_error_m).fold(0.0, f32::max),
            finite_and_invertible: primitives.iter().all(|p| p.finite_and_invertible),
            duration_secs: self.duration_secs,
            primitives,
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

    /// The first check that does not hold, naming the primitive: matrices that do not invert,
    /// or a bind pose that does not reproduce the mesh within [`TOLERANCE_M`].
    pub fn first_failure(&self) -> Option<Mismatch> {
        self.primitives.iter().find_map(|p| {
            // Weight sums and finite positions are refused by `read`, so they cannot fail here.
            if !p.finite_and_invertible {
                Some(Mismatch::new("finite, invertible inverse bind matrices", format!("others in {}", p.name)))
            } else if p.bind_pose_error_m > TOLERANCE_M {
                Some(Mismatch::new(
                    format!("the bind pose to reproduce the mesh within {:.1} mm", TOLERANCE_M * 1e3),
                    format!("{:.4} mm in {}", p.bind_pose_error_m * 1e3, p.name),
                ))
            } else {
                None
            }
        })
    }

    /// True when every primitive's own data holds: matrices invert and the bind pose
    /// reproduces the mesh within [`TOLERANCE_M`] (weights summing to 1 and finite positions
    /// are `read`'s to refuse).
    pub fn passes(&self) -> bool {
        self.first_failure().is_none()
    }
}
