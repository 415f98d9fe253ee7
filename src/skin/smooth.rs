//! Smooth weights from distances measured inside the body (the default method).
//!
//! Follows Dionne and de Lasa 2013, "Geodesic Voxel Binding for Production Character
//! Meshes" (SCA '13): the body is voxelised into a solid (`solid`), each bone's distance is
//! measured through that solid, not through the air (so an arm lying against the torso is
//! far from the torso's bones), and a voxel's weight for a bone falls off with that
//! distance. Here:
//!
//! - the distance is divided by the bone's own thickness (the median distance from it to the
//!   part of the skin it is nearest to), so that the broad torso belongs to the spine and not
//!   to the clavicles and upper arms whose joints lie nearer its skin;
//! - the falloff is `w = (d / r)^-4`, normalised per voxel: equal shares where a voxel is as
//!   far from two bones, the nearer bone taking over within about a limb's thickness;
//! - the voxels' weights are averaged with their neighbours inside the solid, along each
//!   axis in turn, for [`SMOOTHING_ROUNDS`] rounds, which widens the blend at a joint to a
//!   few centimetres, then carried a few voxels out into the air for the loose pieces around
//!   the body;
//! - a vertex's weights are interpolated trilinearly between the voxel centres around it, so
//!   they change continuously over the skin, and the four largest are kept continuously
//!   ([`Influences::top_four`]).

use std::borrow::Cow;

use glam::Vec3;
use rayon::prelude::*;

use super::chains::Chains;
use super::solid::{floor, Grid, Solid};
use super::Influences;
use crate::body::measure::Part;
use crate::bvh::JointId;

/// Voxels per stature: a voxel of 8.5 mm on a 1.7 m body, finer than a finger.
pub const VOXELS_PER_STATURE: f32 = 200.0;

/// The exponent of the falloff `w = d^-FALLOFF_POWER`.
pub const FALLOFF_POWER: i32 = 4;

/// The most voxels a grid may have; a larger one takes coarser voxels.
const MAX_GRID_VOXELS: usize = 1 << 26;

/// How far inside the body a bone's distance is measured, as a fraction of stature: further,
/// its weight is taken as none (it would be below `(reach / thickness)^-4` of the weight at its
/// own thickness: under 1/50 for the torso's, under 1/2000 for a limb's).
pub const BONE_REACH_FRACTION: f32 = 0.2;

/// Rounds of averaging the voxels' weights with their neighbours along each axis in turn
/// (a blur of about `sqrt(2 n / 3)` voxels on each axis).
pub const SMOOTHING_ROUNDS: usize = 10;

/// How many voxels out from the solid the weights are carried, for the vertices of loose
/// pieces lying off the body; vertices further out take their weights by transfer.
pub const REACH_VOXELS: usize = 6;

/// A bone as the weights see it: the segment from its joint to the next joint of its chain
/// (or to its tip).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bone {
    /// The joint that moves the bone.
    pub joint: JointId,
    /// Its joint's bind position, scene space.
    pub from: Vec3,
    /// The next joint's (or the tip's) bind position.
    pub to: Vec3,
}

/// The bones of the chains, in chain order: each limb's segments to the point past its last
/// joint, the spine's, the neck to the head, and the head to `top_y` (the top of the body).
pub fn bones(chains: &Chains, top_y: f32) -> Vec<Bone> {
    let mut out = Vec::new();
    for chain in chains.arms.iter().chain(&chains.legs).chain([&chains.spine]) {
        out.extend(chain.windows(2).map(|w| Bone { joint: w[0].0, from: w[0].1, to: w[1].1 }));
    }
    if let (Some(neck), Some(head)) = (chains.neck, chains.head) {
        if chains.spine.last().map(|s| s.0) != Some(head.0) {
            out.push(Bone { joint: neck.0, from: neck.1, to: head.1 });
        }
    }
    if let Some(head) = chains.head {
        let reach = (top_y - head.1.y).max(0.0) * 0.8;
        out.push(Bone { joint: head.0, from: head.1, to: head.1 + Vec3::Y * reach });
    }
    out
}

