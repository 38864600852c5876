//! The STEP file's own geometric validation properties beside torse's figures for
//! the same solids (`report.json`'s `validation`).
use super::import::Input;
use super::run::{SegmentReport, SegmentSamples};
pub use crate::report::ValidationCheck;

/// The checks for an input (empty for meshes and for files without properties).
pub fn checks(input: &Input, segments: &[SegmentSamples], reports: &[SegmentReport]) -> Vec<ValidationCheck> {
    let Some(cad) = &input.cad else { return Vec::new() };
    if cad.validation.is_empty() {
        return Vec::new();
    }
    // mesh vertex → solid occurrence: each face's samples are one run of vertices
    let mut starts = Vec::with_capacity(cad.faces.len());
    let mut n = 0usize;
    for f in &cad.faces {
        starts.push(n);
        n += f.samples.points.len();
    }
    let solid_of_vertex = |v: u32| -> Option<usize> {
        let i = starts.partition_point(|&s| s <= v as usize).checked_sub(1)?;
        cad.faces.get(i).map(|f| f.solid)
    };
    // per report segment: (solid, area, refused)
    let per_segment: Vec<(Option<usize>, f64, bool)> = reports
        .iter()
        .map(|r| {
            let solid = segments.get(r.index).and_then(|s| s.source_vertex.first()).and_then(|&v| solid_of_vertex(v));
            (solid, r.area_3d, r.refusal.is_some())
        })
        .collect();
    cad.validation
        .iter()
        .map(|p| {
            let torse_value = (p.kind == "surface area")
                .then(|| {
                    let covered = per_segment.iter().filter(|(s, _, _)| s.is_some_and(|s| p.solids.contains(&s)));
                    let mut area = 0.0;
                    for (_, a, refused) in covered {
                        if *refused {
                            return None;
                        }
                        area += a;
                    }
                    Some(vec![area])
                })
                .flatten();
            let relative_difference =
                torse_value.as_ref().map(|t| t.iter().zip(&p.value).map(|(a, b)| (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)).fold(0.0, f64::max));
            ValidationCheck {
                property: p.property.clone(),
                kind: p.kind.clone(),
                target: p.target.clone(),
                solids: p.solids.clone(),
                file_value: p.value.clone(),
                torse_value,
                relative_difference,
            }
        })
        .collect()
}
