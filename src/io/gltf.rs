//! glTF 2.0 reader (`.gltf` with external or embedded buffers, and binary `.glb`).
//!
//! The JSON is parsed with the `gltf` crate's typed schema ([`gltf::json`]); the
//! crate's loader is *not* used. Buffers are loaded here so that
//! * `data:` URIs (base64 or percent-encoded) are decoded in memory,
//! * external URIs are percent-decoded and confined to the folder of the model
//!   file: absolute paths, drive letters, any URI scheme other than `data:`
//!   (`file:`, `http:`, …), `..` steps that leave the folder, and symbolic links
//!   that resolve outside it are all refused with an error naming the URI,
//! * every size the file declares (accessor counts, strides, offsets, buffer view
//!   and buffer lengths, GLB chunk lengths) is checked against the bytes really
//!   present and against [`ImportLimits`] before anything is allocated from it.
//!
//! The scene read is the default scene, else scene 0, else every root node.
//! Nodes are walked with their transforms applied (matrix, or translation ×
//! rotation × scale); normals are mapped by the inverse transpose and
//! renormalised, and triangles under a mirroring transform are flipped so they
//! keep their outward orientation. The walk is bounded by
//! [`ImportLimits::max_nesting`] and refuses cycles and nodes with two parents.
//!
//! Every `TRIANGLES`, `TRIANGLE_STRIP` and `TRIANGLE_FAN` primitive becomes a part
//! (named `node/mesh` or `node/mesh/primitive`); points and lines are skipped.
//! Strip and fan triangles that repeat a vertex (restart/stitching triangles) are
//! dropped; all other triangles, zero-area ones included, are kept. Vertices are
//! not welded across primitives. Normals (`NORMAL`) and texture coordinates
//! (`TEXCOORD_0`) are kept when every primitive read has them.
//!
//! Any component type is accepted for attributes, with the `normalized` flag
//! honoured; indices must be unsigned byte, short or int. Sparse accessors are
//! supported. Materials, textures, animations, skins, morph targets and unknown
//! extensions are ignored. The unit is the metre, as the glTF specification says.
use super::limits::ImportLimits;
use crate::error::{Error, Result};
use crate::mesh::{ImportedMesh, LengthUnit, Mesh};
use gltf::json;
use json::accessor::{ComponentType, Type};
use json::mesh::{Mode, Semantic};
use json::validation::Checked;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// Read a `.gltf` or `.glb` file into a triangle mesh (unit [`LengthUnit::Metre`]).
///
/// The format is recognised by the `glTF` magic bytes (or a `.glb` extension);
/// anything else is parsed as glTF JSON. External buffers are looked up next to
/// the file and never outside its folder.
///
/// # Errors
/// [`Error::Input`] naming the file and the JSON path, accessor, buffer view,
/// buffer, node or URI at fault, when the file is malformed, refers to data that
/// is not there or not allowed, exceeds `limits`, holds non-finite positions, or
/// has no triangles in its scene.
pub fn read_gltf(path: &Path, limits: &ImportLimits) -> Result<ImportedMesh> {
    let bytes = limits.read_file(path, path, "")?;
    let base = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mesh = read_gltf_slice(&bytes, path, Some(&base), limits)?;
    Ok(ImportedMesh { path: path.to_path_buf(), mesh, unit: LengthUnit::Metre })
}

/// Read glTF JSON or GLB bytes already in memory.
///
/// `name_for_errors` is the path reported in errors (its `.glb` extension, if
/// any, forces binary parsing). External buffer URIs are resolved inside
/// `base_dir`; with `None` only embedded (`data:` or GLB) buffers are allowed.
///
/// # Errors
/// As [`read_gltf`].
pub fn read_gltf_slice(bytes: &[u8], name_for_errors: &Path, base_dir: Option<&Path>, limits: &ImportLimits) -> Result<Mesh> {
    let ctx = Ctx { path: name_for_errors, limits };
    let is_glb_name = name_for_errors.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    let (json_bytes, bin) = if bytes.starts_with(b"glTF") || is_glb_name { split_glb(&ctx, bytes)? } else { (bytes, None) };
    let root = json::Root::from_slice(json_bytes).map_err(|e| {
        let hint = match json_bytes.iter().find(|b| !b.is_ascii_whitespace()) {
            Some(b'{') | None => "",
            Some(_) => " (neither glTF JSON nor GLB)",
        };
        ctx.err(format!("invalid glTF JSON{hint}: {e}"))
    })?;
    for (i, ext) in root.extensions_required.iter().enumerate() {
        if GEOMETRY_EXTENSIONS_UNSUPPORTED.contains(&ext.as_str()) {
            return Err(ctx.err(format!("extensionsRequired[{i}]: {ext} (compressed geometry) is not supported")));
        }
    }
    let instances = walk_scene(&ctx, &root)?;
    let mut buffers = Buffers { slots: vec![None; root.buffers.len()], owned_bytes: 0 };
    for inst in &instances {
        let mesh = root
            .meshes
            .get(inst.mesh)
            .ok_or_else(|| ctx.err(format!("nodes[{}].mesh: meshes[{}] does not exist ({} meshes)", inst.node, inst.mesh, root.meshes.len())))?;
        for prim in &mesh.primitives {
            for ai in accessors_read(prim) {
                for b in buffers_of_accessor(&root, ai) {
                    buffers.load(&ctx, &root, b, bin, base_dir)?;
                }
            }
        }
    }
    build_mesh(&ctx, &root, &instances, &buffers)
}

/// Required extensions without which the geometry cannot be read. Other
/// extensions (materials, texture transforms, lights, vendor extensions) do not
/// change the triangles and are ignored.
const GEOMETRY_EXTENSIONS_UNSUPPORTED: &[&str] = &["KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_meshopt_compression"];

struct Ctx<'a> {
    path: &'a Path,
    limits: &'a ImportLimits,
}

impl Ctx<'_> {
    fn err(&self, reason: String) -> Error {
        Error::Input { path: self.path.to_path_buf(), reason }
    }
}

// ---------------------------------------------------------------------------
// GLB container

