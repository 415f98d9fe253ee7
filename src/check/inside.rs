//! Which points lie inside a closed surface: the crossings of a ray along z from each point,
//! cast both forward and back. By parity, a point counts as inside only when both rays say
//! so, so a hole in the surface in front of or behind a point does not make it inside. The
//! rays run front to back because a standing body is shallow that way.
//!
//! The points are binned into a grid of columns over their footprint on the x-y plane and
//! the surface's triangles are passed over once, each meeting the points of the columns it
//! covers: no grid over the surface is built, so testing a garment against a million-vertex
//! body posed at a frame costs one pass over the body's triangles. For a few points (the
//! skeleton's joints), a triangle that spans no point's x or no point's y is skipped before
//! its corners are read.

use glam::{Vec2, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::bins::Bins;

/// A small offset of every ray off the grid's axes, so that a ray through a vertex or along
/// an edge of a regular mesh does not count one crossing twice.
const RAY_OFFSET: Vec2 = Vec2::new(1.234_567e-6, 2.345_678e-6);

/// The crossings of the surface of `triangles` (indices into `positions`, counter-clockwise
/// seen from outside) by the rays from each of `points` along +z and along -z.
pub fn crossings(positions: &[Vec3], triangles: &[[u32; 3]], points: &[Vec3]) -> Vec<Crossings> {
    let rays: Vec<Vec2> = points.par_iter().map(|p| Vec2::new(p.x, p.y) + RAY_OFFSET).collect();
    let Some(grid) = Columns::over(&rays, points) else { return vec![Crossings::default(); points.len()] };
    let slots = few_rays_slots(&rays, positions, triangles.len());
    // A few runs of triangles per thread, each counting into its own crossings, kept in the
    // columns' order: the points a triangle meets lie side by side.
    let run = triangles.len().div_ceil(2 * rayon::current_num_threads()).max(1 << 12);
    let counts = triangles
        .par_chunks(run)
        .map(|chunk| {
            let mut counts = vec![Crossings::default(); points.len()];
            for t in chunk {
                if let Some(slots) = &slots {
                    let [a, b, c] = t.map(|v| slots[v as usize]);
                    if a[0] == b[0] && b[0] == c[0] || a[1] == b[1] && b[1] == c[1] {
                        continue;
                    }
                }
                let [a, b, c] = t.map(|v| positions[v as usize]);
                let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
                let Some((first, last)) = grid.cells(Vec2::new(lo.x, lo.y), Vec2::new(hi.x, hi.y)) else { continue };
                let Some(flat) = Flat::new(a, b, c) else { continue };
                // Facing +z (counter-clockwise seen from above): the surface is left going up
                // the ray.
                let facing = flat.area.signum() as i32;
                for y in first[1]..=last[1] {
                    let row = y * grid.dims[0];
                    let span = grid.bins.span(row + first[0], row + last[0]);
                    for ((q, z), count) in
                        grid.rays[span.clone()].iter().zip(&grid.z[span.clone()]).zip(&mut counts[span])
                    {
                        // The box without branching: it and the triangle's first test are
                        // one branch a point, which a run of points mostly outside
                        // mispredicts less than five.
                        let in_box = (q.x >= lo.x) & (q.x <= hi.x) & (q.y >= lo.y) & (q.y <= hi.y);
                        if let Some(at) = flat.crossing_if(*q, in_box) {
                            count.add(at > *z, facing);
                        }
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
    let mut out = vec![Crossings::default(); points.len()];
    for (&i, c) in grid.bins.items.iter().zip(counts) {
        out[i as usize] = c;
    }
    out
}

/// At most this many rays are few enough for [`few_rays_slots`].
const FEW_RAYS: usize = 64;

/// For a few rays against a large surface (the skeleton's joints against a posed body),
/// per vertex of the surface the number of rays left of it and below it. A triangle whose
/// corners all have the same number either way spans no ray's x or no ray's y, and is
/// skipped after reading six small numbers rather than its corners' positions. `None` when
/// the rays are many: most triangles then span some ray.
fn few_rays_slots(rays: &[Vec2], positions: &[Vec3], triangles: usize) -> Option<Vec<[u16; 2]>> {
    if rays.len() > FEW_RAYS || rays.len() * 64 > triangles {
        return None;
    }
    // Padded to whole runs of eight and counted, not searched: no branches, and the
    // compiler runs eight comparisons at once.
    let padded = |f: fn(&Vec2) -> f32| {
        let mut v: Vec<f32> = rays.iter().map(f).collect();
        v.resize(rays.len().next_multiple_of(8), f32::INFINITY);
        v
    };
    let (xs, ys) = (padded(|r| r.x), padded(|r| r.y));
    let slot = |edges: &[f32], at: f32| {
        let mut below = [0u16; 8];
        for run in edges.chunks_exact(8) {
            for (b, e) in below.iter_mut().zip(run) {
                *b += u16::from(*e < at);
            }
        }
        below.iter().sum::<u16>()
    };
    Some(positions.par_iter().map(|p| [slot(&xs, p.x), slot(&ys, p.y)]).collect())
}

/// Whether each of `points` is inside the closed surface of `triangles` by
/// [`Crossings::inside`]: by parity, or by the winding number where the surface overlaps
/// itself (the skeleton's joints in a posed body).
pub fn points_inside(positions: &[Vec3], triangles: &[[u32; 3]], points: &[Vec3]) -> Vec<bool> {
    crossings(positions, triangles, points).iter().map(Crossings::inside).collect()
}

/// Whether each of `points` is inside by parity alone ([`Crossings::inside_by_parity`]).
pub fn points_inside_by_parity(positions: &[Vec3], triangles: &[[u32; 3]], points: &[Vec3]) -> Vec<bool> {
    crossings(positions, triangles, points).iter().map(Crossings::inside_by_parity).collect()
}

/// Columns over the points' box per point.
const COLUMNS_PER_POINT: f32 = 2.0;

/// The points binned into columns over their footprint, [`COLUMNS_PER_POINT`], and stored
/// column after column (x fastest), so that the points of a run of columns lie side by side.
struct Columns {
    /// The points' box.
    lo: Vec2,
    hi: Vec2,
    /// Columns per unit of length.
    per_cell: Vec2,
    dims: [usize; 2],
    /// The points' numbers, column after column.
    bins: Bins,
    /// The rays' x and y and the points' z, in the same order.
    rays: Vec<Vec2>,
    z: Vec<f32>,
}

impl Columns {
    /// `None` for no points.
    fn over(rays: &[Vec2], points: &[Vec3]) -> Option<Columns> {
        let empty = || (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        let (lo, hi) = rays
            .par_iter()
            .fold(empty, |(lo, hi), r| (lo.min(*r), hi.max(*r)))
            .reduce(empty, |a, b| (a.0.min(b.0), a.1.max(b.1)));
        if !(lo.x <= hi.x && lo.y <= hi.y) {
            return None;
        }
        let extent = (hi - lo).max(Vec2::splat(1e-6));
        // About one point in two columns over the box, and at most 2^22 columns: the points
        // of a garment crowd where it is seen edge-on (the sides of a leg), and so do the
        // body's triangles; a triangle meets the points of a run of columns at once. A pass
        // over a million-triangle body takes as long with eight columns a point, and a
        // coarser body (`dress::proxy`, tested at every dressing pose) less with two: the
        // columns cost less to set up (the bench's 100k trouser vertices against 65k
        // triangles: 4.1 ms a test against 5.8 ms with eight).
        // Columns four times as tall as wide: a triangle costs a run per row it covers.
        let side = (extent.x * extent.y / (rays.len() as f32 * COLUMNS_PER_POINT).max(1.0))
            .sqrt()
            .max((extent.x * extent.y / (1 << 22) as f32).sqrt())
            .max(1e-6);
        let cell = Vec2::new(side / 2.0, side * 2.0);
        let dims = [(extent.x / cell.x) as usize + 1, (extent.y / cell.y) as usize + 1];
        let at = |r: Vec2| {
            let c = ((r - lo) / cell).as_uvec2();
            (c.y as usize).min(dims[1] - 1) * dims[0] + (c.x as usize).min(dims[0] - 1)
        };
        // Each point's column found on all threads, then binned in one pass (twice over).
        let columns: Vec<u32> = rays.par_iter().map(|r| at(*r) as u32).collect();
        let bins =
            Bins::new(dims[0] * dims[1], |f| columns.iter().enumerate().for_each(|(i, &c)| f(i as u32, c as usize)));
        Some(Columns {
            lo,
            hi,
            per_cell: 1.0 / cell,
            dims,
            rays: bins.items.par_iter().map(|&i| rays[i as usize]).collect(),
            z: bins.items.par_iter().map(|&i| points[i as usize].z).collect(),
            bins,
        })
    }

    /// The first and last column (x, y) a footprint from `lo` to `hi` covers; `None` when it
    /// misses the points' box (most triangles, when the points are few).
    fn cells(&self, lo: Vec2, hi: Vec2) -> Option<([usize; 2], [usize; 2])> {
        if hi.x < self.lo.x || hi.y < self.lo.y || lo.x > self.hi.x || lo.y > self.hi.y {
            return None;
        }
        let (a, b) = ((lo - self.lo) * self.per_cell, (hi - self.lo) * self.per_cell);
        let clamp = |v: f32, k: usize| (v as i64).clamp(0, self.dims[k] as i64 - 1) as usize;
        Some(([clamp(a.x, 0), clamp(a.y, 1)], [clamp(b.x, 0), clamp(b.y, 1)]))
    }
}

/// The crossings of the two rays from a point, along +z and along -z.
#[derive(Debug, Clone, Copy, Default)]
pub struct Crossings {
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

    /// Inside by an odd number of crossings both in front of the point and behind it.
    pub fn inside_by_parity(&self) -> bool {
        self.above % 2 == 1 && self.below % 2 == 1
    }

    /// Inside by parity, or, where a posed body overlaps itself (two shells over the point
    /// make the parity even), by a winding number of at least one both ways.
    pub fn inside(&self) -> bool {
        self.inside_by_parity() || (self.winding_above >= 1 && self.winding_below >= 1)
    }
}

/// A triangle seen along z: its corners' x and y, its z, and twice its signed area there.
struct Flat {
    a: Vec2,
    b: Vec2,
    c: Vec2,
    z: Vec3,
    area: f32,
}

impl Flat {
    /// `None` for a triangle edge-on to z.
    fn new(a: Vec3, b: Vec3, c: Vec3) -> Option<Flat> {
        let (a2, b2, c2) = (Vec2::new(a.x, a.y), Vec2::new(b.x, b.y), Vec2::new(c.x, c.y));
        let area = (b2 - a2).perp_dot(c2 - a2);
        (area != 0.0).then_some(Flat { a: a2, b: b2, c: c2, z: Vec3::new(a.z, b.z, c.z), area })
    }

    /// Where the line along z through `q` (x, y) crosses the triangle (its z there), if it
    /// does and `also` holds. Two of the barycentric coordinates are first told non-negative
    /// by their signs against the area's, together with `also`, in one branch, and divided
    /// only then.
    fn crossing_if(&self, q: Vec2, also: bool) -> Option<f32> {
        let (pu, pv) = ((self.b - q).perp_dot(self.c - q), (self.c - q).perp_dot(self.a - q));
        let signs = if self.area > 0.0 { (pu >= 0.0) & (pv >= 0.0) } else { (pu <= 0.0) & (pv <= 0.0) };
        if !(also & signs) {
            return None;
        }
        let (u, v) = (pu / self.area, pv / self.area);
        let w = 1.0 - u - v;
        (u >= 0.0 && v >= 0.0 && w >= 0.0).then_some(u * self.z.x + v * self.z.y + w * self.z.z)
    }
}

/// How much of a garment lies inside the body, at rest and over the checked frames: all of
/// it, and the part that has left the skin under it (`check::under`), which is what the
/// garment's weights decide; the rest lies over skin that another part of the body has come
/// over.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InsideReport {
    /// Share of the garment's vertices inside the body at rest, 0 to 1.
    pub rest: f32,
    /// The largest share inside at a checked frame.
    pub worst: f32,
    /// The frame time of the largest share, seconds.
    pub worst_time_secs: f32,
    /// Share of the vertices inside the body at rest whose skin is not under another part.
    pub beyond_skin_rest: f32,
    /// The largest such share at a checked frame.
    pub beyond_skin_worst: f32,
    /// Its frame time, seconds.
    pub beyond_skin_worst_time_secs: f32,
}

impl InsideReport {
    /// At rest: the shares inside, all and beyond the skin.
    pub fn at_rest(all: f32, beyond_skin: f32) -> InsideReport {
        InsideReport {
            rest: all,
            worst: all,
            worst_time_secs: 0.0,
            beyond_skin_rest: beyond_skin,
            beyond_skin_worst: beyond_skin,
            beyond_skin_worst_time_secs: 0.0,
        }
    }

    /// Keeps the shares at `time` where they are the worst so far.
    pub fn add(&mut self, all: f32, beyond_skin: f32, time: f32) {
        if all > self.worst {
            (self.worst, self.worst_time_secs) = (all, time);
        }
        if beyond_skin > self.beyond_skin_worst {
            (self.beyond_skin_worst, self.beyond_skin_worst_time_secs) = (beyond_skin, time);
        }
    }

    /// The worst increase over the rest pose, percentage points.
    pub fn increase_points(&self) -> f32 {
        100.0 * (self.worst - self.rest).max(0.0)
    }

    /// The worst increase of the share beyond the skin, percentage points.
    pub fn beyond_skin_increase_points(&self) -> f32 {
        100.0 * (self.beyond_skin_worst - self.beyond_skin_rest).max(0.0)
    }
}

/// A sphere of radius 1 about the origin, of `rings` x `around` quads (each two triangles,
/// counter-clockwise seen from outside), each pole a ring of copies of one point, for tests.
#[cfg(test)]
pub(crate) fn unit_sphere(rings: usize, around: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut positions = Vec::new();
    for r in 0..=rings {
        let polar = std::f32::consts::PI * r as f32 / rings as f32;
        for a in 0..around {
            let azimuth = std::f32::consts::TAU * a as f32 / around as f32;
            positions.push(Vec3::new(polar.sin() * azimuth.cos(), polar.cos(), polar.sin() * azimuth.sin()));
        }
    }
    let at = |r: usize, a: usize| (r * around + a % around) as u32;
    let triangles = (0..rings)
        .flat_map(|r| {
            (0..around).flat_map(move |a| {
                [[at(r, a), at(r + 1, a), at(r + 1, a + 1)], [at(r, a), at(r + 1, a + 1), at(r, a + 1)]]
            })
        })
        .collect();
    (positions, triangles)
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

    /// Asserts that `got` counts, for each point, the crossings a pass over every triangle
    /// finds above and below it.
    fn assert_every_crossing_found(positions: &[Vec3], triangles: &[[u32; 3]], points: &[Vec3], got: &[Crossings]) {
        for (p, c) in points.iter().zip(got) {
            let q = Vec2::new(p.x, p.y) + RAY_OFFSET;
            let zs: Vec<f32> = triangles
                .iter()
                .filter_map(|t| {
                    let [a, b, c] = t.map(|v| positions[v as usize]);
                    Flat::new(a, b, c).and_then(|f| f.crossing_if(q, true))
                })
                .collect();
            let above = zs.iter().filter(|z| **z > p.z).count() as u32;
            assert_eq!((c.above, c.below), (above, zs.len() as u32 - above), "{p}");
        }
    }

    #[test]
    fn few_points_against_a_fine_surface_find_every_crossing() {
        // A sphere of 64 x 32 quads and 30 points in and around it: few enough points for
        // the skipping of triangles that span no point's x or y.
        let (positions, triangles) = unit_sphere(32, 64);
        let points: Vec<Vec3> = (0..30)
            .map(|i| Vec3::new(0.071 * i as f32 - 1.1, 0.9 - 0.06 * i as f32, 0.05 * (i % 7) as f32 - 0.15))
            .collect();
        assert!(few_rays_slots(
            &points.iter().map(|p| Vec2::new(p.x, p.y)).collect::<Vec<_>>(),
            &positions,
            triangles.len()
        )
        .is_some());
        let got = crossings(&positions, &triangles, &points);
        assert_every_crossing_found(&positions, &triangles, &points, &got);
        let inside = got.iter().filter(|c| c.inside_by_parity()).count();
        assert!(inside > 5 && inside < 30, "{inside} of 30 inside");
    }

    #[test]
    fn the_columns_find_every_crossing_a_full_pass_finds() {
        let (positions, triangles) = cube();
        // Points in and around the cube, several to a column and some on its faces' lines.
        let points: Vec<Vec3> = (0..400)
            .map(|i| Vec3::new(0.013 * (i % 97) as f32 - 0.2, 0.5 - 0.0037 * i as f32, 0.02 * (i % 70) as f32 - 0.4))
            .chain([Vec3::new(0.5, 0.0, 0.5), Vec3::new(0.0, 0.5, 0.5), Vec3::splat(0.5)])
            .collect();
        let got = crossings(&positions, &triangles, &points);
        assert_every_crossing_found(&positions, &triangles, &points, &got);
        assert!(got.iter().any(Crossings::inside_by_parity) && !got.iter().all(Crossings::inside_by_parity));
        assert!(crossings(&positions, &triangles, &[]).is_empty());
        // A fine sphere and a shell of points just off it, crowded where it is seen edge-on
        // (as a garment is at the sides of a leg): many points to a run of columns.
        let (positions, triangles) = unit_sphere(24, 48);
        let points: Vec<Vec3> = (0..3000)
            .map(|i| {
                let (polar, azimuth) = (0.37 + 0.001 * i as f32, 0.618_034 * i as f32);
                let r = if i % 2 == 0 { 1.01 } else { 0.99 };
                r * Vec3::new(polar.sin() * azimuth.cos(), polar.cos(), polar.sin() * azimuth.sin())
            })
            .collect();
        let got = crossings(&positions, &triangles, &points);
        assert_every_crossing_found(&positions, &triangles, &points, &got);
        let inside = got.iter().filter(|c| c.inside_by_parity()).count();
        assert!((1400..=1600).contains(&inside), "{inside}");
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
        // Through the cube's vertices and edges, where the rays meet several triangles.
        let inside = [Vec3::splat(0.5), Vec3::new(0.5, 0.2, 0.5), Vec3::new(0.999, 0.5, 0.001)];
        let outside = [Vec3::new(0.5, 0.5, 1.5), Vec3::new(0.5, 0.5, -0.5), Vec3::new(1.5, 0.5, 0.5)];
        let points: Vec<Vec3> = inside.iter().chain(&outside).copied().collect();
        assert_eq!(points_inside_by_parity(&p, &t, &points), [true, true, true, false, false, false]);
    }

    #[test]
    fn a_hole_above_a_point_does_not_make_it_inside() {
        let (p, mut t) = cube();
        // Without the front face, the ray forward crosses nothing.
        t.retain(|tri| !tri.iter().all(|&v| p[v as usize].z == 1.0));
        assert_eq!(points_inside_by_parity(&p, &t, &[Vec3::splat(0.5)]), [false]);
    }
}
