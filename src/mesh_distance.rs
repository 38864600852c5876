//! Exact point-to-triangle-mesh distances through a uniform grid.
//!
//! A fit's deviation is measured from the input's samples to the fitted surface. On a
//! faceted mesh whose vertices all lie on its edges (an oloid's hull, a coarse band),
//! the samples say nothing about the surface between them: a fit can pass through
//! every vertex and still leave the facets, or trim part of the piece away. The
//! two-way check of a fitted piece ([`crate::pipeline`]) measures points of the fitted
//! surface against the input's triangles and points of the triangles against the
//! fitted surface's tessellation, with [`TriangleGrid::distance`].

use crate::estimate::{dot, sub};

/// Distance from `p` to the triangle `(a, b, c)` (closest point by Voronoi regions,
/// Ericson, *Real-Time Collision Detection*, §5.1.5). Degenerate triangles give the
/// distance to their edges.
pub fn point_triangle_distance(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    let dist = |q: [f64; 3]| {
        let d = sub(p, q);
        dot(d, d).sqrt()
    };
    let on = |o: [f64; 3], e: [f64; 3], t: f64| [o[0] + t * e[0], o[1] + t * e[1], o[2] + t * e[2]];
    if d1 <= 0.0 && d2 <= 0.0 {
        return dist(a);
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return dist(b);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return dist(on(a, ab, d1 / (d1 - d3)));
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return dist(c);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return dist(on(a, ac, d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return dist(on(b, sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    let denom = va + vb + vc;
    if !(denom.abs() > 0.0) || !denom.is_finite() {
        // a degenerate triangle: its edges
        let seg = |a: [f64; 3], b: [f64; 3]| {
            let e = sub(b, a);
            let l = dot(e, e);
            let t = if l > 0.0 { (dot(sub(p, a), e) / l).clamp(0.0, 1.0) } else { 0.0 };
            dist(on(a, e, t))
        };
        return seg(a, b).min(seg(b, c)).min(seg(c, a));
    }
    let (v, w) = (vb / denom, vc / denom);
    dist([a[0] + ab[0] * v + ac[0] * w, a[1] + ab[1] * v + ac[1] * w, a[2] + ab[2] * v + ac[2] * w])
}

/// The triangles of a mesh bucketed by a uniform grid of cubic cells over their
/// bounding box: each triangle is listed in every cell its bounding box meets.
pub struct TriangleGrid<'a> {
    points: &'a [[f64; 3]],
    triangles: &'a [[u32; 3]],
    lo: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    /// cell `i`'s triangles: `items[offsets[i]..offsets[i + 1]]`
    offsets: Vec<u32>,
    items: Vec<u32>,
}

/// At most this many cells per triangle in the grid (larger triangles are rare; they
/// are still listed in every cell they meet, the grid is just coarser).
const GRID_CELLS_PER_TRIANGLE: f64 = 2.0;

impl<'a> TriangleGrid<'a> {
    /// The grid of `triangles` over `points`, with cells about the size of the mean
    /// triangle's longest edge (`None` for no triangle or non-finite points).
    pub fn new(points: &'a [[f64; 3]], triangles: &'a [[u32; 3]]) -> Option<Self> {
        let corner = |t: &[u32; 3], k: usize| points.get(t[k] as usize).copied();
        let tris: Vec<[[f64; 3]; 3]> = triangles.iter().filter_map(|t| Some([corner(t, 0)?, corner(t, 1)?, corner(t, 2)?])).collect();
        if tris.is_empty() || tris.len() != triangles.len() {
            return None;
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut edge_sum = 0.0;
        for t in &tris {
            for p in t {
                for i in 0..3 {
                    lo[i] = lo[i].min(p[i]);
                    hi[i] = hi[i].max(p[i]);
                }
            }
            let l = |a: [f64; 3], b: [f64; 3]| dot(sub(a, b), sub(a, b)).sqrt();
            edge_sum += l(t[0], t[1]).max(l(t[1], t[2])).max(l(t[2], t[0]));
        }
        if !(lo.iter().chain(&hi).all(|x| x.is_finite())) {
            return None;
        }
        let extent = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
        // cells of the mean triangle's size, but no more than ~2 cells per triangle
        // over the box (a thin strip's box is mostly empty)
        let volume_cell = |c: f64| (0..3).map(|i| ((hi[i] - lo[i]) / c).floor() + 1.0).product::<f64>();
        let mut cell = (edge_sum / tris.len() as f64).max(extent * 1e-6).max(f64::MIN_POSITIVE);
        while volume_cell(cell) > GRID_CELLS_PER_TRIANGLE * tris.len() as f64 + 64.0 {
            cell *= 1.5;
        }
        let dims = [0, 1, 2].map(|i| (((hi[i] - lo[i]) / cell).floor() as usize + 1).max(1));
        let index = |p: [f64; 3], i: usize| (((p[i] - lo[i]) / cell).floor().max(0.0) as usize).min(dims[i] - 1);
        let range = |t: &[[f64; 3]; 3]| {
            let mut r = [[usize::MAX, 0]; 3];
            for p in t {
                for i in 0..3 {
                    let c = index(*p, i);
                    r[i] = [r[i][0].min(c), r[i][1].max(c)];
                }
            }
            r
        };
        let flat = |x: usize, y: usize, z: usize| (z * dims[1] + y) * dims[0] + x;
        let ncell = dims[0] * dims[1] * dims[2];
        let mut counts = vec![0u32; ncell + 1];
        for t in &tris {
            let r = range(t);
            for z in r[2][0]..=r[2][1] {
                for y in r[1][0]..=r[1][1] {
                    for x in r[0][0]..=r[0][1] {
                        counts[flat(x, y, z) + 1] += 1;
                    }
                }
            }
        }
        for i in 0..ncell {
            counts[i + 1] += counts[i];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; counts[ncell] as usize];
        for (k, t) in tris.iter().enumerate() {
            let r = range(t);
            for z in r[2][0]..=r[2][1] {
                for y in r[1][0]..=r[1][1] {
                    for x in r[0][0]..=r[0][1] {
                        let c = flat(x, y, z);
                        items[fill[c] as usize] = k as u32;
                        fill[c] += 1;
                    }
                }
            }
        }
        Some(TriangleGrid { points, triangles, lo, cell, dims, offsets: counts, items })
    }

    fn triangle_distance(&self, p: [f64; 3], k: u32) -> f64 {
        let t = self.triangles[k as usize].map(|v| self.points[v as usize]);
        point_triangle_distance(p, t[0], t[1], t[2])
    }

    /// Distance from `p` to the nearest triangle: the cells in shells of growing
    /// radius around `p`'s cell, until the next shell lies farther than the nearest
    /// triangle found (a point outside the grid starts from its nearest cell).
    pub fn distance(&self, p: [f64; 3]) -> f64 {
        let c = [0, 1, 2].map(|i| ((((p[i] - self.lo[i]) / self.cell).floor().max(0.0)) as usize).min(self.dims[i] - 1));
        let mut best = f64::INFINITY;
        let max_r = self.dims.iter().copied().max().unwrap_or(1);
        for r in 0..=max_r {
            // the cells within r − 1 of p's cell are done, and a triangle not yet seen
            // meets none of them: it lies at least (r − 1) cells from p
            if r > 0 && best <= (r - 1) as f64 * self.cell {
                break;
            }
            let lo = [0, 1, 2].map(|i| c[i] as i64 - r as i64);
            let hi = [0, 1, 2].map(|i| c[i] as i64 + r as i64);
            for z in lo[2].max(0)..=hi[2].min(self.dims[2] as i64 - 1) {
                for y in lo[1].max(0)..=hi[1].min(self.dims[1] as i64 - 1) {
                    for x in lo[0].max(0)..=hi[0].min(self.dims[0] as i64 - 1) {
                        let on_shell = x == lo[0] || x == hi[0] || y == lo[1] || y == hi[1] || z == lo[2] || z == hi[2];
                        if !on_shell {
                            continue;
                        }
                        let cell = ((z as usize) * self.dims[1] + y as usize) * self.dims[0] + x as usize;
                        for &k in &self.items[self.offsets[cell] as usize..self.offsets[cell + 1] as usize] {
                            best = best.min(self.triangle_distance(p, k));
                        }
                    }
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(p: [f64; 3], pts: &[[f64; 3]], tris: &[[u32; 3]]) -> f64 {
        tris.iter().map(|t| point_triangle_distance(p, pts[t[0] as usize], pts[t[1] as usize], pts[t[2] as usize])).fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn triangle_distance_in_each_voronoi_region() {
        let (a, b, c) = ([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]);
        let d = |p| point_triangle_distance(p, a, b, c);
        assert!((d([0.5, 0.5, 3.0]) - 3.0).abs() < 1e-15); // face
        assert!((d([-1.0, -1.0, 0.0]) - 2f64.sqrt()).abs() < 1e-15); // vertex a
        assert!((d([3.0, -1.0, 0.0]) - 2f64.sqrt()).abs() < 1e-15); // vertex b
        assert!((d([1.0, -2.0, 0.0]) - 2.0).abs() < 1e-15); // edge ab
        assert!((d([2.0, 2.0, 0.0]) - 2f64.sqrt()).abs() < 1e-15); // edge bc
        assert!((d([-0.5, 1.0, 0.0]) - 0.5).abs() < 1e-15); // edge ca
                                                            // degenerate: a segment
        assert!((point_triangle_distance([1.0, 1.0, 0.0], a, b, [1.0, 0.0, 0.0]) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn grid_distance_equals_brute_force() {
        // a wavy sheet of thin and regular triangles, queried near and far
        let n = 24;
        let mut pts = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let (x, y) = (i as f64 / n as f64 * 3.0, j as f64 / n as f64);
                pts.push([x, y, 0.2 * (3.0 * x).sin() * y]);
            }
        }
        let mut tris = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let v = (j * (n + 1) + i) as u32;
                let w = v + (n + 1) as u32;
                tris.push([v, v + 1, w + 1]);
                tris.push([v, w + 1, w]);
            }
        }
        // and one long sliver across the sheet
        pts.push([-1.0, 0.5, 0.5]);
        pts.push([4.0, 0.5, 0.5]);
        pts.push([4.0, 0.52, 0.5]);
        let m = pts.len() as u32;
        tris.push([m - 3, m - 2, m - 1]);
        let grid = TriangleGrid::new(&pts, &tris).unwrap();
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..500 {
            let p = [rnd() * 7.0 - 2.0, rnd() * 3.0 - 1.0, rnd() * 2.0 - 1.0];
            let (g, b) = (grid.distance(p), brute(p, &pts, &tris));
            assert!((g - b).abs() <= 1e-14 * (1.0 + b), "{p:?}: grid {g} brute {b}");
        }
    }
}
