//! The closest point of a triangle mesh to a query point: a bounding volume hierarchy over
//! the triangles (each node's box holds its triangles), searched nearest box first and
//! pruned by the best distance so far, and each triangle's own box is tested before the
//! triangle. The tree is built as a linear BVH (Karras 2012, "Maximizing parallelism in the
//! construction of BVHs, octrees, and k-d trees"): the triangles sorted once by the Morton
//! code of their centres, each run split where its codes' highest differing bit changes; on
//! a million-triangle body that builds in three quarters of the time of median splits and
//! answers as fast. Each node holds up to four runs, the longest split until there are four,
//! with their boxes side by side, so that a visit finds four distances at once (one SIMD
//! operation per axis) and reads one node. A garment vertex 1.4 cm off a million-triangle
//! body (the median on the bench's trousers) tests about 60 triangles, every one whose box
//! lies within its distance of the skin; its 100k queries take 212 ms against 240 ms in a
//! binary tree of the same leaves (up to 12 triangles: fewer make more nodes for the same
//! triangles). A leaf: it uses nothing of the crate, so both the garment transfer and the
//! check use it.

use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// Triangles per leaf, at most.
const LEAF: usize = 12;

/// Points searched in turn on one thread by [`TriangleTree::closest_each`], each from the
/// answer before it.
const RUN: usize = 256;

/// Below this many triangles a subtree is built on one thread.
const PARALLEL_MIN: usize = 1 << 15;

/// A point on the mesh: its triangle, barycentric coordinates and distance.
#[derive(Debug, Clone, Copy)]
pub struct Closest {
    /// Index into the mesh's triangles.
    pub triangle: u32,
    /// Barycentric coordinates on it.
    pub bary: Vec3,
    /// The closest point.
    pub point: Vec3,
    /// Distance to it.
    pub distance: f32,
}

/// A child of a [`Wide`] node: a leaf of `count` triangles from `first` in the tree's
/// order, or (`count` 0) the wide node `first`.
#[derive(Debug, Clone, Copy)]
struct Child {
    first: u32,
    count: u32,
}

/// No child in a slot of a [`Wide`] node.
const NO_CHILD: Child = Child { first: u32::MAX, count: u32::MAX };

/// A node of the four-wide tree the search walks: the boxes of up to four children lane by
/// lane, so that their four distances are found at once, and each visit reads one node.
#[derive(Debug, Clone, Copy)]
struct Wide {
    lo: [Vec4; 3],
    hi: [Vec4; 3],
    children: [Child; 4],
}

/// A node with no children yet.
const EMPTY_NODE: Wide = Wide { lo: [Vec4::INFINITY; 3], hi: [Vec4::NEG_INFINITY; 3], children: [NO_CHILD; 4] };

impl Wide {
    /// Puts `child`, whose box is from `lo` to `hi`, in slot `slot`.
    fn set(&mut self, slot: usize, child: Child, lo: Vec3, hi: Vec3) {
        for axis in 0..3 {
            (self.lo[axis][slot], self.hi[axis][slot]) = (lo[axis], hi[axis]);
        }
        self.children[slot] = child;
    }

    /// The box of its children's boxes.
    fn bounds(&self) -> [Vec3; 2] {
        [
            Vec3::new(self.lo[0].min_element(), self.lo[1].min_element(), self.lo[2].min_element()),
            Vec3::new(self.hi[0].max_element(), self.hi[1].max_element(), self.hi[2].max_element()),
        ]
    }
}

/// A mesh's triangles in a bounding volume hierarchy.
pub struct TriangleTree<'a> {
    positions: &'a [Vec3],
    triangles: &'a [[u32; 3]],
    /// The nodes, each before its children.
    wide: Vec<Wide>,
    /// The whole tree: the first wide node, or one leaf (or nothing, `count` 0 and no wide
    /// node).
    root: Child,
    /// The triangles, leaf after leaf.
    order: Vec<u32>,
    /// Their corners, in the same order: a search reads them side by side.
    corners: Vec<[Vec3; 3]>,
}

impl<'a> TriangleTree<'a> {
    /// The tree of `triangles` (indices into `positions`).
    pub fn new(positions: &'a [Vec3], triangles: &'a [[u32; 3]]) -> Self {
        Self::within(positions, triangles, Vec3::splat(f32::NEG_INFINITY), Vec3::splat(f32::INFINITY))
    }

