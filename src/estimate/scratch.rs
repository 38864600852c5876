//! The scratch pools of the per-slot passes: a worker's [`Scratch`] (the
//! neighbourhood being gathered, its [`StampSet`] of visited vertices, the weighted
//! points and the fit's buffer) and the [`ScratchPool`] that lends them to rayon's
//! jobs and takes them back. Takes a vertex count, returns reusable buffers; no
//! numbers are computed here.

/// A set of ids in `0..n` cleared in constant time: an id is in the set while its
/// stamp equals the current epoch. One array per worker, reused for every slot, so
/// that gathering a neighbourhood costs one load and store per candidate (no
/// hashing, no clearing).
pub(super) struct StampSet {
    pub(super) stamp: Vec<u32>,
    pub(super) epoch: u32,
}
impl StampSet {
    pub(super) fn new(n: usize) -> Self {
        Self { stamp: vec![0; n], epoch: 1 }
    }
    /// Inserts `k` (which must be below `n`); true if it was not present.
    #[inline]
    pub(super) fn insert(&mut self, k: u32) -> bool {
        let s = &mut self.stamp[k as usize];
        if *s == self.epoch {
            false
        } else {
            *s = self.epoch;
            true
        }
    }
    /// Empties the set.
    pub(super) fn clear(&mut self) {
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            // after 2³² clears the old stamps could come back
            self.stamp.fill(0);
            self.epoch = 1;
        }
    }
}

/// Scratch space of one worker.
pub(super) struct Scratch {
    pub(super) verts: StampSet,
    pub(super) frontier: Vec<u32>,
    pub(super) next: Vec<u32>,
    /// `(vertex, slot, squared distance)` of the neighbourhood
    pub(super) pts: Vec<(u32, u32, f64)>,
    pub(super) rings: usize,
    pub(super) wpts: Vec<([f64; 3], f64)>,
    pub(super) buf: Vec<([f64; 3], f64)>,
}
impl Scratch {
    /// Scratch for a mesh of `nv` vertices.
    pub(super) fn new(nv: usize) -> Self {
        Self { verts: StampSet::new(nv), frontier: Vec::new(), next: Vec::new(), pts: Vec::new(), rings: 0, wpts: Vec::new(), buf: Vec::new() }
    }
}

/// Scratch spaces handed to the workers of [`Pass1s::run`](super::passes::Pass1s::run) and [`Pass2s::run`](super::passes::Pass2s::run) and back: rayon starts
/// many more jobs than it has threads, and each would otherwise allocate (and
/// fault in) its own vertex-sized [`StampSet`].
pub(super) struct ScratchPool {
    pub(super) nv: usize,
    pub(super) free: std::sync::Mutex<Vec<Scratch>>,
}
/// A [`Scratch`] on loan from a [`ScratchPool`], returned when dropped.
pub(super) struct Lease<'a> {
    pool: &'a ScratchPool,
    sc: Option<Scratch>,
}
impl ScratchPool {
    pub(super) fn lease(&self) -> Lease<'_> {
        let sc = self.free.lock().ok().and_then(|mut f| f.pop()).unwrap_or_else(|| Scratch::new(self.nv));
        Lease { pool: self, sc: Some(sc) }
    }
}
impl Drop for Lease<'_> {
    fn drop(&mut self) {
        if let (Some(sc), Ok(mut free)) = (self.sc.take(), self.pool.free.lock()) {
            free.push(sc);
        }
    }
}
impl Lease<'_> {
    pub(super) fn get(&mut self) -> &mut Scratch {
        let nv = self.pool.nv;
        self.sc.get_or_insert_with(|| Scratch::new(nv))
    }
}
