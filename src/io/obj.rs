//! Wavefront OBJ reader.
//!
//! A line-based reader written for this crate rather than a wrapper around a
//! general OBJ loader, because the importer must
//! * name the line of every problem (bad number, NaN/infinite coordinate,
//!   index 0, index out of range, face with fewer than three corners),
//! * check counts against [`ImportLimits`] before the data grows,
//! * triangulate polygons correctly: a face with more than three corners is
//!   projected to its best-fit plane (normal to its Newell normal); a convex one
//!   is fanned from its first corner, a non-convex one (up to 5000 corners) is
//!   split by ear clipping, which is right where a fan is not; polygons with zero
//!   area or crossing edges are refused with the line number,
//! * skip `l` (line) and `p` (point) elements instead of turning them into
//!   degenerate triangles.
//!
//! What is read: `v`, `vt`, `vn`, `f` (and the old `fo`), `o` and `g`. Every
//! object/group name becomes a part ([`Mesh::part_names`]); faces before the
//! first `o`/`g` go to a part called `default`, and a name that comes back later
//! reuses its part. Materials (`mtllib`, `usemtl`) are not loaded at all, so a
//! missing `.mtl` file is harmless. Free-form geometry, `s` and other statements
//! are ignored. Trailing `#` comments and `\` line continuations are honoured.
//! A fourth `v` value (the rational weight `w`) and vertex colours are ignored.
//!
//! Vertices: the mesh keeps the OBJ vertices that some face uses, in file order
//! (unused vertices are dropped), so the connectivity of the file is preserved.
//! Texture coordinates and normals are kept only when *every* face corner has
//! one and each vertex always gets the same value; when a vertex carries
//! different `vt` (a UV seam) or `vn` (faceted normals) values in different
//! faces, the attribute is dropped (`None`) rather than splitting vertices, since
//! the surface analysis needs the connectivity more than the attribute. Normals
//! are normalised; a zero normal drops them as well.
//!
//! Vertices are not welded: coincident `v` entries stay distinct vertices.
//! Zero-area triangles written as such in the file are kept.
//!
//! The text is parsed in chunks of whole lines on all threads and joined in file
//! order (relative indices, line numbers and parts resolved against the chunks
//! before); a file with line continuations, text that is not UTF-8, or any error
//! is read line by line instead, so results and messages are the same either way.
use super::limits::ImportLimits;
use crate::error::{Error, Result};
use crate::geom::{cross, dot, newell_normal, orient2, sub, unit};
use crate::mesh::{ImportedMesh, LengthUnit, Mesh};
use std::collections::HashMap;
use std::io::{BufRead, Read};
use std::path::Path;

const MISSING: u32 = u32::MAX;

/// Read an OBJ file into a triangle mesh (unit [`LengthUnit::Unitless`]).
///
/// See the module documentation for what is read and how polygons are split.
///
/// # Errors
/// [`Error::Input`] naming the file, and the line where one is to blame, when the
/// file cannot be read, exceeds `limits`, holds malformed or non-finite numbers,
/// invalid indices or degenerate polygons, or has no faces.
pub fn read_obj(path: &Path, limits: &ImportLimits) -> Result<ImportedMesh> {
    let bytes = limits.read_file(path, path, "")?;
    let raw = parse_bytes(&bytes, path, limits, CHUNK_BYTES)?;
    drop(bytes);
    let mesh = build_mesh(raw, path)?;
    Ok(ImportedMesh { path: path.to_path_buf(), mesh, unit: LengthUnit::Unitless })
}

/// Read OBJ text from `reader` into a triangle mesh.
///
/// `name_for_errors` is the path reported in errors. At most
/// [`ImportLimits::max_file_bytes`] bytes are read.
///
/// # Errors
/// As [`read_obj`].
pub fn read_obj_from<R: BufRead>(reader: R, name_for_errors: &Path, limits: &ImportLimits) -> Result<Mesh> {
    let mut bytes = Vec::new();
    if let Err(e) = reader.take(limits.max_file_bytes.saturating_add(1)).read_to_end(&mut bytes) {
        let line = bytes.iter().filter(|&&b| b == b'\n').count() + 1;
        return Err(input_err(name_for_errors, format!("line {line}: read failed: {e}")));
    }
    let raw = parse_bytes(&bytes, name_for_errors, limits, CHUNK_BYTES)?;
    drop(bytes);
    build_mesh(raw, name_for_errors)
}

/// Bytes per chunk of the parallel parser (a chunk ends at a line end).
const CHUNK_BYTES: usize = 1 << 20;

/// Parses the whole text: in parallel chunks when that gives the same result
/// ([`parse_chunked`]), otherwise (and for every error, so that the message and
/// its line are the sequential reader's) line by line.
fn parse_bytes(bytes: &[u8], path: &Path, limits: &ImportLimits, chunk_bytes: usize) -> Result<RawObj> {
    if bytes.len() as u64 <= limits.max_file_bytes {
        if let Some(raw) = parse_chunked(bytes, limits, chunk_bytes) {
            return Ok(raw);
        }
    }
    parse(bytes, path, limits)
}

/// What one chunk of lines holds, with indices and names local to the chunk.
#[derive(Default)]
struct Chunk {
    positions: Vec<[f64; 3]>,
    texcoords: Vec<[f64; 2]>,
    normals: Vec<[f64; 3]>,
    corner_v: Vec<u32>,
    /// per corner, as in [`RawObj::corner_vt`] (empty while no corner has one)
    corner_vt: Vec<u32>,
    /// per corner, as in [`RawObj::corner_vn`] (empty while no corner has one)
    corner_vn: Vec<u32>,
    /// corners with a negative (relative) index: `(corner, attribute 0/1/2 for
    /// v/vt/vn, index relative to the chunk's first element of that kind)`
    relative: Vec<(usize, u8, i64)>,
    /// end of each face in the chunk's corner arrays
    face_end: Vec<usize>,
    /// line of each face, counted from the chunk's first line (1-based)
    face_line: Vec<usize>,
    /// part of each face as an index into `parts`
    face_part: Vec<u32>,
    /// the chunk's parts in the order faces first use them; `None` is the part
    /// current where the chunk starts (set by an earlier chunk)
    parts: Vec<Option<String>>,
    /// the current part at the chunk's end, `None` if the chunk names none
    last_part: Option<String>,
    /// line ends in the chunk
    newlines: usize,
    ignored_elements: usize,
    triangles: u64,
}

/// Parses one chunk of complete lines. `None` wherever the sequential reader
/// could see something else (any error, a line continuation, text that is not
/// UTF-8): the caller then reads the file line by line.
fn parse_chunk(text: &[u8]) -> Option<Chunk> {
    let text = std::str::from_utf8(text).ok()?;
    // on ASCII text without vertical tabs (U+000B, Unicode white space but not
    // ASCII white space) the two splits agree, and the ASCII one is faster
    let (nul, vtab) = match memchr::memchr2(0, 0x0b, text.as_bytes()) {
        None => (false, false),
        Some(_) => (text.as_bytes().contains(&0), text.as_bytes().contains(&0x0b)),
    };
    if nul {
        return None;
    }
    if !vtab && text.is_ascii() {
        parse_chunk_with(text, str::split_ascii_whitespace)
    } else {
        parse_chunk_with(text, str::split_whitespace)
    }
}

