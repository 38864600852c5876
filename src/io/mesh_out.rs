//! Tessellation writers: Wavefront OBJ and binary glTF (GLB), with normals and
//! texture coordinates (the development, so a texture shows no stretch).
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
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

/// The OBJ text of a mesh (`v`, `vt`, `vn`, `f v/vt/vn`), one `o` per part.
///
/// # Errors
/// [`Error::Output`] for an empty or inconsistent mesh.
pub fn obj_string(mesh: &Mesh, path_for_errors: &Path) -> Result<String> {
    check(mesh, path_for_errors)?;
    let mut s = String::with_capacity(mesh.positions.len() * 64);
    s.push_str("# written by torse\n");
    for p in &mesh.positions {
        let _ = writeln!(s, "v {:?} {:?} {:?}", p[0], p[1], p[2]);
    }
    if let Some(uv) = &mesh.uvs {
        for t in uv {
            let _ = writeln!(s, "vt {:?} {:?}", t[0], t[1]);
        }
    }
    if let Some(nn) = &mesh.normals {
        for n in nn {
            let _ = writeln!(s, "vn {:?} {:?} {:?}", n[0], n[1], n[2]);
        }
    }
    let mut part = u32::MAX;
    for (i, tri) in mesh.triangles.iter().enumerate() {
        let p = mesh.part_of_triangle.get(i).copied().unwrap_or(0);
        if p != part {
            part = p;
            let name = mesh.part_names.get(p as usize).cloned().unwrap_or_else(|| format!("part{p}"));
            let _ = writeln!(s, "o {}", name.replace(char::is_whitespace, "_"));
        }
        s.push('f');
        for &v in tri {
            let v = v + 1;
            match (mesh.uvs.is_some(), mesh.normals.is_some()) {
                (true, true) => {
                    let _ = write!(s, " {v}/{v}/{v}");
                }
                (true, false) => {
                    let _ = write!(s, " {v}/{v}");
                }
                (false, true) => {
                    let _ = write!(s, " {v}//{v}");
                }
                (false, false) => {
                    let _ = write!(s, " {v}");
                }
            }
        }
        s.push('\n');
    }
    Ok(s)
}

/// Writes the mesh as OBJ, atomically.
///
/// # Errors
/// [`Error::Output`].
pub fn write_obj(path: &Path, mesh: &Mesh) -> Result<()> {
    write_atomic(path, obj_string(mesh, path)?.as_bytes())
}

/// The GLB bytes of a mesh: one node, one mesh, one primitive (positions, normals,
/// texture coordinates when present, u32 indices). glTF positions are f32; torse
/// writes the coordinates as given (glTF's unit is the metre by convention; the unit
/// of the model is stated in `asset.extras.unit`).
///
/// # Errors
/// [`Error::Output`] for an empty or inconsistent mesh.
pub fn glb_bytes(mesh: &Mesh, unit: &str, path_for_errors: &Path) -> Result<Vec<u8>> {
    check(mesh, path_for_errors)?;
    let n = mesh.positions.len();
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut push_f32 = |bin: &mut Vec<u8>, data: &[f32], comps: usize, ty: &str, with_bounds: bool| {
        let offset = bin.len();
        for v in data {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        let view = views.len();
        views.push(format!("{{\"buffer\":0,\"byteOffset\":{offset},\"byteLength\":{},\"target\":34962}}", data.len() * 4));
        let mut acc = format!("{{\"bufferView\":{view},\"componentType\":5126,\"count\":{},\"type\":\"{ty}\"", data.len() / comps);
        if with_bounds {
            let mut lo = vec![f32::INFINITY; comps];
            let mut hi = vec![f32::NEG_INFINITY; comps];
            for c in data.chunks(comps) {
                for k in 0..comps {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
            let _ = write!(acc, ",\"min\":{lo:?},\"max\":{hi:?}");
        }
        acc.push('}');
        accessors.push(acc);
        accessors.len() - 1
    };
    let pos: Vec<f32> = mesh.positions.iter().flat_map(|p| p.map(|v| v as f32)).collect();
    let pos_acc = push_f32(&mut bin, &pos, 3, "VEC3", true);
    let mut attrs = format!("\"POSITION\":{pos_acc}");
    if let Some(nn) = &mesh.normals {
        let d: Vec<f32> = nn.iter().flat_map(|p| p.map(|v| v as f32)).collect();
        let a = push_f32(&mut bin, &d, 3, "VEC3", false);
        let _ = write!(attrs, ",\"NORMAL\":{a}");
    }
    if let Some(uv) = &mesh.uvs {
        let d: Vec<f32> = uv.iter().flat_map(|p| p.map(|v| v as f32)).collect();
        let a = push_f32(&mut bin, &d, 2, "VEC2", false);
        let _ = write!(attrs, ",\"TEXCOORD_0\":{a}");
    }
    let offset = bin.len();
    for t in &mesh.triangles {
        for v in t {
            bin.extend_from_slice(&v.to_le_bytes());
        }
    }
    views.push(format!("{{\"buffer\":0,\"byteOffset\":{offset},\"byteLength\":{},\"target\":34963}}", mesh.triangles.len() * 12));
    accessors.push(format!("{{\"bufferView\":{},\"componentType\":5125,\"count\":{},\"type\":\"SCALAR\"}}", views.len() - 1, mesh.triangles.len() * 3));
    let idx_acc = accessors.len() - 1;
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let _ = n;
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
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json.as_bytes());
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    Ok(out)
}

/// Writes the mesh as GLB, atomically.
///
/// # Errors
/// [`Error::Output`].
pub fn write_glb(path: &Path, mesh: &Mesh, unit: &str) -> Result<()> {
    write_atomic(path, &glb_bytes(mesh, unit, path)?)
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
