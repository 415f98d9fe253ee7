//! Cross-section contours: a mesh cut by a plane, its segments joined into contours.
//!
//! A segment's ends lie on mesh edges; two segments that end on the same (welded) edge belong
//! to the same contour, so contours follow the surface's topology, not mere proximity. Each
//! contour reports its centre as the paper does, the middle of its extent in the plane's two
//! axes (`O = (min + max) / 2`), with its girth (perimeter) for landmarks.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// A plane: points `p` with `(p - origin) · normal = 0`, with two in-plane axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// A point on the plane.
    pub origin: Vec3,
    /// Unit normal.
    pub normal: Vec3,
    /// First in-plane unit axis.
    pub u: Vec3,
    /// Second in-plane unit axis, `normal × u`.
    pub v: Vec3,
}

impl Plane {
    /// The horizontal plane at height `y`, with in-plane axes x and z.
    pub fn horizontal(y: f32) -> Plane {
        Plane { origin: Vec3::new(0.0, y, 0.0), normal: Vec3::Y, u: Vec3::X, v: Vec3::Z }
    }

    /// The plane through `origin` across `normal`, with in-plane axes chosen from it.
    pub fn across(origin: Vec3, normal: Vec3) -> Plane {
        let normal = normal.normalize();
        let u = normal.any_orthonormal_vector();
        Plane { origin, normal, u, v: normal.cross(u) }
    }

    /// In-plane coordinates of a point on the plane.
    pub fn to_2d(&self, p: Vec3) -> Vec2 {
        let d = p - self.origin;
        Vec2::new(d.dot(self.u), d.dot(self.v))
    }

    /// The 3D point of in-plane coordinates.
    pub fn to_3d(&self, q: Vec2) -> Vec3 {
        self.origin + self.u * q.x + self.v * q.y
    }
}

/// One contour of a cross-section.
#[derive(Debug, Clone, PartialEq)]
pub struct Contour {
    /// Smallest in-plane coordinates (x and z for a horizontal plane).
    pub min: Vec2,
    /// Largest in-plane coordinates.
    pub max: Vec2,
    /// Length of the contour, metres.
    pub girth: f32,
}

impl Contour {
    /// The paper's contour centre, `(min + max) / 2`, in-plane.
    pub fn centre(&self) -> Vec2 {
        (self.min + self.max) / 2.0
    }

    /// Width along the plane's first axis (x for a horizontal plane).
    pub fn width(&self) -> f32 {
        self.max.x - self.min.x
    }

    /// True when `x` lies within the contour's extent along the first axis, widened by `tol`.
    pub fn spans(&self, x: f32, tol: f32) -> bool {
        (self.min.x - tol..=self.max.x + tol).contains(&x)
    }
}

/// A cross-section: the contours of one plane, largest girth first.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// The plane.
    pub plane: Plane,
    /// Its contours.
    pub contours: Vec<Contour>,
}

fn edge_key(a: u32, b: u32) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    (u64::from(lo) << 32) | u64::from(hi)
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Cuts the triangles `tris` (indices into `positions`, whose vertices `weld` maps to their
/// welded representative) by a plane.
pub fn section<'a>(
    positions: &[Vec3],
    weld: &[u32],
    tris: impl IntoIterator<Item = &'a [u32; 3]>,
    plane: Plane,
) -> Section {
    let (segments, ends) = cut(positions, weld, tris, &[plane]).pop().unwrap_or_default();
    Section { plane, contours: join(&segments, &ends) }
}

/// Cuts the triangles by several planes, runs of them in parallel. The runs' segments are
/// joined in the triangles' order, so the sections are those of one pass.
pub fn sections(positions: &[Vec3], weld: &[u32], tris: &[[u32; 3]], planes: &[Plane]) -> Vec<Section> {
    let run = (tris.len() / (4 * rayon::current_num_threads().max(1))).max(1 << 14);
    sections_in_runs(positions, weld, tris, planes, run)
}

