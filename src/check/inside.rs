//! Which points lie inside a closed surface: the parity of a ray's crossings along z, cast
//! both forward and back through a grid of columns over the surface's triangles. A point
//! counts as inside only when both rays say so, so a hole in the surface in front of or
//! behind a point does not make it inside. The rays run front to back because a standing
//! body is shallow that way: a column along y would hold every wall triangle of a leg from
//! hip to ankle.

use glam::{Vec2, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::bins::Bins;

/// A small offset of every ray off the grid's axes, so that a ray through a vertex or along
/// an edge of a regular mesh does not count one crossing twice.
const RAY_OFFSET: Vec2 = Vec2::new(1.234_567e-6, 2.345_678e-6);

/// A closed surface's triangles binned into vertical columns.
pub struct Enclosure<'a> {
    positions: &'a [Vec3],
    triangles: &'a [[u32; 3]],
    origin: Vec2,
    cell: f32,
    dims: [usize; 2],
    columns: Bins,
}

impl<'a> Enclosure<'a> {
    /// Bins `triangles` (indices into `positions`) by their footprint on the x-y plane.
    pub fn new(positions: &'a [Vec3], triangles: &'a [[u32; 3]]) -> Self {
        let xy = |v: u32| Vec2::new(positions[v as usize].x, positions[v as usize].y);
        let (lo, hi) = triangles
            .iter()
            .flatten()
            .fold((Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)), |(lo, hi), &v| {
                (lo.min(xy(v)), hi.max(xy(v)))
            });
        let (lo, hi) = if lo.x <= hi.x { (lo, hi) } else { (Vec2::ZERO, Vec2::ZERO) };
        let extent = (hi - lo).max(Vec2::splat(1e-6));
        // About a hundred triangles per column's worth of floor at most, and 2^22 columns.
        let cell = (extent.x * extent.y / (triangles.len().max(1) as f32 / 8.0))
            .sqrt()
            .max((extent.x * extent.y / (1 << 22) as f32).sqrt());
        let cell = cell.max(1e-6);
        let dims = [(extent.x / cell) as usize + 1, (extent.y / cell) as usize + 1];
        let coords = |p: Vec2| {
            let q = (p - lo) / cell;
            [(q.x.max(0.0) as usize).min(dims[0] - 1), (q.y.max(0.0) as usize).min(dims[1] - 1)]
        };
        let ranges: Vec<([usize; 2], [usize; 2])> = triangles
            .par_iter()
            .map(|t| {
                let [a, b, c] = t.map(xy);
                (coords(a.min(b).min(c)), coords(a.max(b).max(c)))
            })
            .collect();
        let columns = Bins::new(dims[0] * dims[1], |f| {
            for (t, (l, h)) in ranges.iter().enumerate() {
                for z in l[1]..=h[1] {
                    for x in l[0]..=h[0] {
                        f(t as u32, z * dims[0] + x);
                    }
                }
            }
        });
        Enclosure { positions, triangles, origin: lo, cell, dims, columns }
    }

    /// Whether `p` is inside: an odd number of crossings both in front of it and behind it.
    pub fn contains(&self, p: Vec3) -> bool {
        let q = Vec2::new(p.x, p.y) + RAY_OFFSET;
        let c = (q - self.origin) / self.cell;
        if c.x < 0.0 || c.y < 0.0 || c.x >= self.dims[0] as f32 || c.y >= self.dims[1] as f32 {
            return false;
        }
        let i = c.y as usize * self.dims[0] + c.x as usize;
        let (mut above, mut below) = (0u32, 0u32);
        for &t in self.columns.cell(i) {
            let [a, b, c] = self.triangles[t as usize].map(|v| self.positions[v as usize]);
            if let Some(z) = crossing(q, a, b, c) {
                if z > p.z {
                    above += 1;
                } else {
                    below += 1;
                }
            }
        }
        above % 2 == 1 && below % 2 == 1
    }

    /// The share of `points` inside.
    pub fn share_inside(&self, points: &[Vec3]) -> f32 {
        let inside = points.par_iter().filter(|p| self.contains(**p)).count();
        inside as f32 / points.len().max(1) as f32
    }
}

