//! The conversion: scan and motion in, a skinned, animated glTF out, checked by the
//! reference skinner against the pipeline's own deformation.
//!
//! Orchestration only: `bvh::read` and `body::obj::read`, then `scan::survey_mesh`
//! (orientation, measurement), `fit::map` and `fit::fit` (coincidence), `skin::compute`
//! (weights), `bake::bake` (channels), `export::mesh::prepare` and `export::write`, and
//! `expect::compare` on the written file. Each stage is called once, in order, with the
//! previous stages' plain structs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::Vec3;
use serde::Serialize;

use crate::body::joint::BodyJoint;
use crate::body::orient::Given;
use crate::check::TOLERANCE_M;
use crate::dress::{self, GarmentReport};
use crate::error::{Error, Mismatch, Result};
use crate::expect::{self, CheckReport, Expected};
use crate::export::{self, Asset, Format};
use crate::fit::{self, BoneReport, Role};
use crate::motion::{self, MotionReport};
use crate::scan::{survey_mesh, Survey};
use crate::skin;

pub use crate::expect::CheckFrames;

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
    /// How the body's vertices are weighted.
    pub weights: skin::Method,
    /// Where to write the report as JSON, if anywhere.
    pub report: Option<PathBuf>,
    /// Garments, in the scan's coordinates and units, each written as a mesh of its own.
    pub garments: Vec<PathBuf>,
    /// Resample the motion to this many frames a second.
    pub fps: Option<f64>,
    /// Drop keys while every vertex stays within this many millimetres of the full-rate
    /// deformation.
    pub max_error_mm: Option<f32>,
    /// Whether planted feet are held in place.
    pub feet: Feet,
    /// Whether the legs are kept from passing through each other.
    pub legs: Legs,
}

/// What happens where the legs would pass through each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Legs {
    /// Turned out at the hips just enough to stay apart, and the arms at the shoulders off
    /// the hips (`motion::apart`).
    #[default]
    Apart,
    /// As the motion has them.
    Free,
}

/// What happens to the feet where they touch the floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Feet {
    /// As the motion has them.
    #[default]
    Free,
    /// Held in place while planted, on y = 0 (`--feet lock`).
    Lock,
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
    pub mapping: BTreeMap<BodyJoint, String>,
    /// The coincidence table.
    pub bones: Vec<BoneReport>,
    /// The weights: method, influences per vertex, vertices per joint, transferred.
    pub weights: skin::WeightReport,
    /// Per garment: vertices, how many matched the body directly, how many were filled in,
    /// and how much lies inside the body.
    pub garments: Vec<GarmentReport>,
    /// The motion: rate, keys, reduction.
    pub motion: MotionReport,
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

/// Frames, spread evenly over the motion from the first to the last, at which garments are
/// kept out of the body (every other one is a frame the check compares by default).
const DRESS_POSES: usize = 17;

/// How many stages [`convert_with_progress`] reports for `options` (resampling, keeping the
/// legs apart, planted feet and the key reduction run only when asked for).
pub fn stage_count(options: &Options) -> u64 {
    10 + u64::from(options.fps.is_some())
        + u64::from(options.legs == Legs::Apart)
        + u64::from(options.max_error_mm.is_some())
        + u64::from(options.feet == Feet::Lock)
}

/// What the key reduction keeps in hand below the error asked for, for the rounding of the
/// written floats and of the engines' arithmetic, metres.
const REDUCTION_MARGIN_M: f32 = 1e-5;

/// [`convert`], calling `on_stage` with each stage's name as it starts (for a progress
/// display; there are [`stage_count`] of them).
///
/// # Errors
/// As [`convert`].
pub fn convert_with_progress(options: &Options, on_stage: &mut dyn FnMut(&str)) -> Result<Conversion> {
    let mut wrote = false;
    let result = run_stages(options, on_stage, &mut wrote).and_then(|done| {
        if let Some(report) = &options.report {
            let json = serde_json::to_vec_pretty(&done.report)
                .map_err(|e| Error::Io { path: report.clone(), source: std::io::Error::other(e) })?;
            crate::atomic_write(report, &json)?;
        }
        Ok(done)
    });
    if result.is_err() && wrote {
        // A run that fails after writing leaves nothing at the output. (Before writing, a
        // file already there is left alone; an input named as the output is refused first.)
        for path in written_files(&options.out) {
            let _ = std::fs::remove_file(path);
        }
    }
    result
}

/// The files a conversion writes at `out`: the file, and for `.gltf` its `.bin`.
fn written_files(out: &Path) -> [PathBuf; 2] {
    let bin = if Format::for_path(out) == Format::Gltf { out.with_extension("bin") } else { out.to_path_buf() };
    [out.to_path_buf(), bin]
}

