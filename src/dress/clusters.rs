//! The vertices a garment is kept out of the body by. Keeping out tries several weights for
//! each vertex at every dressing pose, and lifting several lifts; on a fine garment (a
//! scanned or simulated one of a hundred thousand vertices) that would cost more than the
//! rest of the conversion, while what it decides changes only over centimetres: where one
//! part of the body comes over another, or a fold closes. So a garment of more than
//! [`SAMPLES`] distinct positions is clustered by cells of a grid over its rest positions
//! (vertex clustering, as the merged body of `dress::proxy`), each cell's vertex nearest the
//! cell's mean stands for the cell, and every vertex of the cell follows what is decided for
//! it (`Choice`); such a garment is not lifted (`dress::lift`). A clustered garment's weights
//! are also smoothed at the clusters' scale ([`Clusters::smooth`]), as a coarse garment's are
//! along its edges. A coarser garment is kept out and lifted vertex by vertex: each cluster is
//! a position and the copies of it, which move with it.

use glam::Vec3;
use rayon::prelude::*;

use crate::bins::Bins;
use crate::skin::edges::{self, Reach};
use crate::skin::garment::{self, BodySurface};
use crate::skin::Influences;

/// Garments with more distinct positions than this are clustered, by cells of an edge
/// chosen so that the garment's surface covers about this many of them.
pub const SAMPLES: usize = 8192;

/// A garment's vertices in clusters.
#[derive(Debug, Clone)]
pub struct Clusters {
    /// Per cluster, the vertex that stands for it; ascending.
    pub reps: Vec<usize>,
    /// The members of each cluster (`reps`' order), the representative among them.
    pub members: Bins,
    /// The edge of the grid's cells, for a garment clustered by cells; `None` for one whose
    /// clusters are its positions.
    pub cell: Option<f32>,
}