fn sections_in_runs(positions: &[Vec3], weld: &[u32], tris: &[[u32; 3]], planes: &[Plane], run: usize) -> Vec<Section> {
    let runs: Vec<Vec<Cuts>> = tris.par_chunks(run).map(|r| cut(positions, weld, r, planes)).collect();
    planes
        .iter()
        .enumerate()
        .map(|(k, plane)| {
            let (mut segments, mut ends) = (Vec::new(), Vec::new());
            for r in &runs {
                segments.extend_from_slice(&r[k].0);
                ends.extend_from_slice(&r[k].1);
            }
            Section { plane: *plane, contours: join(&segments, &ends) }
        })
        .collect()
}

/// One plane's cuts: the segments in the plane, and the welded edges each segment's two
/// ends lie on.
type Cuts = (Vec<(Vec2, Vec2)>, Vec<(u64, u64)>);

/// The cuts of the triangles by each plane.
fn cut<'a>(
    positions: &[Vec3],
    weld: &[u32],
    tris: impl IntoIterator<Item = &'a [u32; 3]>,
    planes: &[Plane],
) -> Vec<Cuts> {
    let mut cuts: Vec<Cuts> = vec![Cuts::default(); planes.len()];
    for tri in tris {
        let p = tri.map(|i| positions[i as usize]);
        let w = tri.map(|i| weld[i as usize]);
        for (plane, (segments, ends)) in planes.iter().zip(&mut cuts) {
            let d = p.map(|q| (q - plane.origin).dot(plane.normal));
            let mut hits: [(u64, Vec2); 2] = [(0, Vec2::ZERO); 2];
            let mut n = 0;
            for (a, b) in [(0, 1), (1, 2), (2, 0)] {
                // A vertex exactly on the plane counts as above it, so each edge is cut once.
                if (d[a] >= 0.0) != (d[b] >= 0.0) && n < 2 {
                    let t = d[a] / (d[a] - d[b]);
                    hits[n] = (edge_key(w[a], w[b]), plane.to_2d(p[a].lerp(p[b], t)));
                    n += 1;
                }
            }
            if n == 2 {
                segments.push((hits[0].1, hits[1].1));
                ends.push((hits[0].0, hits[1].0));
            }
        }
    }
    cuts
}

/// Joins segments that share an edge into contours. Sorting the segments' edge keys puts the
/// two ends on one edge side by side, which is cheaper than hashing them.
fn join(segments: &[(Vec2, Vec2)], ends: &[(u64, u64)]) -> Vec<Contour> {
    let mut parent: Vec<usize> = (0..segments.len()).collect();
    let mut keyed: Vec<(u64, usize)> = ends.iter().enumerate().flat_map(|(i, &(a, b))| [(a, i), (b, i)]).collect();
    keyed.sort_unstable();
    for pair in keyed.windows(2) {
        if pair[0].0 == pair[1].0 {
            let (ri, rj) = (find(&mut parent, pair[0].1), find(&mut parent, pair[1].1));
            parent[ri] = rj;
        }
    }
    let mut index_of_root: Vec<usize> = vec![usize::MAX; segments.len()];
    let mut contours: Vec<Contour> = Vec::new();
    for (i, &(a, b)) in segments.iter().enumerate() {
        let root = find(&mut parent, i);
        if index_of_root[root] == usize::MAX {
            index_of_root[root] = contours.len();
            contours.push(Contour { min: a, max: a, girth: 0.0 });
        }
        let c = &mut contours[index_of_root[root]];
        c.min = c.min.min(a).min(b);
        c.max = c.max.max(a).max(b);
        c.girth += a.distance(b);
    }
    contours.sort_by(|a, b| b.girth.total_cmp(&a.girth).then(a.min.x.total_cmp(&b.min.x)));
    contours
}