fn run_stages(options: &Options, on_stage: &mut dyn FnMut(&str), wrote: &mut bool) -> Result<Conversion> {
    let mut stages = Stages { on_stage, timings: Vec::new() };
    let bvh = stages.run("read BVH", || crate::bvh::read(&options.bvh))?;
    if bvh.motion.frame_count() == 0 {
        // A file may declare no frames; there is then no motion to convert or check.
        return Err(Error::Fit {
            path: options.bvh.clone(),
            problem: Mismatch::new("a motion of at least one frame", "no frames after MOTION"),
        });
    }
    let body_name = options.scan.file_stem().map_or("body".into(), |s| s.to_string_lossy().into_owned());
    // The garments are read beside the scan, whose reader leaves a thread idle part of the
    // time; the scan's error comes first.
    let read = if options.garments.is_empty() { "read scan" } else { "read scan and garments" };
    let (mesh, garments) = stages.run(read, || {
        rayon::join(|| crate::body::read::read(&options.scan), || dress::read(&options.garments, &[body_name.as_str()]))
    });
    let (mesh, garments) = (mesh?, garments?);
    refuse_overwriting_an_input(options)?;
    let (mut body, survey) = stages.run("measure", || survey_mesh(&mesh, &options.scan, options.given))?;
    let fit = stages.run("coincide", || coincide(options, &bvh, &body.skeleton))?;
    let scene: Vec<Vec3> = std::mem::take(&mut body.scene);
    let weights = stages.run("weight", || {
        let skin_body = skin::Body {
            positions: &scene,
            weld: &body.weld,
            triangles: &mesh.triangles,
            parts: &body.parts,
            stature_m: body.stature_m,
        };
        skin::compute(options.weights, &bvh, &fit, &skin_body)
    });
    let floor_y = body.skeleton.lowest_y();
    let soles = motion::feet::soles(&bvh, &fit, &scene, &weights.influences);
    let shapes = || leg_shapes(&bvh, &fit, &body, &scene, &garments);
    let (edited, feet_report, legs_report) = edit_motion(options, &mut stages, &bvh, &fit, floor_y, &soles, shapes)?;
    let moving = edited.as_ref().unwrap_or(&bvh);
    let expected = Expected::anchored(moving, &bvh, &fit, floor_y);
    let full = stages.run("bake", || crate::bake::bake(moving, &fit));
    let mut warnings: Vec<String> = bvh.warnings.iter().map(|w| format!("{}: {w}", options.bvh.display())).collect();
    warnings.extend(survey.warnings.iter().map(|w| format!("{}: {w}", options.scan.display())));
    let texture = export::mesh::texture(&mesh, &options.scan, &mut warnings);
    // The body's own piece: the closed surface garments take their weights from and are
    // kept outside of, and the joints are tested against. `None` when it is the whole scan,
    // which is then the check's own copy of the triangles.
    let in_body = |t: &&[u32; 3]| t.iter().all(|&v| body.parts[v as usize].is_some());
    let body_surface: Option<Vec<[u32; 3]>> =
        (!mesh.triangles.iter().all(|t| in_body(&t))).then(|| mesh.triangles.iter().filter(in_body).copied().collect());
    // The body's mesh is prepared beside the garments' dressing, which leaves a thread idle
    // part of the time.
    let (((garment_meshes, mut garment_reports), dress_warnings), body_mesh) = stages.run("prepare meshes", || {
        rayon::join(
            || {
                let triangles = body_surface.as_deref().unwrap_or(&mesh.triangles);
                let surface =
                    skin::garment::BodySurface { positions: &scene, triangles, influences: &weights.influences };
                let poses = if garments.is_empty() { Vec::new() } else { expected.skinning_at(DRESS_POSES) };
                let mut warnings = Vec::new();
                let dressed = dress::dress(&garments, &body.frame, &surface, body.stature_m, &poses, &mut warnings);
                (dressed, warnings)
            },
            || export::mesh::prepare(body_name, &mesh, &body.frame, &scene, &weights.influences, texture),
        )
    });
    warnings.extend(dress_warnings);
    let meshes: Vec<_> = std::iter::once(body_mesh).chain(garment_meshes).collect();
    let joints = export::joint_nodes(&bvh, &fit);
    let (clip, mut motion_report) = reduce_keys(options, &mut stages, full, &joints, &meshes, &bvh);
    motion_report.feet = feet_report;
    motion_report.legs = legs_report;
    let asset = Asset {
        meshes,
        joints,
        clip,
        clip_name: options.bvh.file_stem().map_or("motion".into(), |s| s.to_string_lossy().into_owned()),
    };
    let weight_report = weights.report(&bvh);
    // Only the asset is needed from here on; free the rest before writing and checking.
    drop((mesh, scene, weights, garments));
    stages.run("write", || export::write(&asset, &options.out, Format::for_path(&options.out)))?;
    *wrote = true;
    let (meshes, clip) = for_the_check(asset);
    let check = stages.run("check", || {
        let written = expect::Written { meshes: &meshes, body_surface: body_surface.as_deref() };
        expect::compare(&options.out, &expected, written, &check_plan(options, &clip.times_secs))
    })?;
    if let Some(r) = &mut motion_report.reduction {
        r.checked_mm = Some(check.max_difference_mm);
    }
    warnings.extend(check.outside.warning().map(|w| format!("{}: {w}", options.out.display())));
    garment_reports.iter_mut().for_each(|g| g.inside = check.inside_of(&g.name));
    let mapping = fit.mapping.roles.iter().map(|(r, j)| (r.body_joint(), bvh.joint(*j).name.clone())).collect();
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
            weights: weight_report,
            garments: garment_reports,
            motion: motion_report,
            check,
        },
    })
}

