//! The skin under each garment vertex, followed through the motion: the closest point of the
//! body's surface at rest, carried by the body's own deformation (its triangle posed, the
//! same barycentric coordinates) and lifted off it along the posed triangle's normal as far
//! as the garment vertex lay off it at rest: where the vertex would be if it rode its skin.
//!
//! Such a marker stays outside its own skin whatever the motion, since it rides on it; it is
//! inside the posed body only where another part of the body has come over that place (an
//! arm against the hip, one thigh into the other). A garment vertex inside the body whose
//! marker is outside has left the skin it covers: that is what the garment's weights decide.
//! A vertex whose marker is inside cannot be outside with any weights that follow its skin:
//! linear blend skinning allows no better.

use glam::Vec3;
use rayon::prelude::*;

use crate::closest::{bounds, Closest, TriangleTree};

/// How far from the body a garment vertex may be and still have skin under it, as a
/// fraction of the body's height (as far as the garment transfer matches).
pub const REACH_FRACTION: f32 = 0.04;

/// The least lift of a marker off the skin, metres, for garment vertices lying on it.
pub const LEAST_LIFT_M: f32 = 1e-3;

/// A garment vertex's skin: a point of a body triangle and the lift off it.
#[derive(Debug, Clone, Copy)]
struct Marker {
    triangle: u32,
    bary: Vec3,
    /// Along the triangle's normal (signed: towards the garment vertex at rest).
    lift: f32,
}

/// The skin under the vertices of one garment, found for all of them or as they are asked
/// for.
#[derive(Debug, Clone)]
pub struct SkinUnder {
    markers: Vec<Option<Marker>>,
    /// Per vertex, whether its skin has been looked for.
    known: Vec<bool>,
    /// How far from the body a vertex may be and still have skin under it, metres.
    reach: f32,
}

impl SkinUnder {
    /// The skin under each of `garment` (rest positions) on the body's closed `surface`
    /// (`body` its rest positions); none for a vertex farther than [`REACH_FRACTION`] of the
    /// body's height.
    pub fn new(body: &[Vec3], surface: &[[u32; 3]], garment: &[Vec3]) -> SkinUnder {
        let mut under = SkinUnder::unknown(body, surface, garment.len());
        under.find(body, surface, garment, &(0..garment.len()).collect::<Vec<_>>());
        under
    }

    /// The skin under none of `count` vertices yet: [`SkinUnder::find`] looks for it.
    pub fn unknown(body: &[Vec3], surface: &[[u32; 3]], count: usize) -> SkinUnder {
        let (lo, hi) = surface
            .par_iter()
            .flat_map_iter(|t| t.iter().map(|&v| body[v as usize].y))
            .fold(|| (f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), y| (lo.min(y), hi.max(y)))
            .reduce(|| (f32::INFINITY, f32::NEG_INFINITY), |a, b| (a.0.min(b.0), a.1.max(b.1)));
        SkinUnder { markers: vec![None; count], known: vec![false; count], reach: REACH_FRACTION * (hi - lo).max(0.0) }
    }

    /// Looks for the skin under those of `vertices` (of `garment`, rest positions) not yet
    /// looked for, as [`SkinUnder::new`] does for all.
    pub fn find(&mut self, body: &[Vec3], surface: &[[u32; 3]], garment: &[Vec3], vertices: &[usize]) {
        let todo: Vec<usize> = vertices.iter().copied().filter(|&v| !self.known[v]).collect();
        if !todo.is_empty() {
            let (lo, hi) = bounds(todo.iter().map(|&v| garment[v]));
            self.find_in(&self.tree(body, surface, lo, hi), garment, &todo);
        }
    }

    /// The tree of the body's triangles that vertices between `lo` and `hi` may have under
    /// them, for [`SkinUnder::find_in`].
    pub fn tree<'a>(&self, body: &'a [Vec3], surface: &'a [[u32; 3]], lo: Vec3, hi: Vec3) -> TriangleTree<'a> {
        TriangleTree::within(body, surface, lo - self.reach, hi + self.reach)
    }