/// Each bone's thickness: the median distance to it of the surface voxels (solid voxels
/// with air beside them) that are nearer to it than to any other bone; bones that are nearest
/// to no surface voxel take the median of the others.
fn radii(table: &[[u32; 6]], per_bone: &[Vec<f32>], floor: f32) -> Vec<f32> {
    let mut owned: Vec<Vec<f32>> = vec![Vec::new(); per_bone.len()];
    for s in (0..table.len()).filter(|&s| table[s].contains(&u32::MAX)) {
        let nearest = (0..per_bone.len()).map(|b| (per_bone[b][s], b)).min_by(|x, y| x.0.total_cmp(&y.0));
        if let Some((d, b)) = nearest.filter(|(d, _)| d.is_finite()) {
            owned[b].push(d.max(floor));
        }
    }
    let median = |v: &mut Vec<f32>| {
        v.sort_unstable_by(f32::total_cmp);
        v.get(v.len() / 2).copied()
    };
    let mut radii: Vec<Option<f32>> = owned.iter_mut().map(median).collect();
    let mut known: Vec<f32> = radii.iter().flatten().copied().collect();
    let fallback = median(&mut known).unwrap_or(floor);
    radii.iter_mut().map(|r| r.take().unwrap_or(fallback)).collect()
}

/// Every joint's weight per voxel of the solid and of a shell of [`REACH_VOXELS`] around
/// it (voxel-major: field voxel `s`'s are `weights[s * n..(s + 1) * n]`, `n` the joints).
struct VoxelWeights {
    grid: Grid,
    /// Per grid voxel, its number in the field, or `u32::MAX` outside it.
    slot: Vec<u32>,
    /// The joints, each once, in the order of their weights.
    joints: Vec<u16>,
    weights: Vec<f32>,
}

impl VoxelWeights {
    /// The falloff of each bone's distance inside `solid`, normalised per voxel,
    /// [`SMOOTHING_ROUNDS`] rounds of averaging each voxel with its solid neighbours,
    /// then carried out into the air around the solid, a layer of voxels at a time, each
    /// taking the average of its neighbours already in the field.
    fn new(solid: &Solid, bones: &[Bone], reach_m: f32) -> VoxelWeights {
        let per_bone: Vec<Vec<f32>> =
            bones.par_iter().map(|b| solid.distances_from_segment(b.from, b.to, reach_m)).collect();
        let floor = 0.5 * solid.grid.cell;
        let table = solid.neighbour_table();
        let radii = radii(&table, &per_bone, floor);
        let mut joints: Vec<u16> = Vec::new();
        let column: Vec<usize> = bones
            .iter()
            .map(|b| {
                joints.iter().position(|j| *j == b.joint.0).unwrap_or_else(|| {
                    joints.push(b.joint.0);
                    joints.len() - 1
                })
            })
            .collect();
        let n = joints.len();
        let mut weights = vec![0.0f32; solid.len() * n];
        // In blocks of voxels, bone by bone, so that each bone's distances are read in order.
        const BLOCK: usize = 1024;
        weights.par_chunks_mut(n * BLOCK).enumerate().for_each(|(block, w)| {
            let first = block * BLOCK;
            for (b, field) in per_bone.iter().enumerate() {
                let scale = 1.0 / radii[b];
                for (k, d) in field[first..first + w.len() / n].iter().enumerate() {
                    if d.is_finite() {
                        w[k * n + column[b]] += (d.max(floor) * scale).powi(-FALLOFF_POWER);
                    }
                }
            }
            for w in w.chunks_mut(n) {
                let sum: f32 = w.iter().sum();
                if sum > 0.0 {
                    w.iter_mut().for_each(|x| *x /= sum);
                }
            }
        });
        drop(per_bone);
        smooth_inside(&table, &mut weights, n);
        let (slot, weights) = carry_out(solid, &table, weights, n);
        VoxelWeights { grid: solid.grid.clone(), slot, joints, weights }
    }

