//! `bvh2gltf measure`: a scan read, its body found among its pieces, oriented, normalised
//! and measured.
//!
//! Takes an OBJ path and what the flags fix; returns a serialisable `Survey` with the
//! joints both in scene space (metres, +Y up, facing +Z, feet on y = 0) and in the file's
//! own coordinates and units.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::body::components::find_components;
use crate::body::joint::{BodyJoint, Skeleton};
use crate::body::measure::{self, Landmarks, Measurements, Part, Pose};
use crate::body::orient::{self, Given, Source};
use crate::body::read::ScanFormat;
use crate::body::BodyMesh;
use crate::error::{Error, Mismatch, Result};
use crate::space::{Frame, SignedAxis, Units};

/// How a piece of the scan is used.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PieceUse {
    /// Vertices in it.
    pub vertices: usize,
    /// Triangles in it.
    pub triangles: usize,
    /// Its OBJ group, when the file has groups.
    pub group: Option<String>,
    /// `"body"` for the measured body, else `"attached"`.
    pub role: &'static str,
    /// The body part it is attached to (the part nearest its centre).
    pub part: Part,
}

/// What `measure` reports. Lengths in metres unless named `_file`.
#[derive(Debug, Clone, Serialize)]
pub struct Survey {
    /// The scan file.
    pub file: PathBuf,
    /// The file's unit: `m`, `dm`, `cm`, `mm` or `in`.
    pub units: Units,
    /// The file's up axis, such as `+y`.
    pub up: SignedAxis,
    /// The file's axis the body faces.
    pub front: SignedAxis,
    /// Whether units, up and front were guessed or given.
    pub sources: Sources,
    /// The arms' pose: `T`, `A` or `arms-down`.
    pub pose: Pose,
    /// Floor to crown.
    pub stature_m: f32,
    /// Landmark heights.
    pub landmarks: Landmarks,
    /// Body measurements.
    pub measurements: Measurements,
    /// Joints in scene space, metres.
    pub joints: BTreeMap<BodyJoint, Vec3>,
    /// The same joints in the file's coordinates and units.
    pub joints_file: BTreeMap<BodyJoint, Vec3>,
    /// Per joint, the landmarks and the rule that placed it.
    pub joint_sources: BTreeMap<BodyJoint, crate::body::measure::JointSource>,
    /// Vertices, triangles and seams of the file.
    pub mesh: MeshSummary,
    /// Every connected piece and how it is used, largest first.
    pub components: Vec<PieceUse>,
    /// Vertices of the body per part.
    pub part_vertices: std::collections::BTreeMap<String, usize>,
    /// Oddities accepted.
    pub warnings: Vec<String>,
}

/// The measured body as the later stages take it: where the file sits in scene space, the
/// skeleton, and each vertex's part.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// The map from the file's coordinates to scene space.
    pub frame: Frame,
    /// The joints, scene space.
    pub skeleton: Skeleton,
    /// Per vertex of the file, its body part (`None` for other pieces).
    pub parts: Vec<Option<Part>>,
    /// Per vertex of the file, its welded representative (the first vertex at its position).
    pub weld: Vec<u32>,
    /// Per vertex of the file, its position in scene space.
    pub scene: Vec<Vec3>,
    /// Floor to crown, metres.
    pub stature_m: f32,
}

/// Sources of the orientation values.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sources {
    /// How the units were decided.
    pub units: Source,
    /// How up was decided.
    pub up: Source,
    /// How front was decided.
    pub front: Source,
}

/// Counts of the file.
#[derive(Debug, Clone, Serialize)]
pub struct MeshSummary {
    /// `v` lines.
    pub vertices: usize,
    /// Triangles after fanning polygons.
    pub triangles: usize,
    /// Whether the file has texture coordinates.
    pub has_uvs: bool,
    /// Whether the file has normals.
    pub has_normals: bool,
    /// Extra vertices a single-index mesh needs for UV and normal seams; the file's vertex
    /// order is kept otherwise.
    pub seam_splits: usize,
    /// `v` lines no face uses.
    pub unreferenced_vertices: usize,
    /// The file's format, found from its content: `obj`, `ply`, `stl` or `gltf`.
    pub format: ScanFormat,
    /// Whether the file has vertex colours.
    pub has_colours: bool,
    /// The `map_Kd` texture, when there is one.
    pub texture: Option<PathBuf>,
}

/// Reads and measures a scan.
///
/// # Errors
/// [`Error::Io`], [`Error::Obj`] or [`Error::Mesh`] for a file that cannot be read, and
/// [`Error::Body`] for a mesh that is not a standing human.
pub fn survey(path: &Path, given: Given) -> Result<(Body, Survey)> {
    let mesh = crate::body::read::read(path)?;
    survey_mesh(&mesh, path, given)
}

