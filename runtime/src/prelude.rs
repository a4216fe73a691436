//! What every module of the runtime uses from `alloc` and `nmpc_special`, so that the same
//! code builds with and without `std` (`use crate::prelude::*;`). With `std` these names are
//! those of the standard prelude; without it they come from `alloc`, and `f64`'s `sqrt`,
//! `exp`, … from [`FloatMath`](nmpc_special::FloatMath).

#[allow(unused_imports)] // with `std`, `f64`'s inherent methods are chosen instead
pub(crate) use nmpc_special::FloatMath as _;

pub(crate) use alloc::{format, string::String, vec, vec::Vec};