    /// The joints' weights at `p` into `out` (one per joint of [`VoxelWeights::joints`]),
    /// interpolated between the centres of the field's
    /// voxels around it. False when none of them is in the field.
    fn weights_at(&self, p: Vec3, out: &mut [f32]) -> bool {
        let grid = &self.grid;
        let q = (p - grid.origin) / grid.cell - 0.5;
        let base = Vec3::new(floor(q.x), floor(q.y), floor(q.z));
        let f = q - base;
        out.fill(0.0);
        // The eight voxels' numbers in the field (`u32::MAX` outside the field or the grid).
        let strides = [1, grid.dims[0], grid.dims[0] * grid.dims[1]];
        let mut slots = [u32::MAX; 8];
        let within = (0..3).all(|a| base[a] >= 0.0 && base[a] + 1.0 < grid.dims[a] as f32);
        if within {
            // The usual case (the grid has a margin around the body): no corner to test.
            let first = grid.index([base.x as usize, base.y as usize, base.z as usize]);
            for (corner, s) in slots.iter_mut().enumerate() {
                let at = (0..3).map(|a| ((corner >> a) & 1) * strides[a]).sum::<usize>();
                *s = self.slot[first + at];
            }
        } else {
            for (corner, s) in slots.iter_mut().enumerate() {
                let c = [0, 1, 2].map(|a| base[a] + ((corner >> a) & 1) as f32);
                if c.iter().zip(grid.dims).all(|(x, n)| *x >= 0.0 && *x < n as f32) {
                    *s = self.slot[grid.index(c.map(|x| x as usize))];
                }
            }
        }
        let n = self.joints.len();
        let mut any = false;
        for (corner, &s) in slots.iter().enumerate() {
            if s == u32::MAX {
                continue;
            }
            let s = s as usize;
            // Never exactly zero, so that a point on a voxel's face still reads it.
            let w = (0..3).map(|a| if (corner >> a) & 1 == 1 { f[a] } else { 1.0 - f[a] }).product::<f32>().max(1e-6);
            for (o, x) in out.iter_mut().zip(&self.weights[s * n..(s + 1) * n]) {
                *o += w * x;
            }
            any = true;
        }
        any
    }
}

/// [`SMOOTHING_ROUNDS`] rounds of averaging each solid voxel's `n` weights with its solid
/// neighbours along x, then along y, then along z (a box filter of three voxels on each
/// axis in turn, kept inside the solid).
fn smooth_inside(table: &[[u32; 6]], weights: &mut Vec<f32>, n: usize) {
    let mut next = vec![0.0f32; weights.len()];
    for _ in 0..SMOOTHING_ROUNDS {
        for axis in 0..3 {
            next.par_chunks_mut(n).enumerate().for_each(|(s, out)| {
                out.copy_from_slice(&weights[s * n..(s + 1) * n]);
                let mut count = 1.0f32;
                for &t in &table[s][2 * axis..2 * axis + 2] {
                    if t != u32::MAX {
                        let t = t as usize;
                        out.iter_mut().zip(&weights[t * n..(t + 1) * n]).for_each(|(o, w)| *o += w);
                        count += 1.0;
                    }
                }
                out.iter_mut().for_each(|o| *o /= count);
            });
            std::mem::swap(weights, &mut next);
        }
    }
}

/// The weights carried out from the solid into the air around it, [`REACH_VOXELS`] layers
/// of voxels, each voxel taking the average of its face neighbours of the layers before:
/// per grid voxel its number in the field (`u32::MAX` outside it), and the weights.
fn carry_out(solid: &Solid, table: &[[u32; 6]], mut weights: Vec<f32>, n: usize) -> (Vec<u32>, Vec<f32>) {
    let grid = &solid.grid;
    let mut slot: Vec<u32> = vec![u32::MAX; grid.len()];
    let mut frontier: Vec<usize> = Vec::new();
    for (s, neighbours) in table.iter().enumerate() {
        let i = solid.grid_index(s);
        slot[i] = s as u32;
        if neighbours.contains(&u32::MAX) {
            frontier.push(i);
        }
    }
    // Each layer about as large as the surface, growing a little: room made once.
    weights.reserve(frontier.len() * n * REACH_VOXELS * 3 / 2);
    for _ in 0..REACH_VOXELS {
        // Air voxels beside the last layer.
        let mut next: Vec<usize> =
            frontier.par_iter().flat_map_iter(|&i| grid.face_neighbours(i)).filter(|&j| slot[j] == u32::MAX).collect();
        next.par_sort_unstable();
        next.dedup();
        let first = (weights.len() / n) as u32;
        let mut layer = vec![0.0f32; next.len() * n];
        layer.par_chunks_mut(n).zip(&next).for_each(|(sum, &i)| {
            let mut count = 0.0f32;
            for j in grid.face_neighbours(i) {
                // Voxels of this layer are not in the field yet: only older ones count.
                match slot.get(j) {
                    Some(&t) if t != u32::MAX && t < first => {
                        let t = t as usize;
                        sum.iter_mut().zip(&weights[t * n..(t + 1) * n]).for_each(|(s, w)| *s += w);
                        count += 1.0;
                    }
                    _ => {}
                }
            }
            sum.iter_mut().for_each(|s| *s /= count);
        });
        weights.extend(layer);
        for (k, &i) in next.iter().enumerate() {
            slot[i] = first + k as u32;
        }
        frontier = next;
    }
    (slot, weights)
}

