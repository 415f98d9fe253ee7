//! The reference skinner's reading of a file's nodes and first animation, and the nodes'
//! world matrices at any time by the glTF rules (LINEAR: translations and scales lerped,
//! rotations slerped; STEP held; times clamped to the first and last key).

use std::path::Path;

use glam::{Mat4, Quat, Vec3};

use super::bad;
use crate::error::Result;

#[derive(Debug, Clone)]
pub(super) struct NodeTrs {
    parent: Option<usize>,
    translation: Vec3,
    rotation: Quat,
    scale: Vec3,
    matrix: Option<Mat4>,
}

#[derive(Debug, Clone)]
pub(super) enum Values {
    Translation(Vec<Vec3>),
    Rotation(Vec<Quat>),
    Scale(Vec<Vec3>),
}

#[derive(Debug, Clone)]
pub(super) struct Channel {
    pub(super) node: usize,
    pub(super) times: Vec<f32>,
    values: Values,
    step: bool,
}

impl Channel {
    /// The animated property: `rotation`, `translation` or `scale`.
    pub(super) fn path(&self) -> &'static str {
        match self.values {
            Values::Translation(_) => "translation",
            Values::Rotation(_) => "rotation",
            Values::Scale(_) => "scale",
        }
    }
}

/// Every node's rest transform and parent.
pub(super) fn read_nodes(doc: &gltf::Document) -> Vec<NodeTrs> {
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
    nodes
}

/// The bytes the first animation's samplers read, each accessor counted once.
pub(super) fn animation_bytes(doc: &gltf::Document) -> usize {
    let Some(animation) = doc.animations().next() else { return 0 };
    let mut seen = std::collections::BTreeSet::new();
    let mut bytes = 0;
    for sampler in animation.samplers() {
        for accessor in [sampler.input(), sampler.output()] {
            if seen.insert(accessor.index()) {
                bytes += accessor.count() * accessor.size();
            }
        }
    }
    bytes
}

/// The first animation's channels and its length in seconds.
pub(super) fn read_animation<'a>(
    doc: &'a gltf::Document,
    get: impl Clone + Fn(gltf::Buffer<'a>) -> Option<&'a [u8]>,
    path: &Path,
) -> Result<(Vec<Channel>, f32)> {
    let mut channels = Vec::new();
    let mut duration_secs = 0.0f32;
    let Some(animation) = doc.animations().next() else { return Ok((channels, duration_secs)) };
    for ch in animation.channels() {
        let r = ch.reader(get.clone());
        let times: Vec<f32> = r.read_inputs().ok_or_else(|| bad(path, "animation key times", "none"))?.collect();
        duration_secs = duration_secs.max(times.last().copied().unwrap_or(0.0));
        let values = match r.read_outputs().ok_or_else(|| bad(path, "animation key values", "none"))? {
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
    Ok((channels, duration_secs))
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

/// World matrices of every node at `time` (`None`: the nodes' rest transforms).
pub(super) fn world(nodes: &[NodeTrs], channels: &[Channel], time: Option<f32>) -> Vec<Mat4> {
    let mut local: Vec<NodeTrs> = nodes.to_vec();
    if let Some(t) = time {
        for ch in channels {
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
        let own = n.matrix.unwrap_or_else(|| Mat4::from_scale_rotation_translation(n.scale, n.rotation, n.translation));
        let m = match n.parent {
            Some(p) if depth < local.len() => resolve(p, local, world, depth + 1) * own,
            _ => own,
        };
        world[i] = Some(m);
        m
    }
    (0..local.len()).map(|i| resolve(i, &local, &mut world, 0)).collect()
}
