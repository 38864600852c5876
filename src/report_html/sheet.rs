//! `report.html` of a `torse fit --sheet-metal` run: the numbers of `report.json`
//! (thickness, K-factor and where it came from, areas, the development's isometry
//! check), the flat pattern as drawn in `development.svg` (bend centre lines by
//! direction, bend zones, labels), the bend table and the notes. One HTML file, no
//! scripts, no external resources; every number is also in a `data-value` attribute
//! at full precision, as `report.json` has it.
use super::CSS;
use crate::io::svg::{svg_string, xml_escape, SvgOptions};
use crate::pattern::FlatPattern;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;

/// Writes the sheet-metal report for `report` (the `report.json` value) and
/// `pattern` to `path`, atomically.
///
/// # Errors
/// [`crate::Error::Output`] when the file cannot be written.
pub fn write_sheet_report_html(path: &Path, report: &Value, pattern: &FlatPattern) -> crate::error::Result<()> {
    crate::io::atomic::write_atomic(path, render_sheet(report, pattern).as_bytes())
}

fn text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => "–".into(),
        v => v.to_string(),
    }
}

/// A number for reading (7 significant digits) with the exact value beside it.
fn num(v: &Value) -> (String, String) {
    match v.as_f64() {
        Some(x) => (format!("{x:.7}").trim_end_matches('0').trim_end_matches('.').to_string(), x.to_string()),
        None => (text(v), text(v)),
    }
}

/// The sheet-metal report as an HTML document.
pub fn render_sheet(report: &Value, pattern: &FlatPattern) -> String {
    let mut out = String::with_capacity(1 << 16);
    // writing into a String cannot fail
    let _ = render_into(&mut out, report, pattern);
    out
}

fn render_into(out: &mut String, r: &Value, pattern: &FlatPattern) -> std::fmt::Result {
    let sm = &r["sheet_metal"];
    let units = r["units"].as_str().unwrap_or("");
    writeln!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>torse sheet metal: {}</title><style>{CSS}</style></head><body>",
        xml_escape(&text(&r["input"]))
    )?;
    writeln!(out, "<h1>torse fit --sheet-metal</h1>\n<table class=\"summary\">")?;
    let status = text(&r["status"]);
    writeln!(
        out,
        "<tr data-key=\"status\" data-value=\"{0}\"><td class=\"k\">status</td><td class=\"{1}\">{0}</td></tr>",
        xml_escape(&status),
        if status == "ok" { "status-ok" } else { "status-bad" }
    )?;
    let rows: [(&str, &str, &Value, &str); 9] = [
        ("input", "input", &r["input"], ""),
        ("units", "units", &r["units"], ""),
        ("thickness", "thickness T", &sm["thickness"], units),
        ("k_factor", "K-factor", &sm["k_factor"], ""),
        ("k_factor_source", "K-factor from", &sm["k_factor_source"], ""),
        ("max_deviation", "neutral surface from the exact offset K·T (max)", &r["max_deviation"], units),
        ("area_3d", "area of the neutral surface", &r["area_3d"], units),
        ("area_flat", "area of the pattern", &r["area_flat"], units),
        ("max_length_error_rel", "isometry: largest relative edge-length error", &r["development"]["max_length_error_rel"], ""),
    ];
    for (key, label, v, unit) in rows {
        let (shown, exact) = num(v);
        let unit = if unit.is_empty() || !v.is_number() { String::new() } else { format!(" {unit}{}", if key.starts_with("area") { "²" } else { "" }) };
        writeln!(out, "<tr data-key=\"{key}\" data-value=\"{}\"><td class=\"k\">{label}</td><td>{}{unit}</td></tr>", xml_escape(&exact), xml_escape(&shown))?;
    }
    writeln!(out, "</table>")?;

    writeln!(out, "<h2>Flat pattern</h2>\n<figure>")?;
    let svg = svg_string(pattern, &SvgOptions::default());
    // the SVG document without its XML declaration, inline
    let body = svg.find("<svg").map_or(svg.as_str(), |i| &svg[i..]);
    out.push_str(body);
    writeln!(
        out,
        "<figcaption>Cut outlines black; bend centre lines dashed, red where the flanges rise towards the viewer (BEND_UP) and blue where they go away (BEND_DOWN), labelled with direction, angle, inner radius and K; bend-zone edges (tangent lines) grey.</figcaption></figure>"
    )?;

    let bends = sm["bends"].as_array().cloned().unwrap_or_default();
    writeln!(out, "<h2>Bends ({})</h2>", bends.len())?;
    if !bends.is_empty() {
        writeln!(
            out,
            "<table class=\"summary\" id=\"bends\"><tr><td class=\"k\">#</td><td class=\"k\">faces (inner, outer)</td><td class=\"k\">direction</td><td class=\"k\">angle °</td><td class=\"k\">inner radius</td><td class=\"k\">neutral radius</td><td class=\"k\">bend allowance (r + K·T)·θ</td><td class=\"k\">measured on the pattern</td><td class=\"k\">rel. error</td><td class=\"k\">label</td></tr>"
        )?;
        for (i, b) in bends.iter().enumerate() {
            let faces = b["faces"].as_array().map(|f| f.iter().map(text).collect::<Vec<_>>().join(", ")).unwrap_or_default();
            write!(out, "<tr data-bend=\"{i}\"><td>{i}</td><td>{}</td><td>{}</td>", xml_escape(&faces), xml_escape(&text(&b["direction"])))?;
            for key in ["angle_deg", "inner_radius", "neutral_radius", "bend_allowance", "neutral_length", "rel_error"] {
                let (shown, exact) = num(&b[key]);
                write!(out, "<td data-key=\"{key}\" data-value=\"{}\">{}</td>", xml_escape(&exact), xml_escape(&shown))?;
            }
            writeln!(out, "<td>{}</td></tr>", xml_escape(&text(&b["label"])))?;
        }
        writeln!(out, "</table>")?;
    }
    if let Some(fl) = sm["flat_lengths"].as_array().filter(|a| !a.is_empty()) {
        writeln!(out, "<h2>Flat lengths</h2>\n<table class=\"summary\"><tr><td class=\"k\">solid</td><td class=\"k\">measured across the bend lines</td><td class=\"k\">straight lengths + bend allowances</td><td class=\"k\">rel. error</td></tr>")?;
        for f in fl {
            let cells: Vec<String> = ["flat_length", "flat_length_formula", "rel_error"].iter().map(|k| num(&f[*k]).0).collect();
            writeln!(out, "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>", text(&f["solid"]), cells[0], cells[1], cells[2])?;
        }
        writeln!(out, "</table>")?;
    }
    if let Some(notes) = r["notes"].as_array().filter(|a| !a.is_empty()) {
        writeln!(out, "<h2>Notes</h2>\n<ul class=\"notes\">")?;
        for n in notes {
            writeln!(out, "<li>{}</li>", xml_escape(&text(n)))?;
        }
        writeln!(out, "</ul>")?;
    }
    writeln!(out, "</body></html>")
}
