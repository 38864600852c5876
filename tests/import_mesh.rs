use std::path::Path;
use torse::io::limits::ImportLimits;
#[test]
fn probe() {
    let l = ImportLimits::default();
    for f in ["trimesh/tube.obj","trimesh/capsule.obj","trimesh/ico4.obj","compas/hypar.obj","crane-crumpled-developable/CrumpledDevelopable.obj","odedstein-meshes/cube_no_bottom.obj"] {
        let p = Path::new("fixtures/models").join(f);
        match torse::io::obj::read_obj(&p, &l) {
            Ok(m) => println!("{f}: v {} t {} n {} uv {} parts {:?} bbox {:?}", m.mesh.positions.len(), m.mesh.triangles.len(), m.mesh.normals.is_some(), m.mesh.uvs.is_some(), m.mesh.part_names, m.mesh.bbox()),
            Err(e) => println!("{f}: ERR {e}"),
        }
    }
    for f in ["trimesh/cube.glb","trimesh/monkey.glb","openmaterial/cone_gold.gltf","openmaterial/torus_gold.gltf","openmaterial/sphere_gold.gltf"] {
        let p = Path::new("fixtures/models").join(f);
        match torse::io::gltf::read_gltf(&p, &l) {
            Ok(m) => println!("{f}: v {} t {} n {} uv {} parts {:?} bbox {:?}", m.mesh.positions.len(), m.mesh.triangles.len(), m.mesh.normals.is_some(), m.mesh.uvs.is_some(), m.mesh.part_names, m.mesh.bbox()),
            Err(e) => println!("{f}: ERR {e}"),
        }
    }
}