/// [`parse_chunk`] with `split` cutting a line into words.
fn parse_chunk_with<'a, W: Iterator<Item = &'a str>>(text: &'a str, split: impl Fn(&'a str) -> W) -> Option<Chunk> {
    let mut c = Chunk::default();
    // the current part: `None` = the one inherited from earlier chunks
    let mut current: Option<String> = None;
    let mut current_local: Option<u32> = None;
    let mut local_of: HashMap<Option<String>, u32> = HashMap::new();
    // the lines as `split_inclusive('\n')` cuts them, found with a vectorised search
    let bytes = text.as_bytes();
    let mut next_line = 0usize;
    let lines = std::iter::from_fn(|| {
        if next_line >= bytes.len() {
            return None;
        }
        let start = next_line;
        next_line = memchr::memchr(b'\n', &bytes[start..]).map_or(bytes.len(), |k| start + k + 1);
        Some(&text[start..next_line])
    });
    for (i, line) in lines.enumerate() {
        let line_no = i + 1;
        let body = line.trim_end_matches(['\n', '\r']);
        if line.ends_with('\n') {
            c.newlines += 1;
        }
        // the common lines (`v` with plain numbers, `f` with plain positive
        // indices) read straight from the bytes; whatever else, or any doubt, takes
        // the general path below, which gives the same result for these lines
        match fast_line(body) {
            Some(FastLine::Vertex(p)) => {
                c.positions.push(p);
                continue;
            }
            Some(FastLine::Face(n, v)) => {
                let first = c.corner_v.len();
                c.corner_v.extend_from_slice(&v[..n]);
                for attr in [&mut c.corner_vt, &mut c.corner_vn] {
                    if !attr.is_empty() {
                        attr.extend(std::iter::repeat_n(MISSING, n));
                    }
                }
                end_face(&mut c, first, line_no, &current, &mut current_local, &mut local_of)?;
                continue;
            }
            None => {}
        }
        if body.ends_with('\\') {
            return None;
        }
        let body = match body.as_bytes().iter().position(|&b| b == b'#') {
            Some(k) => &body[..k],
            None => body,
        };
        let mut words = split(body);
        let Some(keyword) = words.next() else { continue };
        match keyword {
            "v" => c.positions.push(parse_floats::<3>(&mut words, 3, "", 0, Path::new("")).ok()?),
            "vt" => c.texcoords.push(parse_floats::<2>(&mut words, 1, "", 0, Path::new("")).ok()?),
            "vn" => c.normals.push(parse_floats::<3>(&mut words, 3, "", 0, Path::new("")).ok()?),
            "f" | "fo" => {
                let first = c.corner_v.len();
                for w in words {
                    let mut parts = w.split('/');
                    let v = parts.next().filter(|s| !s.is_empty())?;
                    let vt = parts.next().filter(|s| !s.is_empty());
                    let vn = parts.next().filter(|s| !s.is_empty());
                    if parts.next().is_some() {
                        return None;
                    }
                    let corner = c.corner_v.len();
                    let defined = [c.positions.len(), c.texcoords.len(), c.normals.len()];
                    let mut index = |s: Option<&str>, kind: u8| -> Option<u32> {
                        let Some(s) = s else { return Some(MISSING) };
                        let i: i64 = s.parse().ok()?;
                        if i > 0 {
                            (i - 1 < MISSING as i64).then_some((i - 1) as u32)
                        } else if i < 0 {
                            c.relative.push((corner, kind, defined[kind as usize] as i64 + i));
                            Some(MISSING)
                        } else {
                            None
                        }
                    };
                    let (had_vt, had_vn) = (vt.is_some(), vn.is_some());
                    let (v, vt, vn) = (index(Some(v), 0)?, index(vt, 1)?, index(vn, 2)?);
                    c.corner_v.push(v);
                    push_attribute(&mut c.corner_vt, had_vt, vt, corner);
                    push_attribute(&mut c.corner_vn, had_vn, vn, corner);
                }
                end_face(&mut c, first, line_no, &current, &mut current_local, &mut local_of)?;
            }
            "o" | "g" => {
                let name = words.collect::<Vec<_>>().join(" ");
                current = Some(if !name.is_empty() {
                    name
                } else if keyword == "o" {
                    String::from("unnamed object")
                } else {
                    String::from("unnamed group")
                });
                current_local = None;
            }
            "l" | "p" => c.ignored_elements += 1,
            _ => {}
        }
    }
    c.last_part = current;
    Some(c)
}

/// Appends corner `corner`'s texture coordinate or normal index `value` (MISSING
/// if the corner has none, or while a relative index waits to be resolved) to the
/// chunk's array for it, which stays empty while no corner has that attribute.
fn push_attribute(attr: &mut Vec<u32>, present: bool, value: u32, corner: usize) {
    if present || !attr.is_empty() {
        attr.resize(corner, MISSING);
        attr.push(value);
    }
}

/// Closes the face whose corners start at `first` in the chunk's corner arrays:
/// its triangle count, line and part (`None` if it has fewer than three corners).
fn end_face(
    c: &mut Chunk,
    first: usize,
    line_no: usize,
    current: &Option<String>,
    current_local: &mut Option<u32>,
    local_of: &mut HashMap<Option<String>, u32>,
) -> Option<()> {
    let corners = c.corner_v.len() - first;
    if corners < 3 {
        return None;
    }
    c.triangles += corners as u64 - 2;
    let part = match *current_local {
        Some(p) => p,
        None => {
            let next = c.parts.len() as u32;
            let id = *local_of.entry(current.clone()).or_insert(next);
            if id == next {
                c.parts.push(current.clone());
            }
            *current_local = Some(id);
            id
        }
    };
    c.face_end.push(c.corner_v.len());
    c.face_line.push(line_no);
    c.face_part.push(part);
    Some(())
}

/// A line [`fast_line`] read.
enum FastLine {
    Vertex([f64; 3]),
    /// corner count (3 or 4) and the 0-based vertex indices
    Face(usize, [u32; 4]),
}

/// Most digits of an index the fast path reads (fewer than overflow a `u64`).
const FAST_INDEX_DIGITS: usize = 18;

