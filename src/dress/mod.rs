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

pub mod clusters;
pub mod lift;
pub mod proxy;

use clusters::{Choice, Clusters};
use proxy::Proxy;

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
    /// Vertices lifted off the skin at rest, out of a fold of the body that no weights keep
    /// them out of (`dress::lift`).
    pub lifted: usize,
    /// The largest share, over the dressing poses, of the matched vertices that pass behind
    /// the skin they were matched to (the tangent plane of that body triangle, posed): how
    /// well the garment follows its own skin, whatever other parts of the body do. For a
    /// garment kept out by clusters (`dress::clusters`), over the clusters' representatives:
    /// their members take their choices.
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
    if garments.is_empty() {
        return (meshes, reports);
    }
    let weigh = |g: &Garment| {
        let scene: Vec<Vec3> = g.mesh.positions.iter().map(|p| frame.scene_from_file(*p)).collect();
        let weights = garment::weigh(body, &scene, &g.mesh.triangles, stature_m);
        (scene, weights)
    };
    // The proxy beside the first garment's weights: neither needs the other, and each
    // leaves a thread idle part of the time.
    let (proxy, first) = rayon::join(|| Proxy::new(body, poses), || weigh(&garments[0]));
    let mut first = Some(first);
    for g in garments {
        let (mut scene, mut weights) = first.take().unwrap_or_else(|| weigh(g));
        if let Some(w) = few_matched(weights.matched_count(), scene.len(), stature_m) {
            warnings.push(format!("{}: {w}", g.path.display()));
        }
        // Smoothed along the garment: unlike the body's voxel field, the transfer jumps where
        // the closest point of the body does (the groin, across a fold), on a fine garment as
        // on a coarse one. A fine one at the scale it is kept out at.
        let weld = g.mesh.welded();
        let clusters = Clusters::new(&scene, &g.mesh.triangles, &weld);
        let reach = Reach::for_stature(stature_m);
        if clusters.cell.is_some() {
            clusters.smooth(&mut weights.influences, &scene, &g.mesh.triangles, reach);
        } else {
            // Every vertex takes part, whatever its edges' length (any edge over a micrometre).
            edges::smooth(&mut weights.influences, &scene, &weld, &g.mesh.triangles, Reach { voxel: 1e-6, ..reach });
        }
        // Those kept out and measured: the clusters' representatives, or every vertex.
        let watched = if clusters.cell.is_some() { clusters.reps.clone() } else { (0..scene.len()).collect() };
        // Keeping out does not change which skin each vertex was matched to.
        let own_skin = OwnSkin::new(&scene, &watched, &weights, body);
        // Every copy of a position as one: its neighbours, and the garment's own normals.
        let welded: Vec<[u32; 3]> =
            g.mesh.triangles.iter().map(|t| t.map(|v| weld.get(v as usize).copied().unwrap_or(v))).collect();
        let neighbours = welded_neighbours(scene.len(), &welded, &weld);
        let (choices, still_inside) =
            keep_outside(&scene, &neighbours, &weights, body, &proxy, &own_skin, poses, &clusters.reps);
        let reweighted = clusters.follow_choices(&choices, &mut weights, body);
        // A garment kept out by clusters is not lifted: finer than a lift is high, it shows
        // each lifted patch as a lump at a bent joint (`dress::lift`).
        let lifted = if clusters.cell.is_some() {
            0
        } else {
            let normals = garment::vertex_normals(&scene, &welded);
            let lifts =
                lift::lift(&scene, &normals, &neighbours, &weights, body, &proxy, poses, &still_inside, stature_m);
            let chosen = clusters.spread(&lifts, scene.len());
            lift::apply(&chosen, &mut scene, &normals, &weld, &neighbours, &welded, &weights, body, &proxy, poses)
        };
        let under_own_skin_worst = under_own_skin(&scene, &watched, &weights, &own_skin, poses);
        let texture = export::mesh::texture(&g.mesh, &g.path, warnings);
        let matched = weights.matched_count();
        reports.push(GarmentReport {
            name: g.name.clone(),
            file: g.path.clone(),
            vertices: scene.len(),
            matched,
            filled: scene.len() - matched,
            reweighted,
            lifted,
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

/// The warning for a garment of which fewer than a tenth of the vertices lie on the body
/// (within [`garment::MATCH_DISTANCE`] of stature, normals agreeing): most likely it is not
/// in the scan's coordinates and units, and its weights are guesses. (A loose garment, a
/// skirt or a cape, has most of its vertices off the body but its waist or shoulders on it.)
fn few_matched(matched: usize, vertices: usize, stature_m: f32) -> Option<String> {
    (10 * matched < vertices).then(|| {
        format!(
            "only {matched} of its {vertices} vertices lie on the body (within {:.1} cm of it, facing alike) and most \
             of its weights are guessed: a garment must be given in the scan's own coordinates and units",
            100.0 * garment::MATCH_DISTANCE * stature_m
        )
    })
}

/// Keeps a garment out of the body as far as its weights can. Every vertex of `sample` (the
/// clusters' representatives, ascending) outside the body at rest that one of `poses`
/// (skinning matrices per joint) pushes inside, or that passes behind the skin it was matched
/// to, tries the weights of the skin under it instead, in order of how far they move it from
/// its own: halfway to the skin's weights at its matched point, those weights, halfway to
/// each corner of the matched triangle, each corner. It keeps the first that, over the poses,
/// leaves its skin at the fewest (`check::under`: inside the body where riding its skin would
/// not be, which its weights decide), then passes behind its own skin at the fewest, then is
/// inside at the fewest (where another part of the body has come over its skin, no weights
/// that follow the skin keep it out, but some fare better than others). The gentler weights
/// come first so that a vertex moves no further from its neighbours than it must: a change
/// between neighbours stretches the edge between them. Inside is tested against `proxy` (the
/// body, or a coarser one for a fine scan); the skin a vertex was matched to and the skin
/// under it are the body's own. Returns the vertices whose weights changed, with the choice
/// each made, and the vertices that are inside at some pose with the weights they keep,
/// with whether they are at each pose.
#[allow(clippy::too_many_arguments)]
fn keep_outside(
    positions: &[Vec3],
    neighbours: &[Vec<u32>],
    weights: &garment::GarmentWeights,
    body: &BodySurface<'_>,
    proxy: &Proxy,
    own_skin: &OwnSkin,
    poses: &[Vec<Mat4>],
    sample: &[usize],
) -> (Vec<(usize, Choice)>, StillInside) {
    let at_rest: Vec<Vec3> = sample.iter().map(|&v| positions[v]).collect();
    let inside_at_rest = points_inside_by_parity(&proxy.positions, &proxy.triangles, &at_rest);
    // First the vertices some pose pushes inside, or behind their skin, with their own weights.
    let watched: Vec<usize> =
        sample.iter().zip(inside_at_rest).filter(|(_, inside)| !inside).map(|(v, _)| *v).collect();
    let mut pushed = vec![false; watched.len()];
    for (skinning, surface) in poses.iter().zip(&proxy.posed) {
        let moved: Vec<(Vec3, bool)> = watched
            .par_iter()
            .map(|&v| {
                let p = weights.influences[v].skin_point(positions[v], skinning);
                (p, own_skin.posed(v, skinning).is_some_and(|skin| skin.behind(p)))
            })
            .collect();
        let points: Vec<Vec3> = moved.iter().map(|m| m.0).collect();
        let inside = points_inside_by_parity(surface, &proxy.triangles, &points);
        for ((pushed, inside), (_, behind)) in pushed.iter_mut().zip(inside).zip(&moved) {
            *pushed |= inside || *behind;
        }
    }
    // Then, for those only, the weights they may take instead (each once), at every pose.
    let options: Vec<(usize, Vec<(Choice, Influences)>)> = watched
        .iter()
        .zip(&pushed)
        .filter(|(_, pushed)| **pushed)
        .map(|(&v, _)| (v, options_of(v, weights, body)))
        .collect();
    if options.is_empty() {
        return (Vec::new(), Vec::new());
    }
    // The skin under those vertices only: no other is asked for.
    let asked: Vec<usize> = options.iter().map(|(v, _)| *v).collect();
    let under = SkinUnder::from_closest(body.positions, body.triangles, positions, &weights.closest, &asked);
    // Per option, the poses it leaves its skin at, passes behind it at, and is inside at.
    // And per pose, whether each option (in order) is inside.
    let mut counts: Vec<Vec<[usize; 3]>> = options.iter().map(|o| vec![[0; 3]; o.1.len()]).collect();
    let inside: Vec<Vec<bool>> = poses
        .iter()
        .zip(&proxy.posed)
        .map(|(skinning, surface)| {
            count_fates(positions, body, proxy, surface, &under, own_skin, skinning, &options, &mut counts)
        })
        .collect();
    // The first of the fewest: the weights as transferred unless another does better, and
    // tears no edge of the vertex's (all chosen against the neighbours' weights as they are).
    let stretch = |v: usize, inf: Influences| {
        edge_stretch(positions, &weights.influences, &neighbours[v], positions[v], inf, poses)
    };
    let chosen: Vec<usize> = options
        .par_iter()
        .zip(&counts)
        .map(|((v, opts), count)| {
            let mut order: Vec<usize> = (0..opts.len()).collect();
            order.sort_by_key(|&k| (count[k], k));
            let mut own = None;
            let mut tears = |k: usize| {
                stretch(*v, opts[k].1) > f32::max(*own.get_or_insert_with(|| stretch(*v, opts[0].1)), TEAR_STRAIN)
            };
            order.into_iter().find(|&k| k == 0 || !tears(k)).unwrap_or(0)
        })
        .collect();
    let (mut changed, mut still_inside, mut at) = (Vec::new(), Vec::new(), 0);
    for (((v, opts), count), &best) in options.iter().zip(&counts).zip(&chosen) {
        if best != 0 {
            changed.push((*v, opts[best].0));
        }
        if count[best][2] > 0 {
            still_inside.push((*v, inside.iter().map(|flags| flags[at + best]).collect()));
        }
        at += opts.len();
    }
    (changed, still_inside)
}

/// The weights vertex `v` may take, its own first, each once: halfway to the skin's weights
/// at its matched point, those weights, halfway to each corner of the matched triangle, each
/// corner.
fn options_of(v: usize, weights: &garment::GarmentWeights, body: &BodySurface<'_>) -> Vec<(Choice, Influences)> {
    let own = weights.influences[v];
    let mut choices = vec![Choice::Own];
    if let Some(closest) = weights.closest[v] {
        let corners = body.triangles[closest.triangle as usize];
        choices.extend([Choice::Skin(0.5), Choice::Skin(1.0)]);
        choices.extend(corners.map(|k| Choice::Vertex(k, 0.5)));
        choices.extend(corners.map(|k| Choice::Vertex(k, 1.0)));
    }
    let mut options: Vec<(Choice, Influences)> = Vec::with_capacity(choices.len());
    for choice in choices {
        let inf = choice.apply(own, weights.closest[v].as_ref(), body);
        // Alike weights fare alike: the first of them stands for them all.
        if !options.iter().any(|(_, o)| *o == inf) {
            options.push((choice, inf));
        }
    }
    options
}

/// The vertices that stay inside the body at some dressing pose, with whether they are at
/// each.
type StillInside = Vec<(usize, Vec<bool>)>;

/// The strain an option may stretch a vertex's edges to (`|ln(l / l0)|`, a factor of 4.5),
/// unless the weights as transferred stretch them further.
const TEAR_STRAIN: f32 = 1.5;

/// The largest strain `|ln(l / l0)|` over `poses` of the edges from a vertex at `at` at rest,
/// with the weights `inf`, to its `neighbours` (at `positions`, with `influences`).
fn edge_stretch(
    positions: &[Vec3],
    influences: &[Influences],
    neighbours: &[u32],
    at: Vec3,
    inf: Influences,
    poses: &[Vec<Mat4>],
) -> f32 {
    let mut worst = 0.0f32;
    for skinning in poses {
        let p = inf.skin_point(at, skinning);
        for &n in neighbours {
            let n = n as usize;
            let l0 = at.distance(positions[n]);
            let l = p.distance(influences[n].skin_point(positions[n], skinning));
            if l0 > 0.0 && l > 0.0 {
                worst = worst.max((l / l0).ln().abs());
            }
        }
    }
    worst
}

/// Each vertex's neighbours along the edges of the `welded` triangles (whose corners are the
/// representatives of `weld`), copies of a position taken as one: every copy has the same
/// neighbours (their representatives), so that copies measure their edges alike.
fn welded_neighbours(count: usize, welded: &[[u32; 3]], weld: &[u32]) -> Vec<Vec<u32>> {
    let rep = |v: usize| weld.get(v).map_or(v, |r| *r as usize);
    let mut neighbours = garment::neighbours(count, welded);
    for v in 0..count {
        if rep(v) != v {
            neighbours[v] = neighbours[rep(v)].clone();
        }
    }
    neighbours
}

/// The body's vertex `k` posed by `skinning`, for the few vertices a test asks for.
fn posed_corner<'a>(body: &'a BodySurface<'a>, skinning: &'a [Mat4]) -> impl Fn(u32) -> Vec3 + Sync + 'a {
    move |k| body.influences[k as usize].skin_point(body.positions[k as usize], skinning)
}

/// The skin each watched garment vertex was matched to, where the vertex lay in front of it
/// at rest: a vertex that passes behind it in motion lets the skin show through. Each skin's
/// corners are gathered once with their influences: posed at every dressing pose, they are
/// read from this short list rather than from the body's million vertices, where each corner
/// is a cache miss (10k watched vertices at 17 poses: 74 ms before).
struct OwnSkin {
    /// Per garment vertex, its place in `skins`; [`NO_SKIN`] if it has none (it was not
    /// watched or not matched, or lay behind its skin at rest).
    slot: Vec<u32>,
    skins: Vec<RestSkin>,
}

/// No skin of its own, in [`OwnSkin::slot`].
const NO_SKIN: u32 = u32::MAX;

/// A matched point at rest, and its triangle's corners with their influences.
struct RestSkin {
    closest: garment::Closest,
    corners: [(Vec3, Influences); 3],
}

/// A garment vertex's own skin at a pose: its matched point and that triangle's corners.
struct PosedSkin {
    closest: garment::Closest,
    corners: [Vec3; 3],
}

impl PosedSkin {
    /// Whether a vertex moved to `p` is behind this skin.
    fn behind(&self, p: Vec3) -> bool {
        side(p, &self.closest, self.corners) < 0.0
    }
}

impl OwnSkin {
    /// The own skins of `watched` (vertices of the garment at `positions`, at rest).
    fn new(
        positions: &[Vec3],
        watched: &[usize],
        weights: &garment::GarmentWeights,
        body: &BodySurface<'_>,
    ) -> OwnSkin {
        let found: Vec<Option<RestSkin>> = watched
            .par_iter()
            .map(|&v| {
                let closest = weights.closest[v].filter(|_| weights.matched[v])?;
                let corners = body.triangles[closest.triangle as usize]
                    .map(|k| (body.positions[k as usize], body.influences[k as usize]));
                (side(positions[v], &closest, corners.map(|c| c.0)) > 0.0).then_some(RestSkin { closest, corners })
            })
            .collect();
        let mut slot = vec![NO_SKIN; positions.len()];
        let mut skins = Vec::new();
        for (&v, skin) in watched.iter().zip(found) {
            if let Some(skin) = skin {
                slot[v] = skins.len() as u32;
                skins.push(skin);
            }
        }
        OwnSkin { slot, skins }
    }

    /// Whether vertex `v` has a skin of its own.
    fn has(&self, v: usize) -> bool {
        self.slot[v] != NO_SKIN
    }

    /// Vertex `v`'s own skin posed by `skinning`; `None` if it has none.
    fn posed(&self, v: usize, skinning: &[Mat4]) -> Option<PosedSkin> {
        let skin = self.skins.get(self.slot[v] as usize)?;
        Some(PosedSkin { closest: skin.closest, corners: skin.corners.map(|(p, inf)| inf.skin_point(p, skinning)) })
    }
}

/// Adds to `counts`, for each vertex of `options` and each of the weights it may take,
/// whether at the pose `skinning` it has left its skin (it lies inside the body while riding
/// its skin would not), has passed behind the skin it was matched to, and lies inside the
/// body (`proxy`, at this pose `surface`): every point and marker in one inside test.
/// Returns the last, option after option.
#[allow(clippy::too_many_arguments)]
fn count_fates(
    positions: &[Vec3],
    body: &BodySurface<'_>,
    proxy: &Proxy,
    surface: &[Vec3],
    under: &SkinUnder,
    own_skin: &OwnSkin,
    skinning: &[Mat4],
    options: &[(usize, Vec<(Choice, Influences)>)],
    counts: &mut [Vec<[usize; 3]>],
) -> Vec<bool> {
    let corner = posed_corner(body, skinning);
    // Where each of a vertex's weights moves it, in order, and whether that is behind its skin.
    let moved: Vec<(Vec3, bool)> = options
        .par_iter()
        .flat_map_iter(|(v, opts)| {
            let skin = own_skin.posed(*v, skinning);
            opts.iter().map(move |(_, inf)| {
                let p = inf.skin_point(positions[*v], skinning);
                (p, skin.as_ref().is_some_and(|s| s.behind(p)))
            })
        })
        .collect();
    // Each vertex's marker, if it has skin under it.
    let markers: Vec<Option<Vec3>> =
        options.par_iter().map(|(v, _)| under.at_with(*v, body.triangles, &corner)).collect();
    let points: Vec<Vec3> = moved.iter().map(|m| m.0).chain(markers.iter().flatten().copied()).collect();
    let mut inside = points_inside_by_parity(surface, &proxy.triangles, &points);
    let (moved_inside, mut markers_inside) = (&inside[..moved.len()], inside[moved.len()..].iter());
    let mut at = 0;
    for (count, marker) in counts.iter_mut().zip(&markers) {
        // Whether another part of the body has come over the vertex's skin.
        let covered = marker.is_some() && markers_inside.next().copied().unwrap_or(false);
        for c in count.iter_mut() {
            let (inside, behind) = (moved_inside[at], moved[at].1);
            for (n, happened) in c.iter_mut().zip([inside && !covered, behind, inside]) {
                *n += usize::from(happened);
            }
            at += 1;
        }
    }
    inside.truncate(moved.len());
    inside
}

/// Which side of the matched body triangle's plane (through the closest point) a garment
/// vertex is on: positive outside.
fn side(p: Vec3, closest: &garment::Closest, corners: [Vec3; 3]) -> f32 {
    let [a, b, c] = corners;
    let on = a * closest.bary.x + b * closest.bary.y + c * closest.bary.z;
    (p - on).dot((b - a).cross(c - a))
}

/// The largest share over `poses` of those of `vertices` matched to a skin (and outside it
/// at rest) that pass behind it.
fn under_own_skin(
    positions: &[Vec3],
    vertices: &[usize],
    weights: &garment::GarmentWeights,
    own_skin: &OwnSkin,
    poses: &[Vec<Mat4>],
) -> f32 {
    let watched: Vec<usize> = vertices.iter().copied().filter(|&v| own_skin.has(v)).collect();
    let mut worst = 0.0f32;
    for skinning in poses {
        let under = watched
            .par_iter()
            .filter(|&&v| {
                let p = weights.influences[v].skin_point(positions[v], skinning);
                own_skin.posed(v, skinning).is_some_and(|skin| skin.behind(p))
            })
            .count();
        worst = worst.max(under as f32 / watched.len().max(1) as f32);
    }
    worst
}
