//! How much a skinned mesh stretches: the edge strain `|ln(l / l0)|` of every edge of the
//! welded mesh (vertices at the same stored position, the copies a UV or normal seam makes,
//! are one), and the share of triangles that collapse below a quarter of their rest area.
//! `docs/ARCHITECTURE.md` ("Edge strain") defines the figures.

use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::bins::Bins;

/// Mantissa bits of the histogram's key: the strain's bins are `2^-13` of a unit of
/// `ln(l^2 / l0^2)` wide at most, so percentiles are exact to 6.2e-5 of strain.
const KEY_BITS: u32 = 13;

/// The largest strain the histogram holds; larger ones count in its last bin (the maximum
/// is kept exactly).
const RANGE: f32 = 12.0;

/// The histogram's key of a squared length ratio `q >= 1`: the top bits of its float
/// representation above those of 1, which grow with `q` (and so with `ln q`) for positive
/// floats. No logarithm per edge.
fn key(q: f32) -> usize {
    ((q.to_bits() >> (23 - KEY_BITS)).saturating_sub(1f32.to_bits() >> (23 - KEY_BITS))) as usize
}

/// The strain at the upper edge of bin `k`: `ln(l / l0) = ln(q) / 2`.
fn strain_of_key(k: usize) -> f32 {
    let bits = ((k as u32 + 1) + (1f32.to_bits() >> (23 - KEY_BITS))) << (23 - KEY_BITS);
    0.5 * f32::from_bits(bits).ln()
}

/// Bins of the histogram: every key up to the squared ratio of [`RANGE`].
fn bins() -> usize {
    key((2.0 * RANGE).exp()) + 1
}

/// A triangle collapses when its area falls below this fraction of its rest area.
pub const COLLAPSE_FRACTION: f32 = 0.25;

/// Strain of one mesh over the frames measured.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StrainReport {
    /// Edges of the welded mesh.
    pub edges: usize,
    /// Frames measured.
    pub frames: usize,
    /// 99th percentile of `|ln(l / l0)|` over every edge at every frame.
    pub p99: f32,
    /// 99.9th percentile.
    pub p999: f32,
    /// Largest.
    pub max: f32,
    /// Share of the welded mesh's triangles whose area falls below a quarter of their rest
    /// area at some measured frame.
    pub collapsed_share: f32,
    /// Where the largest strain is: the joint with the largest weight at the edge's first
    /// end (its region), and the time, seconds.
    pub worst_joint: Option<String>,
    /// The time of the largest strain, seconds.
    pub worst_time_secs: f32,
}

impl StrainReport {
    /// One phrase: the percentiles, the largest and where it is, the collapsed share.
    pub fn summary(&self) -> String {
        format!(
            "strain p99 {:.3}, p99.9 {:.3}, max {:.3} ({} at {:.2} s), {:.3}% of triangles below a quarter of their area",
            self.p99,
            self.p999,
            self.max,
            self.worst_joint.as_deref().unwrap_or("-"),
            self.worst_time_secs,
            self.collapsed_share * 100.0
        )
    }
}

/// Accumulates one mesh's strain frame by frame. The welded edges are kept as each welded
/// vertex's list of higher-numbered neighbours, so a million-vertex mesh costs a few bytes
/// per edge.
#[derive(Debug, Clone)]
pub struct StrainMeter<'a> {
    triangles: &'a [[u32; 3]],
    /// `targets[offsets[a]..offsets[a + 1]]`: the welded neighbours `b > a` of welded vertex `a`.
    offsets: Vec<u32>,
    targets: Vec<u32>,
    /// Each edge's squared length at rest, in the order of `targets`: found once, not at
    /// every frame (a read of the other end's rest position each, a cache miss).
    rest_lengths: Vec<f32>,
    /// Per triangle, the squared doubled area it collapses below (0 for a triangle with no
    /// area at rest, which cannot).
    collapse_below: Vec<f32>,
    collapsed: Vec<bool>,
    histogram: Vec<u32>,
    frames: usize,
    max: f32,
    worst: Option<(u32, f32)>,
}

/// Twice the area of triangle `t`, squared: no square roots.
fn doubled_area_squared(p: &[Vec3], t: &[u32; 3]) -> f32 {
    let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
    (b - a).cross(c - a).length_squared()
}