/// Reads a line body (without its line end) of the form `v x y z …` (three finite
/// numbers first) or `f i j k [l]` (three or four plain positive
/// indices), words apart by spaces or tabs, as the general path would; `None` for
/// any other line, which the general path then reads (and judges).
#[inline]
fn fast_line(text: &str) -> Option<FastLine> {
    let body = text.as_bytes();
    let sep = |b: u8| b == b' ' || b == b'\t';
    if body.len() < 2 || !sep(body[1]) {
        return None;
    }
    // the words after the keyword, as (start, end): at most `N`, `None` if more
    fn words<const N: usize>(body: &[u8], sep: impl Fn(u8) -> bool) -> Option<([(usize, usize); N], usize)> {
        let mut words = [(0usize, 0usize); N];
        let mut n = 0;
        let mut i = 2;
        while i < body.len() {
            if sep(body[i]) {
                i += 1;
                continue;
            }
            if n == N {
                return None;
            }
            let start = i;
            while i < body.len() && !sep(body[i]) {
                i += 1;
            }
            words[n] = (start, i);
            n += 1;
        }
        Some((words, n))
    }
    match body[0] {
        b'v' => {
            // a continuation is the general path's to refuse; words after the third
            // are ignored there too (a comment among the first three fails to parse)
            if body.last() == Some(&b'\\') {
                return None;
            }
            let mut p = [0.0f64; 3];
            let mut i = 2;
            for x in p.iter_mut() {
                while i < body.len() && sep(body[i]) {
                    i += 1;
                }
                let start = i;
                while i < body.len() && !sep(body[i]) {
                    i += 1;
                }
                if start == i {
                    return None;
                }
                *x = text[start..i].parse().ok()?;
                if !x.is_finite() {
                    return None;
                }
            }
            Some(FastLine::Vertex(p))
        }
        b'f' => {
            let (words, n) = words::<4>(body, sep)?;
            if n < 3 {
                return None;
            }
            let mut v = [0u32; 4];
            for (k, &(a, b)) in words[..n].iter().enumerate() {
                let w = &body[a..b];
                if w.len() > FAST_INDEX_DIGITS {
                    return None;
                }
                let mut x: u64 = 0;
                for &d in w {
                    if !d.is_ascii_digit() {
                        return None;
                    }
                    x = x * 10 + (d - b'0') as u64;
                }
                // 0 is an error and indices past the sentinel are refused: both left
                // to the general path
                if x == 0 || x > MISSING as u64 {
                    return None;
                }
                v[k] = (x - 1) as u32;
            }
            Some(FastLine::Face(n, v))
        }
        _ => None,
    }
}

/// Parses the text in chunks of about `chunk_bytes` (split at line ends) on all
/// threads and joins them in order: relative indices, line numbers and parts are
/// resolved against the chunks before. The result is the sequential reader's;
/// `None` when that cannot be guaranteed (see [`parse_chunk`]) or the file has an
/// error, which the sequential reader then reports.
fn parse_chunked(bytes: &[u8], limits: &ImportLimits, chunk_bytes: usize) -> Option<RawObj> {
    use rayon::prelude::*;
    let mut bounds = vec![0usize];
    let mut at = 0usize;
    while at < bytes.len() {
        let want = at.saturating_add(chunk_bytes.max(1)).min(bytes.len());
        let end = match bytes[want..].iter().position(|&b| b == b'\n') {
            Some(k) => want + k + 1,
            None => bytes.len(),
        };
        bounds.push(end);
        at = end;
    }
    let chunks: Vec<Option<Chunk>> = bounds.par_windows(2).map(|w| parse_chunk(&bytes[w[0]..w[1]])).collect();
    let chunks: Vec<Chunk> = chunks.into_iter().collect::<Option<_>>()?;
    let total = |f: fn(&Chunk) -> usize| chunks.iter().map(f).sum::<usize>();
    let (nv, nt, nn) = (total(|c| c.positions.len()), total(|c| c.texcoords.len()), total(|c| c.normals.len()));
    let triangles: u64 = chunks.iter().map(|c| c.triangles).sum();
    if nv > limits.max_vertices || nt > limits.max_vertices || nn > limits.max_vertices || nv >= MISSING as usize {
        return None;
    }
    if triangles > limits.max_triangles as u64 {
        return None;
    }
    let (ncorners, nfaces) = (total(|c| c.corner_v.len()), total(|c| c.face_end.len()));
    // where each chunk's items go, and its parts by global id (in file order: a
    // part a chunk inherits is the one current where it starts)
    struct Place {
        positions: usize,
        texcoords: usize,
        normals: usize,
        corners: usize,
        faces: usize,
        lines: usize,
        parts: Vec<u32>,
    }
    let mut part_names: Vec<String> = Vec::new();
    let mut part_index: HashMap<String, u32> = HashMap::new();
    let mut current_part = String::from("default");
    let mut at = Place { positions: 0, texcoords: 0, normals: 0, corners: 0, faces: 0, lines: 0, parts: Vec::new() };
    let mut places = Vec::with_capacity(chunks.len());
    let mut ignored_elements = 0;
    for c in &chunks {
        let parts = c
            .parts
            .iter()
            .map(|name| {
                let name = name.as_ref().unwrap_or(&current_part);
                match part_index.get(name) {
                    Some(&id) => id,
                    None => {
                        let id = part_names.len() as u32;
                        part_names.push(name.clone());
                        part_index.insert(name.clone(), id);
                        id
                    }
                }
            })
            .collect();
        if let Some(p) = &c.last_part {
            current_part = p.clone();
        }
        ignored_elements += c.ignored_elements;
        places.push(Place { parts, ..at });
        at = Place {
            positions: at.positions + c.positions.len(),
            texcoords: at.texcoords + c.texcoords.len(),
            normals: at.normals + c.normals.len(),
            corners: at.corners + c.corner_v.len(),
            faces: at.faces + c.face_end.len(),
            lines: at.lines + c.newlines,
            parts: Vec::new(),
        };
    }
    // the chunks copied into place on all threads (each into its own part of the
    // arrays), relative indices resolved against the elements before the chunk
    let mut raw = RawObj {
        positions: vec![[0.0; 3]; nv],
        texcoords: vec![[0.0; 2]; nt],
        normals: vec![[0.0; 3]; nn],
        corner_v: vec![0; ncorners],
        // an attribute no chunk has stays empty (every corner MISSING)
        corner_vt: if chunks.iter().all(|c| c.corner_vt.is_empty()) { Vec::new() } else { vec![MISSING; ncorners] },
        corner_vn: if chunks.iter().all(|c| c.corner_vn.is_empty()) { Vec::new() } else { vec![MISSING; ncorners] },
        face_start: vec![0; nfaces + 1],
        face_line: vec![0; nfaces],
        face_part: vec![0; nfaces],
        part_names,
        ignored_elements,
    };
    /// `v` cut into consecutive pieces of the given lengths.
    fn pieces<T>(mut v: &mut [T], lens: impl Iterator<Item = usize>) -> Vec<&mut [T]> {
        let mut out = Vec::new();
        for n in lens {
            let (a, b) = std::mem::take(&mut v).split_at_mut(n);
            out.push(a);
            v = b;
        }
        out
    }
    let (vt_kept, vn_kept) = (!raw.corner_vt.is_empty(), !raw.corner_vn.is_empty());
    let dst = pieces(&mut raw.positions, chunks.iter().map(|c| c.positions.len()))
        .into_iter()
        .zip(pieces(&mut raw.texcoords, chunks.iter().map(|c| c.texcoords.len())))
        .zip(pieces(&mut raw.normals, chunks.iter().map(|c| c.normals.len())))
        .zip(pieces(&mut raw.corner_v, chunks.iter().map(|c| c.corner_v.len())))
        .zip(pieces(&mut raw.corner_vt, chunks.iter().map(|c| if vt_kept { c.corner_v.len() } else { 0 })))
        .zip(pieces(&mut raw.corner_vn, chunks.iter().map(|c| if vn_kept { c.corner_v.len() } else { 0 })))
        .zip(pieces(&mut raw.face_start[1..], chunks.iter().map(|c| c.face_end.len())))
        .zip(pieces(&mut raw.face_line, chunks.iter().map(|c| c.face_end.len())))
        .zip(pieces(&mut raw.face_part, chunks.iter().map(|c| c.face_end.len())));
    let dst: Vec<_> = dst.collect();
    let ok = dst.into_par_iter().zip(chunks.par_iter()).zip(places.par_iter()).all(|((((((((((p, t), n), cv), ct), cn), fs), fl), fp), c), pl)| {
        p.copy_from_slice(&c.positions);
        t.copy_from_slice(&c.texcoords);
        n.copy_from_slice(&c.normals);
        cv.copy_from_slice(&c.corner_v);
        // (a chunk without the attribute leaves its MISSING entries)
        if !c.corner_vt.is_empty() {
            ct.copy_from_slice(&c.corner_vt);
        }
        if !c.corner_vn.is_empty() {
            cn.copy_from_slice(&c.corner_vn);
        }
        let defined = [pl.positions as i64, pl.texcoords as i64, pl.normals as i64];
        for &(corner, kind, rel) in &c.relative {
            let i = defined[kind as usize] + rel;
            if i < 0 {
                return false;
            }
            let target = match kind {
                0 => &mut *cv,
                1 => &mut *ct,
                _ => &mut *cn,
            };
            target[corner] = i as u32;
        }
        for (d, &e) in fs.iter_mut().zip(&c.face_end) {
            *d = pl.corners + e;
        }
        for (d, &l) in fl.iter_mut().zip(&c.face_line) {
            *d = pl.lines + l;
        }
        for (d, &q) in fp.iter_mut().zip(&c.face_part) {
            *d = pl.parts[q as usize];
        }
        true
    });
    ok.then_some(raw)
}

