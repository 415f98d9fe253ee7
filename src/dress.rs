//! Garments on the body (`--garment`): each read like a scan, in the scan's own coordinates
//! and units, weighted from the body's surface (`skin::garment`) and written as a mesh of
//! its own that shares the body's skin. Garments never change the rig: the skeleton and the
//! body's weights are found from the body alone, before this stage.

use std::path::PathBuf;

use glam::{Mat4, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::body::BodyMesh;
use crate::check::under::SkinUnder;
use crate::check::{points_inside_by_parity, InsideReport};
use crate::error::Result;
use crate::export::{self, SkinnedMesh};
use crate::skin::garment::{self, BodySurface};
use crate::skin::Influences;
use crate::space::Frame;

/// Base colours of untextured garments, in turn: denim, leather, charcoal, maroon (linear
/// RGBA), so that each stands apart from the body and from the others.
const CLOTH: [[f32; 4]; 4] =
    [[0.10, 0.16, 0.33, 1.0], [0.25, 0.12, 0.06, 1.0], [0.08, 0.08, 0.09, 1.0], [0.30, 0.05, 0.06, 1.0]];

/// A garment as read.
#[derive(Debug, Clone)]
pub struct Garment {
    /// Its file.
    pub path: PathBuf,
    /// Its mesh's name: the file's stem, made distinct from the body's and the other
    /// garments'.
    pub name: String,
    /// The mesh, in the file's (the scan's) coordinates.
    pub mesh: BodyMesh,
}

/// What `--report` says of a garment.
#[derive(Debug, Clone, Serialize)]
pub struct GarmentReport {
    /// The mesh's name in the file.
    pub name: String,
    /// The garment's file.
    pub file: PathBuf,
    /// Its vertices (`v` lines).
    pub vertices: usize,
    /// Vertices that took their weights directly from the body's surface.
    pub matched: usize,
    /// Vertices whose weights were filled in over the garment.
    pub filled: usize,
    /// Vertices that took the weights of the skin under them to stay out of the body.
    pub reweighted: usize,
    /// The largest share, over the dressing poses, of the matched vertices that pass behind
    /// the skin they were matched to (the tangent plane of that body triangle, posed): how
    /// well the garment follows its own skin, whatever other parts of the body do.
    pub under_own_skin_worst: f32,
    /// How much of it lies inside the body, at rest and at worst (filled in by the check).
    pub inside: Option<InsideReport>,
}

/// Reads every garment; `taken` are names already used (the body's).
///
/// # Errors
/// As [`crate::body::read::read`], naming the garment's file.
pub fn read(paths: &[PathBuf], taken: &[&str]) -> Result<Vec<Garment>> {
    let mut names: Vec<String> = taken.iter().map(|s| (*s).to_owned()).collect();
    let mut out = Vec::with_capacity(paths.len());
    for path in paths {
        let mesh = crate::body::read::read(path)?;
        let stem = path.file_stem().map_or("garment".into(), |s| s.to_string_lossy().into_owned());
        let name = distinct(&stem, &names);
        names.push(name.clone());
        out.push(Garment { path: path.clone(), name, mesh });
    }
    Ok(out)
}

/// `stem`, or `stem-2`, `stem-3`, ... if it is taken.
fn distinct(stem: &str, taken: &[String]) -> String {
    let mut name = stem.to_owned();
    let mut k = 1;
    while taken.contains(&name) {
        k += 1;
        name = format!("{stem}-{k}");
    }
    name
}

/// Weighs and prepares every garment for the writer. `frame` puts the scan's (and so the
/// garments') coordinates in scene space; `poses` are the skinning matrices of the frames
/// the garments are kept out of the body at; `warnings` gets a line for each texture that
/// cannot be embedded.
pub fn dress(
    garments: &[Garment],
    frame: &Frame,
    body: &BodySurface<'_>,
    stature_m: f32,
    poses: &[Vec<Mat4>],
    warnings: &mut Vec<String>,
) -> (Vec<SkinnedMesh>, Vec<GarmentReport>) {
    let mut meshes = Vec::with_capacity(garments.len());
    let mut reports = Vec::with_capacity(garments.len());
    for g in garments {
        let scene: Vec<Vec3> = g.mesh.positions.iter().map(|p| frame.scene_from_file(*p)).collect();
        let mut weights = garment::weigh(body, &scene, &g.mesh.triangles, stature_m);
        let reweighted = keep_outside(&scene, &mut weights, body, poses);
        let under_own_skin_worst = under_own_skin(&scene, &weights, body, poses);
        let texture = export::mesh::texture(&g.mesh, &g.path, warnings);
        let matched = weights.matched_count();
        reports.push(GarmentReport {
            name: g.name.clone(),
            file: g.path.clone(),
            vertices: scene.len(),
            matched,
            filled: scene.len() - matched,
            reweighted,
            under_own_skin_worst,
            inside: None,
        });
        let mut mesh = export::mesh::prepare(g.name.clone(), &g.mesh, frame, &scene, &weights.influences, texture);
        if mesh.texture.is_none() {
            mesh.base_colour = CLOTH[meshes.len() % CLOTH.len()];
        }
        meshes.push(mesh);
    }
    (meshes, reports)
}

/// The body at one pose, as a closed surface.
fn posed_body(body: &BodySurface<'_>, skinning: &[Mat4]) -> Vec<Vec3> {
    body.positions.par_iter().zip(body.influences).map(|(p, inf)| inf.skin_point(*p, skinning)).collect()
}

/// Keeps a garment out of the body as far as its weights can: every vertex outside the body
/// at rest that one of `poses` (skinning matrices per joint) pushes inside tries the weights
/// of the skin under it instead (each corner of the body triangle it matched, and that
/// triangle's dominant joint alone) and keeps whichever leaves its skin at the fewest poses
/// (`check::under`: inside the body where riding its skin would not be, which its weights
/// decide), then of those whichever is inside at the fewest (where another part of the body
/// has come over its skin, no weights that follow the skin keep it out, but some may fare
/// better than others). Returns how many vertices changed.
pub fn keep_outside(
    positions: &[Vec3],
    weights: &mut garment::GarmentWeights,
    body: &BodySurface<'_>,
    poses: &[Vec<Mat4>],
) -> usize {
    let under = SkinUnder::from_closest(body.positions, body.triangles, positions, &weights.closest);
    let outside_at_rest: Vec<bool> =
        points_inside_by_parity(body.positions, body.triangles, positions).iter().map(|inside| !inside).collect();
    // First the vertices some pose pushes inside with their own weights.
    let watched: Vec<usize> = (0..positions.len()).filter(|&v| outside_at_rest[v]).collect();
    let mut pushed = vec![false; positions.len()];
    for skinning in poses {
        let moved: Vec<Vec3> =
            watched.par_iter().map(|&v| weights.influences[v].skin_point(positions[v], skinning)).collect();
        let inside = points_inside_by_parity(&posed_body(body, skinning), body.triangles, &moved);
        for (&v, inside) in watched.iter().zip(inside) {
            pushed[v] |= inside;
        }
    }
    // Then, for those only, the weights they may take instead, at every pose.
    let options: Vec<(usize, Vec<Influences>)> = (0..positions.len())
        .filter(|&v| pushed[v])
        .map(|v| {
            let mut c = vec![weights.influences[v]];
            if let Some(closest) = weights.closest[v] {
                let corners = body.triangles[closest.triangle as usize];
                c.extend(corners.iter().map(|&k| body.influences[k as usize]));
                c.push(Influences::single(garment::influences_at(body, &closest).joints()[0]));
            }
            (v, c)
        })
        .collect();
    if options.is_empty() {
        return 0;
    }
    // Per option, the poses it leaves its skin at and the poses it is inside at.
    let mut counts: Vec<Vec<(usize, usize)>> = options.iter().map(|o| vec![(0, 0); o.1.len()]).collect();
    for skinning in poses {
        for (count, found) in counts.iter_mut().zip(inside_at(positions, body, &under, skinning, &options)) {
            for (c, (inside, left)) in count.iter_mut().zip(found) {
                *c = (c.0 + usize::from(left), c.1 + usize::from(inside));
            }
        }
    }
    let mut changed = 0;
    for ((v, opts), count) in options.iter().zip(&counts) {
        // The first of the fewest: the weights as transferred unless another does better.
        let best = (0..opts.len()).min_by_key(|&k| (count[k], k)).unwrap_or(0);
        if best != 0 {
            weights.influences[*v] = opts[best];
            changed += 1;
        }
    }
    changed
}

/// For each vertex of `options` and each of the weights it may take, whether at the pose
/// `skinning` it lies inside the body, and whether it does while riding its skin would not
/// (it has left its skin): every point and marker in one inside test.
fn inside_at(
    positions: &[Vec3],
    body: &BodySurface<'_>,
    under: &SkinUnder,
    skinning: &[Mat4],
    options: &[(usize, Vec<Influences>)],
) -> Vec<Vec<(bool, bool)>> {
    let posed = posed_body(body, skinning);
    let moved: Vec<Vec3> = options
        .par_iter()
        .flat_map_iter(|(v, opts)| opts.iter().map(|inf| inf.skin_point(positions[*v], skinning)))
        .collect();
    // Each vertex's marker, if it has skin under it; the markers follow the options.
    let markers: Vec<Option<Vec3>> = options.iter().map(|(v, _)| under.at(*v, &posed, body.triangles)).collect();
    let points: Vec<Vec3> = moved.iter().copied().chain(markers.iter().flatten().copied()).collect();
    let inside = points_inside_by_parity(&posed, body.triangles, &points);
    let (moved_inside, mut markers_inside) = (&inside[..moved.len()], inside[moved.len()..].iter());
    let mut at = 0;
    options
        .iter()
        .zip(&markers)
        .map(|((_, opts), marker)| {
            // Whether another part of the body has come over the vertex's skin.
            let covered = marker.is_some() && markers_inside.next().copied().unwrap_or(false);
            let found = moved_inside[at..at + opts.len()].iter().map(|&i| (i, i && !covered)).collect();
            at += opts.len();
            found
        })
        .collect()
}

/// Which side of the matched body triangle's plane (through the closest point) a garment
/// vertex is on: positive outside.
fn side(p: Vec3, closest: &garment::Closest, corners: [Vec3; 3]) -> f32 {
    let [a, b, c] = corners;
    let on = a * closest.bary.x + b * closest.bary.y + c * closest.bary.z;
    (p - on).dot((b - a).cross(c - a))
}

/// The largest share over `poses` of the matched vertices (outside their skin at rest) that
/// pass behind it.
fn under_own_skin(
    positions: &[Vec3],
    weights: &garment::GarmentWeights,
    body: &BodySurface<'_>,
    poses: &[Vec<Mat4>],
) -> f32 {
    let corners = |c: &garment::Closest, pose: Option<&[Mat4]>| {
        body.triangles[c.triangle as usize].map(|v| {
            let p = body.positions[v as usize];
            pose.map_or(p, |s| body.influences[v as usize].skin_point(p, s))
        })
    };
    let watched: Vec<(usize, garment::Closest)> = (0..positions.len())
        .filter_map(|v| Some((v, weights.closest[v].filter(|_| weights.matched[v])?)))
        .filter(|(v, c)| side(positions[*v], c, corners(c, None)) > 0.0)
        .collect();
    let mut worst = 0.0f32;
    for skinning in poses {
        let under = watched
            .par_iter()
            .filter(|(v, c)| {
                let moved = weights.influences[*v].skin_point(positions[*v], skinning);
                side(moved, c, corners(c, Some(skinning))) < 0.0
            })
            .count();
        worst = worst.max(under as f32 / watched.len().max(1) as f32);
    }
    worst
}
