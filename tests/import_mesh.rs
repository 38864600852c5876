//! Mesh import (OBJ, glTF, GLB): real third-party models, hand-made cases and
//! hostile inputs. Fixture origins and licences: fixtures/README.md.
use std::path::{Path, PathBuf};
use torse::geom::{cross, dist, norm, sub};
use torse::io::gltf::{read_gltf, read_gltf_slice};
use torse::io::limits::ImportLimits;
use torse::io::obj::{read_obj, read_obj_from};
use torse::mesh::{ImportedMesh, LengthUnit, Mesh};

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(rel)
}

fn model(rel: &str) -> PathBuf {
    fixture(&format!("models/{rel}"))
}

fn limits() -> ImportLimits {
    ImportLimits::default()
}

fn obj(rel: &str) -> Mesh {
    let m = read_obj(&model(rel), &limits()).unwrap_or_else(|e| panic!("{rel}: {e}"));
    assert_eq!(m.unit, LengthUnit::Unitless);
    check_consistent(&m.mesh, rel);
    m.mesh
}

fn gltf(rel: &str) -> Mesh {
    let m = read_gltf(&model(rel), &limits()).unwrap_or_else(|e| panic!("{rel}: {e}"));
    assert_eq!(m.unit, LengthUnit::Metre);
    check_consistent(&m.mesh, rel);
    m.mesh
}

/// Invariants every imported mesh must satisfy.
fn check_consistent(m: &Mesh, what: &str) {
    let n = m.positions.len();
    assert!(!m.triangles.is_empty(), "{what}: no triangles");
    for t in &m.triangles {
        assert!(t.iter().all(|&i| (i as usize) < n), "{what}: index out of range in {t:?}");
    }
    assert!(m.positions.iter().flatten().all(|v| v.is_finite()), "{what}: non-finite position");
    assert_eq!(m.part_of_triangle.len(), m.triangles.len(), "{what}");
    assert!(m.part_of_triangle.iter().all(|&p| (p as usize) < m.part_names.len()), "{what}");
    if let Some(ns) = &m.normals {
        assert_eq!(ns.len(), n, "{what}: normals");
        for v in ns {
            let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-6, "{what}: normal not unit: {v:?}");
        }
    }
    if let Some(uv) = &m.uvs {
        assert_eq!(uv.len(), n, "{what}: uvs");
    }
}

fn tri_area(m: &Mesh, t: [u32; 3]) -> f64 {
    let [a, b, c] = t.map(|i| m.positions[i as usize]);
    0.5 * norm(cross(sub(b, a), sub(c, a)))
}
fn area(m: &Mesh) -> f64 {
    m.triangles.iter().map(|&t| tri_area(m, t)).sum()
}
/// Number of (undirected) edges used by exactly `k` triangles, keyed by vertex index.
fn edges_with_use(m: &Mesh, k: usize) -> usize {
    let mut count = std::collections::HashMap::new();
    for t in &m.triangles {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_insert(0usize) += 1;
        }
    }
    count.values().filter(|&&c| c == k).count()
}
fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b}");
}
fn assert_bbox(m: &Mesh, lo: [f64; 3], hi: [f64; 3], tol: f64, what: &str) {
    let (l, h) = m.bbox().unwrap_or_else(|| panic!("{what}: empty"));
    for k in 0..3 {
        assert_close(l[k], lo[k], tol, &format!("{what} min[{k}]"));
        assert_close(h[k], hi[k], tol, &format!("{what} max[{k}]"));
    }
}

// ---------------------------------------------------------------------------
// Real models

#[test]
fn trimesh_tube_with_missing_mtl() {
    let text = std::fs::read_to_string(model("trimesh/tube.obj")).unwrap();
    assert!(text.contains("mtllib fat_pipe.mtl"));
    assert!(!model("trimesh/fat_pipe.mtl").exists(), "the test needs the .mtl to be missing");
    let m = obj("trimesh/tube.obj");
    // 120 `f` lines, all triangles; 128 `v` lines (seam duplicates are kept, not welded)
    assert_eq!(m.triangles.len(), 120);
    assert_eq!(m.positions.len(), 128);
    // v/vt/vn indices are equal in every corner, so both attributes are kept
    assert!(m.normals.is_some() && m.uvs.is_some());
    assert_eq!(m.part_names, vec!["1"]); // `g 0` has no faces, `g 1` has them all
    let (lo, hi) = m.bbox().unwrap();
    assert_close(hi[1] - lo[1], 11.84375, 1e-9, "tube length");
}

#[test]
fn trimesh_capsule() {
    let m = obj("trimesh/capsule.obj");
    assert_eq!(m.positions.len(), 5252);
    assert_eq!(m.triangles.len(), 10200);
    assert_bbox(&m, [-1.0, -1.0, -1.5], [1.0, 1.0, 1.5], 1e-6, "capsule");
}

