//! A coarser body for keeping garments out of a fine one: the body's vertices merged by
//! cells of a grid (vertex clustering, as in Rossignac and Borrel 1993, "Multi-resolution 3D
//! approximations for rendering complex scenes"), each cell's vertices replaced by their
//! mean, and the triangles that keep three distinct corners.
//!
//! Dressing tests every garment vertex against the body posed at each dressing pose, twice;
//! each test poses the body and passes over its triangles, so on a scan of millions of
//! triangles posing and passing would cost more than the rest of the conversion. Merging
//! maps a closed surface onto a closed one: each edge of the merged surface is met by an
//! even number of its triangles (a triangle whose corners merge drops out, and so do the
//! edges it shared), so the parity of a ray's crossings still tells inside from outside, now
//! of a surface that lies within a fraction of a cell of the body's. A cell (about 8 mm on a
//! body scanned to a million vertices) is small beside a garment's distance from the skin
//! (1.4 cm at the median on the bench's trousers).
//! Bodies of up to [`FINE_ABOVE`] triangles are tested as they are. The check always tests
//! the body itself.

use std::sync::atomic::AtomicBool;
use std::sync::atomic::Ordering::Relaxed;

use glam::{Mat4, Vec3};
use rayon::prelude::*;

use crate::skin::garment::BodySurface;
use crate::skin::Influences;

/// Bodies with more triangles than this are merged.
pub const FINE_ABOVE: usize = 1 << 18;

/// About how many cells of the body's surface the merged body keeps.
pub const CELLS: f32 = 32_768.0;

/// The surface the garments are kept out of: the body's, or a merged one, at rest and at
/// each dressing pose.
#[derive(Debug, Clone)]
pub struct Proxy {
    /// Rest positions.
    pub positions: Vec<Vec3>,
    /// Per vertex, the influences that pose it.
    pub influences: Vec<Influences>,
    /// The closed surface.
    pub triangles: Vec<[u32; 3]>,
    /// The positions at each dressing pose, made once for every garment and every test.
    pub posed: Vec<Vec<Vec3>>,
}

impl Proxy {
    /// The body as it is, if it has at most [`FINE_ABOVE`] triangles, else merged by cells
    /// of an edge chosen so that its surface covers about [`CELLS`] of them; posed at each
    /// of `poses` (skinning matrices, one per joint).
    pub fn new(body: &BodySurface<'_>, poses: &[Vec<Mat4>]) -> Proxy {
        let mut proxy = if body.triangles.len() <= FINE_ABOVE {
            Proxy {
                positions: body.positions.to_vec(),
                influences: body.influences.to_vec(),
                triangles: body.triangles.to_vec(),
                posed: Vec::new(),
            }
        } else {
            // Summed in fixed runs, then the runs in order: the same cell on any number of
            // threads (a parallel sum of floats adds in the order the threads split it).
            let runs: Vec<f64> = body
                .triangles
                .par_chunks(1 << 14)
                .map(|run| {
                    run.iter()
                        .map(|t| {
                            let [a, b, c] = t.map(|v| body.positions[v as usize]);
                            f64::from(0.5 * (b - a).cross(c - a).length())
                        })
                        .sum::<f64>()
                })
                .collect();
            let area = runs.iter().sum::<f64>() as f32;
            merged(body, (area / CELLS).sqrt())
        };
        proxy.posed = poses
            .iter()
            .map(|skinning| {
                proxy.positions.par_iter().zip(&proxy.influences).map(|(p, inf)| inf.skin_point(*p, skinning)).collect()
            })
            .collect();
        proxy
    }
}

