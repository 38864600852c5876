//! Default tolerances, each with its geometric meaning.

/// Relative tolerance for "exact" identities (conversion, generators, development):
/// 1e-9 of the model scale. Computations are exact in exact arithmetic; this bounds rounding.
pub const EXACT_REL: f64 = 1e-9;

/// Relative threshold below which a smallest/largest eigenvalue ratio of a moment
/// matrix is treated as singular (Lemma 4 degeneracy).
pub const DEGENERATE_REL: f64 = 1e-12;

/// Default fitting tolerance: 2e-4 of the bounding-box diagonal (a 0.2 mm on a 1 m part).
pub const DEFAULT_FIT_REL: f64 = 2e-4;