#[test]
fn trimesh_ico4() {
    let m = obj("trimesh/ico4.obj");
    // icosphere subdivided 4 times: 10·4⁴+2 vertices, 20·4⁴ faces
    assert_eq!(m.positions.len(), 642);
    assert_eq!(m.triangles.len(), 1280);
    // one `vn` per face: per-vertex normals are inconsistent, so they are dropped
    assert!(m.normals.is_none());
    assert_eq!(m.part_names, vec!["Icosphere_Icosphere.001"]);
    // a closed sphere of radius 1 around its bounding box centre
    let (lo, hi) = m.bbox().unwrap();
    let c = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    for p in &m.positions {
        assert_close(dist(*p, c), 1.0, 1e-3, "ico4 radius");
    }
    assert_eq!(edges_with_use(&m, 2), 1280 * 3 / 2);
}

#[test]
fn compas_hypar_quads_are_split() {
    let m = obj("compas/hypar.obj");
    // 9×9 vertex grid, 64 quads → 128 triangles
    assert_eq!(m.positions.len(), 81);
    assert_eq!(m.triangles.len(), 128);
    for p in &m.positions {
        let [x, y, z] = *p;
        assert_close(z, 3.0 - 0.6 * x - 0.6 * y + 0.24 * x * y, 1e-9, "hypar surface");
    }
    assert_bbox(&m, [0.0, 0.0, 0.0], [5.0, 5.0, 3.0], 1e-9, "hypar");
}

#[test]
fn crane_crumpled_developable_keeps_its_flattening() {
    let m = obj("crane-crumpled-developable/CrumpledDevelopable.obj");
    assert_eq!(m.positions.len(), 289);
    assert_eq!(m.triangles.len(), 512);
    let uv = m.uvs.as_ref().expect("one vt per vertex: uvs kept");
    // the stored texture coordinates are an isometric flattening
    for t in &m.triangles {
        for i in 0..3 {
            let (a, b) = (t[i] as usize, t[(i + 1) % 3] as usize);
            let d3 = dist(m.positions[a], m.positions[b]);
            let d2 = ((uv[a][0] - uv[b][0]).powi(2) + (uv[a][1] - uv[b][1]).powi(2)).sqrt();
            assert!((d2 / d3 - 1.0).abs() < 1e-4, "edge {a}-{b}: {d2} vs {d3}");
        }
    }
    // open 17×17 grid: 16 boundary edges on each side
    assert_eq!(edges_with_use(&m, 1), 64);
}

#[test]
fn odedstein_cube_no_bottom() {
    let m = obj("odedstein-meshes/cube_no_bottom.obj");
    assert_eq!(m.positions.len(), 25);
    assert_eq!(m.triangles.len(), 40);
    // 33 vt for 25 v: UV seams, so uvs are dropped rather than cutting the mesh
    assert!(m.uvs.is_none());
    // five 2×2 faces of the [-1,1]³ cube
    assert_close(area(&m), 20.0, 1e-9, "area");
    assert_bbox(&m, [-1.0; 3], [1.0; 3], 1e-9, "cube_no_bottom");
    // the missing bottom leaves one boundary loop of 8 edges
    assert_eq!(edges_with_use(&m, 1), 8);
}

#[test]
fn trimesh_cube_glb() {
    let m = gltf("trimesh/cube.glb");
    assert_eq!(m.positions.len(), 8);
    assert_eq!(m.triangles.len(), 12);
    assert_bbox(&m, [-1.0; 3], [1.0; 3], 1e-5, "cube");
    assert_close(area(&m), 24.0, 1e-4, "cube area");
    assert_eq!(edges_with_use(&m, 2), 18, "closed cube: every edge shared twice");
}

#[test]
fn trimesh_monkey_glb() {
    let m = gltf("trimesh/monkey.glb");
    // Suzanne: 500 faces (468 quads + 32 triangles) = 968 triangles
    assert_eq!(m.triangles.len(), 968);
    assert_eq!(m.positions.len(), 1966);
    assert!(m.normals.is_some() && m.uvs.is_some());
    assert_eq!(m.part_names.len(), 1);
}

#[test]
fn openmaterial_cone_external_buffer() {
    let m = gltf("openmaterial/cone_gold.gltf");
    // 32 side triangles + a 32-gon base fanned into 30
    assert_eq!(m.positions.len(), 65);
    assert_eq!(m.triangles.len(), 62);
    assert_eq!(m.part_names, vec!["Cone/Cone"]);
    // r = 1, h = 2 along y: apex at y = 1, base circle at y = -1
    assert_bbox(&m, [-1.0; 3], [1.0; 3], 1e-6, "cone");
    let apex: Vec<_> = m.positions.iter().filter(|p| p[1] > 0.999).collect();
    assert_eq!(apex.len(), 1);
    assert_close(apex[0][0].hypot(apex[0][2]), 0.0, 1e-6, "apex on axis");
    for p in m.positions.iter().filter(|p| p[1] < -0.999) {
        let r = p[0].hypot(p[2]);
        assert!(r < 1e-6 || (r - 1.0).abs() < 1e-6, "base vertex at radius {r}");
    }
}

