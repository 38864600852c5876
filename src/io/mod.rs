//! Readers and writers. They depend on plain data ([`crate::mesh::Mesh`],
//! [`crate::patch::RuledPatch`], [`crate::pattern::FlatPattern`]), never on the fitting maths.
pub mod atomic;
pub mod dxf;
pub mod gltf;
pub mod limits;
pub mod mesh_out;
pub mod obj;
pub mod step_in;
pub mod step_out;
pub mod svg;