/// Points of a mesh, at most, that shape the legs kept apart.
const LEG_SHAPE_POINTS: usize = 100_000;

/// The body's own vertices and its garments', scene space: what shapes the legs that
/// `--legs apart` keeps apart. `None` when the motion's legs cannot be turned.
fn leg_shapes(
    bvh: &crate::bvh::Bvh,
    fit: &fit::Fit,
    body: &crate::scan::Body,
    scene: &[Vec3],
    garments: &[dress::Garment],
) -> Option<motion::apart::LimbShapes> {
    // At most about [`LEG_SHAPE_POINTS`] of each mesh, evenly taken: a fine scan's spacing is
    // well below what the shapes need.
    let step = |n: usize| n.div_ceil(LEG_SHAPE_POINTS).max(1);
    let own: Vec<Vec3> = scene
        .iter()
        .zip(&body.parts)
        .step_by(step(scene.len()))
        .filter(|(_, part)| part.is_some())
        .map(|(p, _)| *p)
        .collect();
    let worn: Vec<Vec<Vec3>> = garments
        .iter()
        .map(|g| {
            let positions = &g.mesh.positions;
            positions.iter().step_by(step(positions.len())).map(|p| body.frame.scene_from_file(*p)).collect()
        })
        .collect();
    let points: Vec<&[Vec3]> = std::iter::once(own.as_slice()).chain(worn.iter().map(Vec::as_slice)).collect();
    motion::apart::LimbShapes::measure(bvh, fit, &points)
}

/// The motion as the options edit it before the bake: resampled (`--fps`), its legs kept
/// apart (`--legs apart`, shaped by `shapes`), then its feet locked (`--feet lock`); `None` when
/// none of them changes it. Also the feet's report (contacts and sliding as the motion plays,
/// and after the lock) and the legs'.
#[allow(clippy::too_many_arguments)]
fn edit_motion(
    options: &Options,
    stages: &mut Stages<'_>,
    bvh: &crate::bvh::Bvh,
    fit: &fit::Fit,
    floor_y: f32,
    soles: &[motion::feet::Sole; 2],
    shapes: impl FnOnce() -> Option<motion::apart::LimbShapes>,
) -> Result<(Option<crate::bvh::Bvh>, Option<motion::feet::FeetReport>, Option<motion::apart::LegsReport>)> {
    let resampled = match options.fps {
        Some(fps) => Some(
            stages
                .run("resample", || motion::resample::resample(bvh, fps))
                .map_err(|problem| Error::Usage { path: None, problem })?,
        ),
        None => None,
    };
    let moving = resampled.as_ref().unwrap_or(bvh);
    let (apart, legs_report) = match options.legs {
        Legs::Apart => stages.run("keep legs apart", || {
            // No two legs whose joints turn: nothing to keep apart.
            let Some(shapes) = shapes() else { return (None, None) };
            let as_read = Expected::anchored(moving, bvh, fit, floor_y);
            let (apart, report) = motion::apart::apart(&as_read, moving, fit, &shapes);
            (apart, Some(report))
        }),
        Legs::Free => (None, None),
    };
    let moving = apart.as_ref().unwrap_or(moving);
    let as_played = Expected::anchored(moving, bvh, fit, floor_y);
    let locked = match options.feet {
        Feet::Lock => Some(
            stages
                .run("lock feet", || motion::feet::lock(&as_played, moving, fit, soles))
                .map_err(|problem| Error::Fit { path: options.bvh.clone(), problem })?,
        ),
        Feet::Free => None,
    };
    let after = locked.as_ref().map(|l| as_played.with_motion(l));
    let report = stages.run("measure feet", || motion::feet::report(&as_played, after.as_ref(), moving, fit, soles));
    drop(after);
    Ok((locked.or(apart).or(resampled), report, legs_report))
}