/// Whether each of a few `points` is inside the closed surface of `triangles` (counter-
/// clockwise from outside), by the rule of [`Enclosure::contains`] or, where the surface
/// overlaps itself, by the winding number; in one pass over the triangles and no grid: for
/// the skeleton's joints at a frame, where building a grid over a large scan costs far more
/// than the handful of rays.
pub fn points_inside(positions: &[Vec3], triangles: &[[u32; 3]], points: &[Vec3]) -> Vec<bool> {
    // The rays sorted along x, so each triangle meets only those over its footprint.
    let mut order: Vec<usize> = (0..points.len()).collect();
    let ray = |i: usize| Vec2::new(points[i].x, points[i].y) + RAY_OFFSET;
    order.sort_by(|&a, &b| ray(a).x.total_cmp(&ray(b).x));
    let xs: Vec<f32> = order.iter().map(|&i| ray(i).x).collect();
    let counts = triangles
        .par_chunks(4096)
        .map(|chunk| {
            let mut counts = vec![Crossings::default(); points.len()];
            for t in chunk {
                let [a, b, c] = t.map(|v| positions[v as usize]);
                let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
                let first = xs.partition_point(|x| *x < lo.x);
                for (k, &i) in order.iter().enumerate().skip(first) {
                    if xs[k] > hi.x {
                        break;
                    }
                    let q = ray(i);
                    if q.y < lo.y || q.y > hi.y {
                        continue;
                    }
                    if let Some(z) = crossing(q, a, b, c) {
                        // Facing +z (counter-clockwise seen from above): the surface is left
                        // going up the ray.
                        let facing = (b - a).cross(c - a).z.signum() as i32;
                        counts[i].add(z > points[i].z, facing);
                    }
                }
            }
            counts
        })
        .reduce(
            || vec![Crossings::default(); points.len()],
            |mut x, y| {
                for (a, b) in x.iter_mut().zip(y) {
                    a.merge(b);
                }
                x
            },
        );
    counts.iter().map(Crossings::inside).collect()
}

/// The crossings of the two rays from a point, along +z and along -z.
#[derive(Debug, Clone, Copy, Default)]
struct Crossings {
    above: u32,
    below: u32,
    /// The winding numbers: crossings of triangles facing along the ray less those facing
    /// against it.
    winding_above: i32,
    winding_below: i32,
}

impl Crossings {
    fn add(&mut self, above: bool, facing: i32) {
        if above {
            (self.above, self.winding_above) = (self.above + 1, self.winding_above + facing);
        } else {
            (self.below, self.winding_below) = (self.below + 1, self.winding_below - facing);
        }
    }

    fn merge(&mut self, other: Crossings) {
        self.above += other.above;
        self.below += other.below;
        self.winding_above += other.winding_above;
        self.winding_below += other.winding_below;
    }

    /// Inside by parity both ways (as [`Enclosure::contains`]), or, where a posed body
    /// overlaps itself (two shells over the point make the parity even), by a winding number
    /// of at least one both ways.
    fn inside(&self) -> bool {
        (self.above % 2 == 1 && self.below % 2 == 1) || (self.winding_above >= 1 && self.winding_below >= 1)
    }
}

/// Where the line along z through `q` (x, y) crosses triangle `abc` (its z there), if it does.
fn crossing(q: Vec2, a: Vec3, b: Vec3, c: Vec3) -> Option<f32> {
    let (a2, b2, c2) = (Vec2::new(a.x, a.y), Vec2::new(b.x, b.y), Vec2::new(c.x, c.y));
    let area = (b2 - a2).perp_dot(c2 - a2);
    if area == 0.0 {
        return None;
    }
    let u = (b2 - q).perp_dot(c2 - q) / area;
    let v = (c2 - q).perp_dot(a2 - q) / area;
    let w = 1.0 - u - v;
    (u >= 0.0 && v >= 0.0 && w >= 0.0).then_some(u * a.z + v * b.z + w * c.z)
}

