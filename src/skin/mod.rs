//! Skin weights (DESIGN §4): up to four (joint, weight) influences per vertex of the body.
//!
//! Takes the body in scene space with its measured parts and the coincided skeleton; returns
//! `SkinWeights`. The limb chains are built once (`chains`); a `Method` weights the
//! body's own vertices (`smooth`: a voxel field, the default; `paper`: the paper's regions
//! and equal shares); every other vertex (detached pieces) takes its weights from the weighted
//! ones by `transfer`; smooth weights are then averaged along the mesh's edges (`edges`).

use std::collections::BTreeMap;

use glam::{Mat4, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::body::measure::Part;
use crate::bvh::{Bvh, JointId};
use crate::fit::Fit;

pub mod chains;
pub mod edges;
pub mod garment;
pub mod paper;
pub mod smooth;
pub mod solid;
pub mod transfer;

pub use chains::Chains;

/// How far a vertex's weights may sum from 1: the glTF validator's 2e-7 per non-zero
/// weight, for four weights.
pub const WEIGHT_SUM_TOLERANCE: f32 = 4.0 * 2e-7;

/// One vertex's influences. Invariant: weights sorted descending and summing to 1 within
/// [`WEIGHT_SUM_TOLERANCE`] (or all zero for [`Influences::NONE`]); unused slots are
/// (joint 0, weight 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Influences {
    joints: [u16; 4],
    weights: [f32; 4],
}

impl Influences {
    /// No influence: a vertex not weighted yet.
    pub const NONE: Influences = Influences { joints: [0; 4], weights: [0.0; 4] };

    /// The whole vertex on one joint.
    pub fn single(joint: u16) -> Influences {
        Influences { joints: [joint, 0, 0, 0], weights: [1.0, 0.0, 0.0, 0.0] }
    }

    /// Shared equally between two joints, the higher index first.
    pub fn halves(a: u16, b: u16) -> Influences {
        Influences { joints: [a.max(b), a.min(b), 0, 0], weights: [0.5, 0.5, 0.0, 0.0] }
    }

    /// The four largest of `pairs` (joint, weight; each joint at most once), kept so that
    /// weights stay continuous where the set of four changes: the fifth largest is
    /// subtracted from each before they are renormalised, so a joint enters or leaves the
    /// four at weight 0. Non-positive and non-finite weights are ignored; ties go to the
    /// lower joint. `NONE` when nothing is left.
    pub fn top_four(pairs: impl IntoIterator<Item = (u16, f32)>) -> Influences {
        // The five largest, in order, found in one pass.
        let mut top = [(0u16, 0.0f32); 5];
        let mut found = 0;
        let before = |a: (u16, f32), b: (u16, f32)| a.1 > b.1 || (a.1 == b.1 && a.0 < b.0);
        for pair in pairs.into_iter().filter(|p| p.1 > 0.0 && p.1.is_finite()) {
            if found == 5 && !before(pair, top[4]) {
                continue;
            }
            let mut k = found.min(4);
            while k > 0 && before(pair, top[k - 1]) {
                top[k] = top[k - 1];
                k -= 1;
            }
            top[k] = pair;
            found = (found + 1).min(5);
        }
        let fifth = if found == 5 { top[4].1 } else { 0.0 };
        let mut kept = [(0u16, 0.0f32); 4];
        let mut n = 0;
        for &(j, w) in top.iter().take(found.min(4)) {
            if w > fifth {
                kept[n] = (j, w - fifth);
                n += 1;
            }
        }
        if n == 0 && found > 0 {
            // Five or more equal weights: no continuous choice exists, keep the first four.
            n = found.min(4);
            kept[..n].copy_from_slice(&top[..n]);
        }
        let sum: f32 = kept[..n].iter().map(|p| p.1).sum();
        if n == 0 || sum.is_nan() || sum <= 0.0 {
            return Influences::NONE;
        }
        let mut out = Influences::NONE;
        for (k, (j, w)) in kept[..n].iter().enumerate() {
            (out.joints[k], out.weights[k]) = (*j, w / sum);
        }
        out
    }