    /// The tree of those of `triangles` whose box meets the box from `lo` to `hi`: every
    /// triangle that has a point there. Its answers still number the triangles in
    /// `triangles`.
    pub fn within(positions: &'a [Vec3], triangles: &'a [[u32; 3]], lo: Vec3, hi: Vec3) -> Self {
        let corners = |t: &[u32; 3]| t.map(|v| positions[v as usize]);
        let items: Vec<(Vec3, u32)> = triangles
            .par_iter()
            .enumerate()
            .filter_map(|(i, t)| {
                let [a, b, c] = corners(t);
                let meets = a.min(b).min(c).cmple(hi).all() && a.max(b).max(c).cmpge(lo).all();
                meets.then(|| ((a + b + c) / 3.0, i as u32))
            })
            .collect();
        let (codes, order) = morton_order(&items);
        // Freed before the corners are gathered: the two are the tree's largest temporaries.
        drop(items);
        let leaf_corners: Vec<[Vec3; 3]> = order.par_iter().map(|&t| corners(&triangles[t as usize])).collect();
        let (wide, root) = if codes.is_empty() {
            (Vec::new(), Child { first: 0, count: 0 })
        } else {
            let (wide, root, _) = build(&codes, 0, &leaf_corners);
            (wide, root)
        };
        TriangleTree { positions, triangles, wide, root, order, corners: leaf_corners }
    }

    /// The mesh's vertices.
    pub fn positions(&self) -> &'a [Vec3] {
        self.positions
    }

    /// The mesh's triangles, all of them (the tree's answers number them).
    pub fn triangles(&self) -> &'a [[u32; 3]] {
        self.triangles
    }

    /// The closest point of the mesh to `p` no farther than `limit` (which may be infinite),
    /// if any; of triangles equally close, the lowest numbered, so that a tree over fewer of
    /// the triangles gives the same answer wherever it holds the nearest.
    pub fn closest(&self, p: Vec3, limit: f32) -> Option<Closest> {
        self.closest_from(p, limit, None)
    }

    /// [`TriangleTree::closest`] for each of `points`, on all threads. Points that follow one
    /// another in `points` mostly lie side by side (a mesh's vertices in file order): each
    /// search starts from the triangle the one before it found, as near as the answer
    /// or nearly, and so passes over most of the tree at once. The answers are the same.
    pub fn closest_each(&self, points: &[Vec3], limit: f32) -> Vec<Option<Closest>> {
        points
            .par_chunks(RUN)
            .flat_map_iter(|run| {
                let mut last = None;
                run.iter().map(move |&p| {
                    let found = self.closest_from(p, limit, last);
                    last = found.map(|c| c.triangle);
                    found
                })
            })
            .collect()
    }

    /// [`TriangleTree::closest`], starting from triangle `start` (one the tree holds) as the
    /// best so far where it is within `limit`: a search with less to pass over, and the same
    /// answer, the nearest and lowest numbered being the same whichever is met first.
    fn closest_from(&self, p: Vec3, limit: f32, start: Option<u32>) -> Option<Closest> {
        let mut reach = limit * limit;
        let mut best: Option<Closest> = None;
        if let Some(t) = start {
            let [a, b, c] = self.triangles[t as usize].map(|v| self.positions[v as usize]);
            let (point, bary) = closest_on_triangle(p, a, b, c);
            let d = point.distance_squared(p);
            if d <= reach {
                reach = d;
                best = Some(Closest { triangle: t, bary, point, distance: d });
            }
        }
        let (px, py, pz) = (Vec4::splat(p.x), Vec4::splat(p.y), Vec4::splat(p.z));
        // Each wide node takes the place of at least one level of the binary tree, which is
        // at most 64 deep (its nodes split the keys' 64 bits one at a time: no two keys are
        // alike), and leaves at most three children a level waiting.
        let mut stack = [(NO_CHILD, 0.0f32); 4 * 96];
        let mut depth = 0;
        if self.root.count > 0 || !self.wide.is_empty() {
            (stack[0], depth) = ((self.root, 0.0), 1);
        }
        while depth > 0 {
            depth -= 1;
            let (child, gap) = stack[depth];
            if gap > reach {
                continue;
            }
            if child.count > 0 {
                let leaf = child.first as usize..(child.first + child.count) as usize;
                for (&t, &[a, b, c]) in self.order[leaf.clone()].iter().zip(&self.corners[leaf]) {
                    // A triangle whose box lies beyond the best so far cannot be nearer.
                    let gap = (a.min(b).min(c) - p).max(p - a.max(b).max(c)).max(Vec3::ZERO).length_squared();
                    if gap > reach {
                        continue;
                    }
                    let (point, bary) = closest_on_triangle(p, a, b, c);
                    let d = point.distance_squared(p);
                    // Of equally close triangles the lowest numbered, whatever the tree's shape.
                    if d <= reach && best.is_none_or(|b| d < b.distance || (d == b.distance && t < b.triangle)) {
                        reach = d;
                        best = Some(Closest { triangle: t, bary, point, distance: d });
                    }
                }
                continue;
            }
            let node = &self.wide[child.first as usize];
            // The four children's distances at once, lane by lane.
            let along = |lo: Vec4, hi: Vec4, q: Vec4| {
                let d = (lo - q).max(q - hi).max(Vec4::ZERO);
                d * d
            };
            let gaps = (along(node.lo[0], node.hi[0], px) + along(node.lo[1], node.hi[1], py))
                + along(node.lo[2], node.hi[2], pz);
            // Those within reach, the nearest on top, to be searched first.
            let mut near = [(NO_CHILD, 0.0f32); 4];
            let mut n = 0;
            for (k, &gap) in gaps.to_array().iter().enumerate() {
                if node.children[k].count != u32::MAX && gap <= reach {
                    let mut at = n;
                    while at > 0 && near[at - 1].1 < gap {
                        near[at] = near[at - 1];
                        at -= 1;
                    }
                    near[at] = (node.children[k], gap);
                    n += 1;
                }
            }
            stack[depth..depth + n].copy_from_slice(&near[..n]);
            depth += n;
        }
        best.map(|b| Closest { distance: b.distance.sqrt(), ..b })
    }
}

