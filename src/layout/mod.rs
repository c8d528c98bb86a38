//! View-independent preprocessing (§3, §6): the records the GPU paths draw from,
//! computed once in f64 and rounded to the GPU formats. Nothing here changes
//! when the view changes.

pub mod legacy;
pub mod modern;