fn read_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b: [u8; 4] = bytes.get(at..at.checked_add(4)?)?.try_into().ok()?;
    Some(u32::from_le_bytes(b))
}

/// Split a GLB file into its JSON chunk and optional BIN chunk.
fn split_glb<'b>(ctx: &Ctx<'_>, bytes: &'b [u8]) -> Result<(&'b [u8], Option<&'b [u8]>)> {
    let len = bytes.len();
    if len < 12 {
        return Err(ctx.err(format!("truncated GLB: {len} bytes, the header alone needs 12")));
    }
    if &bytes[0..4] != b"glTF" {
        return Err(ctx.err(format!("not a GLB file: magic bytes {:?}, expected \"glTF\"", String::from_utf8_lossy(&bytes[0..4]))));
    }
    let version = read_u32(bytes, 4).ok_or_else(|| ctx.err(String::from("truncated GLB header")))?;
    if version != 2 {
        return Err(ctx.err(format!("unsupported GLB version {version} (expected 2)")));
    }
    let declared = read_u32(bytes, 8).ok_or_else(|| ctx.err(String::from("truncated GLB header")))? as u64;
    if declared != len as u64 {
        let hint = if declared > len as u64 { " (truncated file?)" } else { "" };
        return Err(ctx.err(format!("GLB header length field says {declared} bytes but the file has {len}{hint}")));
    }
    let mut pos = 12usize;
    let mut json_chunk: Option<&[u8]> = None;
    let mut bin_chunk: Option<&[u8]> = None;
    let mut chunk_no = 0usize;
    while pos < len {
        if len - pos < 8 {
            return Err(ctx.err(format!("truncated GLB chunk header at byte {pos}")));
        }
        let clen = read_u32(bytes, pos).ok_or_else(|| ctx.err(format!("truncated GLB chunk header at byte {pos}")))? as usize;
        let ctype = &bytes[pos + 4..pos + 8];
        let start = pos + 8;
        let left = len - start;
        if clen > left {
            return Err(ctx.err(format!("GLB chunk {chunk_no} at byte {pos}: chunk length {clen} exceeds the {left} bytes left in the file")));
        }
        let data = &bytes[start..start + clen];
        match (chunk_no, ctype) {
            (0, b"JSON") => json_chunk = Some(data),
            (0, _) => return Err(ctx.err(format!("GLB chunk 0 has type {:?}, expected \"JSON\"", String::from_utf8_lossy(ctype)))),
            (1, b"BIN\0") => bin_chunk = Some(data),
            _ => {} // unknown chunk types are skipped, as the specification requires
        }
        chunk_no += 1;
        // chunkLength includes any padding, so the next chunk starts right here
        // (some writers do not pad the JSON chunk to 4 bytes; this reads those too)
        pos = start + clen;
    }
    let json_chunk = json_chunk.ok_or_else(|| ctx.err(String::from("GLB has no JSON chunk")))?;
    Ok((json_chunk, bin_chunk))
}

// ---------------------------------------------------------------------------
// Buffers and URIs

struct Buffers<'b> {
    slots: Vec<Option<Cow<'b, [u8]>>>,
    /// bytes held by owned (decoded or read) buffers so far
    owned_bytes: u64,
}

impl<'b> Buffers<'b> {
    fn load(&mut self, ctx: &Ctx<'_>, root: &json::Root, index: usize, bin: Option<&'b [u8]>, base_dir: Option<&Path>) -> Result<()> {
        let Some(slot) = self.slots.get_mut(index) else {
            return Ok(()); // reported when the accessor is read
        };
        if slot.is_some() {
            return Ok(());
        }
        let Some(buffer) = root.buffers.get(index) else {
            return Ok(());
        };
        let declared = buffer.byte_length.0;
        let (data, source): (Cow<'b, [u8]>, String) = match buffer.uri.as_deref() {
            None => match (index, bin) {
                (0, Some(b)) => (Cow::Borrowed(b), String::from("GLB BIN chunk")),
                _ => return Err(ctx.err(format!("buffers[{index}] has no uri and there is no GLB BIN chunk for it"))),
            },
            Some(uri) if is_data_uri(uri) => (Cow::Owned(decode_data_uri(ctx, index, uri)?), String::from("data: URI")),
            Some(uri) => {
                let file = resolve_uri(ctx, index, uri, base_dir)?;
                let what = format!("buffers[{index}] (uri {uri:?})");
                (Cow::Owned(ctx.limits.read_file(&file, ctx.path, &what)?), format!("uri {uri:?}"))
            }
        };
        if let Cow::Owned(v) = &data {
            self.owned_bytes += v.len() as u64;
            if self.owned_bytes > ctx.limits.max_file_bytes {
                return Err(ctx.err(format!("buffers[{index}]: buffer data in total exceeds the import limit of {} bytes", ctx.limits.max_file_bytes)));
            }
        }
        if (data.len() as u64) < declared {
            return Err(ctx.err(format!("buffers[{index}]: byteLength is {declared} but only {} bytes are available ({source})", data.len())));
        }
        // Views must stay within the declared length, even if more bytes are present.
        let data = match data {
            Cow::Borrowed(b) => Cow::Borrowed(&b[..declared as usize]),
            Cow::Owned(mut v) => {
                v.truncate(declared as usize);
                Cow::Owned(v)
            }
        };
        *slot = Some(data);
        Ok(())
    }

    fn get(&self, index: usize) -> Option<&[u8]> {
        self.slots.get(index)?.as_deref()
    }
}

/// Buffers an accessor reads from (its view and its sparse views).
fn buffers_of_accessor(root: &json::Root, ai: usize) -> Vec<usize> {
    let mut views = Vec::new();
    if let Some(acc) = root.accessors.get(ai) {
        views.extend(acc.buffer_view.as_ref().map(|v| v.value()));
        if let Some(s) = &acc.sparse {
            views.push(s.indices.buffer_view.value());
            views.push(s.values.buffer_view.value());
        }
    }
    views.iter().filter_map(|&v| root.buffer_views.get(v)).map(|v| v.buffer.value()).collect()
}