/// The nodes over `codes` (the items' Morton codes, sorted, the first at `offset` in the
/// tree's order; `corners` the triangles in that order): a node takes up to four runs of the
/// codes, splitting the longest run that is more than a leaf where its codes' highest
/// differing bit changes (in the middle where they are all alike) until it has four. Returns
/// the nodes (the first is the root, unless the root is a leaf), the root and its box.
/// Subtrees of [`PARALLEL_MIN`] items or more are built side by side.
fn build(codes: &[u64], offset: u32, corners: &[[Vec3; 3]]) -> (Vec<Wide>, Child, [Vec3; 2]) {
    if codes.len() < PARALLEL_MIN {
        let mut nodes = Vec::with_capacity(codes.len() / LEAF);
        let (root, bounds) = build_into(&mut nodes, codes, offset, corners);
        return (nodes, root, bounds);
    }
    let (runs, count) = runs(codes);
    let subtrees: Vec<_> =
        runs[..count].par_iter().map(|r| build(&codes[r.clone()], offset + r.start as u32, corners)).collect();
    let mut nodes = vec![EMPTY_NODE];
    let mut root = EMPTY_NODE;
    for (slot, (sub, child, [lo, hi])) in subtrees.into_iter().enumerate() {
        // The subtree's nodes after those before it: its inner children move with them.
        let base = nodes.len() as u32;
        let moved = |c: Child| if c.count == 0 { Child { first: c.first + base, ..c } } else { c };
        nodes.extend(sub.into_iter().map(|w| Wide { children: w.children.map(moved), ..w }));
        root.set(slot, moved(child), lo, hi);
    }
    let bounds = root.bounds();
    nodes[0] = root;
    (nodes, Child { first: 0, count: 0 }, bounds)
}

/// [`build`] on one thread, into `nodes`: returns the root and its box.
fn build_into(nodes: &mut Vec<Wide>, codes: &[u64], offset: u32, corners: &[[Vec3; 3]]) -> (Child, [Vec3; 2]) {
    if codes.len() <= LEAF {
        let leaf = offset as usize..offset as usize + codes.len();
        let (lo, hi) = bounds(corners[leaf].iter().flatten().copied());
        return (Child { first: offset, count: codes.len() as u32 }, [lo, hi]);
    }
    let at = nodes.len();
    nodes.push(EMPTY_NODE);
    let (runs, count) = runs(codes);
    for (slot, r) in runs[..count].iter().enumerate() {
        let (child, [lo, hi]) = build_into(nodes, &codes[r.clone()], offset + r.start as u32, corners);
        nodes[at].set(slot, child, lo, hi);
    }
    (Child { first: at as u32, count: 0 }, nodes[at].bounds())
}

