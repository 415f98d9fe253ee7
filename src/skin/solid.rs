//! The body as a solid of voxels, and distances measured inside it.
//!
//! A voxel is inside when the majority of the axis-aligned rays through its column that
//! cross the surface an even number of times say so (parity along x, y and z, a column with
//! an odd count, which a hole or an open boundary makes, casts no vote: the idea of
//! Nooruddin and Turk 2003, "Simplification and Repair of Polygonal Models Using Volumetric
//! Techniques"), and every voxel the surface passes through is solid too, so that a part
//! thinner than a voxel stays joined to the rest. Distances inside the solid are shortest
//! paths over the 26-neighbour voxel graph (Dijkstra), so a path from a bone may not cut
//! through air: an arm lying against the torso is far from the torso's bones.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::atomic::{AtomicBool, Ordering};

use glam::Vec3;
use rayon::prelude::*;

/// Ray offsets inside a voxel column, as a fraction of a voxel: off the centre, so that a
/// ray through a mesh laid out on round coordinates does not run along its edges.
const RAY_OFFSET: [f32; 2] = [0.5137, 0.4729];

/// `x.floor()` without the library call the baseline x86-64 target makes of it, for the
/// voxel loops (exact for |x| < 2^31, which every grid coordinate is).
pub fn floor(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// `x.ceil()`, as [`floor`].
fn ceil(x: f32) -> f32 {
    -floor(-x)
}

/// A regular grid of cubic voxels.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The corner of voxel (0, 0, 0).
    pub origin: Vec3,
    /// Voxel edge, metres.
    pub cell: f32,
    /// Voxels along x, y, z.
    pub dims: [usize; 3],
}

impl Grid {
    /// A grid around `points` with a margin of `margin` voxels (at least two) on every side,
    /// so that no voxel holding a point lies on the grid's boundary, rounding as it may.
    pub fn around(points: &[Vec3], cell: f32, margin: usize) -> Grid {
        let empty = || (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let (lo, hi) = points
            .par_iter()
            .fold(empty, |(lo, hi), p| (lo.min(*p), hi.max(*p)))
            .reduce(empty, |a, b| (a.0.min(b.0), a.1.max(b.1)));
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (Vec3::ZERO, Vec3::ZERO) };
        let margin = margin.max(2);
        let origin = lo - Vec3::splat(cell * margin as f32);
        let n = |a: f32, b: f32| ((b - a) / cell).floor() as usize + 1 + 2 * margin;
        Grid { origin, cell, dims: [n(lo.x, hi.x), n(lo.y, hi.y), n(lo.z, hi.z)] }
    }

    /// Voxels in the grid.
    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    /// Whether the grid has no voxel.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The linear index of voxel `c`.
    pub fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// The voxel holding `p`, if inside the grid.
    pub fn voxel(&self, p: Vec3) -> Option<[usize; 3]> {
        self.voxel_in_units((p - self.origin) / self.cell)
    }

    /// The voxel holding `q`, given in voxel units from the origin, if inside the grid.
    fn voxel_in_units(&self, q: Vec3) -> Option<[usize; 3]> {
        let c = [floor(q.x), floor(q.y), floor(q.z)];
        let ok = (0..3).all(|a| c[a] >= 0.0 && (c[a] as usize) < self.dims[a]);
        ok.then(|| c.map(|x| x as usize))
    }

    /// The centre of voxel `c`.
    pub fn centre(&self, c: [usize; 3]) -> Vec3 {
        self.origin + (Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) + 0.5) * self.cell
    }

    /// The linear indices of the voxels sharing a face with voxel `index`, within the grid.
    pub fn face_neighbours(&self, index: usize) -> impl Iterator<Item = usize> {
        let c = self.coords(index);
        let dims = self.dims;
        let strides = [1, dims[0], dims[0] * dims[1]];
        (0..3).flat_map(move |a| {
            let below = (c[a] > 0).then(|| index - strides[a]);
            let above = (c[a] + 1 < dims[a]).then(|| index + strides[a]);
            below.into_iter().chain(above)
        })
    }

    /// The voxel of linear index `index`.
    pub fn coords(&self, index: usize) -> [usize; 3] {
        let (x, rest) = (index % self.dims[0], index / self.dims[0]);
        [x, rest % self.dims[1], rest / self.dims[1]]
    }
}