fn hex_value(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// Decode `%XX` escapes.
fn percent_decode(s: &str) -> Option<Vec<u8>> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hi = hex_value(*b.get(i + 1)?)?;
            let lo = hex_value(*b.get(i + 2)?)?;
            out.push(hi << 4 | lo);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    Some(out)
}

/// Decode standard (or URL-safe) base64; padding optional, whitespace ignored.
/// On failure returns the offending character position.
pub(crate) fn base64_decode(s: &str) -> std::result::Result<Vec<u8>, usize> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3 + 3);
    let mut acc: u32 = 0;
    let mut nbits = 0u32;
    let mut padding = 0usize;
    let mut digits = 0usize;
    for (pos, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => {
                padding += 1;
                if padding > 2 {
                    return Err(pos);
                }
                continue;
            }
            c if c.is_ascii_whitespace() => continue,
            _ => return Err(pos),
        };
        if padding > 0 {
            return Err(pos); // data after padding
        }
        digits += 1;
        acc = (acc << 6) | u32::from(v);
        nbits += 6;
        if nbits >= 8 {
            nbits -= 8;
            out.push((acc >> nbits) as u8);
            acc &= (1 << nbits) - 1;
        }
    }
    if digits % 4 == 1 {
        return Err(s.len());
    }
    Ok(out)
}

/// `data:` URI (scheme compared without regard to case).
fn is_data_uri(uri: &str) -> bool {
    uri.as_bytes().get(..5).is_some_and(|b| b.eq_ignore_ascii_case(b"data:"))
}

fn decode_data_uri(ctx: &Ctx<'_>, index: usize, uri: &str) -> Result<Vec<u8>> {
    // the first five bytes are ASCII ("data:"), so byte 5 is a character boundary
    let rest = uri.get(5..).unwrap_or_default();
    let Some((header, payload)) = rest.split_once(',') else {
        return Err(ctx.err(format!("buffers[{index}]: data: URI has no ',' separator")));
    };
    let hb = header.as_bytes();
    let is_base64 = hb.len() >= 7 && hb[hb.len() - 7..].eq_ignore_ascii_case(b";base64");
    if is_base64 {
        base64_decode(payload).map_err(|pos| ctx.err(format!("buffers[{index}]: invalid base64 in data: URI at character {pos} of the payload")))
    } else {
        percent_decode(payload).ok_or_else(|| ctx.err(format!("buffers[{index}]: invalid percent-encoding in data: URI")))
    }
}

/// URI scheme (`file`, `http`, or a drive letter `C`), if the reference has one.
fn uri_scheme(uri: &str) -> Option<&str> {
    let end = uri.find([':', '/', '?', '#'])?;
    let scheme = &uri[..end];
    let mut chars = scheme.chars();
    let first = chars.next()?;
    (uri[end..].starts_with(':') && first.is_ascii_alphabetic() && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'))).then_some(scheme)
}

/// Resolve a relative buffer URI inside `base_dir`, refusing anything that
/// could name a file elsewhere.
fn resolve_uri(ctx: &Ctx<'_>, index: usize, uri: &str, base_dir: Option<&Path>) -> Result<PathBuf> {
    let refuse = |why: &str| ctx.err(format!("buffers[{index}]: uri {uri:?} refused: {why}"));
    if let Some(scheme) = uri_scheme(uri) {
        return Err(if scheme.len() == 1 {
            refuse("absolute path with a drive letter")
        } else {
            refuse(&format!("URI scheme \"{scheme}:\" not allowed (only relative file names and data: URIs)"))
        });
    }
    let Some(base_dir) = base_dir else {
        return Err(refuse("external files cannot be read when the model is read from memory"));
    };
    // Query and fragment are not part of the file name.
    let reference = uri.split(['?', '#']).next().unwrap_or_default();
    let decoded = percent_decode(reference).ok_or_else(|| refuse("invalid percent-encoding"))?;
    let decoded = String::from_utf8(decoded).map_err(|_| refuse("not UTF-8 after percent-decoding"))?;
    if decoded.starts_with('/') {
        return Err(refuse("absolute path"));
    }
    if decoded.contains('\\') {
        return Err(refuse("backslash in path"));
    }
    if decoded.contains(':') {
        return Err(refuse("':' in path (drive letter or scheme)"));
    }
    if decoded.contains('\0') {
        return Err(refuse("NUL in path"));
    }
    let mut parts: Vec<&str> = Vec::new();
    for part in decoded.split('/') {
        match part {
            "" | "." => {}
            ".." => {
                if parts.pop().is_none() {
                    return Err(refuse("'..' escapes the model's folder"));
                }
            }
            p => parts.push(p),
        }
    }
    if parts.is_empty() {
        return Err(refuse("names no file"));
    }
    let mut joined = base_dir.to_path_buf();
    for p in &parts {
        joined.push(p);
    }
    let canon_base = base_dir.canonicalize().map_err(|e| ctx.err(format!("buffers[{index}]: model folder {}: {e}", base_dir.display())))?;
    let canon = joined.canonicalize().map_err(|e| ctx.err(format!("buffers[{index}]: cannot open uri {uri:?}: {e}")))?;
    if !canon.starts_with(&canon_base) {
        return Err(refuse("resolves outside the model's folder (symbolic link?)"));
    }
    Ok(canon)
}

// ---------------------------------------------------------------------------
// Scene graph

type Mat4 = [f64; 16]; // column-major, m[col * 4 + row]

const IDENTITY: Mat4 = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];

fn mat_mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut m = [0.0; 16];
    for c in 0..4 {
        for r in 0..4 {
            m[c * 4 + r] = (0..4).map(|k| a[k * 4 + r] * b[c * 4 + k]).sum();
        }
    }
    m
}

