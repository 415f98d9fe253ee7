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
use crate::check::{self, FileReport, InsideReport, StrainReport};
use crate::closest::{bounds, TriangleTree};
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
    /// Per garment (every mesh after the body), how much of it lies inside the body at rest
    /// and at the compared frames, in the file's deformation.
    pub inside: Vec<(String, InsideReport)>,
    /// The joints outside the body's surface, at rest and in motion.
    pub outside: OutsideReport,
    /// Bytes of the file's animation data (key times and values).
    pub animation_bytes: usize,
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
    /// `joint_from_model` per joint in the bind pose.
    bind_inverse: Vec<Mat4>,
}

impl<'a> Expected<'a> {
    /// The poses of `bvh` on `fit`'s coincided skeleton; `floor_y` is the body's lowest
    /// joint height.
    pub fn new(bvh: &'a Bvh, fit: &'a Fit, floor_y: f32) -> Self {
        Self::anchored(bvh, bvh, fit, floor_y)
    }

    /// The poses of `bvh`, an edit of the motion `read`, with the root anchored by `read`'s
    /// first frame (as the coincidence anchored it), so that an edit of the first frame
    /// moves the body where the edit means and not the whole motion with it.
    pub fn anchored(bvh: &'a Bvh, read: &Bvh, fit: &'a Fit, floor_y: f32) -> Self {
        let c = fit.scene_from_bvh;
        let mut first = Vec::new();
        pose::world_transforms(read, read.motion.frame(0), fit.reading, &mut first);
        // The root's anchor: over the origin in the first frame, at the height that puts the
        // first frame's lowest joint on the body's lowest joint.
        let first_root = bvh.roots().next().map_or(Vec3::ZERO, |r| c.vector(first[r.index()].translation));
        let lowest = first.iter().map(|t| c.vector(t.translation).y).fold(f32::INFINITY, f32::min);
        let anchor = Vec3::new(0.0, floor_y + fit.root_scale * (first_root.y - lowest), 0.0);
        let bind_inverse = fit
            .bind_world
            .iter()
            .map(|t| Mat4::from_rotation_translation(t.rotation, t.translation).inverse())
            .collect();
        Expected { bvh, fit, first_root, anchor, bind_inverse }
    }

    /// The skinning matrices (`model_from_joint * joint_from_model`) at BVH frame `frame`.
    pub fn skinning(&self, frame: usize) -> Vec<Mat4> {
        self.pose_and_skinning(frame).1
    }

    /// [`Expected::pose`] and [`Expected::skinning`] at once.
    pub fn pose_and_skinning(&self, frame: usize) -> (Vec<Mat4>, Vec<Mat4>) {
        let pose = self.pose(frame);
        let skinning = pose.iter().zip(&self.bind_inverse).map(|(m, b)| *m * *b).collect();
        (pose, skinning)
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

    /// The poses of `bvh`, an edit of this motion, on the same anchor.
    pub fn with_motion<'b>(&self, bvh: &'b Bvh) -> Expected<'b>
    where
        'a: 'b,
    {
        Expected {
            bvh,
            fit: self.fit,
            first_root: self.first_root,
            anchor: self.anchor,
            bind_inverse: self.bind_inverse.clone(),
        }
    }

    /// The motion's frames.
    pub fn frame_count(&self) -> usize {
        self.bvh.motion.frame_count()
    }

    /// Skinning matrices at `count` frames spread evenly from the motion's first frame to its
    /// last.
    pub fn skinning_at(&self, count: usize) -> Vec<Vec<Mat4>> {
        let n = self.frame_count();
        let mut frames: Vec<usize> = (0..count).map(|k| k * n.saturating_sub(1) / (count - 1).max(1)).collect();
        frames.dedup();
        frames.iter().map(|&f| self.skinning(f)).collect()
    }
}

/// The meshes as written, in file order, the body first.
#[derive(Debug, Clone, Copy)]
pub struct Written<'a> {
    /// The meshes.
    pub meshes: &'a [SkinnedMesh],
    /// The body's closed surface (indices into its vertices), inside which the later
    /// meshes, its garments, are looked for; `None` for all of the body mesh's triangles
    /// (as the file has them: seam copies stand where the vertices they copy do).
    pub body_surface: Option<&'a [[u32; 3]]>,
}

/// Which frames the check looks at and how close it asks the file to be.
#[derive(Debug, Clone)]
pub struct Plan<'a> {
    /// The clip's frame times, seconds.
    pub times_secs: &'a [f32],
    /// Frames compared vertex by vertex with the pipeline's deformation.
    pub compared: Vec<usize>,
    /// Frames at which the strain, the garments inside the body and the joints outside it
    /// are measured.
    pub measured: Vec<usize>,
    /// The largest distance allowed, metres.
    pub tolerance_m: f32,
}

/// The skeleton against the skin: the joints outside the body's surface, at rest and at the
/// measured frames.
#[derive(Debug, Clone, Default, Serialize)]
pub struct OutsideReport {
    /// Joints outside the body in the bind pose.
    pub at_rest: Vec<String>,
    /// Per measured frame with a joint outside that is inside at rest: the frame and those
    /// joints.
    pub frames: Vec<OutsideFrame>,
}