/// The solid voxels of a closed (or nearly closed) surface, numbered densely.
#[derive(Debug, Clone)]
pub struct Solid {
    /// The grid.
    pub grid: Grid,
    /// Per grid voxel, its number among the solid ones, or `u32::MAX` outside.
    slot: Vec<u32>,
    /// Per solid voxel, its grid index.
    voxels: Vec<usize>,
}

impl Solid {
    /// Voxelises the triangles `triangles` of `positions` in `grid` (made `around` their
    /// corners).
    pub fn new(grid: Grid, positions: &[Vec3], triangles: &[[u32; 3]]) -> Solid {
        let surface: Vec<AtomicBool> = (0..grid.len()).map(|_| AtomicBool::new(false)).collect();
        let crossings = trace(&grid, positions, triangles, &surface);
        let votes: Vec<(Vec<u8>, Vec<u8>)> =
            crossings.into_par_iter().enumerate().map(|(axis, c)| votes(&grid, axis, c)).collect();
        let solid: Vec<bool> = (0..grid.len())
            .into_par_iter()
            .map(|i| {
                let inside: u8 = votes.iter().map(|v| v.0[i]).sum();
                let voters: u8 = votes.iter().map(|v| v.1[i]).sum();
                (inside > 0 && 2 * inside > voters) || surface[i].load(Ordering::Relaxed)
            })
            .collect();
        drop((votes, surface));
        let voxels: Vec<usize> = (0..grid.len()).filter(|&i| solid[i]).collect();
        let mut slot = vec![u32::MAX; grid.len()];
        for (k, &i) in voxels.iter().enumerate() {
            slot[i] = k as u32;
        }
        Solid { grid, slot, voxels }
    }

    /// Solid voxels.
    pub fn len(&self) -> usize {
        self.voxels.len()
    }

    /// Whether no voxel is solid.
    pub fn is_empty(&self) -> bool {
        self.voxels.is_empty()
    }

    /// The solid voxel number of grid voxel `c`, if solid.
    pub fn slot(&self, c: [usize; 3]) -> Option<usize> {
        let s = *self.slot.get(self.grid.index(c))?;
        (s != u32::MAX).then_some(s as usize)
    }

    /// The centre of solid voxel `s`.
    pub fn centre(&self, s: usize) -> Vec3 {
        self.grid.centre(self.grid.coords(self.voxels[s]))
    }

    /// The grid index of solid voxel `s`.
    pub fn grid_index(&self, s: usize) -> usize {
        self.voxels[s]
    }

    /// Per solid voxel, the solid voxels sharing a face with it, below and above along x, y
    /// and z (`u32::MAX` where there is none).
    pub fn neighbour_table(&self) -> Vec<[u32; 6]> {
        (0..self.len())
            .into_par_iter()
            .map(|s| {
                let mut out = [u32::MAX; 6];
                let c = self.grid.coords(self.voxels[s]);
                let [nx, ny, _] = self.grid.dims;
                let strides = [1, nx, nx * ny];
                for a in 0..3 {
                    if c[a] > 0 {
                        out[2 * a] = self.slot[self.voxels[s] - strides[a]];
                    }
                    if c[a] + 1 < self.grid.dims[a] {
                        out[2 * a + 1] = self.slot[self.voxels[s] + strides[a]];
                    }
                }
                out
            })
            .collect()
    }