fn node_matrix(node: &json::Node) -> Option<Mat4> {
    if let Some(m) = node.matrix {
        let mut out = [0.0; 16];
        for (o, v) in out.iter_mut().zip(m) {
            *o = f64::from(v);
        }
        return out.iter().all(|v| v.is_finite()).then_some(out);
    }
    let t = node.translation.unwrap_or([0.0; 3]).map(f64::from);
    let s = node.scale.unwrap_or([1.0; 3]).map(f64::from);
    let q = node.rotation.as_ref().map_or([0.0, 0.0, 0.0, 1.0], |q| q.0).map(f64::from);
    let qn = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let usable = qn > 0.0 && qn.is_finite() && t.iter().chain(&s).all(|v| v.is_finite());
    if !usable {
        return None;
    }
    let [x, y, z, w] = q.map(|v| v / qn);
    // rotation matrix R (row-major r[row][col])
    let r = [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
    ];
    let mut m = IDENTITY;
    for c in 0..3 {
        for row in 0..3 {
            m[c * 4 + row] = r[row][c] * s[c];
        }
        m[12 + c] = t[c];
    }
    Some(m)
}

/// One mesh placed in the world by a node.
struct Instance {
    node: usize,
    mesh: usize,
    world: Mat4,
}

fn walk_scene(ctx: &Ctx<'_>, root: &json::Root) -> Result<Vec<Instance>> {
    let nodes = &root.nodes;
    // (node, depth, parent node or None, where the reference comes from)
    let mut roots: Vec<(usize, String)> = Vec::new();
    let scene_index = match &root.scene {
        Some(s) => Some(s.value()),
        None if !root.scenes.is_empty() => Some(0),
        None => None,
    };
    match scene_index {
        Some(si) => {
            let scene = root.scenes.get(si).ok_or_else(|| ctx.err(format!("scene: scenes[{si}] does not exist ({} scenes)", root.scenes.len())))?;
            for (k, n) in scene.nodes.iter().enumerate() {
                roots.push((n.value(), format!("scenes[{si}].nodes[{k}]")));
            }
        }
        None => {
            let mut has_parent = vec![false; nodes.len()];
            for node in nodes {
                for c in node.children.iter().flatten() {
                    if let Some(h) = has_parent.get_mut(c.value()) {
                        *h = true;
                    }
                }
            }
            roots.extend((0..nodes.len()).filter(|&i| !has_parent[i]).map(|i| (i, format!("nodes[{i}]"))));
            if roots.is_empty() && !nodes.is_empty() {
                return Err(ctx.err(String::from("no scene and no root node: every node is some node's child (cycle in the node hierarchy)")));
            }
        }
    }

    enum Step {
        Enter { node: usize, depth: usize, parent: Mat4, from: String },
        Exit(usize),
    }
    #[derive(Clone, Copy, PartialEq)]
    enum State {
        New,
        OnPath,
        Done,
    }
    let mut state = vec![State::New; nodes.len()];
    let mut stack: Vec<Step> = roots.into_iter().rev().map(|(node, from)| Step::Enter { node, depth: 1, parent: IDENTITY, from }).collect();
    let mut instances = Vec::new();
    while let Some(step) = stack.pop() {
        let (n, depth, parent, from) = match step {
            Step::Exit(n) => {
                if let Some(s) = state.get_mut(n) {
                    *s = State::Done;
                }
                continue;
            }
            Step::Enter { node, depth, parent, from } => (node, depth, parent, from),
        };
        let node = nodes.get(n).ok_or_else(|| ctx.err(format!("{from}: node {n} does not exist ({} nodes)", nodes.len())))?;
        match state[n] {
            State::OnPath => return Err(ctx.err(format!("{from}: node {n} is its own ancestor (cycle in the node hierarchy)"))),
            State::Done => return Err(ctx.err(format!("{from}: node {n} is reached twice (a node may have only one parent)"))),
            State::New => {}
        }
        if depth > ctx.limits.max_nesting {
            return Err(ctx.err(format!("nodes[{n}]: node hierarchy deeper than the nesting limit of {} levels", ctx.limits.max_nesting)));
        }
        state[n] = State::OnPath;
        let local = node_matrix(node).ok_or_else(|| ctx.err(format!("nodes[{n}]: non-finite or invalid transform")))?;
        let world = mat_mul(&parent, &local);
        if world.iter().any(|v| !v.is_finite()) {
            return Err(ctx.err(format!("nodes[{n}]: transform overflows")));
        }
        if let Some(m) = &node.mesh {
            instances.push(Instance { node: n, mesh: m.value(), world });
        }
        stack.push(Step::Exit(n));
        for (k, c) in node.children.as_deref().unwrap_or_default().iter().enumerate().rev() {
            stack.push(Step::Enter { node: c.value(), depth: depth + 1, parent: world, from: format!("nodes[{n}].children[{k}]") });
        }
    }
    Ok(instances)
}

// ---------------------------------------------------------------------------
// Accessors

/// Where an accessor's elements are and how to decode them.
struct Layout<'d> {
    data: &'d [u8],
    offset: usize,
    stride: usize,
    count: usize,
    component: ComponentType,
    components: usize,
    normalized: bool,
}

fn component_size(c: ComponentType) -> usize {
    c.size()
}

fn read_component(data: &[u8], at: usize, c: ComponentType, normalized: bool) -> Option<f64> {
    let b = |n: usize| data.get(at..at.checked_add(n)?);
    Some(match c {
        ComponentType::I8 => {
            let v = f64::from(i8::from_le_bytes(b(1)?.try_into().ok()?));
            if normalized {
                (v / 127.0).max(-1.0)
            } else {
                v
            }
        }
        ComponentType::U8 => {
            let v = f64::from(b(1)?[0]);
            if normalized {
                v / 255.0
            } else {
                v
            }
        }
        ComponentType::I16 => {
            let v = f64::from(i16::from_le_bytes(b(2)?.try_into().ok()?));
            if normalized {
                (v / 32767.0).max(-1.0)
            } else {
                v
            }
        }
        ComponentType::U16 => {
            let v = f64::from(u16::from_le_bytes(b(2)?.try_into().ok()?));
            if normalized {
                v / 65535.0
            } else {
                v
            }
        }
        ComponentType::U32 => {
            let v = f64::from(u32::from_le_bytes(b(4)?.try_into().ok()?));
            if normalized {
                v / 4_294_967_295.0
            } else {
                v
            }
        }
        ComponentType::F32 => f64::from(f32::from_le_bytes(b(4)?.try_into().ok()?)),
    })
}