/// The joints a frame pushes through the skin.
#[derive(Debug, Clone, Serialize)]
pub struct OutsideFrame {
    /// The clip frame.
    pub frame: usize,
    /// Its time, seconds.
    pub time_secs: f32,
    /// The joints outside the body.
    pub joints: Vec<String>,
}

impl CheckReport {
    /// How much of the garment `name` lies inside the body, if it is one.
    pub fn inside_of(&self, name: &str) -> Option<InsideReport> {
        self.inside.iter().find(|(n, _)| n == name).map(|(_, r)| *r)
    }
}

impl OutsideReport {
    /// One line naming each joint the motion pushes through the skin, with the first frame it
    /// does; `None` when there is none.
    pub fn warning(&self) -> Option<String> {
        let mut seen = std::collections::BTreeSet::new();
        let mut joints = Vec::new();
        for f in &self.frames {
            for j in &f.joints {
                if seen.insert(j.clone()) {
                    joints.push(format!("{j} at frame {} ({:.3} s)", f.frame, f.time_secs));
                }
            }
        }
        // The first few by name; the report lists every one.
        const NAMED: usize = 6;
        let more = joints.len().saturating_sub(NAMED);
        joints.truncate(NAMED);
        let rest =
            if more > 0 { format!(" and {more} more (the report's check.outside lists them)") } else { String::new() };
        (!joints.is_empty())
            .then(|| format!("joints inside the skin at rest lie outside it in motion: {}{rest}", joints.join(", ")))
    }
}

/// The names of the joints not `inside`.
fn outside_names(model: &check::Model, inside: &[bool]) -> Vec<String> {
    inside.iter().enumerate().filter(|(_, inside)| !**inside).filter_map(|(j, _)| model.joint_name(0, j)).collect()
}

/// The garments' vertices inside the body (`check::under`): for each garment the skin under
/// its vertices (looked for only under those found inside), and how much lies inside at rest
/// and at worst. The skeleton's joints are tested in the same pass over the body.
struct GarmentsInside<'a> {
    /// The body as stored, then the garments.
    stored: &'a [&'a [Vec3]],
    under: Vec<check::under::SkinUnder>,
    /// Per garment, the body's triangles its skin may be found in, once asked for.
    trees: Vec<Option<TriangleTree<'a>>>,
    reports: Vec<InsideReport>,
}

impl<'a> GarmentsInside<'a> {
    /// The garments at rest, and whether each of `joints` (at rest) is inside the body.
    fn new(stored: &'a [&'a [Vec3]], surface: &'a [[u32; 3]], joints: &[Vec3]) -> (GarmentsInside<'a>, Vec<bool>) {
        let under = stored[1..].iter().map(|g| check::under::SkinUnder::unknown(stored[0], surface, g.len())).collect();
        let trees = stored[1..].iter().map(|_| None).collect();
        let mut inside = GarmentsInside { stored, under, trees, reports: Vec::new() };
        let (shares, joints_inside) = inside.shares(stored, surface, joints);
        inside.reports = shares.into_iter().map(|(all, beyond)| InsideReport::at_rest(all, beyond)).collect();
        (inside, joints_inside)
    }

    /// Each garment's share inside the body posed as `posed` (the body first), all of it and
    /// beyond the skin under it, and whether each of `also` (the joints) is inside
    /// ([`check::inside::Crossings::inside`]): every garment's vertices and `also` in one
    /// inside test, then the markers of those inside in another.
    fn shares<V: AsRef<[Vec3]>>(
        &mut self,
        posed: &[V],
        surface: &'a [[u32; 3]],
        also: &[Vec3],
    ) -> (Vec<(f32, f32)>, Vec<bool>) {
        let body = posed[0].as_ref();
        let garments: Vec<&[Vec3]> = posed[1..].iter().map(AsRef::as_ref).collect();
        let points: Vec<Vec3> = garments.iter().flat_map(|g| g.iter().copied()).chain(also.iter().copied()).collect();
        let crossings = check::inside::crossings(body, surface, &points);
        let (inside, also_inside): (Vec<bool>, Vec<bool>) = (
            crossings[..points.len() - also.len()].iter().map(check::inside::Crossings::inside_by_parity).collect(),
            crossings[points.len() - also.len()..].iter().map(check::inside::Crossings::inside).collect(),
        );
        // The garment of each vertex inside whose skin has a marker, and the marker.
        let (mut which, mut markers) = (Vec::new(), Vec::new());
        let mut all = vec![0usize; garments.len()];
        let mut at = 0;
        for (k, g) in garments.iter().enumerate() {
            let found: Vec<usize> = (0..g.len()).filter(|&v| inside[at + v]).collect();
            at += g.len();
            all[k] = found.len();
            if !found.is_empty() {
                let (body_rest, garment_rest, under) = (self.stored[0], self.stored[k + 1], &mut self.under[k]);
                let tree = self.trees[k].get_or_insert_with(|| {
                    let (lo, hi) = bounds(garment_rest.iter().copied());
                    under.tree(body_rest, surface, lo, hi)
                });
                under.find_in(tree, garment_rest, &found);
            }
            for v in found {
                if let Some(m) = self.under[k].at(v, body, surface) {
                    which.push(k);
                    markers.push(m);
                }
            }
        }
        let covered = check::points_inside_by_parity(body, surface, &markers);
        // Those over skin that another part of the body has come over are not beyond it.
        let mut beyond = all.clone();
        for (&k, &c) in which.iter().zip(&covered) {
            beyond[k] -= usize::from(c);
        }
        let shares = garments
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let share = |n: usize| n as f32 / g.len().max(1) as f32;
                (share(all[k]), share(beyond[k]))
            })
            .collect();
        (shares, also_inside)
    }

    /// Adds the garments posed as `posed` (the body first) at `time`; returns whether each of
    /// `joints` (as posed) is inside the body.
    fn add(&mut self, posed: &[Vec<Vec3>], surface: &'a [[u32; 3]], time: f32, joints: &[Vec3]) -> Vec<bool> {
        let (shares, joints_inside) = self.shares(posed, surface, joints);
        for (report, (all, beyond)) in self.reports.iter_mut().zip(shares) {
            report.add(all, beyond, time);
        }
        joints_inside
    }
}