impl Clusters {
    /// The clusters of a garment at `positions` (rest) with `triangles`, whose copies of a
    /// position are `weld` (each vertex's lowest numbered copy).
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]], weld: &[u32]) -> Clusters {
        let rep = |v: usize| weld.get(v).map_or(v, |r| *r as usize);
        let distinct = (0..positions.len()).filter(|&v| rep(v) == v).count();
        if distinct <= SAMPLES {
            // Every copy with its lowest numbered one.
            let reps: Vec<usize> = (0..positions.len()).filter(|&v| rep(v) == v).collect();
            let mut cluster_of = vec![0usize; positions.len()];
            for (c, &r) in reps.iter().enumerate() {
                cluster_of[r] = c;
            }
            let members = Bins::new(reps.len(), |f| (0..positions.len()).for_each(|v| f(v as u32, cluster_of[rep(v)])));
            return Clusters { reps, members, cell: None };
        }
        let area: f32 = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| positions[v as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum();
        by_cells(positions, (area / SAMPLES as f32).sqrt().max(f32::MIN_POSITIVE))
    }

    /// The cluster count.
    pub fn len(&self) -> usize {
        self.reps.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.reps.is_empty()
    }

    /// Every vertex of the clusters of `choices` (representatives, ascending, and what each
    /// chose) takes the like of its representative's choice: the same share of the body's
    /// weights at its own matched point, or of the same body vertex's. Returns how many
    /// vertices' weights changed.
    pub fn follow_choices(
        &self,
        choices: &[(usize, Choice)],
        weights: &mut garment::GarmentWeights,
        body: &BodySurface<'_>,
    ) -> usize {
        let mut changed = 0;
        for &(rep, choice) in choices {
            let Ok(c) = self.reps.binary_search(&rep) else { continue };
            for &m in self.members.cell(c) {
                let m = m as usize;
                let inf = choice.apply(weights.influences[m], weights.closest[m].as_ref(), body);
                if inf != weights.influences[m] {
                    weights.influences[m] = inf;
                    changed += 1;
                }
            }
        }
        changed
    }

    /// Averages a clustered garment's weights along it, as `skin::edges` does a coarser
    /// garment's along its edges: the representatives' weights over the clusters' own mesh
    /// (the garment's triangles between three clusters), then each vertex's from its
    /// cluster's and the neighbouring clusters', by nearness to their representatives
    /// (falling to nothing at two cells). The transfer jumps where the closest point of the
    /// body jumps (at the groin, across a fold); smoothed at the scale of the clusters, a
    /// fine garment bends like the skin under it, for a few rounds over some thousands of
    /// clusters rather than over every vertex. A garment kept out vertex by vertex is left
    /// as it is.
    pub fn smooth(&self, influences: &mut [Influences], positions: &[Vec3], triangles: &[[u32; 3]], reach: Reach) {
        let Some(cell) = self.cell else { return };
        let mut cluster_of = vec![0u32; influences.len()];
        for c in 0..self.len() {
            for &m in self.members.cell(c) {
                cluster_of[m as usize] = c as u32;
            }
        }
        let mut coarse: Vec<[u32; 3]> = triangles
            .iter()
            .map(|t| t.map(|v| cluster_of[v as usize]))
            .filter(|[a, b, c]| a != b && b != c && c != a)
            .map(|mut t| {
                t.sort_unstable();
                t
            })
            .collect();
        coarse.sort_unstable();
        coarse.dedup();
        let at: Vec<Vec3> = self.reps.iter().map(|&r| positions[r]).collect();
        let mut smoothed: Vec<Influences> = self.reps.iter().map(|&r| influences[r]).collect();
        let own: Vec<u32> = (0..self.len() as u32).collect();
        // Every cluster takes part (any edge over a micrometre): their edges are about a cell long.
        edges::smooth(&mut smoothed, &at, &own, &coarse, Reach { voxel: 1e-6, ..reach });
        let around = Bins::new(self.len(), |f| {
            for &[a, b, c] in &coarse {
                for (p, q) in [(a, b), (b, c), (c, a)] {
                    f(q, p as usize);
                    f(p, q as usize);
                }
            }
        });
        influences.par_iter_mut().enumerate().for_each(|(v, inf)| {
            let c = cluster_of[v];
            let mut near: Vec<u32> = std::iter::once(c).chain(around.cell(c as usize).iter().copied()).collect();
            near.sort_unstable();
            near.dedup();
            let share = |k: u32| (1.0 - positions[v].distance(at[k as usize]) / (2.0 * cell)).max(0.0).powi(2);
            let total: f32 = near.iter().map(|&k| share(k)).sum();
            if total > 0.0 {
                *inf = garment::blend(near.iter().map(|&k| (smoothed[k as usize], share(k) / total)));
            }
        });
    }

    /// How far each of `count` vertices is lifted when every vertex of the clusters of
    /// `lifts` (representatives and how far they are lifted) is lifted as far as its
    /// representative.
    pub fn spread(&self, lifts: &[(usize, f32)], count: usize) -> Vec<f32> {
        let mut amounts = vec![0.0; count];
        for &(rep, amount) in lifts {
            let Ok(c) = self.reps.binary_search(&rep) else { continue };
            for &m in self.members.cell(c) {
                amounts[m as usize] = amount;
            }
        }
        amounts
    }
}