fn type_name(t: Type) -> &'static str {
    match t {
        Type::Scalar => "SCALAR",
        Type::Vec2 => "VEC2",
        Type::Vec3 => "VEC3",
        Type::Vec4 => "VEC4",
        Type::Mat2 => "MAT2",
        Type::Mat3 => "MAT3",
        Type::Mat4 => "MAT4",
    }
}

/// Check a packed or strided run of `count` elements of `elem` bytes, starting at
/// `offset` of a buffer view, against the view and the view against its buffer.
/// Returns the view's bytes.
fn view_bytes<'d>(ctx: &Ctx<'_>, root: &json::Root, buffers: &'d Buffers<'_>, who: &str, view_index: usize) -> Result<(&'d [u8], Option<usize>)> {
    let view = root
        .buffer_views
        .get(view_index)
        .ok_or_else(|| ctx.err(format!("{who}: bufferViews[{view_index}] does not exist ({} buffer views)", root.buffer_views.len())))?;
    let bi = view.buffer.value();
    let buf = buffers
        .get(bi)
        .ok_or_else(|| ctx.err(format!("{who}: bufferViews[{view_index}].buffer: buffers[{bi}] does not exist ({} buffers)", root.buffers.len())))?;
    let start = view.byte_offset.map_or(0, |o| o.0);
    let end = start.checked_add(view.byte_length.0);
    match end {
        Some(end) if end <= buf.len() as u64 => Ok((&buf[start as usize..end as usize], view.byte_stride.map(|s| s.0).filter(|&s| s > 0))),
        _ => Err(ctx.err(format!(
            "{who}: bufferViews[{view_index}] (byteOffset {start}, byteLength {}) extends past the end of buffers[{bi}] ({} bytes)",
            view.byte_length.0,
            buf.len()
        ))),
    }
}

fn check_run(ctx: &Ctx<'_>, who: &str, count: u64, elem: usize, stride: usize, offset: u64, avail: usize) -> Result<()> {
    if count == 0 {
        return Ok(());
    }
    let need = (count - 1).checked_mul(stride as u64).and_then(|v| v.checked_add(elem as u64)).and_then(|v| v.checked_add(offset));
    match need {
        Some(need) if need <= avail as u64 => Ok(()),
        _ => Err(ctx
            .err(format!("{who}: {count} elements of {elem} bytes (stride {stride}) from byte {offset} run past the end of its buffer view ({avail} bytes)"))),
    }
}

/// Validate accessor `ai` (type, component type, bounds) without reading it.
fn layout<'d>(ctx: &Ctx<'_>, root: &json::Root, buffers: &'d Buffers<'_>, ai: usize, role: &str, allowed: &[Type]) -> Result<Layout<'d>> {
    let who = format!("accessors[{ai}] ({role})");
    let acc = root.accessors.get(ai).ok_or_else(|| ctx.err(format!("{role}: accessors[{ai}] does not exist ({} accessors)", root.accessors.len())))?;
    let component = match acc.component_type {
        Checked::Valid(c) => c.0,
        Checked::Invalid => return Err(ctx.err(format!("{who}: invalid componentType"))),
    };
    let ty = match acc.type_ {
        Checked::Valid(t) => t,
        Checked::Invalid => return Err(ctx.err(format!("{who}: invalid type"))),
    };
    if !allowed.contains(&ty) {
        let names: Vec<&str> = allowed.iter().map(|t| type_name(*t)).collect();
        return Err(ctx.err(format!("{who}: type {} not allowed here (expected {})", type_name(ty), names.join(" or "))));
    }
    let components = ty.multiplicity();
    let elem = component_size(component) * components;
    let count = acc.count.0;
    let offset = acc.byte_offset.map_or(0, |o| o.0);
    let (data, stride) = match &acc.buffer_view {
        Some(v) => {
            let (bytes, stride) = view_bytes(ctx, root, buffers, &who, v.value())?;
            let stride = stride.unwrap_or(elem);
            if stride < elem {
                return Err(ctx.err(format!("{who}: byteStride {stride} is smaller than the element size {elem}")));
            }
            check_run(ctx, &who, count, elem, stride, offset, bytes.len())?;
            (bytes, stride)
        }
        None if acc.sparse.is_some() => (&[][..], elem), // zeros, then the sparse values
        None => return Err(ctx.err(format!("{who}: no bufferView and no sparse data (an all-zero accessor is not geometry)"))),
    };
    let count = usize::try_from(count).map_err(|_| ctx.err(format!("{who}: count {count} too large")))?;
    Ok(Layout { data, offset: offset as usize, stride, count, component, components, normalized: acc.normalized })
}

/// Read accessor `ai` as `N`-component f64 values (a `count` already checked
/// against the limits). Sparse substitutions are applied.
fn read_floats<const N: usize>(ctx: &Ctx<'_>, root: &json::Root, buffers: &Buffers<'_>, ai: usize, role: &str, ty: Type) -> Result<Vec<[f64; N]>> {
    let l = layout(ctx, root, buffers, ai, role, &[ty])?;
    let who = format!("accessors[{ai}] ({role})");
    let csize = component_size(l.component);
    let bad = || ctx.err(format!("{who}: read past the end of its data"));
    let mut out: Vec<[f64; N]> = Vec::with_capacity(l.count);
    if root.accessors.get(ai).is_some_and(|a| a.buffer_view.is_some()) {
        for k in 0..l.count {
            let base = l.offset + k * l.stride;
            let mut e = [0.0; N];
            for (c, slot) in e.iter_mut().enumerate().take(l.components) {
                *slot = read_component(l.data, base + c * csize, l.component, l.normalized).ok_or_else(bad)?;
            }
            out.push(e);
        }
    } else {
        out.resize(l.count, [0.0; N]);
    }
    apply_sparse(ctx, root, buffers, ai, &who, &l, &mut out)?;
    Ok(out)
}

