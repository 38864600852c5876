//! What a refused region of a mesh is when no smooth fit takes it: a flat polyhedron
//! (no angle defect inside it), whose planar facets are the exact answer, or, first,
//! cone fans through corners of the mesh (a square-to-round transition's corners),
//! fitted as cones through their apexes ([`super::segment_fit::SegmentFitOptions::apex`]).
//! The pipeline segments the region again with the masks and labels made here
//! ([`crate::segment::SegmentOptions::facet_triangles`], [`crate::segment::SegmentOptions::fan_apex`]).
use super::run::SegmentSamples;
use super::samples::Front;
use crate::dual::{cross3, dot3, norm3, sub3};
use crate::estimate::unit;

/// The cone fans among the triangles of `within` (a flat polyhedron's,
/// [`flat_polyhedron_mask`]): per triangle, the vertex it fans out from, or
/// `u32::MAX`. A triangle belongs to the fan of the one of its vertices that the most
/// triangles of `within` share, when that vertex is on the mesh's boundary, strictly
/// ahead of the other two and shared by at least [`MIN_FAN_TRIANGLES`]; each
/// connected set of one vertex's triangles whose normals turn is a fan. A
/// square-to-round transition's corners are such vertices, every fan triangle
/// reaching from a corner to the circle; its planar triangles have two corners and
/// belong to neither. A fan goes on over neighbours (of any segment) whose vertices
/// all lie within `near` of its rulings (a fan cut along its rulings). Returns the
/// labels and the number of fans.
pub(super) fn cone_fans(front: &Front, within: &[bool], near: f64) -> Option<(Vec<u32>, usize)> {
    let (mesh, est) = (front.mesh, front.est);
    let topo = &est.topology;
    let nt = mesh.triangles.len();
    if within.len() != nt {
        return None;
    }
    let mut count = vec![0u32; mesh.positions.len()];
    for (tri, _) in mesh.triangles.iter().zip(within).filter(|(_, &w)| w) {
        for &v in tri {
            count[v as usize] += 1;
        }
    }
    let mut apex_of = vec![u32::MAX; nt];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if !within[t] || topo.degenerate[t] {
            continue;
        }
        let c = tri.map(|v| count[v as usize]);
        let k = (0..3).max_by_key(|&k| c[k]).unwrap_or(0);
        let ahead = (0..3).all(|j| j == k || c[j] < c[k]);
        if ahead && c[k] as usize >= MIN_FAN_TRIANGLES && est.on_boundary.get(tri[k] as usize).copied().unwrap_or(false) {
            apex_of[t] = tri[k];
        }
    }
    // a fan cut along its rulings (rows of slivers) goes on past the triangles at its
    // apex, over triangles whose every vertex lies on one of its rulings (the lines
    // from the apex through its triangles' vertices), in any segment: not over one
    // at another apex (a planar triangle between two fans) or a planar neighbour
    // with a vertex off the rulings
    // (apexes of fewer triangles than a fan has are none)
    let mut seeds: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    for &a in apex_of.iter().filter(|&&a| a != u32::MAX) {
        *seeds.entry(a).or_default() += 1;
    }
    for a in apex_of.iter_mut() {
        if *a != u32::MAX && seeds[a] < MIN_FAN_TRIANGLES {
            *a = u32::MAX;
        }
    }
    let apexes: std::collections::HashSet<u32> = apex_of.iter().copied().filter(|&a| a != u32::MAX).collect();
    let p = |v: u32| mesh.positions[v as usize];
    let mut rulings: std::collections::HashMap<u32, Vec<[f64; 3]>> = std::collections::HashMap::new();
    for (t, &a) in apex_of.iter().enumerate() {
        if a != u32::MAX {
            for &v in &mesh.triangles[t] {
                if let Some(d) = unit(sub3(p(v), p(a))) {
                    rulings.entry(a).or_default().push(d);
                }
            }
        }
    }
    let on_ruling = |a: u32, v: u32| {
        let d = sub3(p(v), p(a));
        rulings.get(&a).is_some_and(|rs| rs.iter().any(|r| dot3(d, r) > 0.0 && norm3(cross3(d, r)) <= near))
    };
    let mut queue: Vec<usize> = (0..nt).filter(|&t| apex_of[t] != u32::MAX).collect();
    while let Some(t) = queue.pop() {
        let a = apex_of[t];
        for &u in &topo.adjacent[t] {
            let u = u as usize;
            if u < nt
                && apex_of[u] == u32::MAX
                && !topo.degenerate[u]
                && !mesh.triangles[u].iter().any(|v| apexes.contains(v))
                && mesh.triangles[u].iter().all(|&v| on_ruling(a, v))
            {
                apex_of[u] = a;
                queue.push(u);
            }
        }
    }
    // the connected sets; too small ones, and ones whose normals do not turn (a
    // planar polygon triangulated from a corner), are no fans
    let mut seen = vec![false; nt];
    let mut fans = 0;
    for seed in 0..nt {
        if apex_of[seed] == u32::MAX || seen[seed] {
            continue;
        }
        let mut group = vec![seed];
        seen[seed] = true;
        let mut head = 0;
        while head < group.len() {
            let t = group[head];
            head += 1;
            for &u in &topo.adjacent[t] {
                let u = u as usize;
                if u < nt && !seen[u] && apex_of[u] == apex_of[seed] {
                    seen[u] = true;
                    group.push(u);
                }
            }
        }
        let n0 = est.triangle_normal(mesh, seed);
        let turns = group.iter().any(|&t| dot3(n0, est.triangle_normal(mesh, t)).abs() < FAN_TURN_COS);
        if group.len() < MIN_FAN_TRIANGLES || !turns {
            for &t in &group {
                apex_of[t] = u32::MAX;
            }
        } else {
            fans += 1;
        }
    }
    (fans > 0).then_some((apex_of, fans))
}

