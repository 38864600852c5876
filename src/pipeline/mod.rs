//! The converter users run: import → estimate → segment → fit → export / unfold.
pub mod batch;
pub mod cones;
mod facets;
pub mod import;
pub mod inspect;
mod joins;
pub mod model;
mod planar;
mod report;
pub mod run;
mod samples;
pub mod segment_fit;
pub mod sheet;
mod strips;
pub mod trimmed;
pub mod usage;
pub mod validation;
mod write;