fn apply_sparse<const N: usize>(
    ctx: &Ctx<'_>,
    root: &json::Root,
    buffers: &Buffers<'_>,
    ai: usize,
    who: &str,
    l: &Layout<'_>,
    out: &mut [[f64; N]],
) -> Result<()> {
    let Some(sparse) = root.accessors.get(ai).and_then(|a| a.sparse.as_ref()) else {
        return Ok(());
    };
    let n = sparse.count.0;
    if n > l.count as u64 {
        return Err(ctx.err(format!("{who}: sparse.count {n} exceeds the accessor count {}", l.count)));
    }
    let icomp = match sparse.indices.component_type {
        Checked::Valid(c) if matches!(c.0, ComponentType::U8 | ComponentType::U16 | ComponentType::U32) => c.0,
        _ => return Err(ctx.err(format!("{who}: sparse.indices.componentType must be an unsigned integer type"))),
    };
    let swho = format!("{who} sparse.indices");
    let (ibytes, _) = view_bytes(ctx, root, buffers, &swho, sparse.indices.buffer_view.value())?;
    let isize_ = component_size(icomp);
    check_run(ctx, &swho, n, isize_, isize_, sparse.indices.byte_offset.0, ibytes.len())?;
    let vwho = format!("{who} sparse.values");
    let (vbytes, _) = view_bytes(ctx, root, buffers, &vwho, sparse.values.buffer_view.value())?;
    let csize = component_size(l.component);
    let elem = csize * l.components;
    check_run(ctx, &vwho, n, elem, elem, sparse.values.byte_offset.0, vbytes.len())?;
    let ioff = sparse.indices.byte_offset.0 as usize;
    let voff = sparse.values.byte_offset.0 as usize;
    let bad = || ctx.err(format!("{who}: sparse data out of bounds"));
    for k in 0..n as usize {
        let target = read_component(ibytes, ioff + k * isize_, icomp, false).ok_or_else(bad)? as usize;
        let slot = out.get_mut(target).ok_or_else(|| ctx.err(format!("{who}: sparse index {target} at element {k} out of range (count {})", l.count)))?;
        for (c, value) in slot.iter_mut().enumerate().take(l.components) {
            *value = read_component(vbytes, voff + k * elem + c * csize, l.component, l.normalized).ok_or_else(bad)?;
        }
    }
    Ok(())
}

