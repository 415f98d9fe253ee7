//! The deformation the pipeline means, and its comparison with a written file.
//!
//! The expected side is the paper's formula `P' = sum_i w_i M_i,new M_i,bind^-1 P`, with
//! `M_i,bind` the coincidence's bind transforms and `M_i,new` built from the BVH's own world
//! transforms (`bvh::pose`, file axes) rather than from the baked channels: a joint's world
//! rotation is the BVH's world rotation in scene axes, its position its parent's plus the
//! BVH's own bone vector scaled by the coincidence's length ratio, and the root follows the
//! stated rule (the first frame recentred over the origin, the lowest joint of the first
//! frame on the body's lowest joint, moves scaled by the legs' ratio). The file's side is the
//! reference skinner's ([`crate::check`]). `docs/ARCHITECTURE.md` says why they cannot share
//! a mistake.

use std::path::Path;

use glam::{Mat4, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::bvh::pose::{self, Transform};
use crate::bvh::Bvh;
use crate::check::{self, FileReport, StrainReport, TOLERANCE_M};
use crate::error::{Error, Mismatch, Result};
use crate::export::SkinnedMesh;
use crate::fit::Fit;

/// Which frames the check compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CheckFrames {
    /// Nine frames spread over the motion, first and last included.
    #[default]
    Spread,
    /// Every frame.
    All,
}

impl CheckFrames {
    /// The frame indices of a motion of `n` frames.
    pub fn frames(self, n: usize) -> Vec<usize> {
        match self {
            CheckFrames::All => (0..n).collect(),
            CheckFrames::Spread => {
                let mut f: Vec<usize> = (0..9).map(|k| k * n.saturating_sub(1) / 8).collect();
                f.dedup();
                f
            }
        }
    }
}

/// The check's figures.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    /// The file's own checks.
    pub file: FileReport,
    /// Frames compared.
    pub frames: usize,
    /// Per skinned mesh (in file order), the largest distance between the file's deformation
    /// and the pipeline's, millimetres.
    pub mesh_difference_mm: Vec<(String, f32)>,
    /// Largest distance between the file's deformation and the pipeline's, millimetres.
    pub max_difference_mm: f32,
    /// Per skinned mesh, the edge strain of the file's deformation at the compared frames.
    pub strain: Vec<(String, StrainReport)>,
    /// The tolerance, millimetres.
    pub tolerance_mm: f32,
    /// True when every figure is within tolerance.
    pub passed: bool,
}

/// The skeleton's poses as the pipeline means them. The root's anchor comes from the first
/// frame, so it is found once, not per posed frame.
pub struct Expected<'a> {
    bvh: &'a Bvh,
    fit: &'a Fit,
    /// The first root's first-frame position in scene axes, file units.
    first_root: Vec3,
    /// Where the root stands in the first frame, scene space.
    anchor: Vec3,
}

impl<'a> Expected<'a> {
    /// The poses of `bvh` on `fit`'s coincided skeleton; `floor_y` is the body's lowest
    /// joint height.
    pub fn new(bvh: &'a Bvh, fit: &'a Fit, floor_y: f32) -> Self {
        let c = fit.scene_from_bvh;
        let mut first = Vec::new();
        pose::world_transforms(bvh, bvh.motion.frame(0), fit.reading, &mut first);
        // The root's anchor: over the origin in the first frame, at the height that puts the
        // first frame's lowest joint on the body's lowest joint.
        let first_root = bvh.roots().next().map_or(Vec3::ZERO, |r| c.vector(first[r.index()].translation));
        let lowest = first.iter().map(|t| c.vector(t.translation).y).fold(f32::INFINITY, f32::min);
        let anchor = Vec3::new(0.0, floor_y + fit.root_scale * (first_root.y - lowest), 0.0);
        Expected { bvh, fit, first_root, anchor }
    }