/// The warning for units given by a flag that make the body no person 1.0 to 2.2 m tall,
/// with the units that would.
fn given_units_warning(orientation: &orient::Orientation) -> Option<String> {
    let (units, height) = (orientation.units, orientation.height_file_units);
    let fits = Units::for_height(height);
    if orientation.units_source != Source::Given || fits == Some(units) {
        return None;
    }
    let tall = format!("with --units {} the body is {:.3} m tall", units.name(), height * units.metres());
    Some(match fits {
        Some(other) => format!("{tall}; in {} it would be a person 1.0 to 2.2 m tall", other.name()),
        None => format!("{tall}, not a person 1.0 to 2.2 m tall in any of m, dm, cm, mm or in"),
    })
}

/// Measures a mesh already read; `path` names it in errors.
///
/// # Errors
/// As [`survey`].
// Long: orientation, measurement and the report of every piece, in the order `measure`
// prints them.
pub fn survey_mesh(mesh: &BodyMesh, path: &Path, given: Given) -> Result<(Body, Survey)> {
    let body_error = |problem: Mismatch| Error::Body { path: path.into(), problem };
    let comps = find_components(mesh);
    // The body's piece: the whole mesh when it is one piece (most scans), copied out of it
    // only when it is not.
    let one_piece = comps.pieces.len() == 1;
    let body_points: Cow<'_, [Vec3]> = if one_piece && comps.of_vertex.par_iter().all(|c| *c == 0) {
        Cow::Borrowed(&mesh.positions)
    } else {
        mesh.positions.par_iter().zip(&comps.of_vertex).filter(|(_, c)| **c == 0).map(|(p, _)| *p).collect()
    };
    let body_triangles: Cow<'_, [[u32; 3]]> = if one_piece {
        Cow::Borrowed(&mesh.triangles)
    } else {
        mesh.triangles.par_iter().filter(|t| comps.of_vertex[t[0] as usize] == 0).copied().collect()
    };
    let surface = orient::Surface { positions: &mesh.positions, weld: &comps.weld, triangles: &body_triangles };
    let orientation = orient::orient(&surface, &body_points, given).map_err(body_error)?;
    let frame = Frame::new(orientation.up, orientation.front, orientation.units, &body_points);
    let scene: Vec<Vec3> = mesh.positions.par_iter().map(|p| frame.scene_from_file(*p)).collect();
    let measured = measure::measure(&scene, &comps.weld, &body_triangles).map_err(body_error)?;

    // Every other piece goes with the body part nearest its centre.
    let body_vertices: Vec<(Vec3, Part)> = scene
        .iter()
        .zip(&measured.parts)
        .filter_map(|(p, part)| part.map(|q| (*p, q)))
        .step_by((measured.parts.len() / 20_000).max(1))
        .collect();
    let components = comps
        .pieces
        .iter()
        .enumerate()
        .map(|(i, piece)| {
            let centre = frame.scene_from_file((piece.min + piece.max) / 2.0);
            let part = if i == 0 {
                Part::Torso
            } else {
                body_vertices
                    .iter()
                    .min_by(|a, b| a.0.distance_squared(centre).total_cmp(&b.0.distance_squared(centre)))
                    .map_or(Part::Torso, |(_, q)| *q)
            };
            PieceUse {
                vertices: piece.vertex_count,
                triangles: piece.triangle_count,
                group: piece.group.clone(),
                role: if i == 0 { "body" } else { "attached" },
                part,
            }
        })
        .collect();
    let mut counts: std::collections::BTreeMap<Part, usize> = std::collections::BTreeMap::new();
    for part in measured.parts.iter().flatten() {
        *counts.entry(*part).or_insert(0) += 1;
    }
    let part_vertices = counts
        .into_iter()
        .map(|(part, n)| {
            let name = serde_json::to_value(part).ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default();
            (name, n)
        })
        .collect();
    let mut warnings = mesh.warnings.clone();
    let (metres, y_up) = (orientation.units == Units::Metres, orientation.up.to_string() == "+y");
    if mesh.format == ScanFormat::Gltf && !(metres && y_up) {
        warnings.push(format!(
            "glTF is in metres with +Y up, but the body measures as {} with {} up; taken as measured",
            orientation.units.name(),
            orientation.up
        ));
    }
    if let Some(w) = given_units_warning(&orientation) {
        warnings.push(w);
    }
    if comps.pieces.len() > 1 {
        warnings
            .push(format!("{} pieces besides the body were attached to the nearest body part", comps.pieces.len() - 1));
    }
    let survey = Survey {
        file: path.into(),
        units: orientation.units,
        up: orientation.up,
        front: orientation.front,
        sources: Sources {
            units: orientation.units_source,
            up: orientation.up_source,
            front: orientation.front_source,
        },
        pose: measured.pose,
        stature_m: measured.measurements.stature_m,
        landmarks: measured.landmarks,
        measurements: measured.measurements.clone(),
        joints: measured.skeleton.iter().collect(),
        joints_file: measured.skeleton.iter().map(|(j, p)| (j, frame.file_from_scene(p))).collect(),
        joint_sources: measured.joint_sources.clone(),
        mesh: MeshSummary {
            vertices: mesh.positions.len(),
            triangles: mesh.triangles.len(),
            has_uvs: !mesh.triangle_texcoords.is_empty(),
            has_normals: !mesh.triangle_normals.is_empty(),
            seam_splits: mesh.split_vertices,
            unreferenced_vertices: mesh.unreferenced_vertices,
            format: mesh.format,
            has_colours: !mesh.colours.is_empty(),
            texture: mesh.texture.clone(),
        },
        components,
        part_vertices,
        warnings,
    };
    let body = Body {
        frame,
        skeleton: measured.skeleton,
        parts: measured.parts,
        weld: comps.weld,
        scene,
        stature_m: survey.stature_m,
    };
    Ok((body, survey))
}