    /// Shortest distances inside the solid from the segment `a -> b` to every solid voxel's
    /// centre, up to `limit` (`f32::INFINITY` beyond it and where the solid does not
    /// connect). The voxels the segment passes through start at their centre's distance to
    /// it; a segment that misses the solid starts from the solid voxel nearest to it.
    pub fn distances_from_segment(&self, a: Vec3, b: Vec3, limit: f32) -> Vec<f32> {
        let mut dist = vec![f32::INFINITY; self.len()];
        let mut heap = BinaryHeap::new();
        let steps = (a.distance(b) / (0.5 * self.grid.cell)).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let p = a.lerp(b, k as f32 / steps as f32);
            if let Some(s) = self.grid.voxel(p).and_then(|c| self.slot(c)) {
                let d = segment_distance(self.centre(s), a, b);
                if d < dist[s] {
                    dist[s] = d;
                    heap.push((Reverse(d.to_bits()), s as u32));
                }
            }
        }
        if heap.is_empty() {
            let nearest =
                (0..self.len()).map(|s| (segment_distance(self.centre(s), a, b), s)).min_by(|x, y| x.0.total_cmp(&y.0));
            if let Some((d, s)) = nearest {
                dist[s] = d;
                heap.push((Reverse(d.to_bits()), s as u32));
            }
        }
        let [nx, ny, _] = self.grid.dims;
        let steps: Vec<(isize, f32)> = neighbour_offsets()
            .map(|(dx, dy, dz, len)| ((dz * ny as isize + dy) * nx as isize + dx, len * self.grid.cell))
            .collect();
        // Non-negative floats order as their bits do, so the heap needs no float ordering.
        while let Some((Reverse(bits), s)) = heap.pop() {
            let d = f32::from_bits(bits);
            let s = s as usize;
            if d > dist[s] {
                continue;
            }
            let here = self.voxels[s] as isize;
            for &(offset, len) in &steps {
                // A solid voxel is never on the grid's boundary, so its neighbours are in it.
                let Some(&t) = self.slot.get((here + offset) as usize) else { continue };
                if t == u32::MAX {
                    continue;
                }
                let nd = d + len;
                if nd < dist[t as usize] && nd <= limit {
                    dist[t as usize] = nd;
                    heap.push((Reverse(nd.to_bits()), t));
                }
            }
        }
        dist
    }
}

/// The 26 neighbour offsets and their lengths in voxels.
fn neighbour_offsets() -> impl Iterator<Item = (isize, isize, isize, f32)> {
    (-1..=1isize).flat_map(|dz| {
        (-1..=1isize).flat_map(move |dy| {
            (-1..=1isize).filter_map(move |dx| {
                let n = dx * dx + dy * dy + dz * dz;
                (n > 0).then(|| (dx, dy, dz, (n as f32).sqrt()))
            })
        })
    })
}

/// Distance from `p` to the segment `a -> b`.
pub fn segment_distance(p: Vec3, a: Vec3, b: Vec3) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 { ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a + ab * t)
}

/// One pass over the triangles: where the rays through the voxel columns along x, y and z
/// cross them (per axis: column, depth along the axis); and, marked in `surface`, the voxels
/// the surface passes through (a triangle's corners', and for a triangle larger than half a
/// voxel, samples at half a voxel's spacing).
fn trace(grid: &Grid, positions: &[Vec3], triangles: &[[u32; 3]], surface: &[AtomicBool]) -> Vec<Vec<(u32, f32)>> {
    // Each vertex in voxel units and its voxel, once, rather than at every triangle it is a
    // corner of.
    let inverse = 1.0 / grid.cell;
    let (units, voxels): (Vec<Vec3>, Vec<u32>) = positions
        .par_iter()
        .map(|p| {
            let q = (*p - grid.origin) * inverse;
            (q, grid.voxel_in_units(q).map_or(u32::MAX, |c| grid.index(c) as u32))
        })
        .unzip();
    let per_chunk: Vec<[Vec<(u32, f32)>; 3]> = triangles
        .par_chunks(1 << 14)
        .map(|chunk| {
            let mut found: [Vec<(u32, f32)>; 3] = Default::default();
            for t in chunk {
                let q = t.map(|k| units[k as usize]);
                let bounds = (q[0].min(q[1]).min(q[2]), q[0].max(q[1]).max(q[2]));
                for (axis, found) in found.iter_mut().enumerate() {
                    cross(grid.dims, q, bounds, axis, found);
                }
                for i in t
                    .iter()
                    .map(|&k| voxels[k as usize])
                    .filter(|&i| i != u32::MAX)
                    .map(|i| i as usize)
                    .chain(surface_samples(grid, q))
                {
                    surface[i].store(true, Ordering::Relaxed);
                }
            }
            found
        })
        .collect();
    let mut all: Vec<Vec<(u32, f32)>> = vec![Vec::new(); 3];
    for chunk in per_chunk {
        for (a, c) in all.iter_mut().zip(chunk) {
            a.extend(c);
        }
    }
    all
}