/// The body merged by cubes of edge `cell`: each cube's vertices (those the triangles use)
/// become one at their mean, posed by the influences of the lowest numbered of them. On all
/// threads: the used vertices sorted by cube, then by number, give each cube's vertices in
/// ascending order and the cubes z, y, x first to last, whatever the threads.
fn merged(body: &BodySurface<'_>, cell: f32) -> Proxy {
    let n = body.positions.len();
    let used: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
    body.triangles.par_iter().flat_map_iter(|t| t.iter()).for_each(|&v| used[v as usize].store(true, Relaxed));
    let used: Vec<bool> = used.into_iter().map(AtomicBool::into_inner).collect();
    let (lo, hi) = body
        .positions
        .par_iter()
        .zip(&used)
        .filter(|(_, u)| **u)
        .map(|(p, _)| (*p, *p))
        .reduce(|| (Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), (a, b)| (lo.min(a), hi.max(b)));
    // The cells of the used vertices' box. At most 2^24 of them, so that a cell's number
    // and a vertex's fit in one key.
    let grid = |cell: f32| ((hi - lo) / cell).max(Vec3::ZERO).as_uvec3().min(glam::UVec3::splat(1 << 24)) + 1;
    let mut cell = cell;
    while grid(cell).as_dvec3().element_product() > f64::from(1 << 24) {
        cell *= 1.25;
    }
    let dims = grid(cell);
    let cell_of = |p: Vec3| {
        let c = ((p - lo) / cell).as_uvec3().min(dims - 1);
        (u64::from(c.z) * u64::from(dims.y) + u64::from(c.y)) * u64::from(dims.x) + u64::from(c.x)
    };
    let mut keys: Vec<u64> =
        (0..n).into_par_iter().filter(|&v| used[v]).map(|v| cell_of(body.positions[v]) << 32 | v as u64).collect();
    keys.par_sort_unstable();
    let vertex = |k: u64| (k & 0xffff_ffff) as usize;
    // Where each cell's run of keys starts.
    let starts: Vec<usize> =
        (0..keys.len()).into_par_iter().filter(|&i| i == 0 || keys[i] >> 32 != keys[i - 1] >> 32).collect();
    let run = |r: usize| starts[r]..starts.get(r + 1).copied().unwrap_or(keys.len());
    let (positions, influences): (Vec<Vec3>, Vec<Influences>) = (0..starts.len())
        .into_par_iter()
        .map(|r| {
            let keys = &keys[run(r)];
            let sum = keys.iter().fold(Vec3::ZERO, |s, &k| s + body.positions[vertex(k)]);
            (sum / keys.len() as f32, body.influences[vertex(keys[0])])
        })
        .unzip();
    let mut merged_as = vec![u32::MAX; n];
    for r in 0..starts.len() {
        for &k in &keys[run(r)] {
            merged_as[vertex(k)] = r as u32;
        }
    }
    let triangles = body
        .triangles
        .par_iter()
        .filter_map(|t| {
            let [a, b, c] = t.map(|v| merged_as[v as usize]);
            (a != b && b != c && c != a).then_some([a, b, c])
        })
        .collect();
    Proxy { positions, influences, triangles, posed: Vec::new() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::inside::unit_sphere;
    use crate::check::points_inside_by_parity;

    #[test]
    fn a_merged_sphere_holds_what_the_sphere_holds() {
        // A fine sphere of radius 1 (200 x 100 quads) merged by cubes of 0.0473 (its poles,
        // where the copies of a vertex lie a rounding apart, off the cubes' faces).
        let (positions, triangles) = unit_sphere(100, 200);
        let influences = vec![Influences::single(0); positions.len()];
        let body = BodySurface { positions: &positions, triangles: &triangles, influences: &influences };
        let proxy = merged(&body, 0.0473);
        assert!(proxy.positions.len() * 3 < positions.len(), "{} of {}", proxy.positions.len(), positions.len());
        // Every edge of the merged surface is met an even number of times: it is closed.
        let mut edges: Vec<(u32, u32)> = proxy
            .triangles
            .iter()
            .flat_map(|t| [0, 1, 2].map(|k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
            .collect();
        edges.sort_unstable();
        assert!(edges.chunk_by(|a, b| a == b).all(|run| run.len() % 2 == 0));
        // Points in shells at 0.9 and 1.1 and along the axes, inside and outside alike.
        let points: Vec<Vec3> = (0..400)
            .map(|i| {
                let d =
                    Vec3::new((i as f32 * 0.37).sin(), (i as f32 * 0.61).cos(), (i as f32 * 0.23).sin()).normalize();
                d * if i % 2 == 0 { 0.9 } else { 1.1 }
            })
            .collect();
        let inside = points_inside_by_parity(&proxy.positions, &proxy.triangles, &points);
        for (k, (p, inside)) in points.iter().zip(inside).enumerate() {
            assert_eq!(inside, k % 2 == 0, "{p}");
        }
        // Cubes far too small for the body's box are made larger: at most 2^24 of them, each
        // vertex its own cube or a pole's copies one.
        let proxy = merged(&body, 1e-9);
        assert!(proxy.positions.len() <= positions.len() && proxy.triangles.len() * 2 > triangles.len());
        // A body small enough is kept as it is.
        let proxy = Proxy::new(&body, &[vec![Mat4::from_translation(Vec3::X)]]);
        assert_eq!(proxy.triangles, triangles);
        assert_eq!(proxy.posed[0][1], positions[1] + Vec3::X);
    }

    #[test]
    fn a_fine_body_merges_alike_on_any_number_of_threads() {
        let (positions, triangles) = unit_sphere(400, 400);
        assert!(triangles.len() > FINE_ABOVE);
        let influences = vec![Influences::single(0); positions.len()];
        let body = BodySurface { positions: &positions, triangles: &triangles, influences: &influences };
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
            pool.install(|| Proxy::new(&body, &[]))
        };
        let (one, three) = (on(1), on(3));
        assert!(one.triangles.len() < triangles.len());
        assert_eq!((one.positions, one.triangles), (three.positions, three.triangles));
    }
}
