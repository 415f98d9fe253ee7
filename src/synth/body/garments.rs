//! Garments for generated bodies: a pair of trousers as an offset surface of the body's
//! own torso and legs.

use glam::Vec3;

use super::{design, polygonise, sample_params, Body, Design, Params, Shell};
use crate::body::joint::Skeleton;

/// A pair of trousers for the body `params` describes, in the same scene space: a surface
/// 0.8% of stature out from the torso and the legs (1% at the waistband, the top 2% of
/// stature), from just below the waist down to 3% of stature above the ankles, open at the
/// waist and at both hems; about `vertices` vertices.
pub fn trousers(params: &Params, vertices: usize) -> Body {
    let body = design(params);
    let h = params.stature_m;
    let shell = Shell {
        clearance: 0.008 * h,
        band: 0.02 * h,
        band_extra: 0.002 * h,
        hem_y: body.ankle_y + 0.03 * h,
        top_y: body.waist_y - 0.02 * h,
    };
    let d = Design {
        solids: body.legwear.iter().map(|&i| body.solids[i]).collect(),
        joints: Skeleton::default(),
        shell: Some(shell),
        ..body
    };
    // The shell over the hips and legs is about 0.26 h^2, two fifths of a body's area.
    let area = 0.264 * h * h;
    let cell = (area / (vertices.max(500) as f32 / 4.1)).sqrt();
    let (positions, triangles) = polygonise(&d, cell);
    // The cut ends are caps on the two planes; without them the trousers are open there.
    let on_cut = |p: Vec3| (p.y - shell.hem_y).abs() < 1e-4 * h || (p.y - shell.top_y).abs() < 1e-4 * h;
    let triangles: Vec<[u32; 3]> =
        triangles.into_iter().filter(|t| !t.iter().all(|&v| on_cut(positions[v as usize]))).collect();
    let (positions, triangles) = compact(&positions, &triangles);
    Body { positions, triangles, joints: Skeleton::default() }
}

/// The vertices the triangles use, in their order, and the triangles renumbered.
fn compact(positions: &[Vec3], triangles: &[[u32; 3]]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut index = vec![u32::MAX; positions.len()];
    let mut kept = Vec::new();
    let triangles = triangles
        .iter()
        .map(|t| {
            t.map(|v| {
                if index[v as usize] == u32::MAX {
                    index[v as usize] = kept.len() as u32;
                    kept.push(positions[v as usize]);
                }
                index[v as usize]
            })
        })
        .collect();
    (kept, triangles)
}

/// `samples/trousers.obj`: the mannequin's trousers, about 8,000 vertices.
pub fn sample_trousers() -> Body {
    trousers(&sample_params(), 8_000)
}