/// Everything read from the file, before triangulation.
#[derive(Default)]
struct RawObj {
    positions: Vec<[f64; 3]>,
    texcoords: Vec<[f64; 2]>,
    normals: Vec<[f64; 3]>,
    /// per face corner: position index (0-based, not yet range-checked)
    corner_v: Vec<u32>,
    /// per face corner: texture coordinate index or MISSING; empty when every
    /// corner's is MISSING
    corner_vt: Vec<u32>,
    /// per face corner: normal index or MISSING; empty when every corner's is MISSING
    corner_vn: Vec<u32>,
    /// start of each face in the corner arrays (one extra entry at the end)
    face_start: Vec<usize>,
    /// line number of each face
    face_line: Vec<usize>,
    /// part of each face
    face_part: Vec<u32>,
    part_names: Vec<String>,
    ignored_elements: usize,
}

fn input_err(path: &Path, reason: String) -> Error {
    Error::Input { path: path.to_path_buf(), reason }
}

/// Parser state while reading the file.
struct Parser<'a> {
    path: &'a Path,
    limits: &'a ImportLimits,
    raw: RawObj,
    part_index: HashMap<String, u32>,
    current_part: String,
    current_part_id: Option<u32>,
    triangle_count: u64,
}

fn parse<R: BufRead>(reader: R, path: &Path, limits: &ImportLimits) -> Result<RawObj> {
    let mut reader = reader.take(limits.max_file_bytes.saturating_add(1));
    let mut parser = Parser {
        path,
        limits,
        raw: RawObj { face_start: vec![0], ..RawObj::default() },
        part_index: HashMap::new(),
        current_part: String::from("default"),
        current_part_id: None,
        triangle_count: 0,
    };
    let mut total_bytes: u64 = 0;
    let mut line_no: usize = 0;
    let mut buf: Vec<u8> = Vec::new();
    let mut logical = String::new();
    let mut logical_start = 0usize;

    loop {
        buf.clear();
        let n = reader.read_until(b'\n', &mut buf).map_err(|e| input_err(path, format!("line {}: read failed: {e}", line_no + 1)))?;
        if n == 0 {
            if !logical.is_empty() {
                // the last line ended with a continuation mark
                parser.statement(&logical, logical_start)?;
            }
            break;
        }
        line_no += 1;
        total_bytes += n as u64;
        if total_bytes > limits.max_file_bytes {
            return Err(input_err(path, format!("line {line_no}: input exceeds the import limit of {} bytes", limits.max_file_bytes)));
        }
        if buf.contains(&0) {
            return Err(input_err(path, format!("line {line_no}: binary data (NUL byte), not OBJ text")));
        }
        let text = String::from_utf8_lossy(&buf);
        let text = text.trim_end_matches(['\n', '\r']);
        if logical.is_empty() {
            logical_start = line_no;
        }
        if let Some(stripped) = text.strip_suffix('\\') {
            logical.push_str(stripped);
            logical.push(' ');
            continue;
        }
        logical.push_str(text);
        parser.statement(&logical, logical_start)?;
        logical.clear();
    }
    Ok(parser.raw)
}