#[test]
fn openmaterial_torus_external_buffer() {
    let m = gltf("openmaterial/torus_gold.gltf");
    assert_eq!(m.triangles.len(), 1152);
    assert_eq!(m.positions.len(), 637);
    // R = 1, r = 0.25 around y
    assert_bbox(&m, [-1.25, -0.25, -1.25], [1.25, 0.25, 1.25], 1e-5, "torus");
    for p in &m.positions {
        let tube = ((p[0].hypot(p[2]) - 1.0).powi(2) + p[1] * p[1]).sqrt();
        assert_close(tube, 0.25, 1e-4, "torus tube radius");
    }
}

#[test]
fn openmaterial_sphere_data_uri() {
    let m = gltf("openmaterial/sphere_gold.gltf");
    assert_eq!(m.triangles.len(), 960);
    assert_eq!(m.positions.len(), 559);
    for p in &m.positions {
        assert_close(norm(*p), 1.0, 1e-5, "sphere radius");
    }
}

// ---------------------------------------------------------------------------
// Hand-made cases

/// L-shaped hexagon starting next to its reflex corner, so that the fan from the
/// first corner covers area outside the polygon.
const L_SHAPE: [[f64; 2]; 6] = [[2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0], [0.0, 0.0], [2.0, 0.0]];

#[test]
fn non_convex_polygon_is_ear_clipped() {
    // in the xy plane, and moved isometrically into a tilted plane
    let placements: [fn([f64; 2]) -> [f64; 3]; 2] = [|[x, y]| [x, y, 0.0], |[x, y]| [0.6 * x - 0.48 * y + 0.1, 0.8 * x + 0.36 * y, 0.8 * y + 3.0]];
    for place in placements {
        let pts: Vec<[f64; 3]> = L_SHAPE.iter().map(|&p| place(p)).collect();
        let mut text = String::from("o L\n");
        for p in &pts {
            text.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
        }
        text.push_str("f 1 2 3 4 5 6\n");
        let m = read_obj_from(text.as_bytes(), Path::new("l_shape.obj"), &limits()).unwrap();
        assert_eq!(m.triangles.len(), 4);
        assert_close(area(&m), 3.0, 1e-9, "L area");
        // the fan would not do: it covers the notch and double-counts
        let fan: f64 = (1..5).map(|k| 0.5 * norm(cross(sub(pts[k], pts[0]), sub(pts[k + 1], pts[0])))).sum();
        assert!((fan - 3.0).abs() > 0.5, "fixture must defeat a fan ({fan})");
        // every triangle keeps the polygon's orientation
        let n = cross(sub(pts[5], pts[4]), sub(pts[3], pts[4]));
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let tn = cross(sub(b, a), sub(c, a));
            assert!(tn.iter().zip(&n).map(|(x, y)| x * y).sum::<f64>() > 0.0);
        }
    }
}

#[test]
fn large_polygons_are_fast_and_exact() {
    // convex 100000-gon (fanned) and a non-convex comb with 4000 corners
    let n = 100_000;
    let mut text = String::new();
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        text.push_str(&format!("v {} {} 0\n", a.cos(), a.sin()));
    }
    text.push('f');
    for k in 1..=n {
        text.push_str(&format!(" {k}"));
    }
    text.push('\n');
    let m = read_obj_from(text.as_bytes(), Path::new("disk.obj"), &limits()).unwrap();
    assert_eq!(m.triangles.len(), n - 2);
    let exact = 0.5 * n as f64 * (std::f64::consts::TAU / n as f64).sin();
    assert_close(area(&m), exact, 1e-9, "disk area");

    // comb: teeth of width 1 and height 10 on a base of height 1
    let teeth = 1000;
    let mut pts: Vec<[f64; 2]> = vec![[0.0, 0.0], [(2 * teeth) as f64, 0.0]];
    for t in (0..teeth).rev() {
        let x = (2 * t) as f64;
        pts.extend([[x + 2.0, 1.0], [x + 1.0, 1.0], [x + 1.0, 11.0], [x, 11.0]]);
    }
    pts.pop(); // (0, 11) is followed by the closing edge down to (0, 0)
    pts.push([0.0, 11.0]);
    let mut text = String::new();
    for p in &pts {
        text.push_str(&format!("v {} {} 0\n", p[0], p[1]));
    }
    text.push('f');
    for k in 1..=pts.len() {
        text.push_str(&format!(" {k}"));
    }
    text.push('\n');
    let exact: f64 = 0.5
        * (0..pts.len())
            .map(|k| {
                let (p, q) = (pts[k], pts[(k + 1) % pts.len()]);
                p[0] * q[1] - p[1] * q[0]
            })
            .sum::<f64>();
    assert_close(exact, (2 * teeth) as f64 + 10.0 * teeth as f64, 1e-9, "comb area");
    let m = read_obj_from(text.as_bytes(), Path::new("comb.obj"), &limits()).unwrap();
    assert_eq!(m.triangles.len(), pts.len() - 2);
    assert_close(area(&m), exact, 1e-6, "comb triangulated area");
}