/// The clusters of the cubes of edge `cell`, each stood for by its member nearest the
/// members' mean (the lowest numbered of equally near ones).
fn by_cells(positions: &[Vec3], cell: f32) -> Clusters {
    let lo = positions.iter().fold(Vec3::INFINITY, |lo, p| lo.min(*p));
    // 21 bits a coordinate, as the merged body's.
    let key = |p: Vec3| {
        let c = ((p - lo) / cell).as_uvec3().min(glam::UVec3::splat((1 << 21) - 1));
        (u64::from(c.z) << 42) | (u64::from(c.y) << 21) | u64::from(c.x)
    };
    let mut keyed: Vec<(u64, u32)> = positions.par_iter().enumerate().map(|(v, p)| (key(*p), v as u32)).collect();
    keyed.par_sort_unstable();
    let mut reps: Vec<(usize, usize)> = keyed
        .chunk_by(|a, b| a.0 == b.0)
        .enumerate()
        .map(|(c, run)| {
            let mean = run.iter().fold(Vec3::ZERO, |s, (_, v)| s + positions[*v as usize]) / run.len() as f32;
            let nearest = run
                .iter()
                .map(|(_, v)| *v as usize)
                .min_by(|a, b| positions[*a].distance_squared(mean).total_cmp(&positions[*b].distance_squared(mean)))
                .unwrap_or(run[0].1 as usize);
            (nearest, c)
        })
        .collect();
    // Clusters in the order of their representatives.
    reps.sort_unstable();
    let mut place = vec![0usize; reps.len()];
    for (k, (_, c)) in reps.iter().enumerate() {
        place[*c] = k;
    }
    let runs: Vec<&[(u64, u32)]> = keyed.chunk_by(|a, b| a.0 == b.0).collect();
    let members = Bins::new(reps.len(), |f| {
        for (c, run) in runs.iter().enumerate() {
            run.iter().for_each(|(_, v)| f(*v, place[c]));
        }
    });
    Clusters { reps: reps.into_iter().map(|(r, _)| r).collect(), members, cell: Some(cell) }
}

/// Weights a vertex may take instead of its own to stay out of the body, described so that
/// the other vertices of its cluster can take the like of their own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Choice {
    /// Its own weights.
    Own,
    /// Its own blended with (this much of) the body's at its matched point.
    Skin(f32),
    /// Its own blended with (this much of) one body vertex's.
    Vertex(u32, f32),
}

impl Choice {
    /// The weights `own` of a vertex matched to `closest` take by this choice.
    pub fn apply(self, own: Influences, closest: Option<&garment::Closest>, body: &BodySurface<'_>) -> Influences {
        let towards = |other: Influences, share: f32| {
            if share >= 1.0 {
                other
            } else {
                garment::blend([(own, 1.0 - share), (other, share)])
            }
        };
        match self {
            Choice::Own => own,
            Choice::Skin(share) => closest.map_or(own, |c| towards(garment::influences_at(body, c), share)),
            Choice::Vertex(k, share) => towards(body.influences[k as usize], share),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skin::garment::Closest;

    /// A grid of 200 x 200 points 1 mm apart in the plane z = 0, in triangles.
    fn grid() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let points = (0..40_000).map(|i| Vec3::new((i % 200) as f32, (i / 200) as f32, 0.0) * 1e-3).collect();
        let triangles = (0..199u32)
            .flat_map(|y| {
                (0..199u32).flat_map(move |x| {
                    let v = y * 200 + x;
                    [[v, v + 1, v + 201], [v, v + 201, v + 200]]
                })
            })
            .collect();
        (points, triangles)
    }

    #[test]
    fn a_coarse_garment_is_its_own_clusters_and_a_fine_one_is_clustered_by_cells() {
        // A strip of 3 x 2 positions, the last a copy of the first.
        let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::ONE, Vec3::ZERO];
        let clusters = Clusters::new(&positions, &[[0, 1, 2]], &[0, 1, 2, 3, 0]);
        assert_eq!(clusters.reps, vec![0, 1, 2, 3]);
        assert_eq!(clusters.members.cell(0), &[0, 4]);
        assert_eq!(clusters.members.cell(3), &[3]);
        // A grid of 200 x 200 points 1 mm apart, 0.04 m^2: cells of about 2.2 mm.
        let (fine, triangles) = grid();
        let weld: Vec<u32> = (0..40_000).collect();
        let clusters = Clusters::new(&fine, &triangles, &weld);
        assert!(clusters.len() > SAMPLES / 2 && clusters.len() < 2 * SAMPLES, "{}", clusters.len());
        assert!(clusters.reps.windows(2).all(|w| w[0] < w[1]));
        // Every vertex in one cluster, near its representative.
        let mut seen = vec![0; fine.len()];
        for (c, &r) in clusters.reps.iter().enumerate() {
            assert!(clusters.members.cell(c).contains(&(r as u32)));
            for &m in clusters.members.cell(c) {
                seen[m as usize] += 1;
                assert!(fine[m as usize].distance(fine[r]) < 5e-3);
            }
        }
        assert!(seen.iter().all(|s| *s == 1));
    }