impl Parser<'_> {
    fn err(&self, line: usize, msg: String) -> Error {
        input_err(self.path, format!("line {line}: {msg}"))
    }

    /// Handle one logical line.
    fn statement(&mut self, text: &str, line: usize) -> Result<()> {
        let (path, limits) = (self.path, self.limits);
        let text = match text.find('#') {
            Some(i) => &text[..i],
            None => text,
        };
        let mut words = text.split_whitespace();
        let Some(keyword) = words.next() else {
            return Ok(());
        };
        let raw = &mut self.raw;
        match keyword {
            "v" => {
                let p = parse_floats::<3>(&mut words, 3, "vertex", line, path)?;
                if raw.positions.len() >= limits.max_vertices {
                    limits.check_vertices(path, &format!("line {line}"), raw.positions.len() as u64 + 1)?;
                }
                if raw.positions.len() >= MISSING as usize {
                    return Err(self.err(line, String::from("too many vertices for 32-bit indices")));
                }
                raw.positions.push(p);
            }
            "vt" => {
                let t = parse_floats::<2>(&mut words, 1, "texture coordinate", line, path)?;
                if raw.texcoords.len() >= limits.max_vertices {
                    limits.check_vertices(path, &format!("line {line}"), raw.texcoords.len() as u64 + 1)?;
                }
                raw.texcoords.push(t);
            }
            "vn" => {
                let nrm = parse_floats::<3>(&mut words, 3, "normal", line, path)?;
                if raw.normals.len() >= limits.max_vertices {
                    limits.check_vertices(path, &format!("line {line}"), raw.normals.len() as u64 + 1)?;
                }
                raw.normals.push(nrm);
            }
            "f" | "fo" => {
                let first = raw.corner_v.len();
                for w in words {
                    let mut parts = w.split('/');
                    let v = parts.next().filter(|s| !s.is_empty());
                    let vt = parts.next().filter(|s| !s.is_empty());
                    let vn = parts.next().filter(|s| !s.is_empty());
                    let Some(v) = v else {
                        return Err(input_err(path, format!("line {line}: face corner '{w}' has no vertex index")));
                    };
                    if parts.next().is_some() {
                        return Err(input_err(path, format!("line {line}: face corner '{w}' has more than three indices")));
                    }
                    raw.corner_v.push(resolve_index(v, raw.positions.len(), "vertex", line, path)?);
                    raw.corner_vt.push(match vt {
                        Some(s) => resolve_index(s, raw.texcoords.len(), "texture coordinate", line, path)?,
                        None => MISSING,
                    });
                    raw.corner_vn.push(match vn {
                        Some(s) => resolve_index(s, raw.normals.len(), "normal", line, path)?,
                        None => MISSING,
                    });
                }
                let corners = raw.corner_v.len() - first;
                if corners < 3 {
                    return Err(self.err(line, format!("face with {corners} vertices (a face needs at least 3)")));
                }
                self.triangle_count += corners as u64 - 2;
                if self.triangle_count > limits.max_triangles as u64 {
                    limits.check_triangles(path, &format!("line {line}"), self.triangle_count)?;
                }
                let part = match self.current_part_id {
                    Some(p) => p,
                    None => {
                        let id = match self.part_index.get(&self.current_part) {
                            Some(&id) => id,
                            None => {
                                let id = raw.part_names.len() as u32;
                                raw.part_names.push(self.current_part.clone());
                                self.part_index.insert(self.current_part.clone(), id);
                                id
                            }
                        };
                        self.current_part_id = Some(id);
                        id
                    }
                };
                raw.face_start.push(raw.corner_v.len());
                raw.face_line.push(line);
                raw.face_part.push(part);
            }
            "o" | "g" => {
                let name = words.collect::<Vec<_>>().join(" ");
                self.current_part = if !name.is_empty() {
                    name
                } else if keyword == "o" {
                    String::from("unnamed object")
                } else {
                    String::from("unnamed group")
                };
                self.current_part_id = None;
            }
            "l" | "p" => raw.ignored_elements += 1,
            _ => {}
        }
        Ok(())
    }
}

/// Parse up to `N` numbers (at least `required`), ignore any further values.
fn parse_floats<'a, const N: usize>(words: &mut impl Iterator<Item = &'a str>, required: usize, what: &str, line: usize, path: &Path) -> Result<[f64; N]> {
    let mut out = [0.0; N];
    for (k, slot) in out.iter_mut().enumerate() {
        let Some(w) = words.next() else {
            if k < required {
                return Err(input_err(path, format!("line {line}: {what} needs {required} numbers, found {k} (truncated line?)")));
            }
            break;
        };
        let x: f64 = w.parse().map_err(|_| input_err(path, format!("line {line}: {what} value '{w}' is not a number")))?;
        if !x.is_finite() {
            return Err(input_err(path, format!("line {line}: non-finite {what} value '{w}' (NaN or infinity)")));
        }
        *slot = x;
    }
    Ok(out)
}

/// Turn an OBJ index (1-based, or negative = relative to the end) into a 0-based one.
fn resolve_index(s: &str, defined_so_far: usize, what: &str, line: usize, path: &Path) -> Result<u32> {
    let err = |msg: String| input_err(path, format!("line {line}: {msg}"));
    let i: i64 = s.parse().map_err(|_| err(format!("{what} index '{s}' is not an integer")))?;
    let zero_based = match i {
        0 => return Err(err(format!("{what} index 0 is invalid (OBJ indices start at 1)"))),
        i if i > 0 => i - 1,
        i => {
            let r = defined_so_far as i64 + i;
            if r < 0 {
                return Err(err(format!("relative {what} index {i} out of range ({defined_so_far} defined so far)")));
            }
            r
        }
    };
    if zero_based >= MISSING as i64 {
        return Err(err(format!("{what} index {i} out of range")));
    }
    Ok(zero_based as u32)
}

/// Corner `c`'s entry of a per-corner attribute array (MISSING if the array is empty).
fn attribute(attr: &[u32], c: usize) -> u32 {
    attr.get(c).copied().unwrap_or(MISSING)
}

fn build_mesh(mut raw: RawObj, path: &Path) -> Result<Mesh> {
    let face_count = raw.face_line.len();
    if face_count == 0 {
        return Err(input_err(path, format!("no faces ({} vertices, {} line/point elements ignored)", raw.positions.len(), raw.ignored_elements)));
    }
    let corners = |f: usize| raw.face_start[f]..raw.face_start[f + 1];

    // Range checks (absolute indices may refer forward, so they are checked at the
    // end): on all threads; the first bad corner in file order is found again below.
    use rayon::prelude::*;
    let npos = raw.positions.len();
    let (ntex, nnorm) = (raw.texcoords.len(), raw.normals.len());
    let corner_ok = |c: usize| {
        let (vt, vn) = (attribute(&raw.corner_vt, c), attribute(&raw.corner_vn, c));
        (raw.corner_v[c] as usize) < npos && (vt == MISSING || (vt as usize) < ntex) && (vn == MISSING || (vn as usize) < nnorm)
    };
    if !(0..raw.corner_v.len()).into_par_iter().with_min_len(1 << 14).all(corner_ok) {
        for f in 0..face_count {
            for c in corners(f) {
                if corner_ok(c) {
                    continue;
                }
                let line = raw.face_line[f];
                let v = raw.corner_v[c] as usize;
                let reason = if v >= npos {
                    format!("line {line}: vertex index {} out of range ({npos} vertices in the file)", v + 1)
                } else if attribute(&raw.corner_vt, c) != MISSING && attribute(&raw.corner_vt, c) as usize >= ntex {
                    format!("line {line}: texture coordinate index {} out of range ({ntex} in the file)", attribute(&raw.corner_vt, c) as u64 + 1)
                } else {
                    format!("line {line}: normal index {} out of range ({nnorm} in the file)", attribute(&raw.corner_vn, c) as u64 + 1)
                };
                return Err(input_err(path, reason));
            }
        }
    }
    let mut used = vec![false; npos];
    for &v in &raw.corner_v {
        used[v as usize] = true;
    }

    // Keep used vertices in file order (all of them, usually: then as read).
    let (positions, new_index) = if used.par_iter().with_min_len(1 << 14).all(|&u| u) {
        let identity: Vec<u32> = (0..npos as u32).into_par_iter().with_min_len(1 << 14).collect();
        (std::mem::take(&mut raw.positions), identity)
    } else {
        let mut new_index = vec![MISSING; npos];
        let mut positions = Vec::new();
        for (i, p) in raw.positions.iter().enumerate() {
            if used[i] {
                new_index[i] = positions.len() as u32;
                positions.push(*p);
            }
        }
        (positions, new_index)
    };
    let uvs = per_vertex(&raw.corner_v, &raw.corner_vt, &raw.texcoords, &new_index, positions.len());
    let normals = per_vertex(&raw.corner_v, &raw.corner_vn, &raw.normals, &new_index, positions.len())
        .and_then(|ns| ns.into_iter().map(unit).collect::<Option<Vec<_>>>());

    // Triangulate. Files of triangles only are copied on all threads (a triangle
    // is its own triangulation).
    let all_triangles = (0..face_count).into_par_iter().with_min_len(1 << 14).all(|f| raw.face_start[f + 1] - raw.face_start[f] == 3);
    if all_triangles {
        let triangles: Vec<[u32; 3]> = raw
            .corner_v
            .par_chunks_exact(3)
            .with_min_len(4096)
            .map(|c| [new_index[c[0] as usize], new_index[c[1] as usize], new_index[c[2] as usize]])
            .collect();
        return Ok(Mesh { positions, triangles, normals, uvs, part_of_triangle: raw.face_part, part_names: raw.part_names });
    }
    let mut triangles = Vec::new();
    let mut part_of_triangle = Vec::new();
    let mut local = Vec::new();
    let mut pts = Vec::new();
    for f in 0..face_count {
        let ids = &raw.corner_v[corners(f)];
        pts.clear();
        pts.extend(ids.iter().map(|&v| positions[new_index[v as usize] as usize]));
        local.clear();
        triangulate_polygon(&pts, &mut local).map_err(|why| input_err(path, format!("line {}: {}-sided face: {why}", raw.face_line[f], ids.len())))?;
        for t in &local {
            triangles.push([new_index[ids[t[0]] as usize], new_index[ids[t[1]] as usize], new_index[ids[t[2]] as usize]]);
            part_of_triangle.push(raw.face_part[f]);
        }
    }
    Ok(Mesh { positions, triangles, normals, uvs, part_of_triangle, part_names: raw.part_names })
}