#[test]
fn lines_and_points_are_not_triangles() {
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 5 5\nl 1 2 3 4 1\nl 1 5\np 5\nf 1 2 3 4\n";
    let m = read_obj_from(text.as_bytes(), Path::new("lines.obj"), &limits()).unwrap();
    assert_eq!(m.triangles.len(), 2);
    assert_eq!(m.positions.len(), 4, "vertex 5 is only used by a line and a point");
    for t in &m.triangles {
        assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "degenerate triangle {t:?}");
    }
    assert_close(area(&m), 1.0, 1e-12, "square area");
}

#[test]
fn groups_and_objects_become_parts() {
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\no first\nf 2 4 3\ng second part\nf 1 2 4\nf 1 4 3\no first\nf 3 2 1\n";
    let m = read_obj_from(text.as_bytes(), Path::new("parts.obj"), &limits()).unwrap();
    assert_eq!(m.part_names, vec!["default", "first", "second part"]);
    assert_eq!(m.part_of_triangle, vec![0, 1, 2, 2, 1]);
}

/// A tiny glTF document: one triangle in a buffer at `uri`, placed by `nodes`.
fn triangle_gltf(uri: &str, nodes: &str, scene_nodes: &str) -> String {
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": {scene_nodes}}}],
  "nodes": {nodes},
  "meshes": [{{"name": "tri", "primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1}}, "indices": 2}}]}}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}},
    {{"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 3, "type": "VEC3"}},
    {{"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}}
  ],
  "bufferViews": [
    {{"buffer": 0, "byteLength": 72, "byteStride": 24}},
    {{"buffer": 0, "byteOffset": 72, "byteLength": 6}}
  ],
  "buffers": [{{"byteLength": 78, "uri": "{uri}"}}]
}}"#
    )
}

/// Interleaved position + normal for the triangle (0,0,0), (1,0,0), (0,1,0), then u16 indices.
fn triangle_bin() -> Vec<u8> {
    let mut b = Vec::new();
    for p in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]] {
        for v in p.into_iter().chain([0., 0., 1.]) {
            b.extend(v.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2] {
        b.extend(i.to_le_bytes());
    }
    b
}

#[test]
fn gltf_external_bin_and_node_transforms() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("data")).unwrap();
    std::fs::write(dir.path().join("data").join("my tri.bin"), triangle_bin()).unwrap();
    // parent: translate (10, 0, 0); child: scale (2, 3, 4) and translate (0, 0, 1)
    let nodes = r#"[{"name": "parent", "translation": [10, 0, 0], "children": [1]},
                    {"name": "child", "mesh": 0, "scale": [2, 3, 4], "translation": [0, 0, 1]}]"#;
    let path = dir.path().join("moved.gltf");
    std::fs::write(&path, triangle_gltf("data/my%20tri.bin", nodes, "[0]")).unwrap();
    let m = read_gltf(&path, &limits()).unwrap_or_else(|e| panic!("{e}"));
    check_consistent(&m.mesh, "moved.gltf");
    assert_eq!(m.mesh.part_names, vec!["child/tri"]);
    assert_bbox(&m.mesh, [10.0, 0.0, 1.0], [12.0, 3.0, 1.0], 1e-12, "transformed triangle");
    assert_eq!(m.mesh.normals.as_deref(), Some(&[[0.0, 0.0, 1.0]; 3][..]));

    // a matrix with a 90° turn about z and a mirror in x: winding is flipped so
    // the face normal still agrees with the (inverse-transpose mapped) normals
    let nodes = r#"[{"mesh": 0, "matrix": [0,1,0,0, 1,0,0,0, 0,0,1,0, 5,6,7,1]}]"#;
    std::fs::write(&path, triangle_gltf("data/my%20tri.bin", nodes, "[0]")).unwrap();
    let m = read_gltf(&path, &limits()).unwrap().mesh;
    assert_bbox(&m, [5.0, 6.0, 7.0], [6.0, 7.0, 7.0], 1e-12, "mirrored triangle");
    let t = m.triangles[0];
    let [a, b, c] = t.map(|i| m.positions[i as usize]);
    let face = cross(sub(b, a), sub(c, a));
    let n = m.normals.as_ref().unwrap()[0];
    assert!(face[0] * n[0] + face[1] * n[1] + face[2] * n[2] > 0.0, "{face:?} vs {n:?}");

    // the same mesh instanced by two sibling nodes gives two parts
    let nodes = r#"[{"children": [1, 2]}, {"mesh": 0}, {"mesh": 0, "translation": [0, 0, 5]}]"#;
    std::fs::write(&path, triangle_gltf("data/my%20tri.bin", nodes, "[0]")).unwrap();
    let m = read_gltf(&path, &limits()).unwrap().mesh;
    assert_eq!(m.triangles.len(), 2);
    assert_eq!(m.part_names, vec!["node 1/tri", "node 2/tri"]);
    assert_bbox(&m, [0.0; 3], [1.0, 1.0, 5.0], 1e-12, "two instances");
}

