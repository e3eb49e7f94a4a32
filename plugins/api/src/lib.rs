//! Plain data types shared by the Xface-rs host and its plugins.
//!
//! **API boundary:** everything here is plain data with no I/O, so a deformer or an animation
//! source can depend on this crate alone. FAP numbers are 1-based everywhere (FAP 3 is
//! `open_jaw`), exactly as in ISO/IEC 14496-2; only file formats that store 0-based indices
//! convert at their edge.

mod fap;

pub use fap::{Expression, FAP_COUNT, FapFrame, FapId, Viseme};
