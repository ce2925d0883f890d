//! Test fixtures and helpers for girth's own tests, examples and benchmarks (not part of the
//! public API).
//!
//! - [`analytic`] — closed-form measuring cases (cylinders, a bottle, a curved rod) rendered with a
//!   known camera, with their exact truth.
//! - [`shared_dir`] — where the project's `shared/` folder is.

pub mod analytic;

use std::path::PathBuf;

/// The project's `shared/` folder (real CLUBS calibrations, upstream URDFs), from `GIRTH_SHARED`
/// or `../shared` beside the crate. `None` when neither exists; under CI (`CI` set) that is a
/// failure, since `.ci/run` always provides it.
pub fn shared_dir() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("GIRTH_SHARED").map(PathBuf::from),
        Some(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared")),
    ];
    let found = candidates.into_iter().flatten().find(|p| p.is_dir());
    if found.is_none() && std::env::var_os("CI").is_some() {
        panic!("shared/ not found: set GIRTH_SHARED (CI must provide it)");
    }
    found
}