/// Adds to `found` where the rays along `axis` cross the triangle `q` (in voxel units from
/// the grid's origin; `(lo, hi)` its box), with the depth in voxel units.
fn cross(dims: [usize; 3], q: [Vec3; 3], (lo, hi): (Vec3, Vec3), axis: usize, found: &mut Vec<(u32, f32)>) {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let (nu, nv) = (dims[u], dims[v]);
    let offset = |a: usize| RAY_OFFSET[usize::from(a == v)];
    let (last_u, last_v) = (floor(hi[u] - offset(u)), floor(hi[v] - offset(v)));
    let (first_u, first_v) = (ceil(lo[u] - offset(u)).max(0.0), ceil(lo[v] - offset(v)).max(0.0));
    // Most triangles of a fine scan lie between the rays.
    if last_u < first_u || last_v < first_v {
        return;
    }
    for iv in first_v as usize..=(last_v as usize).min(nv - 1) {
        for iu in first_u as usize..=(last_u as usize).min(nu - 1) {
            let (ru, rv) = (iu as f32 + offset(u), iv as f32 + offset(v));
            // Signed areas of the sub-triangles opposite each corner, in the (u, v) plane.
            let e = |a: Vec3, b: Vec3| (b[u] - a[u]) * (rv - a[v]) - (b[v] - a[v]) * (ru - a[u]);
            let w = [e(q[1], q[2]), e(q[2], q[0]), e(q[0], q[1])];
            let area = w[0] + w[1] + w[2];
            let same_side = w.iter().all(|x| *x >= 0.0) || w.iter().all(|x| *x <= 0.0);
            if area == 0.0 || !same_side {
                continue;
            }
            let depth = (w[0] * q[0][axis] + w[1] * q[1][axis] + w[2] * q[2][axis]) / area;
            found.push(((iv * nu + iu) as u32, depth));
        }
    }
}

/// The votes of the rays along `axis` that cross the surface at `crossings`: per voxel,
/// whether its column's ray says it is inside, and whether the column votes at all (its ray
/// crosses the surface an even number of times; one that crosses it an odd number of times
/// went through a hole).
fn votes(grid: &Grid, axis: usize, mut crossings: Vec<(u32, f32)>) -> (Vec<u8>, Vec<u8>) {
    let mut inside_votes = vec![0u8; grid.len()];
    let mut voters = vec![0u8; grid.len()];
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let (nu, nv) = (grid.dims[u], grid.dims[v]);
    crossings.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let voxel = |column: u32, k: usize| {
        let (iu, iv) = (column as usize % nu, column as usize / nu);
        let mut c = [0; 3];
        (c[axis], c[u], c[v]) = (k, iu, iv);
        grid.index(c)
    };
    let mut columns_with_crossings = vec![false; nu * nv];
    for run in crossings.chunk_by(|a, b| a.0 == b.0) {
        let column = run[0].0;
        columns_with_crossings[column as usize] = true;
        if run.len() % 2 == 1 {
            continue;
        }
        for k in 0..grid.dims[axis] {
            voters[voxel(column, k)] += 1;
        }
        for pair in run.chunks_exact(2) {
            let from = (pair[0].1 - 0.5).ceil().max(0.0) as usize;
            let to = (pair[1].1 - 0.5).floor();
            if to < 0.0 {
                continue;
            }
            for k in from..=(to as usize).min(grid.dims[axis] - 1) {
                inside_votes[voxel(column, k)] += 1;
            }
        }
    }
    // A column no ray crossing touches is outside all along, and votes so.
    for (column, crossed) in columns_with_crossings.iter().enumerate() {
        if !crossed {
            for k in 0..grid.dims[axis] {
                voters[voxel(column as u32, k)] += 1;
            }
        }
    }
    (inside_votes, voters)
}

