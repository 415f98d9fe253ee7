//! Weights averaged along the mesh's own edges, after the voxel field (`smooth`).
//!
//! The voxel field is smooth at the scale of its voxels, and a dense scan samples it
//! finely. A coarse mesh, whose edges are as long as the blend at a joint, samples it at a
//! few points only: the blend then falls across one ring of edges, which takes the whole
//! bend, as the paper's bands do, and a loose piece spanning two limbs (hm08's helper skirt)
//! changes owner across one edge. Averaging each vertex with its neighbours along edges, a
//! few rounds, spreads that over a few rings (Dionne and de Lasa 2013 smooth along the mesh
//! after binding too).
//!
//! In a round a vertex takes [`NEIGHBOUR_SHARE`] of its neighbours' mean, each neighbour
//! counted by the inverse of its edge's length, and an edge of length `l` passes only
//! `min(1, (r / l)²)` of that, `r` the [`Reach`]'s spread:
//! - the spread of a round is then about `r` whatever the edges' length, so a coarse mesh is
//!   not blurred across a limb, and an edge bridging two parts (a crotch, an armpit) carries
//!   little;
//! - the two ends of a very short edge (a sliver of a marching-cubes mesh) take mostly each
//!   other's weights, so they stay as alike as their distance: weights that differed across
//!   a 0.1 mm edge would stretch it many times over in motion.
//!
//! Vertices whose edges are all shorter than a voxel are held: the field is already smooth at
//! their scale, and rounds over them would move their weights by less than their edges are
//! long. On a dense scan that leaves nothing to do.
//!
//! Seam copies (vertices at the same position, `weld`) are one vertex here, so a seam does
//! not open.

use glam::Vec3;
use rayon::prelude::*;

use super::Influences;
use crate::bins::Bins;

/// Rounds of averaging along edges.
pub const ROUNDS: usize = 32;

/// The spread of a round, in voxels of the field (`smooth::VOXELS_PER_STATURE`).
pub const SPREAD_VOXELS: f32 = 4.0;

/// How much of its neighbours' mean a vertex takes in a round, over edges within reach.
pub const NEIGHBOUR_SHARE: f32 = 0.5;

/// The lengths the averaging works with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    /// The spread of one round: edges up to this long carry the full share.
    pub spread: f32,
    /// A vertex with an edge longer than this takes part; the others are held.
    pub voxel: f32,
}

impl Reach {
    /// The reach for a body `stature_m` tall: its voxels those of the smooth weights' field.
    pub fn for_stature(stature_m: f32) -> Reach {
        let voxel = stature_m.max(0.1) / super::smooth::VOXELS_PER_STATURE;
        Reach { spread: SPREAD_VOXELS * voxel, voxel }
    }
}

