//! Skin weights (DESIGN §4): up to four (joint, weight) influences per vertex of the body.
//!
//! Takes the body in scene space with its measured parts and the coincided skeleton; returns
//! `SkinWeights`. The limb chains are built once (`chains`); a `Method` weights the
//! body's own vertices (`paper`: the paper's regions and equal shares); every other vertex
//! (detached pieces today) takes its weights from the weighted ones by `transfer`.

use std::collections::BTreeMap;

use glam::Vec3;

use crate::body::measure::Part;
use crate::bvh::Bvh;
use crate::fit::Fit;

pub mod chains;
pub mod paper;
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

    /// The joint indices (BVH joint ids), four slots.
    pub fn joints(&self) -> [u16; 4] {
        self.joints
    }

    /// The weights, four slots.
    pub fn weights(&self) -> [f32; 4] {
        self.weights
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
    /// The paper's: rigid regions bounded by planes at the joints, equal shares in a band
    /// around each boundary.
    #[default]
    Paper,
}

/// Per-vertex influences of the whole mesh, and how they came about.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SkinWeights {
    /// One per vertex of the mesh, each meeting the [`Influences`] invariant and none
    /// [`Influences::NONE`].
    pub influences: Vec<Influences>,
    /// Vertices per region (the name of the region's joint; `(attached pieces)` for those
    /// weighted by transfer).
    pub regions: BTreeMap<String, usize>,
}

/// Weights every vertex: the body's (`parts[i]` is `Some`) by `method`, the rest by
/// transfer from the nearest body vertex.
pub fn compute(
    method: Method,
    bvh: &Bvh,
    fit: &Fit,
    positions: &[Vec3],
    parts: &[Option<Part>],
    stature_m: f32,
) -> SkinWeights {
    let chains = Chains::new(bvh, fit);
    let mut weights = match method {
        Method::Paper => paper::weigh(bvh, &chains, positions, parts, stature_m),
    };
    let (weighted, unweighted): (Vec<usize>, Vec<usize>) = (0..positions.len()).partition(|&i| parts[i].is_some());
    if !unweighted.is_empty() && !weighted.is_empty() {
        let from: Vec<(Vec3, Influences)> = weighted.iter().map(|&i| (positions[i], weights.influences[i])).collect();
        let to: Vec<Vec3> = unweighted.iter().map(|&i| positions[i]).collect();
        for (i, inf) in unweighted.iter().zip(transfer::nearest(&from, &to, stature_m)) {
            weights.influences[*i] = inf;
        }
        *weights.regions.entry("(attached pieces)".into()).or_insert(0) += unweighted.len();
    }
    weights
}