    #[test]
    fn members_follow_their_representatives_choice_with_their_own_skin() {
        // A body triangle in the plane z = 0 with a joint a corner; two garment vertices over
        // it, 1 cm up, in one cluster, on joint 3.
        let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let influences = vec![Influences::single(0), Influences::single(1), Influences::single(2)];
        let body = BodySurface { positions: &positions, triangles: &[[0, 1, 2]], influences: &influences };
        let over = |x: f32, y: f32| Closest {
            triangle: 0,
            bary: Vec3::new(1.0 - x - y, x, y),
            point: Vec3::new(x, y, 0.0),
            distance: 0.01,
        };
        let mut weights = garment::GarmentWeights {
            influences: vec![Influences::single(3); 2],
            matched: vec![true, true],
            closest: vec![Some(over(0.0, 0.0)), Some(over(1.0, 0.0))],
        };
        let clusters = Clusters { reps: vec![0], members: Bins::new(1, |f| (0..2).for_each(|v| f(v, 0))), cell: None };
        // Each takes the skin at its own matched point: corner 0's joint and corner 1's.
        assert_eq!(clusters.follow_choices(&[(0, Choice::Skin(1.0))], &mut weights, &body), 2);
        assert_eq!(weights.influences, [Influences::single(0), Influences::single(1)]);
        // Both take body vertex 2's, halfway.
        assert_eq!(clusters.follow_choices(&[(0, Choice::Vertex(2, 0.5))], &mut weights, &body), 2);
        assert_eq!(weights.influences[0], garment::blend([(Influences::single(0), 0.5), (Influences::single(2), 0.5)]));
        // A representative with no choice changes nothing.
        assert_eq!(clusters.follow_choices(&[(1, Choice::Skin(1.0))], &mut weights, &body), 0);
        // Both lifted as far as their representative, the others not at all.
        assert_eq!(clusters.spread(&[(0, 0.02)], 3), [0.02, 0.02, 0.0]);
    }

    #[test]
    fn a_fine_garment_is_smoothed_across_a_step_in_its_weights_and_a_coarse_one_is_not() {
        // The 200 x 200 grid of 1 mm, on joint 1 left of x = 0.1 and joint 2 right of it.
        let (fine, triangles) = grid();
        let step: Vec<Influences> = fine.iter().map(|p| Influences::single(if p.x < 0.1 { 1 } else { 2 })).collect();
        let share_of_1 = |inf: &Influences| {
            inf.joints().iter().zip(inf.weights()).filter(|(j, _)| **j == 1).map(|(_, w)| w).sum::<f32>()
        };
        let largest_jump = |influences: &[Influences]| {
            (0..40_000usize)
                .filter(|v| v % 200 < 199)
                .map(|v| (share_of_1(&influences[v]) - share_of_1(&influences[v + 1])).abs())
                .fold(0.0f32, f32::max)
        };
        let weld: Vec<u32> = (0..40_000).collect();
        let clusters = Clusters::new(&fine, &triangles, &weld);
        let mut smoothed = step.clone();
        clusters.smooth(&mut smoothed, &fine, &triangles, Reach::for_stature(1.75));
        assert_eq!(largest_jump(&step), 1.0);
        assert!(largest_jump(&smoothed) < 0.2, "{}", largest_jump(&smoothed));
        // Far from the step, as it was; at it, shared.
        assert_eq!(smoothed[100 * 200], step[100 * 200]);
        let at_step = share_of_1(&smoothed[100 * 200 + 100]);
        assert!(at_step > 0.2 && at_step < 0.8, "{at_step}");
        // Kept out vertex by vertex, a garment keeps its weights.
        let coarse = Clusters::new(&fine[..400], &triangles[..0], &weld[..400]);
        let mut kept = step[..400].to_vec();
        coarse.smooth(&mut kept, &fine[..400], &[], Reach::for_stature(1.75));
        assert_eq!(kept, step[..400]);
    }
}
