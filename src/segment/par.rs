//! Helpers of every stage: parallel maps that keep their outputs (and every sum
//! over them) in index order, so that a result does not depend on whether it ran
//! in parallel, and the memory helpers of the breadth-first loops (prefetching,
//! arrays filled at once).
//!
//! Takes slices and closures, returns vectors and flags; holds no state.
use super::PARALLEL_TRIANGLES;
use rayon::prelude::*;

/// Asks for the cache line holding `xs[i]` (if there is one), without waiting
/// for it: the breadth-first loops know which triangles come next well before
/// they read them, and hardware prefetching cannot follow that order.
#[inline(always)]
pub(super) fn prefetch<T>(xs: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(x) = xs.get(i) {
        // SAFETY: a prefetch is a hint; it reads nothing and cannot fault
        #[allow(unused_unsafe)]
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>((x as *const T).cast())
        };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (xs, i);
}

/// For a breadth-first `queue` being read at `head`: the smooth-neighbour lists of
/// the entry [`PREFETCH_AHEAD`] × 2 ahead, and `each` of the neighbours of the entry
/// [`PREFETCH_AHEAD`] ahead (their records, loaded before the loop reaches them).
#[inline(always)]
pub(super) fn prefetch_neighbours(queue: &[u32], head: usize, smooth: &[[u32; 3]], each: impl Fn(usize)) {
    if let Some(&t) = queue.get(head + 2 * PREFETCH_AHEAD) {
        prefetch(smooth, t as usize);
    }
    if let Some(&t) = queue.get(head + PREFETCH_AHEAD) {
        for u in smooth[t as usize] {
            each(u as usize);
        }
    }
}

/// `vec![x; n]`, filled at once, so its pages fault in here rather than one by
/// one in a later serial loop. (Huge pages for such arrays were tried: with the
/// kernel's `defrag = madvise` their faults stall on compaction, and the
/// segmentation got slower and less even, 0.55 → 0.60–0.77 s at 10⁶.)
pub(super) fn filled<T: Clone>(n: usize, x: T) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    v.resize(n, x);
    v
}

/// How far ahead in a breadth-first queue the growing prefetches the neighbours'
/// records (the smooth-neighbour lists twice as far ahead).
pub(super) const PREFETCH_AHEAD: usize = 8;

/// `f(t)` for `t` in `0..nt`, in order (in parallel chunks when `par`).
pub(super) fn per_tri<T: Send>(nt: usize, par: bool, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    if par {
        let mut v = Vec::with_capacity(nt);
        (0..nt).into_par_iter().with_min_len(4096).with_max_len(1 << 15).map(f).collect_into_vec(&mut v);
        v
    } else {
        (0..nt).map(f).collect()
    }
}

/// Whether `f` holds for every triangle of `tris` (in parallel on large sets).
pub(super) fn all_of(tris: &[u32], f: impl Fn(usize) -> bool + Sync + Send) -> bool {
    if tris.len() > PARALLEL_TRIANGLES / 2 {
        tris.par_iter().with_min_len(4096).all(|&t| f(t as usize))
    } else {
        tris.iter().all(|&t| f(t as usize))
    }
}

/// Keeps the triangles of `tris` for which `f` holds, in order (the test runs in
/// parallel on large sets).
pub(super) fn retain_of(tris: &mut Vec<u32>, f: impl Fn(usize) -> bool + Sync + Send) {
    if tris.len() > PARALLEL_TRIANGLES / 2 {
        let keep: Vec<bool> = tris.par_iter().with_min_len(4096).map(|&t| f(t as usize)).collect();
        let mut k = keep.iter();
        tris.retain(|_| k.next().copied().unwrap_or(false));
    } else {
        tris.retain(|&t| f(t as usize));
    }
}

/// `f(i, item, out)` over `items` in order, its outputs concatenated in that order
/// (in parallel chunks when `par`).
pub(super) fn ordered_flat_map<T: Sync, R: Send>(items: &[T], par: bool, f: impl Fn(usize, &T, &mut Vec<R>) + Sync + Send) -> Vec<R> {
    ordered_range_flat_map(items.len(), par, |i, out| f(i, &items[i], out))
}

/// `f(i, out)` for `i` in `0..n`, its outputs concatenated in that order (in
/// parallel chunks when `par`).
pub(super) fn ordered_range_flat_map<R: Send>(n: usize, par: bool, f: impl Fn(usize, &mut Vec<R>) + Sync + Send) -> Vec<R> {
    const CHUNK: usize = 16384;
    if par && n > 2 * CHUNK {
        let parts: Vec<Vec<R>> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut out = Vec::new();
                for i in c * CHUNK..n.min((c + 1) * CHUNK) {
                    f(i, &mut out);
                }
                out
            })
            .collect();
        let mut all = Vec::with_capacity(parts.iter().map(Vec::len).sum());
        for p in parts {
            all.extend(p);
        }
        all
    } else {
        let mut out = Vec::new();
        for i in 0..n {
            f(i, &mut out);
        }
        out
    }
}

/// `f(i, item)` over `items`, in order (in parallel when `par`).
pub(super) fn ordered_map<T: Sync, R: Send>(items: &[T], par: bool, f: impl Fn(usize, &T) -> R + Sync + Send) -> Vec<R> {
    if par && items.len() > 16384 {
        let mut v = Vec::with_capacity(items.len());
        items.par_iter().with_min_len(4096).enumerate().map(|(i, x)| f(i, x)).collect_into_vec(&mut v);
        v
    } else {
        items.iter().enumerate().map(|(i, x)| f(i, x)).collect()
    }
}