/// A node's runs of `codes` (more than a leaf's): up to four, in order.
fn runs(codes: &[u64]) -> ([std::ops::Range<usize>; 4], usize) {
    let mut runs = [0..codes.len(), 0..0, 0..0, 0..0];
    let mut count = 1;
    while count < 4 {
        let Some(k) = (0..count).filter(|&k| runs[k].len() > LEAF).max_by_key(|&k| (runs[k].len(), usize::MAX - k))
        else {
            break;
        };
        let r = runs[k].clone();
        let mid = r.start + split(&codes[r.clone()]);
        runs[k + 1..=count].rotate_right(1);
        (runs[k], runs[k + 1]) = (r.start..mid, mid..r.end);
        count += 1;
    }
    (runs, count)
}

/// Where a sorted run of codes splits: the first code with the highest differing bit set.
fn split(codes: &[u64]) -> usize {
    let (first, last) = (codes[0], codes[codes.len() - 1]);
    if first == last {
        return codes.len() / 2;
    }
    let bit = 63 - (first ^ last).leading_zeros();
    let prefix = last >> bit;
    codes.partition_point(|c| c >> bit < prefix)
}

/// The items' keys, sorted, and their triangles in the same order. A key is the Morton code
/// of the item's centre over the centres' box, as many bits an axis as fit beside the item's
/// place in `items` below it (14 for two million items): the places break ties in triangle
/// order, and plain numbers sort faster than pairs.
fn morton_order(items: &[(Vec3, u32)]) -> (Vec<u64>, Vec<u32>) {
    let place_bits = usize::BITS - items.len().saturating_sub(1).leading_zeros();
    let axis_bits = ((u64::BITS - place_bits) / 3).min(21);
    let (lo, hi) = bounds(items.iter().map(|(c, _)| *c));
    let scale = Vec3::splat(((1u32 << axis_bits) - 1) as f32) / (hi - lo).max(Vec3::splat(1e-12));
    // A coordinate's (up to) 21 bits, two zeros after each.
    let spread = |v: u32| {
        let mut x = u64::from(v) & 0x1f_ffff;
        x = (x | x << 32) & 0x001f_0000_0000_ffff;
        x = (x | x << 16) & 0x001f_0000_ff00_00ff;
        x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
        x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
        x = (x | x << 2) & 0x1249_2492_4924_9249;
        x
    };
    let mut keys: Vec<u64> = items
        .par_iter()
        .enumerate()
        .map(|(k, &(c, _))| {
            let q = ((c - lo) * scale).as_uvec3();
            (spread(q.x) | spread(q.y) << 1 | spread(q.z) << 2) << place_bits | k as u64
        })
        .collect();
    keys.par_sort_unstable();
    let place = (1u64 << place_bits) - 1;
    let order = keys.par_iter().map(|&key| items[(key & place) as usize].1).collect();
    (keys, order)
}

/// The box of `points`: its lowest and highest corner (infinite and inverted for none).
pub fn bounds(points: impl IntoIterator<Item = Vec3>) -> (Vec3, Vec3) {
    points
        .into_iter()
        .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| (lo.min(p), hi.max(p)))
}

