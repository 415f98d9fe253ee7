//! The conversion: scan and motion in, a skinned, animated glTF out, checked by the
//! reference skinner against the pipeline's own deformation.
//!
//! `bvh::read` and `body::obj::read`, then `scan::survey_mesh` (orientation, measurement),
//! `fit::map` and `fit::fit` (coincidence), `skin::compute` (weights), `bake::bake`
//! (channels), `export::write`, and `check::read` on the written file. The expected
//! deformation is the paper's formula `P' = sum w_i M_i,new M_i,bind^-1 P` with `M_i,new`
//! from the BVH's own forward kinematics on the coincided skeleton (not from the baked
//! channels), so a baking or export error shows as a difference.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec2, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::body::orient::Given;
use crate::body::{obj, BodyMesh};
use crate::bvh::pose::{local_translation, world_transforms, Transform};
use crate::bvh::Bvh;
use crate::check::{self, FileReport, TOLERANCE_M};
use crate::error::{Error, Result};
use crate::export::{self, Asset, Format, JointNode};
use crate::fit::{self, BoneReport, Fit, Role};
use crate::scan::{survey_mesh, Survey};
use crate::skin;

/// Which frames the check compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CheckFrames {
    /// Nine frames spread over the motion, first and last included.
    #[default]
    Spread,
    /// Every frame.
    All,
}

/// What to convert and how.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// The scan (OBJ).
    pub scan: PathBuf,
    /// The motion (BVH).
    pub bvh: PathBuf,
    /// The output (`.glb`, or `.gltf` with a `.bin`).
    pub out: PathBuf,
    /// Units and axes fixed by flags.
    pub given: Given,
    /// Roles fixed by a map file.
    pub map: BTreeMap<Role, String>,
    /// Frames the check compares.
    pub check_frames: CheckFrames,
}

/// The check's figures.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    /// The file's own checks.
    pub file: FileReport,
    /// Frames compared.
    pub frames: usize,
    /// Largest distance between the file's deformation and the pipeline's, millimetres.
    pub max_difference_mm: f32,
    /// The tolerance, millimetres.
    pub tolerance_mm: f32,
    /// True when every figure is within tolerance.
    pub passed: bool,
}

/// The report of a conversion (`--report`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// BVH frames.
    pub frames: usize,
    /// Seconds per BVH frame.
    pub frame_time_secs: f64,
    /// The scan's survey: units, axes, pose, measurements, joints.
    pub survey: Survey,
    /// BVH joint per role.
    pub mapping: BTreeMap<String, String>,
    /// The coincidence table.
    pub bones: Vec<BoneReport>,
    /// Vertices per weight region.
    pub weight_regions: BTreeMap<String, usize>,
    /// The check.
    pub check: CheckReport,
}

/// A finished conversion.
#[derive(Debug, Clone)]
pub struct Conversion {
    /// What was written.
    pub out: PathBuf,
    /// Oddities accepted on the way.
    pub warnings: Vec<String>,
    /// Each stage's name and its time, milliseconds.
    pub timings_ms: Vec<(String, f64)>,
    /// Everything measured.
    pub report: Report,
}

/// Converts, writes and checks.
///
/// # Errors
/// Any input error (with its file and line), a BVH that is not a humanoid, a scan that is
/// not a standing human, or a failure to write.
pub fn convert(options: &Options) -> Result<Conversion> {
    convert_with_progress(options, &mut |_| {})
}

/// Times each stage and tells `on_stage` the name of each as it starts.
struct Stages<'a> {
    on_stage: &'a mut dyn FnMut(&str),
    timings: Vec<(String, f64)>,
}

impl Stages<'_> {
    fn run<T>(&mut self, name: &str, f: impl FnOnce() -> T) -> T {
        (self.on_stage)(name);
        let start = std::time::Instant::now();
        let out = f();
        self.timings.push((name.to_owned(), start.elapsed().as_secs_f64() * 1e3));
        out
    }
}

/// How many stages [`convert_with_progress`] reports.
pub const STAGES: u64 = 10;