    /// Adds `share` of each of these weights to its joint's entry of `pairs` (joint, weight),
    /// making the entry if there is none: a weighted sum of several vertices' influences,
    /// for [`Influences::top_four`] to cut back to four.
    pub fn add_to(&self, pairs: &mut Vec<(u16, f32)>, share: f32) {
        for (j, w) in self.joints.into_iter().zip(self.weights) {
            if w > 0.0 {
                match pairs.iter_mut().find(|p| p.0 == j) {
                    Some(p) => p.1 += share * w,
                    None => pairs.push((j, share * w)),
                }
            }
        }
    }

    /// The joint indices (BVH joint ids), four slots.
    pub fn joints(&self) -> [u16; 4] {
        self.joints
    }

    /// The weights, four slots.
    pub fn weights(&self) -> [f32; 4] {
        self.weights
    }

    /// Linear blend skinning of `p`: the weighted sum of `skinning` (one matrix per joint,
    /// `model_from_joint * joint_from_model`) applied to it, over the non-zero weights.
    pub fn skin_point(&self, p: Vec3, skinning: &[Mat4]) -> Vec3 {
        let mut out = Vec3::ZERO;
        for (j, w) in self.joints.into_iter().zip(self.weights) {
            if w != 0.0 {
                out += w * skinning[j as usize].transform_point3(p);
            }
        }
        out
    }

    /// Whether the invariant holds.
    pub fn holds(&self) -> bool {
        let w = self.weights;
        let sorted = w.windows(2).all(|p| p[0] >= p[1]);
        let unused_clean = w.iter().zip(&self.joints).all(|(w, j)| *w > 0.0 || *j == 0);
        let sum = w.iter().sum::<f32>();
        sorted && unused_clean && ((sum - 1.0).abs() <= WEIGHT_SUM_TOLERANCE || *self == Influences::NONE)
    }
}

/// The weighting method for the body's own vertices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Smooth: distances from each bone measured inside the voxelised body, a falloff, the
    /// four largest kept continuously (`smooth`).
    #[default]
    Smooth,
    /// The paper's: rigid regions bounded by planes at the joints, equal shares in a band
    /// around each boundary (`paper`).
    Paper,
}

/// Per-vertex influences of the whole mesh, and how they came about.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SkinWeights {
    /// One per vertex of the mesh, each meeting the [`Influences`] invariant and none
    /// [`Influences::NONE`].
    pub influences: Vec<Influences>,
    /// The method that weighted the body.
    pub method: Method,
    /// Vertices the method left unweighted (loose pieces off the body) that took their
    /// weights by transfer from the nearest weighted vertex.
    pub transferred: usize,
}

/// What the weights are like (`--report`'s `weights`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WeightReport {
    /// `smooth` or `paper`.
    pub method: &'static str,
    /// Vertices with 1, 2, 3 and 4 influences.
    pub influences_per_vertex: [usize; 4],
    /// Vertices per joint that weighs most on them (by the BVH's joint names).
    pub vertices_per_joint: BTreeMap<String, usize>,
    /// Vertices weighted by transfer (loose pieces off the body).
    pub transferred: usize,
}

impl SkinWeights {
    /// The report of these weights; `bvh` names the joints.
    pub fn report(&self, bvh: &Bvh) -> WeightReport {
        // Counted by joint, then named: a million vertices look up no name.
        let mut influences_per_vertex = [0; 4];
        let mut per_joint = vec![0usize; bvh.joints.len()];
        for inf in &self.influences {
            let used = inf.weights().iter().filter(|w| **w > 0.0).count();
            if let Some(slot) = used.checked_sub(1) {
                influences_per_vertex[slot] += 1;
                per_joint[usize::from(inf.joints()[0])] += 1;
            }
        }
        let mut vertices_per_joint: BTreeMap<String, usize> = BTreeMap::new();
        for (k, &n) in per_joint.iter().enumerate().filter(|(_, n)| **n > 0) {
            *vertices_per_joint.entry(bvh.joint(JointId(k as u16)).name.clone()).or_insert(0) += n;
        }
        WeightReport {
            method: match self.method {
                Method::Smooth => "smooth",
                Method::Paper => "paper",
            },
            influences_per_vertex,
            vertices_per_joint,
            transferred: self.transferred,
        }
    }
}