/// Weights every vertex the solid reaches: the body's own (`parts[i]` is `Some`, whose
/// triangles make the solid) and loose pieces within [`REACH_VOXELS`] of it; the others are
/// left [`Influences::NONE`] for transfer.
pub fn weigh(
    chains: &Chains,
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    parts: &[Option<Part>],
    stature_m: f32,
) -> Vec<Influences> {
    let body = |i: u32| parts.get(i as usize).is_some_and(Option::is_some);
    // A scan that is all body (most are) is taken as it is, without copies.
    let all_body = parts.len() == positions.len() && parts.par_iter().all(Option::is_some);
    let (own, body_vertices): (Cow<'_, [[u32; 3]]>, Cow<'_, [Vec3]>) = if all_body {
        (triangles.into(), positions.into())
    } else {
        (
            triangles.par_iter().copied().filter(|t| t.iter().all(|&i| body(i))).collect::<Vec<_>>().into(),
            positions
                .par_iter()
                .zip(parts)
                .filter(|(_, part)| part.is_some())
                .map(|(p, _)| *p)
                .collect::<Vec<_>>()
                .into(),
        )
    };
    let top_y = body_vertices.par_iter().map(|p| p.y).reduce(|| f32::MIN, f32::max);
    let bones = bones(chains, top_y);
    if bones.is_empty() || own.is_empty() {
        return vec![Influences::NONE; positions.len()];
    }
    let mut cell = stature_m.max(0.1) / VOXELS_PER_STATURE;
    let mut grid = Grid::around(&body_vertices, cell, REACH_VOXELS + 1);
    while grid.len() > MAX_GRID_VOXELS {
        cell *= 1.25;
        grid = Grid::around(&body_vertices, cell, REACH_VOXELS + 1);
    }
    drop(body_vertices);
    let solid = Solid::new(grid, positions, &own);
    let field = VoxelWeights::new(&solid, &bones, BONE_REACH_FRACTION * stature_m);
    drop(solid);
    positions
        .par_iter()
        .map_init(
            || vec![0.0; field.joints.len()],
            |w, p| {
                if field.weights_at(*p, w) {
                    Influences::top_four(field.joints.iter().copied().zip(w.iter().copied()))
                } else {
                    Influences::NONE
                }
            },
        )
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_arm_of_voxels_blends_at_its_joint_and_is_rigid_between() {
        // A bar 0.6 long, 0.06 thick, along x: an upper arm from 0 to 0.3, a forearm on.
        let (lo, hi) = (Vec3::new(0.0, -0.03, -0.03), Vec3::new(0.6, 0.03, 0.03));
        let p: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new([lo.x, hi.x][i & 1], [lo.y, hi.y][(i >> 1) & 1], [lo.z, hi.z][(i >> 2) & 1]))
            .collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let t: Vec<[u32; 3]> = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        let bones = [
            Bone { joint: JointId(1), from: Vec3::ZERO, to: Vec3::X * 0.3 },
            Bone { joint: JointId(2), from: Vec3::X * 0.3, to: Vec3::X * 0.6 },
        ];
        let field = VoxelWeights::new(&Solid::new(Grid::around(&p, 0.005, REACH_VOXELS + 1), &p, &t), &bones, 1.0);
        let forearm_share = |x: f32| {
            let mut w = vec![0.0; 2];
            assert!(field.weights_at(Vec3::new(x, 0.03, 0.0), &mut w));
            w[1] / (w[0] + w[1])
        };
        assert!((forearm_share(0.3) - 0.5).abs() < 0.05, "{}", forearm_share(0.3));
        assert!(forearm_share(0.1) < 0.01, "{}", forearm_share(0.1));
        assert!(forearm_share(0.5) > 0.99, "{}", forearm_share(0.5));
        let shares: Vec<f32> = (0..=20).map(|k| forearm_share(0.2 + 0.01 * k as f32)).collect();
        assert!(shares.windows(2).all(|w| w[1] >= w[0] - 1e-4), "{shares:?}");
    }
}
