//! Coincident vertices: per position, the first position bit for bit the same. The scan's
//! pieces and the check's edge strain both see a seam's copies as one vertex this way. A
//! leaf: it uses nothing of the crate.

use glam::Vec3;
use rayon::prelude::*;

/// Per position, the first (lowest-numbered) position with the same bits. Sorting by
/// position, then index, puts coincident positions side by side; each takes the first of
/// its run.
pub fn weld(positions: &[Vec3]) -> Vec<u32> {
    // The keys beside their numbers, so that sorting reads memory in order.
    let mut order: Vec<([u32; 3], u32)> =
        positions.par_iter().enumerate().map(|(i, p)| (p.to_array().map(f32::to_bits), i as u32)).collect();
    order.par_sort_unstable();
    let mut weld = vec![0u32; positions.len()];
    for run in order.chunk_by(|a, b| a.0 == b.0) {
        for &(_, i) in run {
            weld[i as usize] = run[0].1;
        }
    }
    weld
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
    }
}
