//! Readers and writers of the original Xface's files and of phoneme timings.

pub mod anim;
pub mod fap;
pub mod fdp;
pub mod phonemes;
pub mod smil;