#[test]
fn gltf_without_scene_uses_root_nodes() {
    let nodes = r#"[{"mesh": 0, "translation": [1, 2, 3]}]"#;
    let data = triangle_bin();
    let uri = format!("data:application/gltf-buffer;base64,{}", base64(&data));
    let text = triangle_gltf(&uri, nodes, "[0]").replace("\"scene\": 0,", "").replace("\"scenes\": [{\"nodes\": [0]}],", "");
    assert!(!text.contains("scene"));
    let m = read_gltf_slice(text.as_bytes(), Path::new("noscene.gltf"), None, &limits()).unwrap();
    assert_bbox(&m, [1.0, 2.0, 3.0], [2.0, 3.0, 3.0], 1e-12, "root node");
}

#[test]
fn glb_written_here_reads_back() {
    let json = triangle_gltf("X", r#"[{"mesh": 0}]"#, "[0]").replace(", \"uri\": \"X\"", "");
    let glb = make_glb(json.as_bytes(), &triangle_bin());
    let m = read_gltf_slice(&glb, Path::new("tri.glb"), None, &limits()).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2]]);
}

fn make_glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |v: &mut Vec<u8>, b: u8| {
        while !v.len().is_multiple_of(4) {
            v.push(b);
        }
    };
    let mut j = json.to_vec();
    pad(&mut j, b' ');
    let mut b = bin.to_vec();
    pad(&mut b, 0);
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = Vec::new();
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&j);
    out.extend((b.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&b);
    out
}

fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for ch in data.chunks(3) {
        let n = ch.iter().fold(0u32, |acc, &b| acc << 8 | u32::from(b)) << (8 * (3 - ch.len()));
        for k in 0..4 {
            if k <= ch.len() {
                s.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

// ---------------------------------------------------------------------------
// Hostile inputs

fn message(r: torse::Result<ImportedMesh>) -> String {
    match r {
        Ok(m) => panic!("{}: expected an error, got {} triangles", m.path.display(), m.mesh.triangles.len()),
        Err(e) => e.to_string(),
    }
}

fn bad(name: &str, phrases: &[&str]) {
    bad_with(name, phrases, &limits());
}

fn bad_with(name: &str, phrases: &[&str], l: &ImportLimits) {
    let path = fixture(&format!("bad/{name}"));
    assert!(path.exists(), "missing fixture {name}");
    let r = if name.starts_with("obj_") { read_obj(&path, l) } else { read_gltf(&path, l) };
    let e = message(r);
    assert!(e.contains(name), "{name}: message does not name the file: {e}");
    for p in phrases {
        assert!(e.contains(p), "{name}: message lacks {p:?}: {e}");
    }
}

#[test]
fn bad_obj_files() {
    bad("obj_truncated.obj", &["line 5", "needs 3 numbers"]);
    bad("obj_nan.obj", &["line 3", "non-finite", "nan"]);
    bad("obj_inf.obj", &["line 3", "non-finite", "-inf"]);
    bad("obj_index_out_of_range.obj", &["line 5", "vertex index 9 out of range"]);
    bad("obj_index_zero.obj", &["line 4", "index 0"]);
    bad("obj_relative_out_of_range.obj", &["line 4", "relative vertex index -4"]);
    bad("obj_empty.obj", &["no faces"]);
    bad("obj_only_vertices.obj", &["no faces", "3 vertices", "1 line/point"]);
    bad("obj_face_two_vertices.obj", &["line 4", "face with 2 vertices"]);
    bad("obj_degenerate_polygon.obj", &["line 5", "degenerate polygon"]);
    bad("obj_bad_number.obj", &["line 2", "'1,5' is not a number"]);
    bad("obj_garbage.obj", &["line", "binary data"]);
    bad("obj_self_intersecting.obj", &["line 7", "5-sided face", "intersects itself"]);
}

#[test]
fn bad_glb_files() {
    bad("glb_truncated.glb", &["1230 bytes", "615", "truncated"]);
    bad("glb_bad_magic.glb", &["not a GLB file", "magic"]);
    bad("glb_bad_length.glb", &["length field", "5326"]);
    bad("glb_header_length_small.glb", &["length field says 4 bytes"]);
    bad("glb_chunk_too_long.glb", &["GLB chunk 0", "exceeds"]);
    bad("glb_tiny.glb", &["truncated GLB"]);
    bad("glb_version1.glb", &["unsupported GLB version 1"]);
    bad("glb_garbage.glb", &["not a GLB file"]);
}

#[test]
fn bad_gltf_files() {
    bad("gltf_invalid_json.gltf", &["invalid glTF JSON", "line 3"]);
    bad("gltf_not_json.gltf", &["invalid glTF JSON", "neither glTF JSON nor GLB"]);
    bad("gltf_huge_count.gltf", &["accessors[0] (POSITION)", "4000000000 vertices exceed the import limit"]);
    bad("gltf_view_past_end.gltf", &["accessors[0]", "bufferViews[0]", "past the end of buffers[0]"]);
    bad("gltf_index_out_of_range.gltf", &["accessors[1] (indices)", "index 7 at element 2 out of range"]);
    bad("gltf_uri_parent.gltf", &["buffers[0]", "\"../outside.bin\"", "escapes the model's folder"]);
    bad("gltf_uri_percent_parent.gltf", &["\"..%2Foutside.bin\"", "escapes the model's folder"]);
    bad("gltf_uri_absolute.gltf", &["\"/etc/passwd\"", "absolute path"]);
    bad("gltf_uri_percent_absolute.gltf", &["\"%2Fetc%2Fpasswd\"", "absolute path"]);
    bad("gltf_uri_file_scheme.gltf", &["\"file:///etc/passwd\"", "scheme \"file:\" not allowed"]);
    bad("gltf_uri_http.gltf", &["scheme \"https:\" not allowed"]);
    bad("gltf_uri_drive_letter.gltf", &["\"C:/Windows/win.ini\"", "drive letter"]);
    bad("gltf_uri_missing.gltf", &["buffers[0]", "\"does_not_exist.bin\"", "cannot open"]);
    bad("gltf_node_cycle.gltf", &["nodes[0].children[0]", "node 0 is its own ancestor"]);
    bad("gltf_node_cycle_long.gltf", &["nodes[2].children[0]", "node 0 is its own ancestor"]);
    bad("gltf_two_parents.gltf", &["node 2 is reached twice"]);
    bad("gltf_nan_position.gltf", &["accessors[0] (POSITION)", "non-finite", "element 1"]);
    bad("gltf_points_only.gltf", &["no triangles", "1 point/line primitives skipped"]);
    bad("gltf_buffer_short.gltf", &["buffers[0]", "byteLength is 100", "only 36 bytes"]);
    bad("gltf_bad_base64.gltf", &["buffers[0]", "invalid base64", "character 4"]);
    bad("gltf_missing_accessor.gltf", &["accessors[5] does not exist"]);
    bad("gltf_stride_too_small.gltf", &["accessors[0]", "byteStride 4"]);
}

#[test]
fn huge_accessor_count_is_checked_against_the_buffer() {
    // with the vertex limit out of the way, the count is compared with the real bytes
    let l = ImportLimits { max_vertices: usize::MAX, max_triangles: usize::MAX, ..ImportLimits::default() };
    bad_with("gltf_huge_count.gltf", &["accessors[0] (POSITION)", "4000000000 elements", "past the end"], &l);
}

#[test]
fn limits_are_enforced() {
    let l = ImportLimits { max_triangles: 10_000, ..ImportLimits::default() };
    let e = message(read_obj(&model("trimesh/capsule.obj"), &l));
    assert!(e.contains("capsule.obj") && e.contains("line") && e.contains("10001 triangles"), "{e}");
    let l = ImportLimits { max_vertices: 100, ..ImportLimits::default() };
    let e = message(read_gltf(&model("openmaterial/torus_gold.gltf"), &l));
    assert!(e.contains("torus_gold.gltf") && e.contains("accessors[0]") && e.contains("limit"), "{e}");
    let l = ImportLimits { max_file_bytes: 1000, ..ImportLimits::default() };
    let e = message(read_gltf(&model("openmaterial/cone_gold.gltf"), &l));
    assert!(e.contains("cone_gold.gltf") && e.contains("limit of 1000 bytes"), "{e}");
}

#[test]
fn total_buffer_bytes_are_limited() {
    // two buffers that both read the same 1000-byte file
    let dir = tempfile::tempdir().unwrap();
    let mut bin = triangle_bin();
    bin.resize(1000, 0);
    std::fs::write(dir.path().join("tri.bin"), &bin).unwrap();
    let text = triangle_gltf("tri.bin", r#"[{"mesh": 0}]"#, "[0]")
        .replace(r#"{"buffer": 0, "byteOffset": 72, "byteLength": 6}"#, r#"{"buffer": 1, "byteOffset": 72, "byteLength": 6}"#)
        .replace(
            r#""buffers": [{"byteLength": 78, "uri": "tri.bin"}]"#,
            r#""buffers": [{"byteLength": 78, "uri": "tri.bin"}, {"byteLength": 78, "uri": "tri.bin"}]"#,
        );
    assert!(text.contains("\"buffer\": 1"));
    let path = dir.path().join("two.gltf");
    std::fs::write(&path, &text).unwrap();
    assert!(read_gltf(&path, &limits()).is_ok());
    let l = ImportLimits { max_file_bytes: 1600, ..ImportLimits::default() };
    assert!(text.len() < 1600);
    let e = message(read_gltf(&path, &l));
    assert!(e.contains("two.gltf") && e.contains("buffers[1]") && e.contains("in total"), "{e}");
}

#[test]
fn deep_node_nesting_is_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let data = triangle_bin();
    let uri = format!("data:application/octet-stream;base64,{}", base64(&data));
    let chain = |levels: usize| {
        let mut nodes: Vec<String> = (0..levels - 1).map(|i| format!("{{\"children\": [{}]}}", i + 1)).collect();
        nodes.push(String::from("{\"mesh\": 0}"));
        format!("[{}]", nodes.join(","))
    };
    let path = dir.path().join("deep.gltf");
    std::fs::write(&path, triangle_gltf(&uri, &chain(10_000), "[0]")).unwrap();
    let e = message(read_gltf(&path, &limits()));
    assert!(e.contains("deep.gltf") && e.contains("nesting limit of 64"), "{e}");
    // within the limit it reads
    std::fs::write(&path, triangle_gltf(&uri, &chain(64), "[0]")).unwrap();
    assert_eq!(read_gltf(&path, &limits()).unwrap().mesh.triangles.len(), 1);
}

#[cfg(unix)]
#[test]
fn symlink_out_of_the_folder_is_refused() {
    let outer = tempfile::tempdir().unwrap();
    std::fs::write(outer.path().join("outside.bin"), triangle_bin()).unwrap();
    let inner = outer.path().join("model");
    std::fs::create_dir(&inner).unwrap();
    std::os::unix::fs::symlink(outer.path().join("outside.bin"), inner.join("link.bin")).unwrap();
    // a link that stays inside is fine
    std::fs::write(inner.join("real.bin"), triangle_bin()).unwrap();
    std::os::unix::fs::symlink(inner.join("real.bin"), inner.join("inside.bin")).unwrap();
    let path = inner.join("linked.gltf");
    std::fs::write(&path, triangle_gltf("link.bin", r#"[{"mesh": 0}]"#, "[0]")).unwrap();
    let e = message(read_gltf(&path, &limits()));
    assert!(e.contains("linked.gltf") && e.contains("\"link.bin\"") && e.contains("outside the model's folder"), "{e}");
    std::fs::write(&path, triangle_gltf("inside.bin", r#"[{"mesh": 0}]"#, "[0]")).unwrap();
    assert!(read_gltf(&path, &limits()).is_ok());
    // `..` that comes back inside is allowed
    std::fs::create_dir(inner.join("sub")).unwrap();
    std::fs::write(&path, triangle_gltf("sub/../real.bin", r#"[{"mesh": 0}]"#, "[0]")).unwrap();
    assert!(read_gltf(&path, &limits()).is_ok());
}

#[cfg(unix)]
#[test]
fn special_files_are_not_opened() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.bin");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
    assert!(made, "mkfifo (coreutils) could not make {fifo:?}");
    let path = dir.path().join("fifo.gltf");
    std::fs::write(&path, triangle_gltf("pipe.bin", r#"[{"mesh": 0}]"#, "[0]")).unwrap();
    let e = message(read_gltf(&path, &limits()));
    assert!(e.contains("fifo.gltf") && e.contains("not a regular file"), "{e}");
    let e = message(read_obj(&fifo, &limits()));
    assert!(e.contains("pipe.bin") && e.contains("not a regular file"), "{e}");
}

#[test]
fn compressed_geometry_is_refused_clearly() {
    let text = triangle_gltf("tri.bin", r#"[{"mesh": 0}]"#, "[0]").replacen(
        "\"asset\"",
        "\"extensionsRequired\": [\"KHR_materials_unlit\", \"KHR_draco_mesh_compression\"], \"asset\"",
        1,
    );
    let e = read_gltf_slice(text.as_bytes(), Path::new("draco.gltf"), None, &limits()).map(|m| m.triangles.len()).unwrap_err().to_string();
    assert!(e.contains("draco.gltf") && e.contains("extensionsRequired[1]") && e.contains("not supported"), "{e}");
}

#[test]
fn external_buffers_need_a_folder() {
    let text = triangle_gltf("tri.bin", r#"[{"mesh": 0}]"#, "[0]");
    let e = read_gltf_slice(text.as_bytes(), Path::new("mem.gltf"), None, &limits()).map(|m| m.triangles.len()).unwrap_err().to_string();
    assert!(e.contains("mem.gltf") && e.contains("\"tri.bin\""), "{e}");
}

/// Every reader on every bad fixture and every model: an `Err` or a mesh, never a panic.
#[test]
fn sweep_never_panics() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(fixture("bad"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let n = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            n.starts_with("obj_") || n.starts_with("gltf_") || n.starts_with("glb_")
        })
        .collect();
    files.sort();
    assert!(files.len() >= 40, "only {} bad fixtures", files.len());
    for dir in ["trimesh", "openmaterial", "compas", "odedstein-meshes", "crane-crumpled-developable"] {
        for e in std::fs::read_dir(model(dir)).unwrap().flatten() {
            if e.path().is_file() {
                files.push(e.path());
            }
        }
    }
    for f in &files {
        let name = f.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        let is_bad = f.parent().and_then(|p| p.file_name()).is_some_and(|d| d == "bad");
        let r = std::panic::catch_unwind(|| {
            let l = limits();
            (read_obj(f, &l).map(|_| ()), read_gltf(f, &l).map(|_| ()))
        });
        let (o, g) = r.unwrap_or_else(|_| panic!("a reader panicked on {}", f.display()));
        for e in [o.as_ref().err(), g.as_ref().err()].into_iter().flatten() {
            assert!(e.to_string().contains(&name), "{}: {e}", f.display());
        }
        if is_bad {
            let own = if name.starts_with("obj_") { &o } else { &g };
            assert!(own.is_err(), "{} was accepted", f.display());
        }
    }
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    fn cube_glb() -> Vec<u8> {
        std::fs::read(model("trimesh/cube.glb")).unwrap()
    }

    fn small_gltf() -> Vec<u8> {
        let uri = format!("data:application/octet-stream;base64,{}", base64(&triangle_bin()));
        triangle_gltf(&uri, r#"[{"mesh": 0, "children": [1]}, {"mesh": 0, "scale": [1, 2, 3]}]"#, "[0]").into_bytes()
    }

    const SMALL_OBJ: &str = "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nvt 0 0\nvt 1 1\nf 3/1 4/2 5/1 6/2 1/1 2/2\ng x\nf 1 2 3\nl 1 2\n";

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

        #[test]
        fn glb_mutations_do_not_panic(cut in 0usize..1300, flips in proptest::collection::vec((0usize..1300, any::<u8>()), 0..6)) {
            let mut b = cube_glb();
            for (at, v) in flips {
                let n = b.len();
                b[at % n] = v;
            }
            b.truncate(cut.min(b.len()));
            let _ = read_gltf_slice(&b, Path::new("fuzz.glb"), None, &limits());
        }

        #[test]
        fn gltf_mutations_do_not_panic(cut in 0usize..2000, flips in proptest::collection::vec((0usize..2000, 32u8..127), 0..6)) {
            let mut b = small_gltf();
            for (at, v) in flips {
                let n = b.len();
                b[at % n] = v;
            }
            b.truncate(cut.min(b.len()));
            let _ = read_gltf_slice(&b, Path::new("fuzz.gltf"), None, &limits());
        }

        #[test]
        fn obj_mutations_do_not_panic(cut in 0usize..200, flips in proptest::collection::vec((0usize..200, 32u8..127), 0..6)) {
            let mut b = SMALL_OBJ.as_bytes().to_vec();
            for (at, v) in flips {
                let n = b.len();
                b[at % n] = v;
            }
            b.truncate(cut.min(b.len()));
            if let Ok(m) = read_obj_from(&b[..], Path::new("fuzz.obj"), &limits()) {
                check_consistent(&m, "fuzz.obj");
            }
        }

        #[test]
        fn random_polygons_triangulate_to_their_area(n in 4usize..12, seed in any::<u64>()) {
            // a star-shaped polygon with random radii: simple, usually non-convex
            let mut s = seed;
            let mut rnd = || { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); (s >> 11) as f64 / (1u64 << 53) as f64 };
            let pts: Vec<[f64; 2]> = (0..n).map(|k| {
                let a = std::f64::consts::TAU * (k as f64 + 0.3 * rnd()) / n as f64;
                let r = 0.3 + rnd();
                [r * a.cos(), r * a.sin()]
            }).collect();
            let exact: f64 = 0.5 * (0..n).map(|k| { let (p, q) = (pts[k], pts[(k + 1) % n]); p[0] * q[1] - p[1] * q[0] }).sum::<f64>();
            let mut text = String::new();
            for p in &pts { text.push_str(&format!("v {} {} {}\n", p[0], p[1], 0.5 * p[0] - 0.25 * p[1])); }
            text.push('f');
            for k in 0..n { text.push_str(&format!(" {}", k + 1)); }
            text.push('\n');
            let m = read_obj_from(text.as_bytes(), Path::new("star.obj"), &limits()).unwrap();
            prop_assert_eq!(m.triangles.len(), n - 2);
            // area in 3D = planar area × |normal scale| of the plane z = 0.5x − 0.25y
            let factor = (1.0f64 + 0.25 + 0.0625).sqrt();
            prop_assert!((area(&m) - exact * factor).abs() < 1e-9 * factor.max(1.0), "{} vs {}", area(&m), exact * factor);
        }
    }
}
