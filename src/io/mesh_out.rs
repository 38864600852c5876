//! Tessellation writers: Wavefront OBJ and binary glTF (GLB), with normals and
//! texture coordinates (the development, so a texture shows no stretch).
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use std::fmt::Write as _;
use std::path::Path;

fn check(mesh: &Mesh, path: &Path) -> Result<()> {
    let bad = |reason: String| Error::Output { path: path.to_path_buf(), reason };
    if mesh.positions.is_empty() || mesh.triangles.is_empty() {
        return Err(bad("no triangles to write".into()));
    }
    if mesh.positions.iter().flatten().any(|v| !v.is_finite()) {
        return Err(bad("non-finite vertex coordinate".into()));
    }
    let n = mesh.positions.len();
    if mesh.triangles.iter().flatten().any(|&i| i as usize >= n) {
        return Err(bad("triangle index out of range".into()));
    }
    if mesh.normals.as_ref().is_some_and(|v| v.len() != n) || mesh.uvs.as_ref().is_some_and(|v| v.len() != n) {
        return Err(bad("normals/uvs do not match the vertex count".into()));
    }
    Ok(())
}

/// Lines formatted per piece of OBJ text, and pieces formatted in parallel before
/// they are written (bounds the memory held at once to a few megabytes).
const OBJ_CHUNK: usize = 1 << 15;
const OBJ_BATCH: usize = 16;

/// One piece of the OBJ text: lines `range` of a section.
#[derive(Clone, Copy)]
enum ObjPiece {
    Positions(usize, usize),
    Uvs(usize, usize),
    Normals(usize, usize),
    Faces(usize, usize),
}

fn push_floats(buf: &mut Vec<u8>, tag: &[u8], vals: &[f64], fb: &mut zmij::Buffer) {
    buf.extend_from_slice(tag);
    for &v in vals {
        buf.push(b' ');
        // shortest round-trip digits ("NaN"/"inf" as the standard formatter writes them)
        buf.extend_from_slice(fb.format(v).as_bytes());
    }
    buf.push(b'\n');
}

fn part_of(mesh: &Mesh, i: usize) -> u32 {
    mesh.part_of_triangle.get(i).copied().unwrap_or(0)
}

/// Appends the text of one piece to `buf`; the pieces concatenated in order are
/// the whole file.
fn obj_piece(mesh: &Mesh, piece: ObjPiece, buf: &mut Vec<u8>) {
    let mut fb = zmij::Buffer::new();
    match piece {
        ObjPiece::Positions(a, b) => {
            buf.reserve((b - a) * 64);
            for p in &mesh.positions[a..b] {
                push_floats(buf, b"v", p, &mut fb);
            }
        }
        ObjPiece::Uvs(a, b) => {
            if let Some(uv) = &mesh.uvs {
                buf.reserve((b - a) * 48);
                for t in &uv[a..b] {
                    push_floats(buf, b"vt", t, &mut fb);
                }
            }
        }
        ObjPiece::Normals(a, b) => {
            if let Some(nn) = &mesh.normals {
                buf.reserve((b - a) * 64);
                for n in &nn[a..b] {
                    push_floats(buf, b"vn", n, &mut fb);
                }
            }
        }
        ObjPiece::Faces(a, b) => {
            buf.reserve((b - a) * 72);
            let mut ib = itoa::Buffer::new();
            // the part of the triangle before the piece: an `o` line starts where it changes
            let mut part = if a == 0 { u32::MAX } else { part_of(mesh, a - 1) };
            let (uv, nn) = (mesh.uvs.is_some(), mesh.normals.is_some());
            for (i, tri) in mesh.triangles[a..b].iter().enumerate() {
                let p = part_of(mesh, a + i);
                if p != part {
                    part = p;
                    let name = mesh.part_names.get(p as usize).cloned().unwrap_or_else(|| format!("part{p}"));
                    buf.extend_from_slice(b"o ");
                    buf.extend_from_slice(name.replace(char::is_whitespace, "_").as_bytes());
                    buf.push(b'\n');
                }
                buf.push(b'f');
                for &v in tri {
                    let v = ib.format(v as u64 + 1).as_bytes();
                    buf.push(b' ');
                    buf.extend_from_slice(v);
                    match (uv, nn) {
                        (true, true) => {
                            buf.push(b'/');
                            buf.extend_from_slice(v);
                            buf.push(b'/');
                            buf.extend_from_slice(v);
                        }
                        (true, false) => {
                            buf.push(b'/');
                            buf.extend_from_slice(v);
                        }
                        (false, true) => {
                            buf.extend_from_slice(b"//");
                            buf.extend_from_slice(v);
                        }
                        (false, false) => {}
                    }
                }
                buf.push(b'\n');
            }
        }
    }
}

