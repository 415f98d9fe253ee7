//! Coincident vertices: per position, the first position bit for bit the same. The scan's
//! pieces and the check's edge strain both see a seam's copies as one vertex this way. A
//! leaf: it uses nothing of the crate.

use glam::Vec3;
use rayon::prelude::*;

/// Per position, the first (lowest-numbered) position with the same bits. Sorting by
/// position, then index, puts coincident positions side by side; each takes the first of
/// its run.
pub fn weld(positions: &[Vec3]) -> Vec<u32> {
    let order = sorted_keys(positions);
    let mut weld = vec![0u32; positions.len()];
    for run in order.chunk_by(|a, b| a >> 32 == b >> 32) {
        for &key in run {
            weld[key as u32 as usize] = run[0] as u32;
        }
    }
    weld
}

/// Each position's bits (x, y, z) and its number as one key, sorted: coincident positions
/// side by side, the lowest-numbered first. Plain numbers sort faster than tuples, and the
/// keys beside their numbers read memory in order (a million positions: 30-50 ms against
/// 49-72 ms as `([u32; 3], u32)` pairs).
pub fn sorted_keys(positions: &[Vec3]) -> Vec<u128> {
    let mut keys: Vec<u128> = positions
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let [x, y, z] = p.to_array().map(|c| u128::from(c.to_bits()));
            x << 96 | y << 64 | z << 32 | i as u128
        })
        .collect();
    keys.par_sort_unstable();
    keys
}

/// A key of [`sorted_keys`] as the position's bits and its number.
pub fn split_key(key: u128) -> ([u32; 3], u32) {
    ([(key >> 96) as u32, (key >> 64) as u32, (key >> 32) as u32], key as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copies_take_the_first_of_their_position() {
        let p = [Vec3::X, Vec3::Y, Vec3::X, Vec3::ZERO, Vec3::Y, Vec3::X, Vec3::new(-0.0, 0.0, 0.0)];
        // -0.0 is not 0.0 bit for bit: a distinct position.
        assert_eq!(weld(&p), [0, 1, 0, 3, 1, 0, 6]);
        assert!(weld(&[]).is_empty());
        let keys = sorted_keys(&p);
        assert_eq!(split_key(keys[0]), ([0, 0, 0], 3));
        assert_eq!(split_key(keys[6]), ([(-0.0f32).to_bits(), 0, 0], 6));
    }
}
