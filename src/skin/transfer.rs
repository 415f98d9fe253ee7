//! Weights carried from weighted vertices to others: each takes the influences of the
//! nearest weighted vertex, found on a uniform grid.

use std::collections::HashMap;

use glam::Vec3;

use super::Influences;

/// Grid cell size, as a fraction of stature (2%: about 3.5 cm on an adult).
const CELL_FRACTION: f32 = 0.02;

/// How many rings of cells the search walks out before it gives up on nearer ones.
const MAX_RINGS: i32 = 64;

/// For each point of `to`, the influences of the nearest point of `from` (ties: the first
/// in `from`). `from` must not be empty.
pub fn nearest(from: &[(Vec3, Influences)], to: &[Vec3], stature_m: f32) -> Vec<Influences> {
    let cell = CELL_FRACTION * stature_m.max(0.1);
    let key = |p: Vec3| ((p.x / cell).floor() as i32, (p.y / cell).floor() as i32, (p.z / cell).floor() as i32);
    let mut grid: HashMap<(i32, i32, i32), Vec<usize>> = HashMap::new();
    for (i, (p, _)) in from.iter().enumerate() {
        grid.entry(key(*p)).or_default().push(i);
    }
    to.iter()
        .map(|&p| {
            let (cx, cy, cz) = key(p);
            let mut best: Option<(f32, usize)> = None;
            for ring in 0..MAX_RINGS {
                for dx in -ring..=ring {
                    for dy in -ring..=ring {
                        for dz in -ring..=ring {
                            if dx.abs().max(dy.abs()).max(dz.abs()) != ring {
                                continue;
                            }
                            for &k in grid.get(&(cx + dx, cy + dy, cz + dz)).map_or(&[][..], Vec::as_slice) {
                                let d = from[k].0.distance_squared(p);
                                if best.is_none_or(|b| d < b.0) {
                                    best = Some((d, k));
                                }
                            }
                        }
                    }
                }
                // A ring further out cannot hold anything nearer than the found one's distance.
                if best.is_some_and(|(d, _)| d.sqrt() < ring as f32 * cell) {
                    break;
                }
            }
            from.get(best.map_or(0, |b| b.1)).map_or(Influences::NONE, |f| f.1)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_point_takes_the_nearest_weights() {
        let from = [(Vec3::ZERO, Influences::single(1)), (Vec3::new(1.0, 0.0, 0.0), Influences::single(2))];
        let to = [Vec3::new(0.2, 0.1, 0.0), Vec3::new(0.9, -0.3, 0.0), Vec3::new(3.0, 0.0, 0.0)];
        let got = nearest(&from, &to, 1.7);
        assert_eq!(got, vec![Influences::single(1), Influences::single(2), Influences::single(2)]);
    }
}