/// The welded mesh's edges as each welded vertex's sorted list of higher-numbered
/// neighbours: `(offsets, targets)`, vertex `a`'s list being
/// `targets[offsets[a]..offsets[a + 1]]`. Each half of the triangles is binned by vertex on
/// its own thread, then runs of vertices merge their two lists, in parallel.
fn adjacency(welded: &[u32], triangles: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
    let n = welded.len();
    let binned = |triangles: &[[u32; 3]]| {
        Bins::new(n, |push| {
            for t in triangles {
                let w = t.map(|i| welded[i as usize]);
                for (a, b) in [(w[0], w[1]), (w[1], w[2]), (w[2], w[0])] {
                    if a != b {
                        push(a.max(b), a.min(b) as usize);
                    }
                }
            }
        })
    };
    let (first, second) = triangles.split_at(triangles.len() / 2);
    let (first, second) = rayon::join(|| binned(first), || binned(second));
    let run = (n / (4 * rayon::current_num_threads().max(1))).max(4096);
    let runs: Vec<(Vec<u32>, Vec<u32>)> = (0..n)
        .step_by(run)
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&start| {
            let (mut counts, mut targets, mut list) = (Vec::new(), Vec::new(), Vec::new());
            for a in start..(start + run).min(n) {
                list.clear();
                list.extend_from_slice(first.cell(a));
                list.extend_from_slice(second.cell(a));
                list.sort_unstable();
                list.dedup();
                counts.push(list.len() as u32);
                targets.extend_from_slice(&list);
            }
            (counts, targets)
        })
        .collect();
    drop((first, second));
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0u32);
    for (counts, _) in &runs {
        for c in counts {
            offsets.push(offsets[offsets.len() - 1] + c);
        }
    }
    let mut targets = Vec::with_capacity(offsets[n] as usize);
    for (_, t) in runs {
        targets.extend_from_slice(&t);
    }
    (offsets, targets)
}