/// Per-vertex attribute when every corner has one and every vertex a single value.
fn per_vertex<const N: usize>(corner_v: &[u32], corner_a: &[u32], values: &[[f64; N]], new_index: &[u32], count: usize) -> Option<Vec<[f64; N]>> {
    // (an empty `corner_a`: no corner has the attribute)
    if values.is_empty() || corner_a.len() != corner_v.len() {
        return None;
    }
    let mut out: Vec<Option<[f64; N]>> = vec![None; count];
    for (&v, &a) in corner_v.iter().zip(corner_a) {
        let value = *values.get(a as usize)?; // MISSING is out of range: no attribute
        let slot = out.get_mut(*new_index.get(v as usize)? as usize)?;
        match slot {
            Some(old) if *old != value => return None,
            _ => *slot = Some(value),
        }
    }
    out.into_iter().collect()
}

/// First pair of edges (edge `i` joins corners `i` and `i + 1`) that cross
/// properly. Edges that only touch, or overlap along a line (bridges to holes),
/// do not count.
fn crossing_edges(p: &[[f64; 2]], eps: f64) -> Option<(usize, usize)> {
    let n = p.len();
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        let (lo_x, hi_x) = (a[0].min(b[0]), a[0].max(b[0]));
        let (lo_y, hi_y) = (a[1].min(b[1]), a[1].max(b[1]));
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue; // neighbours through the closing corner
            }
            let (c, d) = (p[j], p[(j + 1) % n]);
            if c[0].max(d[0]) < lo_x || c[0].min(d[0]) > hi_x || c[1].max(d[1]) < lo_y || c[1].min(d[1]) > hi_y {
                continue;
            }
            let (o1, o2) = (orient2(a, b, c), orient2(a, b, d));
            let (o3, o4) = (orient2(c, d, a), orient2(c, d, b));
            let opposite = |x: f64, y: f64| (x > eps && y < -eps) || (x < -eps && y > eps);
            if opposite(o1, o2) && opposite(o3, o4) {
                return Some((i, j));
            }
        }
    }
    None
}

/// Whether the closed polygon's edge directions turn by a total of one full turn.
fn turns_once(p: &[[f64; 2]]) -> bool {
    let n = p.len();
    let dirs: Vec<f64> = (0..n)
        .filter_map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            let d = [b[0] - a[0], b[1] - a[1]];
            (d != [0.0, 0.0]).then(|| d[1].atan2(d[0]))
        })
        .collect();
    let m = dirs.len();
    let total: f64 = (0..m)
        .map(|i| {
            let mut t = dirs[(i + 1) % m] - dirs[i];
            while t > std::f64::consts::PI {
                t -= std::f64::consts::TAU;
            }
            while t <= -std::f64::consts::PI {
                t += std::f64::consts::TAU;
            }
            t
        })
        .sum();
    (total - std::f64::consts::TAU).abs() < 1e-6
}

/// Largest non-convex polygon that is triangulated (the self-intersection test
/// and ear clipping cost quadratic time in the number of corners). Convex
/// polygons of any size are fanned.
pub(crate) const MAX_NONCONVEX_CORNERS: usize = 5_000;

