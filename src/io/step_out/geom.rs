//! Stage helpers: plain 3-vector arithmetic on `[f64; 3]` (and the conversions to
//! and from truck's `Point3`), and [`PointSet`], a set of points looked up within a
//! tolerance. Takes and returns plain arrays; shared by every stage of the writer.
pub(super) use crate::geom::{cross, dist, dot, norm, sub};
use std::collections::HashMap;
use truck_modeling::Point3;

pub(super) fn p3(p: Point3) -> [f64; 3] {
    [p.x, p.y, p.z]
}

pub(super) fn pt(a: [f64; 3]) -> Point3 {
    Point3::new(a[0], a[1], a[2])
}

/// Points of a model for exact lookups within a tolerance (a grid of cells of twice
/// the tolerance).
pub(crate) struct PointSet {
    tol: f64,
    cells: HashMap<[i64; 3], Vec<[f64; 3]>>,
}

impl PointSet {
    pub(super) fn new(tol: f64) -> Self {
        PointSet { tol, cells: HashMap::new() }
    }
    pub(super) fn key(&self, p: [f64; 3]) -> [i64; 3] {
        p.map(|x| (x / (2.0 * self.tol)).floor() as i64)
    }
    pub(super) fn insert(&mut self, p: [f64; 3]) {
        let k = self.key(p);
        self.cells.entry(k).or_default().push(p);
    }
    pub(super) fn contains(&self, p: [f64; 3]) -> bool {
        if self.cells.is_empty() {
            return false;
        }
        let k = self.key(p);
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let c = [k[0].saturating_add(dx), k[1].saturating_add(dy), k[2].saturating_add(dz)];
                    if self.cells.get(&c).is_some_and(|v| v.iter().any(|q| dist(*q, p) <= self.tol)) {
                        return true;
                    }
                }
            }
        }
        false
    }
}