/// The point of triangle `abc` closest to `p`, and its barycentric coordinates (Ericson,
/// "Real-Time Collision Detection", 5.1.5: by the Voronoi regions of the vertices, edges
/// and face). Kept out of line: inlined into [`TriangleTree::closest`]'s search, it makes
/// that loop slower (100k queries of the bench's trousers: 259-260 ms against 240 ms).
#[inline(never)]
pub fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Vec3) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Vec3::X);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Vec3::Y);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Vec3::new(1.0 - v, v, 0.0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Vec3::Z);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Vec3::new(1.0 - w, 0.0, w));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Vec3::new(0.0, 1.0 - w, w));
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (a + ab * v + ac * w, Vec3::new(1.0 - v - w, v, w))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_closest_point_of_a_triangle_is_in_the_right_region() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let (p, w) = closest_on_triangle(Vec3::new(0.25, 0.25, 1.0), a, b, c);
        assert!(p.distance(Vec3::new(0.25, 0.25, 0.0)) < 1e-6 && w.distance(Vec3::new(0.5, 0.25, 0.25)) < 1e-6);
        let (p, w) = closest_on_triangle(Vec3::new(2.0, -1.0, 0.0), a, b, c);
        assert_eq!((p, w), (b, Vec3::Y));
        let (p, _) = closest_on_triangle(Vec3::new(1.0, 1.0, 0.0), a, b, c);
        assert!(p.distance(Vec3::new(0.5, 0.5, 0.0)) < 1e-6);
    }

    #[test]
    fn the_tree_finds_what_a_full_search_finds() {
        // A zigzag strip of 200000 triangles (deep enough to be built on several threads),
        // queried from points around it.
        let positions: Vec<Vec3> = (0..200_002)
            .map(|i| Vec3::new(i as f32 * 1e-5, (i % 2) as f32 * 0.01, ((i * 7) % 5) as f32 * 0.002))
            .collect();
        let triangles: Vec<[u32; 3]> = (0..200_000).map(|i| [i, i + 1, i + 2]).collect();
        let tree = TriangleTree::new(&positions, &triangles);
        for k in 0..50 {
            let p = Vec3::new(k as f32 * 0.041, 0.013 * (k % 3) as f32, 0.004 * (k % 4) as f32 - 0.006);
            let full = triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|v| positions[v as usize]);
                    closest_on_triangle(p, a, b, c).0.distance(p)
                })
                .fold(f32::INFINITY, f32::min);
            let got = tree.closest(p, f32::INFINITY).map(|c| c.distance);
            assert!(got.is_some_and(|d| (d - full).abs() < 1e-6), "{k}: {got:?} vs {full}");
            // Within a limit short of it, nothing.
            assert!(tree.closest(p, 0.9 * full).is_none() || full == 0.0);
        }
        assert!(TriangleTree::new(&positions, &[]).closest(Vec3::ZERO, f32::INFINITY).is_none());
        // A tree over the triangles near a point finds the same triangle, by its number.
        let p = Vec3::new(1.0, 0.02, 0.0);
        let (full, near) = (tree.closest(p, 0.1), TriangleTree::within(&positions, &triangles, p - 0.1, p + 0.1));
        assert_eq!(full.map(|c| c.triangle), near.closest(p, 0.1).map(|c| c.triangle));
        assert!(near.order.len() < triangles.len() / 2);
        // Searched in turn, each from the answer before it, the same answers: points side by
        // side along the strip, then points far apart, some beyond a limit.
        let points: Vec<Vec3> = (0..2000)
            .map(|k| Vec3::new(k as f32 * 1e-3, 0.005 + 0.003 * (k % 5) as f32, 0.001 * (k % 7) as f32))
            .chain((0..300).map(|k| Vec3::new((k * 37 % 300) as f32 * 6.7e-3, 0.02 * (k % 3) as f32, -0.01)))
            .collect();
        for limit in [f32::INFINITY, 0.012] {
            let each = tree.closest_each(&points, limit);
            for (p, got) in points.iter().zip(each) {
                let one = tree.closest(*p, limit);
                assert_eq!(got.map(|c| (c.triangle, c.distance)), one.map(|c| (c.triangle, c.distance)), "{p}");
            }
        }
    }

    #[test]
    fn triangles_with_one_centre_make_a_balanced_tree_that_answers_with_the_lowest_numbered() {
        // 100000 copies of one triangle (one Morton code: split in halves) and one apart.
        let positions =
            vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::splat(2.0), Vec3::new(3.0, 2.0, 2.0), Vec3::new(2.0, 3.0, 2.0)];
        let triangles: Vec<[u32; 3]> = (0..100_000).map(|_| [0, 1, 2]).chain([[3, 4, 5]]).collect();
        let tree = TriangleTree::new(&positions, &triangles);
        let depth = |tree: &TriangleTree<'_>| {
            fn at(wide: &[Wide], child: Child) -> usize {
                if child.count > 0 {
                    return 1;
                }
                let inner = wide[child.first as usize].children.into_iter().filter(|c| c.count != u32::MAX);
                1 + inner.map(|c| at(wide, c)).max().unwrap_or(0)
            }
            at(&tree.wide, tree.root)
        };
        assert!(depth(&tree) <= 11, "{}", depth(&tree));
        let near = tree.closest(Vec3::new(0.2, 0.2, 0.5), f32::INFINITY);
        assert_eq!(near.map(|c| c.triangle), Some(0));
        let far = tree.closest(Vec3::new(2.2, 2.2, 2.5), f32::INFINITY);
        assert_eq!(far.map(|c| c.triangle), Some(100_000));
    }
}