    /// `model_from_joint` per joint at BVH frame `frame`, scene space.
    pub fn pose(&self, frame: usize) -> Vec<Mat4> {
        let (bvh, fit, c) = (self.bvh, self.fit, self.fit.scene_from_bvh);
        let mut world = Vec::new();
        pose::world_transforms(bvh, bvh.motion.frame(frame), fit.reading, &mut world);
        let mut out: Vec<Transform> = Vec::with_capacity(bvh.joints.len());
        for (j, joint) in bvh.joints.iter().enumerate() {
            let rotation = c.rotation(world[j].rotation);
            let translation = match joint.parent {
                None => self.anchor + fit.root_scale * (c.vector(world[j].translation) - self.first_root),
                Some(p) => {
                    let file_length = joint.offset.length();
                    let ratio = if file_length > 1e-12 { fit.offset[j].length() / file_length } else { fit.scale[j] };
                    let bone = c.vector(world[j].translation - world[p.index()].translation);
                    out[p.index()].translation + ratio * bone
                }
            };
            out.push(Transform { translation, rotation });
        }
        out.iter().map(|t| Mat4::from_rotation_translation(t.rotation, t.translation)).collect()
    }
}

/// Reads the written file with the reference skinner and compares every skinned mesh, at
/// each of `frames`, with the pipeline's deformation of `meshes` (the meshes as written, in
/// file order).
///
/// # Errors
/// [`Error::Gltf`] when the file cannot be read back, [`Error::Check`] when it holds other
/// meshes than were written.
pub fn compare(
    path: &Path,
    bvh: &Bvh,
    fit: &Fit,
    floor_y: f32,
    meshes: &[SkinnedMesh],
    times_secs: &[f32],
    which: CheckFrames,
) -> Result<CheckReport> {
    let model = check::read(path)?;
    let file = model.report();
    let names: Vec<&str> = model.primitives.iter().map(|p| p.name.as_str()).collect();
    let written: Vec<&str> = meshes.iter().map(|m| m.name.as_str()).collect();
    if names != written {
        return Err(Error::Check {
            path: path.into(),
            problem: Mismatch::new(format!("the skinned meshes {written:?}"), format!("{names:?}")),
        });
    }
    let frames = which.frames(bvh.motion.frame_count());
    let bind_inverse: Vec<Mat4> =
        fit.bind_world.iter().map(|t| Mat4::from_rotation_translation(t.rotation, t.translation).inverse()).collect();
    let expected = Expected::new(bvh, fit, floor_y);
    let mut worst = vec![0.0f32; meshes.len()];
    let mut meters = model.strain_meters();
    for &f in &frames {
        let pose = expected.pose(f);
        let skinning: Vec<Mat4> = pose.iter().zip(&bind_inverse).map(|(m, b)| *m * *b).collect();
        let time = times_secs.get(f).copied().unwrap_or(0.0);
        let theirs = model.skin(Some(time));
        for (meter, got) in meters.iter_mut().zip(&theirs) {
            meter.add(got, time);
        }
        for ((mesh, got), worst) in meshes.iter().zip(&theirs).zip(&mut worst) {
            let frame_worst = mesh
                .positions
                .par_iter()
                .zip(&mesh.influences)
                .zip(got)
                .map(|((p, inf), got)| {
                    let mut expected = Vec3::ZERO;
                    for (j, w) in inf.joints().into_iter().zip(inf.weights()) {
                        if w != 0.0 {
                            expected += w * skinning[j as usize].transform_point3(*p);
                        }
                    }
                    expected.distance(*got)
                })
                .reduce(|| 0.0, f32::max);
            *worst = worst.max(frame_worst);
        }
    }
    let max = worst.iter().copied().fold(0.0, f32::max);
    Ok(CheckReport {
        passed: file.passes() && max <= TOLERANCE_M,
        file,
        frames: frames.len(),
        mesh_difference_mm: written.iter().zip(&worst).map(|(n, w)| ((*n).to_owned(), w * 1e3)).collect(),
        max_difference_mm: max * 1e3,
        strain: model.reports(&meters),
        tolerance_mm: TOLERANCE_M * 1e3,
    })
}