/// Writes the OBJ text of a checked mesh to `w`: pieces formatted in parallel, in
/// batches, written in order; each batch is written while the next is formatted.
fn write_obj_text(mesh: &Mesh, w: &mut (dyn std::io::Write + Send)) -> std::io::Result<()> {
    use rayon::prelude::*;
    w.write_all(b"# written by torse\n")?;
    let split = |n: usize, make: fn(usize, usize) -> ObjPiece| (0..n.div_ceil(OBJ_CHUNK)).map(move |c| make(c * OBJ_CHUNK, ((c + 1) * OBJ_CHUNK).min(n)));
    let n = mesh.positions.len();
    let mut pieces: Vec<ObjPiece> = split(n, ObjPiece::Positions).collect();
    if mesh.uvs.is_some() {
        pieces.extend(split(n, ObjPiece::Uvs));
    }
    if mesh.normals.is_some() {
        pieces.extend(split(n, ObjPiece::Normals));
    }
    pieces.extend(split(mesh.triangles.len(), ObjPiece::Faces));
    // two sets of buffers, reused: one is written while the other is filled (fresh
    // allocations of this size would come as new pages from the kernel each time)
    let format = |bufs: &mut [Vec<u8>], batch: &[ObjPiece]| {
        bufs[..batch.len()].par_iter_mut().zip(batch.par_iter()).for_each(|(buf, &p)| {
            buf.clear();
            obj_piece(mesh, p, buf);
        });
    };
    let mut ready: Vec<Vec<u8>> = vec![Vec::new(); OBJ_BATCH];
    let mut next: Vec<Vec<u8>> = vec![Vec::new(); OBJ_BATCH];
    let mut batches = pieces.chunks(OBJ_BATCH);
    let Some(first) = batches.next() else { return Ok(()) };
    format(&mut ready, first);
    let mut filled = first.len();
    loop {
        let following = batches.next();
        let (written, ()) = rayon::join(
            || ready[..filled].iter().try_for_each(|t| w.write_all(t)),
            || {
                if let Some(b) = following {
                    format(&mut next, b);
                }
            },
        );
        written?;
        match following {
            Some(b) => {
                std::mem::swap(&mut ready, &mut next);
                filled = b.len();
            }
            None => return Ok(()),
        }
    }
}

/// The OBJ text of a mesh (`v`, `vt`, `vn`, `f v/vt/vn`), one `o` per part.
/// Coordinates are written with the shortest digits that read back to the same
/// `f64`.
///
/// # Errors
/// [`Error::Output`] for an empty or inconsistent mesh.
pub fn obj_string(mesh: &Mesh, path_for_errors: &Path) -> Result<String> {
    check(mesh, path_for_errors)?;
    let bad = |reason: String| Error::Output { path: path_for_errors.to_path_buf(), reason };
    let mut out = Vec::with_capacity(mesh.positions.len() * 64);
    write_obj_text(mesh, &mut out).map_err(|e| bad(e.to_string()))?;
    String::from_utf8(out).map_err(|e| bad(e.to_string()))
}

/// Writes the mesh as OBJ, atomically; the text is formatted in parallel pieces
/// and streamed into the temporary file, so it is never held whole in memory.
///
/// # Errors
/// [`Error::Output`].
pub fn write_obj(path: &Path, mesh: &Mesh) -> Result<()> {
    check(mesh, path)?;
    // the pieces are large: written straight to the file, without another copy
    crate::io::atomic::write_atomic_with(path, |w| write_obj_text(mesh, w))
}