impl<'a> StrainMeter<'a> {
    /// The meter of the mesh `rest` (positions as stored) and `triangles`.
    pub fn new(rest: &'a [Vec3], triangles: &'a [[u32; 3]]) -> StrainMeter<'a> {
        let (offsets, targets) = adjacency(&crate::weld::weld(rest), triangles);
        let rest_lengths = (0..rest.len())
            .into_par_iter()
            .flat_map_iter(|a| {
                let edges = &targets[offsets[a] as usize..offsets[a + 1] as usize];
                edges.iter().map(move |&b| rest[a].distance_squared(rest[b as usize]))
            })
            .collect();
        StrainMeter {
            triangles,
            offsets,
            targets,
            rest_lengths,
            collapse_below: triangles
                .par_iter()
                .map(|t| COLLAPSE_FRACTION * COLLAPSE_FRACTION * doubled_area_squared(rest, t))
                .collect(),
            collapsed: vec![false; triangles.len()],
            histogram: vec![0; bins()],
            frames: 0,
            max: 0.0,
            worst: None,
        }
    }

    /// Edges of the welded mesh.
    pub fn edges(&self) -> usize {
        self.targets.len()
    }

    /// Adds the mesh posed at `time_secs` (`posed` in the stored vertex order).
    pub fn add(&mut self, posed: &[Vec3], time_secs: f32) {
        self.frames += 1;
        let bins = self.histogram.len();
        let (offsets, targets, rest_lengths) = (&self.offsets, &self.targets, &self.rest_lengths);
        let vertices_count = offsets.len() - 1;
        let chunk = (vertices_count / (4 * rayon::current_num_threads().max(1))).max(4096);
        let vertices: Vec<usize> = (0..vertices_count).step_by(chunk).collect();
        let parts: Vec<(Vec<u32>, f32, u32)> = vertices
            .par_iter()
            .map(|&first| {
                let mut histogram = vec![0u32; bins];
                // The largest squared length ratio, folded to at least 1, and its vertex.
                let (mut max, mut worst) = (0.0f32, 0u32);
                // The highest bin counted: the merge reads no further.
                let mut top = 0usize;
                for a in first..(first + chunk).min(vertices_count) {
                    let posed_a = posed[a];
                    let edges = offsets[a] as usize..offsets[a + 1] as usize;
                    for (&b, &l0) in targets[edges.clone()].iter().zip(&rest_lengths[edges]) {
                        // |ln(l / l0)| = ln(q) / 2 with q = l^2 / l0^2 folded to >= 1: no
                        // square roots, and the logarithm only at the end, for the bins.
                        if l0 <= 0.0 {
                            continue;
                        }
                        let l = posed_a.distance_squared(posed[b as usize]);
                        // The longer over the shorter (infinite for an edge of no length), by
                        // selects rather than branches: stretched and shortened edges mix.
                        let q = l.max(l0) / l.min(l0);
                        let k = key(q).min(bins - 1);
                        histogram[k] += 1;
                        top = top.max(k);
                        if q > max {
                            (max, worst) = (q, a as u32);
                        }
                    }
                }
                histogram.truncate(top + 1);
                (histogram, if max.is_finite() { 0.5 * max.ln() } else { RANGE }, worst)
            })
            .collect();
        for (histogram, max, worst) in parts {
            self.histogram.iter_mut().zip(&histogram).for_each(|(t, c)| *t += c);
            if max > self.max {
                self.max = max;
                self.worst = Some((worst, time_secs));
            }
        }
        self.collapsed.par_iter_mut().zip(self.triangles.par_iter().zip(&self.collapse_below)).for_each(
            |(collapsed, (t, below))| {
                if !*collapsed {
                    *collapsed = doubled_area_squared(posed, t) < *below;
                }
            },
        );
    }

    /// The figures so far; `region(v)` names the joint that weighs most on vertex `v`.
    pub fn report(&self, region: impl Fn(usize) -> Option<String>) -> StrainReport {
        let total: u64 = self.histogram.iter().map(|&c| u64::from(c)).sum();
        let percentile = |q: f64| {
            let rank = ((q * total as f64).ceil() as u64).max(1);
            let mut seen = 0u64;
            for (i, &c) in self.histogram.iter().enumerate() {
                seen += u64::from(c);
                if seen >= rank {
                    return strain_of_key(i).min(self.max);
                }
            }
            self.max
        };
        let (p99, p999) = if total == 0 { (0.0, 0.0) } else { (percentile(0.99), percentile(0.999)) };
        // Triangles with two corners at one place are not triangles of the welded mesh.
        let real = self.collapse_below.iter().filter(|b| **b > 0.0).count();
        let collapsed = self.collapsed.iter().filter(|c| **c).count();
        StrainReport {
            edges: self.edges(),
            frames: self.frames,
            p99,
            p999,
            max: self.max,
            collapsed_share: collapsed as f32 / real.max(1) as f32,
            worst_joint: self.worst.and_then(|(v, _)| region(v as usize)),
            worst_time_secs: self.worst.map_or(0.0, |w| w.1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_strain_falls_in_the_bin_just_below_its_upper_edge() {
        for s in [0.0f32, 1e-5, 3e-4, 0.01, 0.4754, 1.0, 2.5, 7.0, 11.9] {
            let k = key((2.0 * s).exp());
            let upper = strain_of_key(k);
            assert!(upper >= s - 1e-6 && upper - s <= 7e-5, "{s}: bin {k} ends at {upper}");
            assert!(k == 0 || strain_of_key(k - 1) <= s + 1e-6, "{s}: bin {k} starts above it");
        }
        assert_eq!(key((2.0 * RANGE).exp()), bins() - 1);
    }

    #[test]
    fn seam_copies_weld_and_a_stretched_edge_shows() {
        // Two triangles sharing an edge, the second with its own copies of the shared corners.
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        let triangles = [[0, 1, 2], [3, 5, 4]];
        let mut meter = StrainMeter::new(&p, &triangles);
        assert_eq!(meter.edges(), 5);
        meter.add(&p, 0.0);
        let mut posed = p;
        posed[5] = Vec3::new(2.0, 2.0, 0.0);
        meter.add(&posed, 0.5);
        let r = meter.report(|v| Some(format!("v{v}")));
        // Two edges of ten measurements stretch, from 1 to sqrt(5): ln sqrt(5) = 0.805.
        assert!((r.max - 5f32.sqrt().ln()).abs() < 1e-5, "{r:?}");
        assert!((r.p99 - r.max).abs() < 1e-4);
        assert_eq!(r.worst_time_secs, 0.5);
        assert_eq!(r.collapsed_share, 0.0);
        posed[5] = Vec3::new(0.5, 0.5, 0.0);
        meter.add(&posed, 1.0);
        assert_eq!(meter.report(|_| None).collapsed_share, 0.5);
    }
}