    /// As [`SkinUnder::find`], in `tree` ([`SkinUnder::tree`] over a box that holds the
    /// vertices): a caller that asks again and again builds it once.
    pub fn find_in(&mut self, tree: &TriangleTree<'_>, garment: &[Vec3], vertices: &[usize]) {
        let todo: Vec<usize> = vertices.iter().copied().filter(|&v| !self.known[v]).collect();
        let points: Vec<Vec3> = todo.iter().map(|&v| garment[v]).collect();
        let found: Vec<Option<Marker>> = tree
            .closest_each(&points, self.reach)
            .into_par_iter()
            .zip(points)
            .map(|(c, p)| Some(marker(tree.positions(), tree.triangles(), p, &c?)))
            .collect();
        for (v, m) in todo.into_iter().zip(found) {
            (self.markers[v], self.known[v]) = (m, true);
        }
    }

    /// The skin under each of `vertices` (of `garment`) from its closest point of `surface`
    /// (`closest`, per vertex of `garment`; `None` for none within reach), as
    /// [`SkinUnder::new`] finds them. The other vertices have none, and are not looked for.
    pub fn from_closest(
        body: &[Vec3],
        surface: &[[u32; 3]],
        garment: &[Vec3],
        closest: &[Option<Closest>],
        vertices: &[usize],
    ) -> SkinUnder {
        let found: Vec<Option<Marker>> =
            vertices.par_iter().map(|&v| Some(marker(body, surface, garment[v], closest[v].as_ref()?))).collect();
        let mut markers = vec![None; garment.len()];
        for (&v, m) in vertices.iter().zip(found) {
            markers[v] = m;
        }
        SkinUnder { markers, known: vec![true; garment.len()], reach: f32::INFINITY }
    }

    /// Vertex `v`'s marker on the body posed at `posed`, if it has skin under it (and it has
    /// been looked for).
    pub fn at(&self, v: usize, posed: &[Vec3], surface: &[[u32; 3]]) -> Option<Vec3> {
        self.at_with(v, surface, |k| posed[k as usize])
    }

    /// As [`SkinUnder::at`], the posed body's vertex `k` being at `corner(k)`: only the three
    /// corners under the vertex are asked for.
    pub fn at_with(&self, v: usize, surface: &[[u32; 3]], corner: impl Fn(u32) -> Vec3) -> Option<Vec3> {
        let m = self.markers.get(v)?.as_ref()?;
        let [a, b, c] = surface[m.triangle as usize].map(corner);
        Some(a * m.bary.x + b * m.bary.y + c * m.bary.z + normal(a, b, c) * m.lift)
    }
}

/// The marker of a garment vertex at `p` whose closest body point is `c`.
fn marker(body: &[Vec3], surface: &[[u32; 3]], p: Vec3, c: &Closest) -> Marker {
    let normal = face_normal(body, surface[c.triangle as usize]);
    let side = if (p - c.point).dot(normal) < 0.0 { -1.0 } else { 1.0 };
    Marker { triangle: c.triangle, bary: c.bary, lift: side * c.distance.max(LEAST_LIFT_M) }
}

fn face_normal(positions: &[Vec3], t: [u32; 3]) -> Vec3 {
    let [a, b, c] = t.map(|k| positions[k as usize]);
    normal(a, b, c)
}

fn normal(a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    (b - a).cross(c - a).normalize_or_zero()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    #[test]
    fn a_marker_rides_its_skin_as_far_out_as_the_cloth() {
        // A square of skin facing +z, 1 m tall, and a cloth point 2 cm over it; another 1 m off.
        let body = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        let surface = [[0, 1, 2], [0, 2, 3]];
        let under = SkinUnder::new(&body, &surface, &[Vec3::new(0.25, 0.5, 0.02), Vec3::new(0.5, 0.5, 1.0)]);
        assert!(under.at(1, &body, &surface).is_none(), "the far point has no skin under it");
        let at = under.at(0, &body, &surface).unwrap_or(Vec3::NAN);
        assert!(at.distance(Vec3::new(0.25, 0.5, 0.02)) < 1e-6, "{at}");
        // The skin turned a quarter about y and moved: the marker turns and moves with it.
        let turn = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        let posed: Vec<Vec3> = body.iter().map(|p| turn * *p + Vec3::splat(3.0)).collect();
        let at = under.at(0, &posed, &surface).unwrap_or(Vec3::NAN);
        let expected = turn * Vec3::new(0.25, 0.5, 0.02) + Vec3::splat(3.0);
        assert!(at.distance(expected) < 1e-5, "{at} vs {expected}");
    }
}
