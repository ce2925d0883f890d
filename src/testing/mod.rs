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

/// ONNX Runtime for the model tests: loads the library from `ORT_DYLIB_PATH`, or else from the
/// project's `.ort/` where `scripts/setup-onnxruntime` installs it, and returns its path.
/// `None` (the test should skip) when neither has it; under CI (`CI` set) that is a failure,
/// since `.ci/run` runs the setup script.
pub fn onnxruntime() -> Option<PathBuf> {
    let from_env = std::env::var_os("ORT_DYLIB_PATH")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from);
    let from_project = || {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".ort");
        let mut libs: Vec<PathBuf> = std::fs::read_dir(dir)
            .ok()?
            .flatten()
            .filter_map(|e| {
                let capi = e.path().join("onnxruntime/capi");
                std::fs::read_dir(capi).ok()
            })
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("libonnxruntime.so."))
            })
            .collect();
        libs.sort();
        libs.pop()
    };
    let found = from_env.filter(|p| p.is_file()).or_else(from_project);
    match found {
        Some(p) => {
            if let Err(e) = crate::segment::onnx::init_runtime(&p) {
                panic!("{e}");
            }
            Some(p)
        }
        None if std::env::var_os("CI").is_some() => {
            panic!("ONNX Runtime not found: CI must run scripts/setup-onnxruntime")
        }
        None => {
            eprintln!("skipped: no ONNX Runtime (run scripts/setup-onnxruntime)");
            None
        }
    }
}