/// The body as the weights take it: scene space, every vertex of the scan.
#[derive(Debug, Clone, Copy)]
pub struct Body<'a> {
    /// Positions, scene space.
    pub positions: &'a [Vec3],
    /// Per vertex, its welded representative (the first vertex at its position).
    pub weld: &'a [u32],
    /// The scan's triangles.
    pub triangles: &'a [[u32; 3]],
    /// Per vertex, its body part (`None` for other pieces).
    pub parts: &'a [Option<Part>],
    /// Floor to crown, metres.
    pub stature_m: f32,
}

/// Weights every vertex of `body`: the body's own (`parts[i]` is `Some`) by `method`, and
/// whatever the method leaves unweighted (loose pieces) by transfer from the nearest weighted
/// vertex; smooth weights are then averaged along the mesh's edges ([`edges`]). Should the
/// method weight nothing (no bone to weight by), every vertex goes to the first joint, the
/// root.
pub fn compute(method: Method, bvh: &Bvh, fit: &Fit, body: &Body<'_>) -> SkinWeights {
    let Body { positions, weld, triangles, parts, stature_m } = *body;
    let chains = Chains::new(bvh, fit);
    let mut influences = match method {
        Method::Smooth => smooth::weigh(&chains, positions, triangles, parts, stature_m),
        Method::Paper => paper::weigh(&chains, positions, parts, stature_m),
    };
    // Usually every vertex is weighted: the two lists are made only when some is not.
    let unweighted: Vec<usize> =
        (0..positions.len()).into_par_iter().filter(|&i| influences[i] == Influences::NONE).collect();
    let any_weighted = unweighted.len() < positions.len();
    if !any_weighted {
        influences.fill(Influences::single(0));
    } else if !unweighted.is_empty() {
        let from: Vec<(Vec3, Influences)> = (0..positions.len())
            .filter(|&i| influences[i] != Influences::NONE)
            .map(|i| (positions[i], influences[i]))
            .collect();
        let to: Vec<Vec3> = unweighted.iter().map(|&i| positions[i]).collect();
        for (i, inf) in unweighted.iter().zip(transfer::nearest(&from, &to, stature_m)) {
            influences[*i] = inf;
        }
    }
    if method == Method::Smooth && any_weighted {
        edges::smooth(&mut influences, positions, weld, triangles, edges::Reach::for_stature(stature_m));
    }
    SkinWeights { influences, method, transferred: if any_weighted { unweighted.len() } else { 0 } }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_four_largest_are_kept_with_the_fifth_taken_off() {
        let got = Influences::top_four([(3, 0.1), (1, 0.4), (7, 0.2), (2, 0.15), (9, 0.15)]);
        // Fifth largest 0.1: 0.3, 0.1, 0.05, 0.05 of 0.5.
        assert_eq!(got.joints(), [1, 7, 2, 9]);
        let want = [0.6, 0.2, 0.1, 0.1];
        assert!(got.weights().iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-6), "{got:?}");
        assert!(got.holds());
        // A joint entering the four comes in at weight 0: just below and just above the
        // fifth place give the same influences to within the step.
        let below = Influences::top_four([(1, 0.5), (2, 0.2), (3, 0.1), (4, 0.10001), (5, 0.09999), (6, 0.001)]);
        let above = Influences::top_four([(1, 0.5), (2, 0.2), (3, 0.1), (4, 0.09999), (5, 0.10001), (6, 0.001)]);
        assert_ne!(below.joints(), above.joints());
        let weight_of = |inf: Influences, j: u16| {
            inf.joints().iter().zip(inf.weights()).filter(|(k, _)| **k == j).map(|(_, w)| w).sum::<f32>()
        };
        for j in 1..=6 {
            assert!((weight_of(below, j) - weight_of(above, j)).abs() < 1e-3, "joint {j}: {below:?} {above:?}");
        }
    }

    #[test]
    fn fewer_than_five_are_only_renormalised_and_nothing_is_none() {
        let got = Influences::top_four([(4, 2.0), (1, 2.0)]);
        assert_eq!(got.joints(), [1, 4, 0, 0]);
        assert_eq!(got.weights(), [0.5, 0.5, 0.0, 0.0]);
        assert_eq!(Influences::top_four([(1, 0.0), (2, f32::NAN)]), Influences::NONE);
        let equal = Influences::top_four((0..6).map(|j| (j, 1.0)));
        assert_eq!(equal.joints(), [0, 1, 2, 3]);
        assert!(equal.holds());
    }
}
