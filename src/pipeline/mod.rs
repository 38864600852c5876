//! The converter users run: import → estimate → segment → fit → export / unfold.
pub mod segment_fit;