/// The voxels a triangle `q` (in voxel units) passes through beyond its corners' own, from
/// samples at half a voxel's spacing (none for a triangle smaller than that).
fn surface_samples(grid: &Grid, q: [Vec3; 3]) -> impl Iterator<Item = usize> + '_ {
    let longest = q[0].distance_squared(q[1]).max(q[1].distance_squared(q[2])).max(q[2].distance_squared(q[0]));
    let n = if longest <= 0.25 { 0 } else { (2.0 * longest.sqrt()).ceil().min(4096.0) as usize };
    (0..=n).flat_map(move |i| (0..=(n - i)).map(move |j| (i, j))).filter(move |_| n > 0).filter_map(move |(i, j)| {
        let (a, b) = (i as f32 / n as f32, j as f32 / n as f32);
        grid.voxel_in_units(q[0] + (q[1] - q[0]) * a + (q[2] - q[0]) * b).map(|c| grid.index(c))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed box from `lo` to `hi`, twelve triangles.
    fn cuboid(lo: Vec3, hi: Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let t = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        (p, t)
    }

    #[test]
    fn a_closed_box_is_solid_inside_and_empty_outside() {
        let (p, t) = cuboid(Vec3::ZERO, Vec3::new(0.4, 0.2, 0.1));
        let solid = Solid::new(Grid::around(&p, 0.02, 1), &p, &t);
        let inside = solid.grid.voxel(Vec3::new(0.2, 0.1, 0.05)).and_then(|c| solid.slot(c));
        let outside = solid.grid.voxel(Vec3::new(0.43, 0.1, 0.05)).and_then(|c| solid.slot(c));
        assert!(inside.is_some());
        assert!(outside.is_none());
        // About 20 x 10 x 5 voxels, plus the surface's.
        assert!((1000..=1800).contains(&solid.len()), "{}", solid.len());
    }

    #[test]
    fn a_box_with_a_missing_face_is_still_solid() {
        let (p, mut t) = cuboid(Vec3::ZERO, Vec3::new(0.4, 0.2, 0.1));
        t.truncate(10);
        let solid = Solid::new(Grid::around(&p, 0.02, 1), &p, &t);
        let inside = solid.grid.voxel(Vec3::new(0.2, 0.1, 0.05)).and_then(|c| solid.slot(c));
        assert!(inside.is_some());
    }

    #[test]
    fn distances_go_around_air_not_through_it() {
        // Two bars joined at one end, a U: the far end of the second bar is near the first
        // bar's far end in space but far from it inside the solid.
        let (mut p, mut t) = cuboid(Vec3::new(0.06, 0.0, 0.0), Vec3::new(0.5, 0.06, 0.06));
        let bars =
            [(Vec3::new(0.06, 0.12, 0.0), Vec3::new(0.5, 0.18, 0.06)), (Vec3::ZERO, Vec3::new(0.06, 0.18, 0.06))];
        for (lo, hi) in bars {
            let (q, s) = cuboid(lo, hi);
            let base = p.len() as u32;
            p.extend(q);
            t.extend(s.iter().map(|s| s.map(|k| k + base)));
        }
        let solid = Solid::new(Grid::around(&p, 0.01, 1), &p, &t);
        let d = solid.distances_from_segment(Vec3::new(0.45, 0.03, 0.03), Vec3::new(0.49, 0.03, 0.03), f32::INFINITY);
        let at = |q: Vec3| solid.grid.voxel(q).and_then(|c| solid.slot(c)).map(|s| d[s]);
        let across = at(Vec3::new(0.47, 0.15, 0.03)).unwrap_or(f32::NAN);
        assert!(across > 0.8, "{across}");
        let along = at(Vec3::new(0.3, 0.03, 0.03)).unwrap_or(f32::NAN);
        assert!((0.14..0.18).contains(&along), "{along}");
    }
}