/// Averages `influences` along the welded edges of `triangles`, [`ROUNDS`] times. `weld` maps
/// each vertex to its representative (the first at its position); every copy ends with its
/// representative's weights.
pub fn smooth(influences: &mut [Influences], positions: &[Vec3], weld: &[u32], triangles: &[[u32; 3]], reach: Reach) {
    let rep = |v: u32| weld.get(v as usize).copied().unwrap_or(v);
    let corners = |t: &[u32; 3]| t.map(rep);
    let long =
        |a: u32, b: u32| positions[a as usize].distance_squared(positions[b as usize]) > reach.voxel * reach.voxel;
    let long_edges = |t: &[u32; 3]| {
        let [a, b, c] = corners(t);
        [(a, b), (b, c), (c, a)].into_iter().filter(move |&(p, q)| long(p, q))
    };
    // A dense scan has no edge longer than a voxel: one pass that allocates nothing.
    // (Seam copies lie where their representatives do, so the file's own corners serve.)
    if !triangles.par_iter().any(|&[a, b, c]| long(a, b) || long(b, c) || long(c, a)) {
        return;
    }
    let mut free = vec![false; influences.len()];
    let marked: Vec<u32> = triangles.par_iter().flat_map_iter(|t| long_edges(t).flat_map(|(p, q)| [p, q])).collect();
    for v in marked {
        free[v as usize] = true;
    }
    let neighbours = Bins::new(influences.len(), |push| {
        for t in triangles {
            let [a, b, c] = corners(t);
            for (p, q) in [(a, b), (b, c), (c, a)] {
                if p != q {
                    if free[p as usize] {
                        push(q, p as usize);
                    }
                    if free[q as usize] {
                        push(p, q as usize);
                    }
                }
            }
        }
    });
    let moving: Vec<u32> = (0..influences.len() as u32).filter(|&v| free[v as usize]).collect();
    // What each neighbour of a moving vertex passes it in a round (beside `neighbours`' list),
    // and what it keeps of its own: the same every round.
    let mut shares = vec![0.0f32; neighbours.items.len()];
    let mut own = vec![1.0f32; influences.len()];
    for &v in &moving {
        let span = neighbours.span(v as usize, v as usize);
        let around = &neighbours.items[span.clone()];
        let here = positions[v as usize];
        let length = |n: &u32| here.distance(positions[*n as usize]).max(reach.voxel * 1e-4);
        let closeness: f32 = around.iter().map(|n| 1.0 / length(n)).sum();
        for (n, share) in around.iter().zip(&mut shares[span]) {
            let l = length(n);
            *share = NEIGHBOUR_SHARE / (l * closeness) * (reach.spread / l).powi(2).min(1.0);
            own[v as usize] -= *share;
        }
    }
    let mut current: Vec<Influences> = influences.to_vec();
    for _ in 0..ROUNDS {
        let next: Vec<Influences> = moving
            .par_iter()
            .map_init(
                || Vec::with_capacity(32),
                |pairs: &mut Vec<(u16, f32)>, &v| {
                    let span = neighbours.span(v as usize, v as usize);
                    pairs.clear();
                    for (n, w) in neighbours.items[span.clone()].iter().zip(&shares[span]) {
                        current[*n as usize].add_to(pairs, *w);
                    }
                    current[v as usize].add_to(pairs, own[v as usize]);
                    Influences::top_four(pairs.iter().copied())
                },
            )
            .collect();
        for (&v, inf) in moving.iter().zip(next) {
            current[v as usize] = inf;
        }
    }
    for (v, inf) in influences.iter_mut().enumerate() {
        *inf = current[rep(v as u32) as usize];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strip along x, two rows 0.1 apart, vertices every 0.1: the left half on joint 1,
    /// the right on joint 2. Vertex 22 is a seam copy of vertex 6 (x = 0.3, lower row) that
    /// the last triangles touching it use.
    fn strip() -> (Vec<Vec3>, Vec<u32>, Vec<[u32; 3]>, Vec<Influences>) {
        let mut positions: Vec<Vec3> =
            (0..22).map(|i| Vec3::new((i / 2) as f32 * 0.1, (i % 2) as f32 * 0.1, 0.0)).collect();
        positions.push(positions[6]);
        let mut weld: Vec<u32> = (0..23).collect();
        weld[22] = 6;
        let mut triangles: Vec<[u32; 3]> =
            (0..10u32).flat_map(|k| [[2 * k, 2 * k + 2, 2 * k + 1], [2 * k + 1, 2 * k + 2, 2 * k + 3]]).collect();
        for t in triangles.iter_mut().skip(6) {
            for v in t.iter_mut().filter(|v| **v == 6) {
                *v = 22;
            }
        }
        let influences = positions.iter().map(|p| Influences::single(if p.x < 0.45 { 1 } else { 2 })).collect();
        (positions, weld, triangles, influences)
    }

    fn share_of_2(inf: &Influences) -> f32 {
        inf.joints().iter().zip(inf.weights()).filter(|(j, _)| **j == 2).map(|(_, w)| w).sum()
    }

    #[test]
    fn a_step_on_a_coarse_mesh_spreads_over_rings_and_seam_copies_agree() {
        let (positions, weld, triangles, mut influences) = strip();
        smooth(&mut influences, &positions, &weld, &triangles, Reach { spread: 0.05, voxel: 0.05 });
        assert!(influences.iter().all(Influences::holds));
        assert_eq!(influences[6], influences[22]);
        // The lower row, left to right: rising, the step spread over several vertices.
        let lower: Vec<f32> = (0..11).map(|k| share_of_2(&influences[2 * k])).collect();
        assert!(lower.windows(2).all(|w| w[1] >= w[0] - 1e-6), "{lower:?}");
        assert!(lower[3] > 0.1 && lower[6] < 0.9, "{lower:?}");
        // The rounds reach a few rings, not the whole strip.
        assert!(lower[0] < 0.05 && lower[10] > 0.95, "{lower:?}");
    }

    #[test]
    fn a_mesh_finer_than_the_voxels_is_left_as_it_is() {
        let (positions, weld, triangles, mut influences) = strip();
        let before = influences.clone();
        smooth(&mut influences, &positions, &weld, &triangles, Reach { spread: 0.1, voxel: 0.2 });
        assert_eq!(influences, before);
    }

    #[test]
    fn a_long_edge_carries_less_than_a_short_one() {
        // Two triangles sharing vertex 0 (joint 1): one reaches joint 2 over short edges, the
        // other joint 3 over edges ten times as long.
        let positions = vec![
            Vec3::ZERO,
            Vec3::new(0.1, 0.0, 0.0),
            Vec3::new(0.0, 0.1, 0.0),
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(0.0, -1.0, 0.0),
        ];
        let weld: Vec<u32> = (0..5).collect();
        let triangles = vec![[0, 1, 2], [0, 3, 4]];
        let mut influences: Vec<Influences> = [1, 2, 2, 3, 3].map(Influences::single).to_vec();
        smooth(&mut influences, &positions, &weld, &triangles, Reach { spread: 0.1, voxel: 0.05 });
        let share = |j: u16| -> f32 {
            let inf = influences[0];
            inf.joints().iter().zip(inf.weights()).filter(|(k, _)| **k == j).map(|(_, w)| w).sum()
        };
        assert!(share(2) > 20.0 * share(3), "{:?}", influences[0]);
    }
}