/// The GLB bytes of a mesh: one node, one mesh, one primitive (positions, normals,
/// texture coordinates when present, u32 indices). glTF positions are f32; torse
/// writes the coordinates as given (glTF's unit is the metre by convention; the unit
/// of the model is stated in `asset.extras.unit`).
///
/// # Errors
/// [`Error::Output`] for an empty or inconsistent mesh.
pub fn glb_bytes(mesh: &Mesh, unit: &str, path_for_errors: &Path) -> Result<Vec<u8>> {
    let (head, bin) = glb_parts(mesh, unit, path_for_errors)?;
    let mut out = Vec::with_capacity(head.len() + bin.len());
    out.extend_from_slice(&head);
    out.extend_from_slice(&bin);
    Ok(out)
}

/// Little-endian `f32`s of `src` into `dst` (`4·N` bytes per item), in parallel.
fn put_f32<const N: usize>(dst: &mut [u8], src: &[[f64; N]]) {
    use rayon::prelude::*;
    const ITEMS: usize = 1 << 14;
    dst.par_chunks_mut(4 * N * ITEMS).zip(src.par_chunks(ITEMS)).for_each(|(d, s)| {
        for (o, v) in d.chunks_exact_mut(4).zip(s.iter().flatten()) {
            o.copy_from_slice(&(*v as f32).to_le_bytes());
        }
    });
}