/// [`convert`], calling `on_stage` with each stage's name as it starts (for a progress
/// display; there are [`STAGES`] of them).
///
/// # Errors
/// As [`convert`].
pub fn convert_with_progress(options: &Options, on_stage: &mut dyn FnMut(&str)) -> Result<Conversion> {
    let mut stages = Stages { on_stage, timings: Vec::new() };
    let bvh = stages.run("read BVH", || crate::bvh::read(&options.bvh))?;
    let mesh = stages.run("read OBJ", || obj::read(&options.scan))?;
    if same_file(&options.out, &options.scan) || same_file(&options.out, &options.bvh) {
        return Err(Error::Usage(format!("{}: the output would overwrite an input", options.out.display())));
    }
    let survey = stages.run("measure", || survey_mesh(&mesh, &options.scan, options.given))?;
    let bvh_error = |problem: String| Error::Body { path: options.bvh.clone(), problem };
    let body: BTreeMap<&str, Vec3> = survey.joint_list.iter().map(|(n, p)| (*n, *p)).collect();
    let fit = stages.run("coincide", || {
        let mapping = fit::map::map(&bvh, &options.map).map_err(bvh_error)?;
        fit::fit(&bvh, mapping, &body).map_err(bvh_error)
    })?;
    let scene: Vec<Vec3> = mesh.positions.iter().map(|p| survey.frame.scene_from_file(*p)).collect();
    let weights = stages.run("weight", || skin::compute(&bvh, &fit, &scene, &survey.parts, survey.stature_m));
    let clip = stages.run("bake", || crate::bake::bake(&bvh, &fit));
    let mut warnings: Vec<String> = bvh.warnings.iter().map(|w| format!("{}: {w}", options.bvh.display())).collect();
    warnings.extend(survey.warnings.iter().map(|w| format!("{}: {w}", options.scan.display())));

    let (vertices, triangles) = stages.run("split vertices", || split_vertices(&mesh));
    let positions: Vec<Vec3> = vertices.iter().map(|v| scene[v.position as usize]).collect();
    let normals = stages.run("normals", || normals(&mesh, &survey, &vertices, &positions, &triangles));
    let uvs: Vec<Vec2> = if mesh.texcoords.is_empty() {
        Vec::new()
    } else {
        vertices.iter().map(|v| mesh.texcoords.get(v.uv as usize).copied().unwrap_or(Vec2::ZERO)).collect()
    };
    let texture = mesh.texture.as_ref().and_then(|t| match std::fs::read(t) {
        Ok(bytes) => {
            let mime =
                if t.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) { "image/png" } else { "image/jpeg" };
            Some((bytes, mime.to_owned()))
        }
        Err(e) => {
            warnings.push(format!(
                "{}: texture {} could not be read ({e}); written without it",
                options.scan.display(),
                t.display()
            ));
            None
        }
    });
    let joints: Vec<JointNode> = bvh
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| JointNode {
            name: joint.name.clone(),
            parent: joint.parent.map(|p| p.index()),
            translation: if joint.is_root() { fit.bind_world[j].translation } else { fit.offset[j] },
            rotation: fit.bind_rotation[j],
            joint_from_model: {
                let t = &fit.bind_world[j];
                let inverse = t.rotation.inverse();
                Mat4::from_rotation_translation(inverse, -(inverse * t.translation))
            },
        })
        .collect();
    let asset = Asset {
        skin_joints: vertices.iter().map(|v| weights.joints[v.position as usize]).collect(),
        skin_weights: vertices.iter().map(|v| weights.weights[v.position as usize]).collect(),
        positions,
        normals,
        uvs,
        triangles,
        joints,
        clip,
        clip_name: options.bvh.file_stem().map_or("motion".into(), |s| s.to_string_lossy().into_owned()),
        texture,
        mesh_name: options.scan.file_stem().map_or("body".into(), |s| s.to_string_lossy().into_owned()),
    };
    // Only the asset is needed from here on; free the rest before writing and checking.
    let weight_regions = weights.regions;
    drop((mesh, scene, vertices, weights.joints, weights.weights));
    stages.run("write", || export::write(&asset, &options.out, Format::for_path(&options.out)))?;
    // The check needs the positions, joints and weights; the rest can go before it reads
    // the file back.
    let mut asset = asset;
    asset.normals = Vec::new();
    asset.uvs = Vec::new();
    asset.triangles = Vec::new();
    asset.texture = None;
    let check = stages.run("check", || check_against(&options.out, &bvh, &fit, &asset, options.check_frames))?;
    let mapping =
        fit.mapping.roles.iter().map(|(r, j)| (r.body_joint().to_owned(), bvh.joint(*j).name.clone())).collect();
    Ok(Conversion {
        out: options.out.clone(),
        timings_ms: stages.timings,
        warnings,
        report: Report {
            frames: bvh.motion.frame_count(),
            frame_time_secs: bvh.motion.frame_time_secs,
            survey,
            mapping,
            bones: fit.bones.clone(),
            weight_regions,
            check,
        },
    })
}