/// Split a polygon into triangles (indices into `pts`) by ear clipping in its
/// best-fit plane (the plane normal to its Newell normal). Triangles keep the
/// polygon's winding. A convex polygon gives the fan from its first corner.
///
/// Corners that are collinear with their neighbours (or repeated) are kept, as
/// zero-area triangles, so the polygon's vertices all stay connected.
///
/// # Errors
/// A short description when the polygon has (numerically) zero area, is too
/// large, or has no ear (for example because it intersects itself).
pub(crate) fn triangulate_polygon(pts: &[[f64; 3]], out: &mut Vec<[usize; 3]>) -> std::result::Result<(), String> {
    let n = pts.len();
    if n < 3 {
        return Err(format!("{n} corners, need at least 3"));
    }
    if n == 3 {
        out.push([0, 1, 2]);
        return Ok(());
    }
    let normal = newell_normal(pts);
    let area2 = dot(normal, normal).sqrt();
    let mut lo = pts[0];
    let mut hi = pts[0];
    for p in pts {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let extent = dot(sub(hi, lo), sub(hi, lo)).sqrt();
    let has_area = area2 > 1e-12 * extent * extent && area2.is_finite();
    if !has_area {
        return Err(String::from("degenerate polygon (zero area: corners coincide or are collinear)"));
    }
    // Orthonormal basis (u, v) of the plane with u × v = n / |n|: the polygon is
    // counter-clockwise (positive area) in these coordinates.
    let nz = [normal[0] / area2, normal[1] / area2, normal[2] / area2];
    let helper = if nz[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let u0 = cross(helper, nz);
    let ul = dot(u0, u0).sqrt();
    let u = [u0[0] / ul, u0[1] / ul, u0[2] / ul];
    let v = cross(nz, u);
    let p2: Vec<[f64; 2]> = pts
        .iter()
        .map(|&p| {
            let d = sub(p, pts[0]);
            [dot(d, u), dot(d, v)]
        })
        .collect();
    let eps = 1e-12 * extent * extent;
    let turn = |a: usize, b: usize, c: usize| orient2(p2[a], p2[b], p2[c]);

    // Convex (no right turn, and the boundary turns once around, which rules out
    // star polygons such as the pentagram): the fan from corner 0.
    if (0..n).all(|i| turn((i + n - 1) % n, i, (i + 1) % n) >= -eps) && turns_once(&p2) {
        out.extend((1..n - 1).map(|i| [0, i, i + 1]));
        return Ok(());
    }
    if n > MAX_NONCONVEX_CORNERS {
        return Err(format!("non-convex polygon with more than {MAX_NONCONVEX_CORNERS} corners is not triangulated"));
    }

    if let Some((i, j)) = crossing_edges(&p2, eps) {
        return Err(format!("polygon intersects itself (its edges {} and {} cross)", i + 1, j + 1));
    }

    // Ear clipping on a circular doubly linked list.
    let mut prev: Vec<usize> = (0..n).map(|i| (i + n - 1) % n).collect();
    let mut next: Vec<usize> = (0..n).map(|i| (i + 1) % n).collect();
    let mut reflex: Vec<bool> = (0..n).map(|i| turn(prev[i], i, next[i]) <= eps).collect();
    let mut reflex_list: Vec<usize> = (0..n).filter(|&i| reflex[i]).collect();
    let mut removed = vec![false; n];
    let mut remaining = n;
    let mut cur = 1;
    let mut misses = 0;
    while remaining > 3 {
        let (a, b, c) = (prev[cur], cur, next[cur]);
        let is_ear = !reflex[b]
            && !reflex_list.iter().any(|&r| {
                if removed[r] || !reflex[r] || r == a || r == b || r == c {
                    return false;
                }
                let q = p2[r];
                if q == p2[a] || q == p2[b] || q == p2[c] {
                    return false;
                }
                orient2(p2[a], p2[b], q) >= -eps && orient2(p2[b], p2[c], q) >= -eps && orient2(p2[c], p2[a], q) >= -eps
            });
        let clip = if is_ear {
            Some(b)
        } else if misses >= remaining {
            // A full turn without an ear: remove a flat (collinear or repeated)
            // corner with a zero-area triangle, which keeps area and vertices.
            let mut k = cur;
            let mut found = None;
            for _ in 0..remaining {
                if turn(prev[k], k, next[k]).abs() <= eps {
                    found = Some(k);
                    break;
                }
                k = next[k];
            }
            match found {
                Some(k) => Some(k),
                None => return Err(String::from("polygon cannot be triangulated (self-intersecting?)")),
            }
        } else {
            None
        };
        match clip {
            Some(b) => {
                let (a, c) = (prev[b], next[b]);
                out.push([a, b, c]);
                removed[b] = true;
                next[a] = c;
                prev[c] = a;
                remaining -= 1;
                for x in [a, c] {
                    reflex[x] = turn(prev[x], x, next[x]) <= eps;
                }
                if reflex_list.len() > 32 && reflex_list.len() > 2 * remaining {
                    reflex_list.retain(|&r| !removed[r] && reflex[r]);
                }
                // Newly reflex corners (possible only through flat corners) must be tested too.
                for x in [a, c] {
                    if reflex[x] && !reflex_list.contains(&x) {
                        reflex_list.push(x);
                    }
                }
                cur = c;
                misses = 0;
            }
            None => {
                cur = next[cur];
                misses += 1;
            }
        }
    }
    let a = prev[cur];
    out.push([a, cur, next[cur]]);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    type TestResult = std::result::Result<(), Box<dyn std::error::Error>>;

    fn tri_area(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
        let n = cross(sub(b, a), sub(c, a));
        0.5 * dot(n, n).sqrt()
    }

    fn read(text: &str) -> Result<Mesh> {
        read_obj_from(text.as_bytes(), Path::new("t.obj"), &ImportLimits::default())
    }

    fn message<T>(r: Result<T>) -> String {
        match r {
            Ok(_) => String::from("<no error>"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn convex_quad_is_fan() -> TestResult {
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let mut out = Vec::new();
        triangulate_polygon(&pts, &mut out)?;
        assert_eq!(out, vec![[0, 1, 2], [0, 2, 3]]);
        Ok(())
    }

    #[test]
    fn non_convex_area_is_preserved() -> TestResult {
        // L shape (area 3), tilted out of the xy plane, wound clockwise too.
        let l2 = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]];
        for reverse in [false, true] {
            for start in 0..6 {
                let mut pts: Vec<[f64; 3]> = (0..6)
                    .map(|k| {
                        let [x, y] = l2[(k + start) % 6];
                        [x, 0.6 * y, 0.8 * y + 5.0]
                    })
                    .collect();
                if reverse {
                    pts.reverse();
                }
                let mut out = Vec::new();
                triangulate_polygon(&pts, &mut out)?;
                assert_eq!(out.len(), 4);
                let area: f64 = out.iter().map(|t| tri_area(pts[t[0]], pts[t[1]], pts[t[2]])).sum();
                assert!((area - 3.0).abs() < 1e-12, "area {area} start {start} rev {reverse}");
                // winding agrees with the polygon
                let n = newell_normal(&pts);
                for t in &out {
                    let tn = cross(sub(pts[t[1]], pts[t[0]]), sub(pts[t[2]], pts[t[0]]));
                    assert!(dot(tn, n) > 0.0);
                }
            }
        }
        Ok(())
    }

    #[test]
    fn pentagram_is_not_fanned() {
        // all left turns, but it winds twice: not convex, and self-intersecting
        let pts: Vec<[f64; 3]> = (0..5)
            .map(|k| {
                let a = std::f64::consts::TAU * (2 * k) as f64 / 5.0;
                [a.cos(), a.sin(), 0.0]
            })
            .collect();
        let mut out = Vec::new();
        assert!(triangulate_polygon(&pts, &mut out).is_err(), "{out:?}");
    }

    #[test]
    fn keyhole_polygon_with_bridge() -> TestResult {
        // a 4×4 square with a 2×2 hole, joined by a bridge edge walked twice
        let pts: Vec<[f64; 3]> = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0], [0.0, 0.0], [1.0, 1.0], [1.0, 3.0], [3.0, 3.0], [3.0, 1.0], [1.0, 1.0]]
            .iter()
            .map(|&[x, y]| [x, y, 0.0])
            .collect();
        let mut out = Vec::new();
        triangulate_polygon(&pts, &mut out)?;
        assert_eq!(out.len(), 8);
        let area: f64 = out.iter().map(|t| tri_area(pts[t[0]], pts[t[1]], pts[t[2]])).sum();
        assert!((area - 12.0).abs() < 1e-12, "{area}: {out:?}");
        Ok(())
    }

    #[test]
    fn collinear_corner_kept() -> TestResult {
        // square with an extra vertex in the middle of one side
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0], [0.0, 2.0, 0.0]];
        let mut out = Vec::new();
        triangulate_polygon(&pts, &mut out)?;
        assert_eq!(out.len(), 3);
        let area: f64 = out.iter().map(|t| tri_area(pts[t[0]], pts[t[1]], pts[t[2]])).sum();
        assert!((area - 4.0).abs() < 1e-12);
        let mut seen: Vec<usize> = out.iter().flatten().copied().collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen, vec![0, 1, 2, 3, 4]);
        Ok(())
    }

    #[test]
    fn degenerate_polygon_rejected() {
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
        let mut out = Vec::new();
        assert!(triangulate_polygon(&pts, &mut out).is_err());
        let e = message(read("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3 4\n"));
        assert!(e.contains("line 5") && e.contains("degenerate"), "{e}");
    }

    #[test]
    fn parts_and_attributes() -> TestResult {
        let m = read(
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 9 9 9\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
             f 1/1 2/2 3/3\ng b\nf 1/1 3/3 4/4\ng default\nf 4/4 3/3 -4/2 # comment\nl 1 2\n",
        )?;
        assert_eq!(m.positions.len(), 4, "unused vertex 5 dropped");
        assert_eq!(m.triangles.len(), 3);
        assert_eq!(m.part_names, vec!["default", "b"]);
        assert_eq!(m.part_of_triangle, vec![0, 1, 0]);
        assert_eq!(m.uvs.as_ref().map(Vec::len), Some(4));
        assert!(m.normals.is_none());
        Ok(())
    }

    #[test]
    fn seam_drops_uvs() -> TestResult {
        let m = read("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 5 5\nf 1/1 2/2 3/3\nf 1/4 3/3 2/2\n")?;
        assert!(m.uvs.is_none());
        Ok(())
    }

    #[test]
    fn errors_name_lines() {
        let cases = [
            ("v 0 0 0\nv 1 0 nan\n", "line 2"),
            ("v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n", "non-finite"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "index 0"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\n", "line 5: vertex index 4 out of range"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 -4 2\n", "relative"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "face with 2 vertices"),
            ("v 0 0 0\nv 1 0\n", "line 2: vertex needs 3 numbers"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
            ("", "no faces"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/0 2 3\n", "texture coordinate index 0"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/5 2/5 3/5\n", "texture coordinate index 5 out of range"),
            ("v 0 0 0\n\0\0\n", "NUL"),
        ];
        for (text, phrase) in cases {
            let e = message(read(text));
            assert!(e.contains("t.obj") && e.contains(phrase), "{text:?}: {e}");
        }
    }

    #[test]
    fn limits_apply() {
        let l = ImportLimits { max_vertices: 2, ..ImportLimits::default() };
        let e = message(read_obj_from("v 0 0 0\nv 1 0 0\nv 0 1 0\n".as_bytes(), Path::new("t.obj"), &l));
        assert!(e.contains("line 3") && e.contains("limit"), "{e}");
        let l = ImportLimits { max_triangles: 1, ..ImportLimits::default() };
        let e = message(read_obj_from("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n".as_bytes(), Path::new("t.obj"), &l));
        assert!(e.contains("line 5") && e.contains("limit"), "{e}");
        let l = ImportLimits { max_file_bytes: 10, ..ImportLimits::default() };
        let e = message(read_obj_from("v 0 0 0\nv 1 0 0\nv 0 1 0\n".as_bytes(), Path::new("t.obj"), &l));
        assert!(e.contains("limit"), "{e}");
    }

    /// The fields of a parse, for comparing the chunked with the sequential reader.
    type RawFields = (Vec<[f64; 3]>, Vec<[f64; 2]>, Vec<[f64; 3]>, [Vec<u32>; 3], Vec<usize>, Vec<usize>, Vec<u32>, Vec<String>, usize);
    fn fields(r: RawObj) -> RawFields {
        // an attribute array left empty is every corner MISSING
        let n = r.corner_v.len();
        let full = |a: Vec<u32>| if a.is_empty() { vec![MISSING; n] } else { a };
        (
            r.positions,
            r.texcoords,
            r.normals,
            [r.corner_v, full(r.corner_vt), full(r.corner_vn)],
            r.face_start,
            r.face_line,
            r.face_part,
            r.part_names,
            r.ignored_elements,
        )
    }

    #[test]
    fn chunked_parse_equals_sequential() -> TestResult {
        let texts = [
            // relative indices, parts named again later, unnamed parts, `fo`, `l`, `p`
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\ng b\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n\
             f 2/-3 4/-2 3/-1\no\nfo 1 2 4\ng\nf 1 3 4\ng b\nf -1 -2 -3\nl 1 2\np 3\no default\nf 1 2 3\n",
            // CRLF, comments, tabs, blank lines, a final line without its end
            "# head\r\nv 0 0 0 # c\r\nv\t1 0 0\r\n\r\nv 0 1 0\r\nvn 0 0 1\r\ng  two  words \r\nf 1//1 2//1 3//1\r\nf 3 2 1",
            // a name outside ASCII, a vertical tab (white space for `split_whitespace`)
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\ng flügel\nf 1 2 3\ng a\x0bb\nf 2 4 3\ns off\nusemtl x\n",
            // faces before their vertices (forward references are checked later)
            "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n",
            // what the fast path reads and what it leaves to the general one: signs,
            // exponents, extra values, comments, leading zeros, quads and larger
            // polygons, tabs, faces with and without attributes in one chunk
            "v +1 -2 3e-5 1\nv 1.5E2 .5 -0.\t9 8 7\nv 1 2 3#c\nv 4\t5  6 # seven\nvt 0 0\n\
             f 01 2 3\nf 1 2 3 4\nf 1 2 3 4 5\nf\t1\t2\t3\nf 1/1 2/1 3/1\nf 3 2 1\nf 1//1 2 3\nvn 0 0 1\nf 4//1 3//1 2//1\nf 2 3 4 # c\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 1 2 3\nf -3/-1 -2/1 -1/1\n",
        ];
        let limits = ImportLimits::default();
        for text in texts {
            let seq = fields(parse(text.as_bytes(), Path::new("t.obj"), &limits)?);
            for chunk in [1, 7, 30, 1 << 20] {
                let par = parse_chunked(text.as_bytes(), &limits, chunk).ok_or("chunked parse refused")?;
                assert_eq!(fields(par), seq, "{text:?} in chunks of {chunk}");
            }
        }
        // what only the sequential reader may decide: continuations, errors, limits
        let refused = [
            "f 1 2 \\\n 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 -4 2\n",
            "v 0 0 0\nv 1 0 nan\n",
            "v 0 0 0\n\0\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n",
            "v 0 0 \u{ff}\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4294967297\n",
            "v 0 0 0\nv 1 0\n",
            "v 0 0 0\nv 1 0 inf\n",
            "v 0 0 0\nv 1 0 1e999\n",
            "v 0 0 0 \\\n",
        ];
        for text in refused {
            for chunk in [1, 1 << 20] {
                let bytes: Vec<u8> = text.chars().map(|c| c as u32 as u8).collect();
                assert!(parse_chunked(&bytes, &limits, chunk).is_none(), "{text:?}");
            }
        }
        let tight = ImportLimits { max_triangles: 1, ..ImportLimits::default() };
        assert!(parse_chunked(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n", &tight, 1).is_none());
        Ok(())
    }

    #[test]
    fn continuation_and_forward_reference() -> TestResult {
        let m = read("f 1 2 \\\n 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n")?;
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        Ok(())
    }
}