/// How near (relative to the fit's tolerance) a cone fan's triangles' planes and
/// ruling edges must pass its apex ([`cone_fans`]): rounding of the coordinates.
pub(super) const FAN_APEX_NEAR: f64 = 1e-2;

/// Fewest triangles of a cone fan ([`cone_fans`]).
const MIN_FAN_TRIANGLES: usize = 4;

/// A cone fan's triangle normals must turn by more than this (cosine of 1e-3 rad).
const FAN_TURN_COS: f64 = 0.9999995;

/// Marks the curved segments made of one cone fan's triangles with their apex
/// ([`SegmentSamples::apex`]) and gives their samples the fan's own normals: at each
/// vertex the angle-weighted mean of its fan triangles' normals (exact along a
/// ruling between two facets of a smooth cone, to second order), and at the apex,
/// which has every normal of the fan, the mean with no weight. Returns how many.
pub(super) fn with_fan_apexes(front: &Front, apex_of: &[u32], segments: &mut [SegmentSamples]) -> usize {
    let mut cones = 0;
    for (seg, sg) in segments.iter_mut().zip(&front.seg.segments) {
        let Some(&t0) = sg.triangles.first() else { continue };
        let apex = apex_of.get(t0 as usize).copied().unwrap_or(u32::MAX);
        if seg.planar || apex == u32::MAX || !sg.triangles.iter().all(|&t| apex_of.get(t as usize) == Some(&apex)) {
            continue;
        }
        let mut sum = vec![[0.0; 3]; seg.points.len()];
        for t in &seg.triangles {
            let [a, b, c] = t.map(|v| seg.points[v as usize]);
            let Some(n) = unit(cross3(sub3(b, a), sub3(c, a))) else { continue };
            // oriented with the estimates' normals (the fit takes either sign, the
            // mean must not mix them)
            let n = if dot3(n, seg.normals[t[0] as usize]) < 0.0 { n.map(|x| -x) } else { n };
            for (k, &v) in t.iter().enumerate() {
                let p = [a, b, c];
                let (u, w) = (sub3(p[(k + 1) % 3], p[k]), sub3(p[(k + 2) % 3], p[k]));
                let angle = norm3(cross3(u, w)).atan2(dot3(u, w));
                let s = &mut sum[v as usize];
                *s = [s[0] + angle * n[0], s[1] + angle * n[1], s[2] + angle * n[2]];
            }
        }
        let mut mean = [0.0; 3];
        for (i, s) in sum.iter().enumerate() {
            if seg.source_vertex[i] == apex {
                continue;
            }
            if let Some(n) = unit(*s) {
                seg.normals[i] = n;
                mean = [mean[0] + n[0], mean[1] + n[1], mean[2] + n[2]];
            }
        }
        let Some(at) = seg.source_vertex.iter().position(|&v| v == apex) else { continue };
        if let Some(m) = unit(mean) {
            seg.normals[at] = m;
        }
        seg.weights[at] = 0.0;
        seg.apex = Some(seg.points[at]);
        cones += 1;
    }
    cones
}