/// Read an index accessor, checking every index against `vertex_count`.
fn read_indices(ctx: &Ctx<'_>, root: &json::Root, buffers: &Buffers<'_>, ai: usize, vertex_count: usize, position_accessor: usize) -> Result<Vec<u32>> {
    let who = format!("accessors[{ai}] (indices)");
    let l = layout(ctx, root, buffers, ai, "indices", &[Type::Scalar])?;
    if !matches!(l.component, ComponentType::U8 | ComponentType::U16 | ComponentType::U32) {
        return Err(ctx.err(format!("{who}: componentType must be unsigned byte, short or int")));
    }
    let vals: Vec<[f64; 1]> = read_floats::<1>(ctx, root, buffers, ai, "indices", Type::Scalar)?;
    let mut out = Vec::with_capacity(vals.len());
    for (k, [v]) in vals.into_iter().enumerate() {
        // values are exact integers below 2^32
        if v >= vertex_count as f64 {
            return Err(ctx.err(format!("{who}: index {v} at element {k} out of range (accessors[{position_accessor}] has {vertex_count} vertices)")));
        }
        out.push(v as u32);
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// Mesh assembly

/// Accessors this reader uses from a primitive (none for points and lines).
fn accessors_read(prim: &json::mesh::Primitive) -> Vec<usize> {
    if !matches!(prim.mode, Checked::Valid(Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)) {
        return Vec::new();
    }
    let mut out: Vec<usize> = [Semantic::Positions, Semantic::Normals, Semantic::TexCoords(0)]
        .into_iter()
        .filter_map(|s| prim.attributes.get(&Checked::Valid(s)).map(|i| i.value()))
        .collect();
    out.extend(prim.indices.as_ref().map(|i| i.value()));
    out
}

struct Assembly {
    mesh: Mesh,
    normals: Vec<[f64; 3]>,
    uvs: Vec<[f64; 2]>,
    all_normals: bool,
    all_uvs: bool,
    skipped: usize,
}

fn build_mesh(ctx: &Ctx<'_>, root: &json::Root, instances: &[Instance], buffers: &Buffers<'_>) -> Result<Mesh> {
    let mut a = Assembly { mesh: Mesh::default(), normals: Vec::new(), uvs: Vec::new(), all_normals: true, all_uvs: true, skipped: 0 };
    for inst in instances {
        let Some(mesh) = root.meshes.get(inst.mesh) else {
            continue;
        };
        let node_name = root.nodes.get(inst.node).and_then(|n| n.name.clone()).unwrap_or_else(|| format!("node {}", inst.node));
        let mesh_name = mesh.name.clone().unwrap_or_else(|| format!("mesh {}", inst.mesh));
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            let name = if mesh.primitives.len() > 1 { format!("{node_name}/{mesh_name}/{pi}") } else { format!("{node_name}/{mesh_name}") };
            add_primitive(ctx, root, buffers, inst, pi, prim, name, &mut a)?;
        }
    }
    let mut mesh = a.mesh;
    if mesh.triangles.is_empty() {
        return Err(ctx.err(format!("no triangles in the scene ({} instanced meshes, {} point/line primitives skipped)", instances.len(), a.skipped)));
    }
    mesh.normals = a.all_normals.then_some(a.normals);
    mesh.uvs = a.all_uvs.then_some(a.uvs);
    Ok(mesh)
}

#[allow(clippy::too_many_arguments)]
fn add_primitive(
    ctx: &Ctx<'_>,
    root: &json::Root,
    buffers: &Buffers<'_>,
    inst: &Instance,
    pi: usize,
    prim: &json::mesh::Primitive,
    name: String,
    a: &mut Assembly,
) -> Result<()> {
    let at = format!("meshes[{}].primitives[{pi}]", inst.mesh);
    let mode = match prim.mode {
        Checked::Valid(m) => m,
        Checked::Invalid => return Err(ctx.err(format!("{at}.mode: invalid primitive mode"))),
    };
    if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
        a.skipped += 1;
        return Ok(());
    }
    let Some(pos_ai) = prim.attributes.get(&Checked::Valid(Semantic::Positions)).map(|i| i.value()) else {
        a.skipped += 1;
        return Ok(());
    };
    let pos_acc = root.accessors.get(pos_ai).ok_or_else(|| ctx.err(format!("{at}.attributes.POSITION: accessors[{pos_ai}] does not exist")))?;
    let vcount = pos_acc.count.0;
    let base = a.mesh.positions.len();
    ctx.limits.check_vertices(ctx.path, &format!("accessors[{pos_ai}] (POSITION)"), base as u64 + vcount)?;
    if base as u64 + vcount > u64::from(u32::MAX) {
        return Err(ctx.err(format!("accessors[{pos_ai}] (POSITION): too many vertices for 32-bit indices")));
    }
    // Index count and triangle count, checked before reading anything.
    let (index_count, idx_ai) = match &prim.indices {
        Some(i) => {
            let ia = root
                .accessors
                .get(i.value())
                .ok_or_else(|| ctx.err(format!("{at}.indices: accessors[{}] does not exist ({} accessors)", i.value(), root.accessors.len())))?;
            (ia.count.0, Some(i.value()))
        }
        None => (vcount, None),
    };
    let tri_count = match mode {
        Mode::Triangles => index_count / 3,
        _ => index_count.saturating_sub(2),
    };
    ctx.limits.check_triangles(ctx.path, &format!("accessors[{}]", idx_ai.unwrap_or(pos_ai)), a.mesh.triangles.len() as u64 + tri_count)?;

    let positions = read_floats::<3>(ctx, root, buffers, pos_ai, "POSITION", Type::Vec3)?;
    if let Some((k, _)) = positions.iter().enumerate().find(|(_, p)| p.iter().any(|v| !v.is_finite())) {
        return Err(ctx.err(format!("accessors[{pos_ai}] (POSITION): non-finite value (NaN or infinity) at element {k}")));
    }
    let vcount = positions.len();
    let attr = |sem: Semantic| prim.attributes.get(&Checked::Valid(sem)).map(|i| i.value());
    let normals = match attr(Semantic::Normals) {
        Some(ni) => {
            let n = read_floats::<3>(ctx, root, buffers, ni, "NORMAL", Type::Vec3)?;
            if n.len() != vcount {
                return Err(ctx.err(format!("accessors[{ni}] (NORMAL): count {} differs from the POSITION count {vcount}", n.len())));
            }
            Some(n)
        }
        None => None,
    };
    let uvs = match attr(Semantic::TexCoords(0)) {
        Some(ti) => {
            let t = read_floats::<2>(ctx, root, buffers, ti, "TEXCOORD_0", Type::Vec2)?;
            if t.len() != vcount {
                return Err(ctx.err(format!("accessors[{ti}] (TEXCOORD_0): count {} differs from the POSITION count {vcount}", t.len())));
            }
            Some(t)
        }
        None => None,
    };
    let indices = match idx_ai {
        Some(ia) => Some(read_indices(ctx, root, buffers, ia, vcount, pos_ai)?),
        None => None,
    };
    let index = |k: usize| -> u32 {
        match &indices {
            Some(ix) => ix[k],
            None => k as u32,
        }
    };
    let n = indices.as_ref().map_or(vcount, Vec::len);

    // Transform.
    let m = &inst.world;
    let lin = [[m[0], m[4], m[8]], [m[1], m[5], m[9]], [m[2], m[6], m[10]]];
    let det = lin[0][0] * (lin[1][1] * lin[2][2] - lin[1][2] * lin[2][1]) - lin[0][1] * (lin[1][0] * lin[2][2] - lin[1][2] * lin[2][0])
        + lin[0][2] * (lin[1][0] * lin[2][1] - lin[1][1] * lin[2][0]);
    for (k, p) in positions.iter().enumerate() {
        let q = [
            m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12],
            m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13],
            m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14],
        ];
        if q.iter().any(|v| !v.is_finite()) {
            return Err(ctx.err(format!("accessors[{pos_ai}] (POSITION): element {k} is not finite after the transform of nodes[{}]", inst.node)));
        }
        a.mesh.positions.push(q);
    }
    match normals {
        Some(ns) if a.all_normals => {
            // cofactor matrix = det · inverse-transpose; the sign of det is restored below
            let c = |r: usize, col: usize| {
                let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
                let (c1, c2) = ((col + 1) % 3, (col + 2) % 3);
                lin[r1][c1] * lin[r2][c2] - lin[r1][c2] * lin[r2][c1]
            };
            let cof = [[c(0, 0), c(0, 1), c(0, 2)], [c(1, 0), c(1, 1), c(1, 2)], [c(2, 0), c(2, 1), c(2, 2)]];
            let sign = if det < 0.0 { -1.0 } else { 1.0 };
            for nrm in ns {
                let t = [0, 1, 2].map(|r| sign * (cof[r][0] * nrm[0] + cof[r][1] * nrm[1] + cof[r][2] * nrm[2]));
                let len = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
                if len > 0.0 && len.is_finite() {
                    a.normals.push([t[0] / len, t[1] / len, t[2] / len]);
                } else {
                    a.all_normals = false;
                    break;
                }
            }
        }
        _ => a.all_normals = false,
    }
    match uvs {
        Some(t) if a.all_uvs => a.uvs.extend(t),
        _ => a.all_uvs = false,
    }

    let part = a.mesh.part_names.len() as u32;
    a.mesh.part_names.push(name);
    let flip = det < 0.0;
    let b = base as u32;
    let mut push = |t: [u32; 3], drop_repeats: bool| {
        if drop_repeats && (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
            return;
        }
        let t = if flip { [t[0], t[2], t[1]] } else { t };
        a.mesh.triangles.push([t[0] + b, t[1] + b, t[2] + b]);
        a.mesh.part_of_triangle.push(part);
    };
    match mode {
        Mode::Triangles => {
            for k in 0..n / 3 {
                push([index(3 * k), index(3 * k + 1), index(3 * k + 2)], false);
            }
        }
        Mode::TriangleStrip => {
            for k in 0..n.saturating_sub(2) {
                let t = if k % 2 == 0 { [index(k), index(k + 1), index(k + 2)] } else { [index(k + 1), index(k), index(k + 2)] };
                push(t, true);
            }
        }
        _ => {
            for k in 1..n.saturating_sub(1) {
                push([index(k), index(k + 1), index(0)], true);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    type TestResult = std::result::Result<(), Box<dyn std::error::Error>>;

    #[test]
    fn base64_round_trip() -> TestResult {
        assert_eq!(base64_decode("aGVsbG8=").map_err(|p| format!("at {p}"))?, b"hello");
        assert_eq!(base64_decode("aGVsbG8").map_err(|p| format!("at {p}"))?, b"hello");
        assert_eq!(base64_decode("AAECAw==").map_err(|p| format!("at {p}"))?, vec![0, 1, 2, 3]);
        assert_eq!(base64_decode("").map_err(|p| format!("at {p}"))?, Vec::<u8>::new());
        assert!(base64_decode("a*bc").is_err());
        assert!(base64_decode("abcde").is_err());
        assert!(base64_decode("ab=c").is_err());
        Ok(())
    }

    #[test]
    fn schemes() {
        assert_eq!(uri_scheme("file:///etc/passwd"), Some("file"));
        assert_eq!(uri_scheme("C:/x.bin"), Some("C"));
        assert_eq!(uri_scheme("data/cone.bin"), None);
        assert_eq!(uri_scheme("a/b:c.bin"), None);
    }

    #[test]
    fn trs_matrix() -> TestResult {
        let node: json::Node = serde_json::from_str(r#"{"translation":[1,2,3],"rotation":[0,0,0.7071067811865476,0.7071067811865476],"scale":[2,2,2]}"#)?;
        let m = node_matrix(&node).ok_or("matrix")?;
        // x axis -> 2·y, then translated
        let p = [m[0] + m[12], m[1] + m[13], m[2] + m[14]];
        assert!((p[0] - 1.0).abs() < 1e-6 && (p[1] - 4.0).abs() < 1e-6 && (p[2] - 3.0).abs() < 1e-6, "{p:?}");
        Ok(())
    }

    #[test]
    fn strip_and_fan() -> TestResult {
        // 4 vertices of a unit square, non-indexed, as strip (zig-zag order) and as fan (loop order)
        let strip = [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.], [1., 1., 0.]];
        let fan = [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
        for (mode, square) in [(5, strip), (6, fan)] {
            let expect = 2;
            let pos: Vec<u8> = square.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
            let b64 = {
                const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
                let mut s = String::new();
                for ch in pos.chunks(3) {
                    let n = ch.iter().fold(0u32, |acc, &b| acc << 8 | u32::from(b)) << (8 * (3 - ch.len()));
                    for k in 0..=ch.len() {
                        s.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
                    }
                }
                s
            };
            let text = format!(
                r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
                "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"mode":{mode}}}]}}],
                "accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],
                "bufferViews":[{{"buffer":0,"byteLength":48}}],
                "buffers":[{{"byteLength":48,"uri":"data:application/octet-stream;base64,{b64}"}}]}}"#
            );
            let m = read_gltf_slice(text.as_bytes(), Path::new("s.gltf"), None, &ImportLimits::default())?;
            assert_eq!(m.triangles.len(), expect, "mode {mode}");
            // both triangles wound counter-clockwise seen from +z
            for t in &m.triangles {
                let [a, b, c] = t.map(|i| m.positions[i as usize]);
                let z = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
                assert!(z > 0.0, "mode {mode}: {t:?}");
            }
        }
        Ok(())
    }

    fn b64(data: &[u8]) -> String {
        const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut s = String::new();
        for ch in data.chunks(3) {
            let n = ch.iter().fold(0u32, |acc, &b| acc << 8 | u32::from(b)) << (8 * (3 - ch.len()));
            for k in 0..=ch.len() {
                s.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            }
        }
        s
    }

    #[test]
    fn sparse_accessor_without_buffer_view() -> TestResult {
        // three zero vertices; sparse sets vertex 1 to (1,0,0) and vertex 2 to (0,1,0)
        let mut bin: Vec<u8> = Vec::new();
        for i in [1u16, 2] {
            bin.extend(i.to_le_bytes());
        }
        for v in [1f32, 0., 0., 0., 1., 0.] {
            bin.extend(v.to_le_bytes());
        }
        let text = format!(
            r#"{{"asset":{{"version":"2.0"}},"nodes":[{{"mesh":0}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "accessors":[{{"componentType":5126,"count":3,"type":"VEC3",
              "sparse":{{"count":2,"indices":{{"bufferView":0,"componentType":5123}},"values":{{"bufferView":1}}}}}}],
            "bufferViews":[{{"buffer":0,"byteLength":4}},{{"buffer":0,"byteOffset":4,"byteLength":24}}],
            "buffers":[{{"byteLength":28,"uri":"data:application/octet-stream;base64,{}"}}]}}"#,
            b64(&bin)
        );
        let m = read_gltf_slice(text.as_bytes(), Path::new("sparse.gltf"), None, &ImportLimits::default())?;
        assert_eq!(m.positions, vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        // a sparse index past the count is an error naming the accessor
        let bad = text.replacen("\"count\":3", "\"count\":2", 1);
        let e = match read_gltf_slice(bad.as_bytes(), Path::new("sparse.gltf"), None, &ImportLimits::default()) {
            Ok(_) => String::new(),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("accessors[0]") && e.contains("sparse index 2 at element 1"), "{e}");
        Ok(())
    }

    #[test]
    fn odd_uris_do_not_panic() {
        let ctx = Ctx { path: Path::new("u.gltf"), limits: &ImportLimits::default() };
        for uri in ["dat\u{e9}x", "data\u{e9}", "data:;base6\u{e9},AA", "data:\u{e9}\u{e9}\u{e9}\u{e9};base64,AA", "data:", "%", "%zz", "a%00b", "\u{e9}:x"] {
            let _ = is_data_uri(uri);
            if is_data_uri(uri) {
                let _ = decode_data_uri(&ctx, 0, uri);
            }
            let _ = uri_scheme(uri);
            let r = resolve_uri(&ctx, 0, uri, Some(Path::new(".")));
            if uri.contains('%') {
                assert!(r.is_err(), "{uri}");
            }
        }
    }
}