/// Reads the written file with the reference skinner and compares every skinned mesh, at
/// each of the plan's frames, with the `expected` deformation of the `written` meshes.
///
/// # Errors
/// [`Error::Gltf`] when the file cannot be read back, [`Error::Check`] when it holds other
/// meshes than were written.
pub fn compare(path: &Path, expected: &Expected<'_>, written: Written<'_>, plan: &Plan<'_>) -> Result<CheckReport> {
    let Written { meshes, body_surface } = written;
    let model = check::read(path)?;
    // The file's own checks beside the strain meters' construction (mostly serial).
    let (file, mut meters) = rayon::join(|| model.report(), || model.strain_meters());
    let names: Vec<&str> = model.primitives.iter().map(|p| p.name.as_str()).collect();
    let written: Vec<&str> = meshes.iter().map(|m| m.name.as_str()).collect();
    if names != written {
        return Err(Error::Check {
            path: path.into(),
            problem: Mismatch::new(format!("the skinned meshes {written:?}"), format!("{names:?}")),
        });
    }
    let body_surface = body_surface.unwrap_or(&model.primitives[0].triangles);
    let mut worst = vec![0.0f32; meshes.len()];
    let stored: Vec<&[Vec3]> = model.primitives.iter().map(|p| p.positions.as_slice()).collect();
    // The garments and the joints against the body in one inside test a frame.
    let (mut inside, joints_inside) = GarmentsInside::new(&stored, body_surface, &model.joint_positions(0, None));
    let mut outside = OutsideReport { at_rest: outside_names(&model, &joints_inside), frames: Vec::new() };
    let mut frames: Vec<usize> = plan.compared.iter().chain(&plan.measured).copied().collect();
    frames.sort_unstable();
    frames.dedup();
    for &f in &frames {
        let time = plan.times_secs.get(f).copied().unwrap_or(0.0);
        let theirs = model.skin(Some(time));
        if plan.measured.contains(&f) {
            for (meter, got) in meters.iter_mut().zip(&theirs) {
                meter.add(got, time);
            }
            let joints_inside = inside.add(&theirs, body_surface, time, &model.joint_positions(0, Some(time)));
            let joints: Vec<String> =
                outside_names(&model, &joints_inside).into_iter().filter(|j| !outside.at_rest.contains(j)).collect();
            if !joints.is_empty() {
                outside.frames.push(OutsideFrame { frame: f, time_secs: time, joints });
            }
        }
        if !plan.compared.contains(&f) {
            continue;
        }
        let skinning = expected.skinning(f);
        for ((mesh, got), worst) in meshes.iter().zip(&theirs).zip(&mut worst) {
            // Squared distances, one square root for the largest.
            let frame_worst = mesh
                .positions
                .par_iter()
                .zip(&mesh.influences)
                .zip(got)
                .map(|((p, inf), got)| inf.skin_point(*p, &skinning).distance_squared(*got))
                .reduce(|| 0.0, f32::max);
            *worst = worst.max(frame_worst.sqrt());
        }
    }
    let max = worst.iter().copied().fold(0.0, f32::max);
    Ok(CheckReport {
        passed: file.passes() && max <= plan.tolerance_m,
        file,
        frames: plan.compared.len(),
        mesh_difference_mm: written.iter().zip(&worst).map(|(n, w)| ((*n).to_owned(), w * 1e3)).collect(),
        max_difference_mm: max * 1e3,
        strain: model.reports(&meters),
        inside: written.iter().skip(1).map(|n| (*n).to_owned()).zip(inside.reports).collect(),
        outside,
        animation_bytes: model.animation_bytes,
        tolerance_mm: plan.tolerance_m * 1e3,
    })
}