/// Horizontal sections at each height of `ys` (ascending), in parallel. Each triangle is
/// visited only for the heights it spans, so the cost is linear in the mesh.
pub fn horizontal(positions: &[Vec3], weld: &[u32], triangles: &[[u32; 3]], ys: &[f32]) -> Vec<Section> {
    let (Some(&first), Some(&last)) = (ys.first(), ys.last()) else { return Vec::new() };
    let step = if ys.len() > 1 { (last - first) / (ys.len() - 1) as f32 } else { 1.0 };
    // Each slice's triangles, in order: each half of the triangles bucketed on a thread of
    // its own, then each slice's two lists joined.
    let bucketed = |from_triangle: usize, triangles: &[[u32; 3]]| {
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); ys.len()];
        for (t, tri) in (from_triangle..).zip(triangles) {
            let y = tri.map(|i| positions[i as usize].y);
            let (lo, hi) = (y[0].min(y[1]).min(y[2]), y[0].max(y[1]).max(y[2]));
            let to = ((hi - first) / step).floor();
            if to < 0.0 {
                continue;
            }
            let from = ((lo - first) / step).ceil().max(0.0) as usize;
            for bucket in buckets.iter_mut().take(to as usize + 1).skip(from) {
                bucket.push(t as u32);
            }
        }
        buckets
    };
    let half = triangles.len() / 2;
    let (first_half, second_half) =
        rayon::join(|| bucketed(0, &triangles[..half]), || bucketed(half, &triangles[half..]));
    let buckets: Vec<Vec<u32>> = first_half
        .into_par_iter()
        .zip(second_half)
        .map(|(mut a, b)| {
            a.extend(b);
            a
        })
        .collect();
    ys.par_iter()
        .zip(buckets.par_iter())
        .map(|(&y, bucket)| {
            section(positions, weld, bucket.iter().map(|&t| &triangles[t as usize]), Plane::horizontal(y))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed box from (0,0,0) to (2,1,1), as 12 triangles.
    fn cube() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p: Vec<Vec3> =
            (0..8).map(|i| Vec3::new(2.0 * (i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32)).collect();
        let quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]];
        let tris = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        (p, tris)
    }

    #[test]
    fn a_box_cut_across_is_one_contour_with_its_perimeter() {
        let (p, t) = cube();
        let weld: Vec<u32> = (0..p.len() as u32).collect();
        let s = section(&p, &weld, &t, Plane::horizontal(0.5));
        assert_eq!(s.contours.len(), 1);
        let c = &s.contours[0];
        assert!((c.girth - 6.0).abs() < 1e-5, "{}", c.girth);
        assert_eq!(c.centre(), Vec2::new(1.0, 0.5));
    }

    #[test]
    fn two_boxes_are_two_contours_and_buckets_match_direct_cuts() {
        let (mut p, mut t) = cube();
        let n = p.len() as u32;
        p.extend(p.clone().iter().map(|q| *q + Vec3::new(5.0, 0.0, 0.0)));
        t.extend(t.clone().iter().map(|tri| tri.map(|i| i + n)));
        let weld: Vec<u32> = (0..p.len() as u32).collect();
        let ys = [0.1, 0.3, 0.5, 0.7, 0.9];
        for s in horizontal(&p, &weld, &t, &ys) {
            assert_eq!(s.contours.len(), 2);
            let direct = section(&p, &weld, &t, s.plane);
            assert_eq!(direct, s);
        }
    }

    #[test]
    fn sections_cut_in_runs_match_one_pass() {
        // 300 boxes side by side, 3600 triangles, cut in runs of 16 boxes' worth at most.
        let (box_p, box_t) = cube();
        let (mut p, mut t) = (Vec::new(), Vec::new());
        for k in 0..300u32 {
            let n = p.len() as u32;
            p.extend(box_p.iter().map(|q| *q * Vec3::new(0.3, 1.0 + 0.001 * k as f32, 1.0) + Vec3::X * k as f32));
            t.extend(box_t.iter().map(|tri| tri.map(|i| i + n)));
        }
        let weld: Vec<u32> = (0..p.len() as u32).collect();
        let planes =
            [Plane::horizontal(0.5), Plane::horizontal(0.999), Plane::across(Vec3::new(40.1, 0.5, 0.5), Vec3::X)];
        let cut_in_runs = sections_in_runs(&p, &weld, &t, &planes, 192);
        assert_eq!(cut_in_runs[0].contours.len(), 300);
        assert_eq!(cut_in_runs[2].contours.len(), 1);
        for s in &cut_in_runs {
            assert_eq!(*s, section(&p, &weld, &t, s.plane));
        }
    }
}