/// The triangles of the refused segments (curved ones no fit could take, planes
/// beyond the tolerance) whose mesh is a flat polyhedron
/// there: every vertex of the segment that lies inside the mesh (not on its boundary,
/// not on a crease) has an angle defect `2π − Σθ` below [`FLAT_DEFECT`], so the
/// triangles are the faces of a developable polyhedron and its planar facets are an
/// exact answer where no smooth developable is within the tolerance (a coarse prism,
/// a faceted rim). A sphere's or saddle's pieces keep their defects and stay refused.
/// Returns the mask over the welded mesh's triangles and the number of segments.
pub(super) fn flat_polyhedron_mask(front: &Front, refused: &[(usize, f64, String)]) -> Option<(Vec<bool>, usize)> {
    use crate::estimate::EdgeKind;
    let (mesh, est, seg) = (&front.mesh, &front.est, &front.seg);
    let topo = &est.topology;
    let nt = mesh.triangles.len();
    let on_crease = |v: u32| {
        topo.triangles_of(v as usize).iter().any(|&t| {
            let tri = mesh.triangles[t as usize];
            (0..3).any(|k| (tri[k] == v || tri[(k + 1) % 3] == v) && topo.edge_kind[t as usize][k] != EdgeKind::Smooth)
        })
    };
    let mut mask = vec![false; nt];
    let mut pieces = 0;
    // each refused segment's inner vertices with an angle defect: none (a flat
    // polyhedron), or one apex of a real cone point (a faceted cone or pyramid: flat
    // but for its apex, it develops with one cut through it)
    let mut candidates: Vec<(usize, Option<u32>)> = Vec::new();
    for &(si, _, _) in refused {
        let Some(sg) = seg.segments.get(si) else { continue };
        let cone_points: Vec<u32> = sg
            .vertices
            .iter()
            .copied()
            .filter(|&v| {
                !(est.on_boundary.get(v as usize).copied().unwrap_or(true)
                    || on_crease(v)
                    || est.angle_defect.get(v as usize).is_some_and(|d| d.abs() <= FLAT_DEFECT))
            })
            .collect();
        match cone_points[..] {
            [] => candidates.push((si, None)),
            [v] if est.angle_defect.get(v as usize).is_some_and(|d| d.abs() >= APEX_MIN_DEFECT) => candidates.push((si, Some(v))),
            _ => {}
        }
    }
    // a few apexes in all (a sphere cut fine enough has one in many pieces)
    let mut apexes: Vec<u32> = candidates.iter().filter_map(|c| c.1).collect();
    apexes.sort_unstable();
    apexes.dedup();
    let apexes_ok = apexes.len() <= MAX_FACETED_APEXES;
    for (si, apex) in candidates {
        if apex.is_none() || apexes_ok {
            pieces += 1;
            for &t in &seg.segments[si].triangles {
                mask[t as usize] = true;
            }
        }
    }
    (pieces > 0).then_some((mask, pieces))
}

/// Most apexes (inner vertices with an angle defect of at least [`APEX_MIN_DEFECT`],
/// one a piece) of the refused pieces written as their mesh's planar facets
/// ([`flat_polyhedron_mask`]): a faceted cone or pyramid has one; a sphere's or
/// saddle's piece has a defect at every vertex.
const MAX_FACETED_APEXES: usize = 4;

/// The smallest angle defect (radians) of a faceted cone's apex: a 32-sided cone of
/// half-angle 26.6° has 3.48, a tessellated sphere of 10⁴ triangles 1.3e-3 at every
/// vertex; a crumpled developable's rounding (2e-5) is no apex.
const APEX_MIN_DEFECT: f64 = 1e-2;

/// How far (relative to the diagonal) the facets of a flat polyhedron may lie from a
/// common plane to be written as one planar face: rounding only.
pub(super) const FACET_COPLANAR_REL: f64 = 1e-9;

/// The largest angle defect (radians) of a vertex of a flat polyhedron: rounding of
/// coordinates written with 6–7 significant digits stays far below it, while a
/// sphere tessellated with 10⁴ triangles still has ~10⁻³ at every vertex.
const FLAT_DEFECT: f64 = 1e-5;