/// The GLB file in two parts: everything up to the binary chunk's data (header,
/// JSON chunk, binary chunk header) and that data, so a writer need not join them.
fn glb_parts(mesh: &Mesh, unit: &str, path_for_errors: &Path) -> Result<(Vec<u8>, Vec<u8>)> {
    use rayon::prelude::*;
    check(mesh, path_for_errors)?;
    let n = mesh.positions.len();
    // layout of the binary chunk: positions, normals, texture coordinates, indices
    let mut sections: Vec<(usize, usize)> = Vec::new(); // (offset, length) in bytes
    let mut len = 0usize;
    for (present, comps) in [(true, 3), (mesh.normals.is_some(), 3), (mesh.uvs.is_some(), 2)] {
        if present {
            sections.push((len, n * comps * 4));
            len += n * comps * 4;
        }
    }
    let idx_offset = len;
    len += mesh.triangles.len() * 12;
    let padded = len.next_multiple_of(4);
    let mut bin = vec![0u8; padded];
    {
        let (attrs, rest) = bin.split_at_mut(idx_offset);
        let (pos, attrs) = attrs.split_at_mut(n * 12);
        put_f32(pos, &mesh.positions);
        let (nrm, tex) = attrs.split_at_mut(if mesh.normals.is_some() { n * 12 } else { 0 });
        if let Some(nn) = &mesh.normals {
            put_f32(nrm, nn);
        }
        if let Some(uv) = &mesh.uvs {
            put_f32(tex, uv);
        }
        const TRIS: usize = 1 << 14;
        rest[..mesh.triangles.len() * 12].par_chunks_mut(12 * TRIS).zip(mesh.triangles.par_chunks(TRIS)).for_each(|(d, s)| {
            for (o, v) in d.chunks_exact_mut(4).zip(s.iter().flatten()) {
                o.copy_from_slice(&v.to_le_bytes());
            }
        });
    }
    // position bounds (of the f32 values written)
    let mut lo = vec![f32::INFINITY; 3];
    let mut hi = vec![f32::NEG_INFINITY; 3];
    for p in &mesh.positions {
        for k in 0..3 {
            let v = p[k] as f32;
            lo[k] = lo[k].min(v);
            hi[k] = hi[k].max(v);
        }
    }
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut attrs = String::new();
    let names = [("POSITION", 3, "VEC3"), ("NORMAL", 3, "VEC3"), ("TEXCOORD_0", 2, "VEC2")];
    let present = [true, mesh.normals.is_some(), mesh.uvs.is_some()];
    let mut sec = sections.iter();
    for (k, &(name, comps, ty)) in names.iter().enumerate() {
        if !present[k] {
            continue;
        }
        let Some(&(offset, bytes)) = sec.next() else { break };
        let view = views.len();
        views.push(format!("{{\"buffer\":0,\"byteOffset\":{offset},\"byteLength\":{bytes},\"target\":34962}}"));
        let mut acc = format!("{{\"bufferView\":{view},\"componentType\":5126,\"count\":{},\"type\":\"{ty}\"", bytes / 4 / comps);
        if k == 0 {
            let _ = write!(acc, ",\"min\":{lo:?},\"max\":{hi:?}");
        }
        acc.push('}');
        accessors.push(acc);
        if !attrs.is_empty() {
            attrs.push(',');
        }
        let _ = write!(attrs, "\"{name}\":{}", accessors.len() - 1);
    }
    views.push(format!("{{\"buffer\":0,\"byteOffset\":{idx_offset},\"byteLength\":{},\"target\":34963}}", mesh.triangles.len() * 12));
    accessors.push(format!("{{\"bufferView\":{},\"componentType\":5125,\"count\":{},\"type\":\"SCALAR\"}}", views.len() - 1, mesh.triangles.len() * 3));
    let idx_acc = accessors.len() - 1;
    let mut json = format!(
        "{{\"asset\":{{\"version\":\"2.0\",\"generator\":\"torse\",\"extras\":{{\"unit\":\"{unit}\"}}}},\"scene\":0,\"scenes\":[{{\"nodes\":[0]}}],\"nodes\":[{{\"mesh\":0}}],\"meshes\":[{{\"primitives\":[{{\"attributes\":{{{attrs}}},\"indices\":{idx_acc},\"mode\":4}}]}}],\"buffers\":[{{\"byteLength\":{}}}],\"bufferViews\":[{}],\"accessors\":[{}]}}",
        bin.len(),
        views.join(","),
        accessors.join(",")
    );
    while !json.len().is_multiple_of(4) {
        json.push(' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut head = Vec::with_capacity(total - bin.len());
    head.extend_from_slice(b"glTF");
    head.extend_from_slice(&2u32.to_le_bytes());
    head.extend_from_slice(&(total as u32).to_le_bytes());
    head.extend_from_slice(&(json.len() as u32).to_le_bytes());
    head.extend_from_slice(b"JSON");
    head.extend_from_slice(json.as_bytes());
    head.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    head.extend_from_slice(b"BIN\0");
    Ok((head, bin))
}

/// Writes the mesh as GLB, atomically.
///
/// # Errors
/// [`Error::Output`].
pub fn write_glb(path: &Path, mesh: &Mesh, unit: &str) -> Result<()> {
    let (head, bin) = glb_parts(mesh, unit, path)?;
    crate::io::atomic::write_atomic_with(path, |w| {
        w.write_all(&head)?;
        w.write_all(&bin)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::limits::ImportLimits;

    fn quad() -> Mesh {
        Mesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.5], [0.0, 1.0, 0.5]],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            normals: Some(vec![[0.0, -0.447, 0.894]; 4]),
            uvs: Some(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.118], [0.0, 1.118]]),
            part_of_triangle: vec![0, 0],
            part_names: vec!["segment 0".into()],
        }
    }

    #[test]
    fn glb_and_obj_read_back_with_torse_readers() {
        let dir = tempfile::tempdir().unwrap();
        let m = quad();
        let g = dir.path().join("q.glb");
        write_glb(&g, &m, "mm").unwrap();
        let back = crate::io::gltf::read_gltf(&g, &ImportLimits::default()).unwrap();
        assert_eq!(back.mesh.triangles.len(), 2);
        assert_eq!(back.mesh.positions.len(), 4);
        let o = dir.path().join("q.obj");
        write_obj(&o, &m).unwrap();
        let back = crate::io::obj::read_obj(&o, &ImportLimits::default()).unwrap();
        assert_eq!(back.mesh.triangles.len(), 2);
        assert!(back.mesh.uvs.is_some());
        assert!(write_obj(&o, &Mesh::default()).is_err());
    }
}