impl Survey {
    /// A human-readable report.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let src = |s: Source| if s == Source::Given { "given" } else { "guessed" };
        let _ = writeln!(out, "units:     {} ({})", self.units.name(), src(self.sources.units));
        let _ = writeln!(out, "up:        {} ({})", self.up, src(self.sources.up));
        let _ = writeln!(out, "front:     {} ({})", self.front, src(self.sources.front));
        let _ = writeln!(out, "pose:      {:?}", self.pose);
        let m = &self.measurements;
        let _ = writeln!(
            out,
            "mesh:      {} vertices, {} triangles, {} seam splits",
            self.mesh.vertices, self.mesh.triangles, self.mesh.seam_splits
        );
        let _ = writeln!(out, "pieces:    {} (the largest is the body)", self.components.len());
        let _ = writeln!(out, "\nstature        {:.3} m", m.stature_m);
        let _ = writeln!(out, "shoulder width {:.3} m", m.shoulder_width_m);
        let _ = writeln!(out, "chest girth    {:.3} m", m.chest_girth_m);
        let _ = writeln!(out, "waist girth    {:.3} m", m.waist_girth_m);
        let _ = writeln!(out, "hip girth      {:.3} m", m.hip_girth_m);
        let _ = writeln!(out, "inseam         {:.3} m", m.inseam_m);
        let _ = writeln!(out, "arm length     {:.3} m", m.arm_length_m);
        let _ = writeln!(out, "leg length     {:.3} m", m.leg_length_m);
        let _ = writeln!(out, "\n{:<16} {:>26}   {:>30}", "joint", "scene (m)", "file");
        for (joint, p) in &self.joints {
            let f = self.joints_file.get(joint).copied().unwrap_or_default();
            let name = joint.name();
            let _ = writeln!(
                out,
                "{name:<16} {:>8.4} {:>8.4} {:>8.4}   {:>9.4} {:>9.4} {:>9.4}",
                p.x, p.y, p.z, f.x, f.y, f.z
            );
        }
        out
    }
}

/// Writes the skeleton as an OBJ in the scan's coordinates: a small octahedron at each joint
/// and a line per bone, so that a viewer shows it over the scan. Written to a temporary file
/// beside `out` and renamed, so a failure leaves nothing at `out`.
///
/// # Errors
/// [`Error::Io`] when the file cannot be written.
pub fn write_skeleton(body: &Body, out: &Path) -> Result<()> {
    use std::fmt::Write;
    let r = 0.01 * body.stature_m;
    let mut text = String::from("# bvh2gltf skeleton, in the scan file's coordinates and units\n");
    let dirs = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    for (i, (joint, p)) in body.skeleton.iter().enumerate() {
        let _ = writeln!(text, "o {joint}");
        for d in dirs {
            let v = body.frame.file_from_scene(p + d * r);
            let _ = writeln!(text, "v {} {} {}", v.x, v.y, v.z);
        }
        let b = i * 6 + 1;
        for [x, y, z] in [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]] {
            let _ = writeln!(text, "f {} {} {}", b + x, b + y, b + z);
        }
    }
    let centre = BodyJoint::ALL.len() * 6;
    let _ = writeln!(text, "o bones");
    for (joint, p) in body.skeleton.iter() {
        let v = body.frame.file_from_scene(p);
        let _ = writeln!(text, "v {} {} {}  # {joint}", v.x, v.y, v.z);
    }
    for child in BodyJoint::ALL {
        if let Some(parent) = child.parent() {
            let _ = writeln!(text, "l {} {}", centre + parent.index() + 1, centre + child.index() + 1);
        }
    }
    crate::atomic_write(out, text.as_bytes())
}