impl Conversion {
    /// One line: what was written, the body found and the check's figures.
    pub fn summary(&self) -> String {
        let (s, c) = (&self.report.survey, &self.report.check);
        format!(
            "{}: {} vertices, {} joints, {:.2} s; body {:.3} m, {:?}-pose; check: {} frames, largest difference {:.4} mm (tolerance {:.1} mm), bind pose {:.4} mm",
            self.out.display(),
            c.file.vertices,
            c.file.joints,
            c.file.duration_secs,
            s.stature_m,
            s.pose,
            c.frames,
            c.max_difference_mm,
            c.tolerance_mm,
            c.file.bind_pose_error_m * 1e3,
        )
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

fn matrix(t: &Transform) -> Mat4 {
    Mat4::from_rotation_translation(t.rotation, t.translation)
}

/// A glTF vertex: a file position with one UV and one normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct Corner {
    position: u32,
    uv: u32,
    normal: u32,
}

/// One glTF vertex per distinct (position, UV, normal). Vertex `i < n` is the file's `i`-th
/// `v` line with the first UV and normal it is used with; seam copies follow after `n`.
fn split_vertices(mesh: &BodyMesh) -> (Vec<Corner>, Vec<[u32; 3]>) {
    let none = [u32::MAX; 3];
    let mut vertices: Vec<Corner> =
        (0..mesh.positions.len() as u32).map(|p| Corner { position: p, uv: u32::MAX, normal: u32::MAX }).collect();
    let mut first_set = vec![false; mesh.positions.len()];
    let mut copies: HashMap<Corner, u32> = HashMap::new();
    let triangles = mesh
        .triangles
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            let uv = mesh.triangle_texcoords.get(t).unwrap_or(&none);
            let nr = mesh.triangle_normals.get(t).unwrap_or(&none);
            [0, 1, 2].map(|k| {
                let corner = Corner { position: tri[k], uv: uv[k], normal: nr[k] };
                let p = tri[k] as usize;
                if !first_set[p] {
                    first_set[p] = true;
                    vertices[p] = corner;
                    tri[k]
                } else if vertices[p] == corner {
                    tri[k]
                } else {
                    *copies.entry(corner).or_insert_with(|| {
                        vertices.push(corner);
                        (vertices.len() - 1) as u32
                    })
                }
            })
        })
        .collect();
    (vertices, triangles)
}

/// The file's normals where it has them (rotated into the scene), else area-weighted normals
/// of the welded surface.
fn normals(
    mesh: &BodyMesh,
    survey: &Survey,
    vertices: &[Corner],
    positions: &[Vec3],
    triangles: &[[u32; 3]],
) -> Vec<Vec3> {
    if !mesh.normals.is_empty() {
        let r = survey.frame.rotation;
        return vertices
            .iter()
            .map(|v| mesh.normals.get(v.normal as usize).map_or(Vec3::Y, |n| (r * *n).normalize_or(Vec3::Y)))
            .collect();
    }
    // Accumulated per file position, so UV seams do not crease; a file that repeats a
    // position on purpose (flat shading) keeps its facets.
    let mut by_position = vec![Vec3::ZERO; mesh.positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            if let Some(acc) = vertices.get(i as usize).and_then(|v| by_position.get_mut(v.position as usize)) {
                *acc += n;
            }
        }
    }
    vertices.iter().map(|v| by_position.get(v.position as usize).map_or(Vec3::Y, |n| n.normalize_or(Vec3::Y))).collect()
}