/// The baked clip with its keys reduced (`--max-error-mm`) or as baked, and the motion's
/// report.
fn reduce_keys(
    options: &Options,
    stages: &mut Stages<'_>,
    full: crate::bake::Clip,
    joints: &[export::JointNode],
    meshes: &[export::SkinnedMesh],
    read: &crate::bvh::Bvh,
) -> (crate::bake::Clip, MotionReport) {
    let names: Vec<String> = joints.iter().map(|j| j.name.clone()).collect();
    match options.max_error_mm {
        Some(mm) => {
            let bound = (mm * 1e-3 - REDUCTION_MARGIN_M).max(0.0);
            let (clip, reduction) = stages.run("reduce keys", || motion::reduce::reduce(&full, joints, meshes, bound));
            let mut report = MotionReport::new(read, options.fps, &full, &clip, &names);
            report.reduction = Some(reduction);
            (clip, report)
        }
        None => {
            let report = MotionReport::new(read, options.fps, &full, &full, &names);
            (full, report)
        }
    }
}

/// The check's frames and tolerance: the frames `--check-frames` names, and with reduced keys
/// every frame time compared at the reduction's bound (that is its promise).
fn check_plan<'a>(options: &Options, times_secs: &'a [f32]) -> expect::Plan<'a> {
    let n = times_secs.len();
    let measured = options.check_frames.frames(n);
    let (compared, tolerance_m) = match options.max_error_mm {
        Some(mm) => (CheckFrames::All.frames(n), mm * 1e-3),
        None => (measured.clone(), TOLERANCE_M),
    };
    expect::Plan { times_secs, compared, measured, tolerance_m }
}

impl Conversion {
    /// One line: what was written, the body found, the check's figures and the body's strain.
    pub fn summary(&self) -> String {
        let (s, c) = (&self.report.survey, &self.report.check);
        let strain = c.strain.first().map(|(_, r)| format!("; {}", r.summary())).unwrap_or_default();
        let garments: String = self
            .report
            .garments
            .iter()
            .map(|g| {
                let inside = g.inside.map_or(String::new(), |i| {
                    format!(
                        ", {:.1}% inside the body at rest and {:.1}% at worst ({:.2} s; {:.1}% beyond the skin under it)",
                        100.0 * i.rest,
                        100.0 * i.worst,
                        i.worst_time_secs,
                        100.0 * i.beyond_skin_worst
                    )
                });
                let strain = c
                    .strain
                    .iter()
                    .find(|(n, _)| *n == g.name)
                    .map_or(String::new(), |(_, s)| format!(", strain p99 {:.3}, p99.9 {:.3}", s.p99, s.p999));
                format!("; garment {}: {} vertices{inside}{strain}", g.name, g.vertices)
            })
            .collect();
        format!(
            "{}: {} vertices, {} joints, {:.2} s; body {:.3} m, {:?}-pose; check: {} frames, largest difference {:.4} mm (tolerance {:.1} mm), bind pose {:.4} mm{strain}{garments}",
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

/// The BVH's joints mapped onto roles and its skeleton coincided with the body's.
fn coincide(options: &Options, bvh: &crate::bvh::Bvh, body: &crate::body::joint::Skeleton) -> Result<fit::Fit> {
    let fit_error = |problem: Mismatch| Error::Fit { path: options.bvh.clone(), problem };
    let mapping = fit::map::map(bvh, &options.map).map_err(fit_error)?;
    fit::fit(bvh, mapping, body).map_err(fit_error)
}

/// An output that names an input is refused before anything is written.
fn refuse_overwriting_an_input(options: &Options) -> Result<()> {
    let inputs = [&options.scan, &options.bvh].into_iter().chain(&options.garments);
    if inputs.into_iter().any(|input| same_file(&options.out, input)) {
        return Err(Error::Usage {
            path: Some(options.out.clone()),
            problem: Mismatch::new("an output apart from the inputs", "the output would overwrite an input"),
        });
    }
    Ok(())
}

/// What the check needs of the written asset: the meshes' positions and influences, and the
/// clip's times; the rest is freed before it reads the file.
fn for_the_check(asset: Asset) -> (Vec<export::SkinnedMesh>, crate::bake::Clip) {
    let Asset { mut meshes, clip, .. } = asset;
    for m in &mut meshes {
        (m.normals, m.uvs, m.triangles, m.texture) = (Vec::new(), Vec::new(), Vec::new(), None);
    }
    (meshes, clip)
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}