/// How much of a garment lies inside the body, at rest and over the checked frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InsideReport {
    /// Share of the garment's vertices inside the body at rest, 0 to 1.
    pub rest: f32,
    /// The largest share inside at a checked frame.
    pub worst: f32,
    /// The frame time of the largest share, seconds.
    pub worst_time_secs: f32,
}

impl InsideReport {
    /// The worst increase over the rest pose, percentage points.
    pub fn increase_points(&self) -> f32 {
        100.0 * (self.worst - self.rest).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed cube of twelve triangles, 0 to 1 on each axis.
    fn cube() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p: Vec<Vec3> = (0..8).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32)).collect();
        let quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]];
        let t = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        (p, t)
    }

    #[test]
    fn the_batch_test_agrees_with_the_grid() {
        let (positions, triangles) = cube();
        let enclosure = Enclosure::new(&positions, &triangles);
        let points: Vec<Vec3> =
            (0..50).map(|i| Vec3::new(0.05 * i as f32 - 0.3, 0.5 - 0.013 * i as f32, 0.02 * i as f32 - 0.4)).collect();
        let batch = points_inside(&positions, &triangles, &points);
        for (p, inside) in points.iter().zip(batch) {
            assert_eq!(inside, enclosure.contains(*p), "{p}");
        }
    }

    #[test]
    fn a_point_inside_two_overlapping_cubes_is_inside() {
        let (p, t) = cube();
        // The cube's faces turned to face outwards, as a mesh's are.
        let t: Vec<[u32; 3]> = t.iter().map(|[a, b, c]| [*a, *c, *b]).collect();
        let shifted: Vec<Vec3> = p.iter().map(|v| *v + Vec3::new(0.3, 0.2, 0.4)).collect();
        let positions: Vec<Vec3> = p.iter().chain(&shifted).copied().collect();
        let triangles: Vec<[u32; 3]> = t.iter().copied().chain(t.iter().map(|tri| tri.map(|v| v + 8))).collect();
        // In both cubes: the parity is even both ways, the winding two.
        let inside = points_inside(
            &positions,
            &triangles,
            &[Vec3::new(0.6, 0.6, 0.7), Vec3::new(0.1, 0.1, 0.1), Vec3::splat(2.0)],
        );
        assert_eq!(inside, vec![true, true, false]);
    }

    #[test]
    fn points_in_a_cube_are_inside_and_points_beside_it_are_not() {
        let (p, t) = cube();
        let e = Enclosure::new(&p, &t);
        assert!(e.contains(Vec3::splat(0.5)));
        // Through the cube's vertices and edges, where the rays meet several triangles.
        assert!(e.contains(Vec3::new(0.5, 0.2, 0.5)) && e.contains(Vec3::new(0.999, 0.5, 0.001)));
        for out in [Vec3::new(0.5, 0.5, 1.5), Vec3::new(0.5, 0.5, -0.5), Vec3::new(1.5, 0.5, 0.5)] {
            assert!(!e.contains(out), "{out}");
        }
        assert_eq!(e.share_inside(&[Vec3::splat(0.5), Vec3::splat(2.0)]), 0.5);
    }

    #[test]
    fn a_hole_above_a_point_does_not_make_it_inside() {
        let (p, mut t) = cube();
        // Without the front face, the ray forward crosses nothing.
        t.retain(|tri| !tri.iter().all(|&v| p[v as usize].z == 1.0));
        assert!(!Enclosure::new(&p, &t).contains(Vec3::splat(0.5)));
    }
}
