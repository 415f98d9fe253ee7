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

use glam::Vec3;
use rayon::prelude::*;

/// Ray offsets inside a voxel column, as a fraction of a voxel: off the centre, so that a
/// ray through a mesh laid out on round coordinates does not run along its edges.
const RAY_OFFSET: [f32; 2] = [0.5137, 0.4729];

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
    pub fn around(points: impl Iterator<Item = Vec3>, cell: f32, margin: usize) -> Grid {
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for p in points {
            (lo, hi) = (lo.min(p), hi.max(p));
        }
        if !lo.is_finite() {
            (lo, hi) = (Vec3::ZERO, Vec3::ZERO);
        }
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
        let q = (p - self.origin) / self.cell;
        let c = [q.x.floor(), q.y.floor(), q.z.floor()];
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
    /// Voxelises the triangles `triangles` of `positions` with voxels of edge `cell`, in a
    /// grid with `margin` empty voxels around the solid.
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]], cell: f32, margin: usize) -> Solid {
        let corner = |t: &[u32; 3], k: usize| positions[t[k] as usize];
        let grid = Grid::around(triangles.iter().flat_map(|t| (0..3).map(move |k| corner(t, k))), cell, margin);
        let votes: Vec<(Vec<u8>, Vec<u8>)> =
            (0..3).into_par_iter().map(|axis| cast_rays(&grid, positions, triangles, axis)).collect();
        let mut solid: Vec<bool> = (0..grid.len())
            .into_par_iter()
            .map(|i| {
                let inside: u8 = votes.iter().map(|v| v.0[i]).sum();
                let voters: u8 = votes.iter().map(|v| v.1[i]).sum();
                inside > 0 && 2 * inside > voters
            })
            .collect();
        drop(votes);
        let mut used = vec![false; positions.len()];
        for t in triangles {
            t.iter().for_each(|&i| used[i as usize] = true);
        }
        let at_corners: Vec<usize> = (0..positions.len())
            .into_par_iter()
            .filter(|&i| used[i])
            .filter_map(|i| grid.voxel(positions[i]).map(|c| grid.index(c)))
            .collect();
        let inside_large: Vec<usize> = triangles
            .par_iter()
            .flat_map_iter(|t| surface_samples(&grid, [corner(t, 0), corner(t, 1), corner(t, 2)]))
            .collect();
        for i in at_corners.into_iter().chain(inside_large) {
            solid[i] = true;
        }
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

    /// The solid voxels sharing a face with solid voxel `s`.
    pub fn face_neighbours(&self, s: usize) -> impl Iterator<Item = usize> + '_ {
        self.grid
            .face_neighbours(self.voxels[s])
            .filter_map(|i| self.slot.get(i).copied())
            .filter(|&t| t != u32::MAX)
            .map(|t| t as usize)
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

/// Casts one ray per voxel column along `axis`: per voxel, whether its column's ray says it
/// is inside, and whether the column votes at all (its ray crosses the surface an even
/// number of times; one that crosses it an odd number of times went through a hole).
fn cast_rays(grid: &Grid, positions: &[Vec3], triangles: &[[u32; 3]], axis: usize) -> (Vec<u8>, Vec<u8>) {
    let mut inside_votes = vec![0u8; grid.len()];
    let mut voters = vec![0u8; grid.len()];
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let (nu, nv) = (grid.dims[u], grid.dims[v]);
    let ray =
        |i: usize, along: usize| grid.origin[along] + (i as f32 + RAY_OFFSET[usize::from(along == v)]) * grid.cell;
    let mut crossings: Vec<(u32, f32)> = Vec::new();
    for t in triangles {
        let p = t.map(|k| positions[k as usize]);
        let (lo, hi) = (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]));
        let first = |a: usize| {
            ((lo[a] - grid.origin[a]) / grid.cell - RAY_OFFSET[usize::from(a == v)]).ceil().max(0.0) as usize
        };
        let last = |a: usize| ((hi[a] - grid.origin[a]) / grid.cell - RAY_OFFSET[usize::from(a == v)]).floor();
        let (Ok(last_u), Ok(last_v)) = (usize::try_from(last(u) as i64), usize::try_from(last(v) as i64)) else {
            continue;
        };
        for iv in first(v)..=last_v.min(nv - 1) {
            for iu in first(u)..=last_u.min(nu - 1) {
                let (qu, qv) = (ray(iu, u), ray(iv, v));
                // Signed areas of the sub-triangles opposite each corner, in the (u, v) plane.
                let e = |a: Vec3, b: Vec3| (b[u] - a[u]) * (qv - a[v]) - (b[v] - a[v]) * (qu - a[u]);
                let w = [e(p[1], p[2]), e(p[2], p[0]), e(p[0], p[1])];
                let area = w[0] + w[1] + w[2];
                let same_side = w.iter().all(|x| *x >= 0.0) || w.iter().all(|x| *x <= 0.0);
                if area == 0.0 || !same_side {
                    continue;
                }
                let depth = (w[0] * p[0][axis] + w[1] * p[1][axis] + w[2] * p[2][axis]) / area;
                crossings.push(((iv * nu + iu) as u32, depth));
            }
        }
    }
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
            let from = ((pair[0].1 - grid.origin[axis]) / grid.cell - 0.5).ceil().max(0.0) as usize;
            let to = ((pair[1].1 - grid.origin[axis]) / grid.cell - 0.5).floor();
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

/// The voxels a triangle passes through beyond its corners' own, from samples at half a
/// voxel's spacing (none for a triangle smaller than that).
fn surface_samples(grid: &Grid, p: [Vec3; 3]) -> impl Iterator<Item = usize> + '_ {
    let longest = p[0].distance_squared(p[1]).max(p[1].distance_squared(p[2])).max(p[2].distance_squared(p[0])).sqrt();
    let n = (longest / (0.5 * grid.cell)).ceil().clamp(1.0, 4096.0) as usize;
    let n = if n == 1 { 0 } else { n };
    (0..=n).flat_map(move |i| (0..=(n - i)).map(move |j| (i, j))).filter(move |_| n > 0).filter_map(move |(i, j)| {
        let (a, b) = (i as f32 / n as f32, j as f32 / n as f32);
        grid.voxel(p[0] + (p[1] - p[0]) * a + (p[2] - p[0]) * b).map(|c| grid.index(c))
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
        let solid = Solid::new(&p, &t, 0.02, 1);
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
        let solid = Solid::new(&p, &t, 0.02, 1);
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
        let solid = Solid::new(&p, &t, 0.01, 1);
        let d = solid.distances_from_segment(Vec3::new(0.45, 0.03, 0.03), Vec3::new(0.49, 0.03, 0.03), f32::INFINITY);
        let at = |q: Vec3| solid.grid.voxel(q).and_then(|c| solid.slot(c)).map(|s| d[s]);
        let across = at(Vec3::new(0.47, 0.15, 0.03)).unwrap_or(f32::NAN);
        assert!(across > 0.8, "{across}");
        let along = at(Vec3::new(0.3, 0.03, 0.03)).unwrap_or(f32::NAN);
        assert!((0.14..0.18).contains(&along), "{along}");
    }
}
