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
use crate::skin::edges::{self, Reach};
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
    /// Vertices that took weights nearer the skin under them, to stay out of the body and in
    /// front of their own skin.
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
        // A coarse garment samples the body's blend at few points, as a coarse body does.
        let weld = g.mesh.welded();
        edges::smooth(&mut weights.influences, &scene, &weld, &g.mesh.triangles, Reach::for_stature(stature_m));
        // Keeping out does not change which skin each vertex was matched to.
        let own_skin = OwnSkin::new(&scene, &weights, body);
        let reweighted = keep_outside(&scene, &mut weights, body, &own_skin, poses);
        let under_own_skin_worst = under_own_skin(&scene, &weights, &own_skin, poses);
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

/// Keeps a garment out of the body as far as its weights can. Every vertex outside the body at
/// rest that one of `poses` (skinning matrices per joint) pushes inside, or that passes behind
/// the skin it was matched to, tries the weights of the skin under it instead, in order of how
/// far they move it from its own: halfway to the skin's weights at its matched point, those
/// weights, halfway to each corner of the matched triangle, each corner. It keeps the first
/// that, over the poses, leaves its skin at the fewest (`check::under`: inside the body where
/// riding its skin would not be, which its weights decide), then passes behind its own skin
/// at the fewest, then is inside at the fewest (where another part of the body has come over
/// its skin, no weights that follow the skin keep it out, but some fare better than others).
/// The gentler weights come first so that a vertex moves no further from its neighbours than
/// it must: a change between neighbours stretches the edge between them. Returns how many
/// vertices changed.
fn keep_outside(
    positions: &[Vec3],
    weights: &mut garment::GarmentWeights,
    body: &BodySurface<'_>,
    own_skin: &OwnSkin<'_>,
    poses: &[Vec<Mat4>],
) -> usize {
    let under = SkinUnder::from_closest(body.positions, body.triangles, positions, &weights.closest);
    let outside_at_rest: Vec<bool> =
        points_inside_by_parity(body.positions, body.triangles, positions).iter().map(|inside| !inside).collect();
    // First the vertices some pose pushes inside, or behind their skin, with their own weights.
    let watched: Vec<usize> = (0..positions.len()).filter(|&v| outside_at_rest[v]).collect();
    let mut pushed = vec![false; positions.len()];
    for skinning in poses {
        let posed = posed_body(body, skinning);
        let moved: Vec<Vec3> =
            watched.par_iter().map(|&v| weights.influences[v].skin_point(positions[v], skinning)).collect();
        let inside = points_inside_by_parity(&posed, body.triangles, &moved);
        for ((&v, inside), p) in watched.iter().zip(inside).zip(&moved) {
            pushed[v] |= inside || own_skin.behind(v, *p, &posed);
        }
    }
    // Then, for those only, the weights they may take instead, at every pose.
    let options: Vec<(usize, Vec<Influences>)> = (0..positions.len())
        .filter(|&v| pushed[v])
        .map(|v| {
            let own = weights.influences[v];
            let mut c = vec![own];
            if let Some(closest) = weights.closest[v] {
                let halfway = |other: Influences| garment::blend([(own, 0.5), (other, 0.5)]);
                let skin = garment::influences_at(body, &closest);
                let corners = body.triangles[closest.triangle as usize].map(|k| body.influences[k as usize]);
                c.extend([halfway(skin), skin]);
                c.extend(corners.map(halfway));
                c.extend(corners);
            }
            (v, c)
        })
        .collect();
    if options.is_empty() {
        return 0;
    }
    // Per option, the poses it leaves its skin at, passes behind it at, and is inside at.
    let mut counts: Vec<Vec<[usize; 3]>> = options.iter().map(|o| vec![[0; 3]; o.1.len()]).collect();
    for skinning in poses {
        let found = fates_at(positions, body, &under, own_skin, skinning, &options);
        for (count, found) in counts.iter_mut().zip(found) {
            for (c, fate) in count.iter_mut().zip(found) {
                for (n, happened) in c.iter_mut().zip([fate.left, fate.behind, fate.inside]) {
                    *n += usize::from(happened);
                }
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

/// What happens to a garment vertex at a pose with given weights.
#[derive(Debug, Clone, Copy)]
struct Fate {
    /// It lies inside the body.
    inside: bool,
    /// It lies inside the body while riding its skin would not: it has left its skin.
    left: bool,
    /// It has passed behind the skin it was matched to.
    behind: bool,
}

/// The skin each matched garment vertex was matched to, where the vertex lay in front of it
/// at rest: a vertex that passes behind it in motion lets the skin show through.
struct OwnSkin<'a> {
    body: &'a BodySurface<'a>,
    /// Per vertex, its matched point if it lay in front of it at rest.
    front_of: Vec<Option<garment::Closest>>,
}

impl<'a> OwnSkin<'a> {
    fn new(positions: &[Vec3], weights: &garment::GarmentWeights, body: &'a BodySurface<'a>) -> OwnSkin<'a> {
        let corners = |c: &garment::Closest| body.triangles[c.triangle as usize].map(|v| body.positions[v as usize]);
        let front_of = (0..positions.len())
            .map(|v| weights.closest[v].filter(|c| weights.matched[v] && side(positions[v], c, corners(c)) > 0.0))
            .collect();
        OwnSkin { body, front_of }
    }

    /// Whether vertex `v`, moved to `p`, is behind its skin, the body's vertex `k` being at
    /// `corner(k)`.
    fn behind_with(&self, v: usize, p: Vec3, corner: impl Fn(u32) -> Vec3) -> bool {
        self.front_of[v].is_some_and(|c| side(p, &c, self.body.triangles[c.triangle as usize].map(&corner)) < 0.0)
    }

    /// Whether vertex `v`, moved to `p`, is behind its skin on the body posed as `posed`.
    fn behind(&self, v: usize, p: Vec3, posed: &[Vec3]) -> bool {
        self.behind_with(v, p, |k| posed[k as usize])
    }
}

/// For each vertex of `options` and each of the weights it may take, its [`Fate`] at the pose
/// `skinning`: every point and marker in one inside test.
fn fates_at(
    positions: &[Vec3],
    body: &BodySurface<'_>,
    under: &SkinUnder,
    own_skin: &OwnSkin<'_>,
    skinning: &[Mat4],
    options: &[(usize, Vec<Influences>)],
) -> Vec<Vec<Fate>> {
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
        .map(|((v, opts), marker)| {
            // Whether another part of the body has come over the vertex's skin.
            let covered = marker.is_some() && markers_inside.next().copied().unwrap_or(false);
            let found = (at..at + opts.len())
                .map(|k| Fate {
                    inside: moved_inside[k],
                    left: moved_inside[k] && !covered,
                    behind: own_skin.behind(*v, moved[k], &posed),
                })
                .collect();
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
    own_skin: &OwnSkin<'_>,
    poses: &[Vec<Mat4>],
) -> f32 {
    let body = own_skin.body;
    let watched: Vec<usize> = (0..positions.len()).filter(|&v| own_skin.front_of[v].is_some()).collect();
    let mut worst = 0.0f32;
    for skinning in poses {
        let corner = |k: u32| body.influences[k as usize].skin_point(body.positions[k as usize], skinning);
        let under = watched
            .par_iter()
            .filter(|&&v| own_skin.behind_with(v, weights.influences[v].skin_point(positions[v], skinning), corner))
            .count();
        worst = worst.max(under as f32 / watched.len().max(1) as f32);
    }
    worst
}