/// The pipeline's own pose of the coincided skeleton at a BVH frame: the BVH's world
/// rotations in scene axes and its bones at the fitted lengths.
pub fn pose_frame(bvh: &Bvh, fit: &Fit, frame: usize) -> Vec<Mat4> {
    let mut world = Vec::new();
    world_transforms(bvh, bvh.motion.frame(frame), fit.reading, &mut world);
    let c = fit.scene_from_bvh;
    let values = bvh.motion.frame(frame).unwrap_or(&[]);
    let mut out: Vec<Transform> = Vec::with_capacity(bvh.joints.len());
    for (j, joint) in bvh.joints.iter().enumerate() {
        let rotation = c * world[j].rotation * c.inverse();
        let own = values.get(joint.first_channel..joint.first_channel + joint.channels.len()).unwrap_or(&[]);
        let translation = match joint.parent {
            None => fit.root_translation(local_translation(joint, own, fit.reading)),
            Some(p) => {
                let local = if joint.has_position_channels() {
                    fit.scale[j] * (c * local_translation(joint, own, fit.reading))
                } else {
                    fit.offset[j]
                };
                out[p.index()].apply(local)
            }
        };
        out.push(Transform { translation, rotation });
    }
    out.iter().map(matrix).collect()
}

fn check_against(path: &Path, bvh: &Bvh, fit: &Fit, asset: &Asset, which: CheckFrames) -> Result<CheckReport> {
    let model = check::read(path)?;
    let file = model.report();
    let n = bvh.motion.frame_count();
    let frames: Vec<usize> = match which {
        CheckFrames::All => (0..n).collect(),
        CheckFrames::Spread => {
            let mut f: Vec<usize> = (0..9).map(|k| k * n.saturating_sub(1) / 8).collect();
            f.dedup();
            f
        }
    };
    let bind_inverse: Vec<Mat4> = fit.bind_world.iter().map(|t| matrix(t).inverse()).collect();
    let mut worst = 0.0f32;
    for &f in &frames {
        let pose = pose_frame(bvh, fit, f);
        let skinning: Vec<Mat4> = pose.iter().zip(&bind_inverse).map(|(m, b)| *m * *b).collect();
        let time = asset.clip.times_secs.get(f).copied().unwrap_or(0.0);
        let theirs = model.skin(Some(time));
        let frame_worst = asset
            .positions
            .par_iter()
            .zip(asset.skin_joints.par_iter().zip(&asset.skin_weights))
            .zip(&theirs)
            .map(|((p, (j, w)), got)| {
                let mut expected = Vec3::ZERO;
                for k in 0..4 {
                    if w[k] != 0.0 {
                        expected += w[k] * skinning[j[k] as usize].transform_point3(*p);
                    }
                }
                expected.distance(*got)
            })
            .reduce(|| 0.0, f32::max);
        worst = worst.max(frame_worst);
    }
    let passed = file.passes() && worst <= TOLERANCE_M;
    Ok(CheckReport {
        file,
        frames: frames.len(),
        max_difference_mm: worst * 1e3,
        tolerance_mm: TOLERANCE_M * 1e3,
        passed,
    })
}

/// Reads a `--map` file: TOML with one key per role, named as `measure` names the joints,
/// and the BVH joint that plays it: `leftUpperArm = "LeftArm"`.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, [`Error::Usage`] for bad TOML or an unknown
/// role.
pub fn read_map(path: &Path) -> Result<BTreeMap<Role, String>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.into(), source })?;
    let table: BTreeMap<String, String> = toml::from_str(&text)
        .map_err(|e| Error::Usage(format!("{}: expected role = \"joint\" lines, found {e}", path.display())))?;
    table
        .into_iter()
        .map(|(role, joint)| {
            fit::map::ALL_ROLES.iter().find(|r| r.body_joint() == role).map(|r| (*r, joint)).ok_or_else(|| {
                Error::Usage(format!("{}: expected a role such as leftUpperArm, found {role:?}", path.display()))
            })
        })
        .collect()
}
