//! Triangle meshes: one type ([`TriangleMesh`]), reading STL/OBJ/DAE files ([`load`](fn@load)), convex
//! hulls as parry shapes ([`convex_hull`]) and writing OBJ ([`TriangleMesh::to_obj`]). The
//! gripper reads its collision meshes here, the scene generator builds and writes its objects'
//! meshes here.
//!
//! - [`triangle`] — the mesh type: lathe, swept tube and box solids, volume, centre of mass.
//! - [`load`](mod@load) — STL (binary and ASCII), OBJ and COLLADA by extension.
//! - [`obj`] — the one OBJ reader and the OBJ writer.
//! - [`hull`] — convex hulls.
//!
//! **Why not the `mesh-loader` crate.** It reads STL and OBJ as well as this module does, but its
//! COLLADA reader (as its source reads, `src/collada/mod.rs` and `instance.rs` of
//! openrr/mesh-loader) does not do what gripper meshes need: a
//! geometry that several `<node>`s instance is placed once (its instances are kept in a map by
//! URL, so the last one wins, and a two-finger DAE that instances one finger twice loses a finger);
//! `<unit meter>` scales only the visual scene that `<scene>` names, so a file without `<scene>` is
//! read in its raw units; it refuses a `<COLLADA>` element without a `version` attribute, which
//! exporters omit; and it calls `panic!()` where a primitive's normal or texture-coordinate
//! indices run out, so a truncated file from a user would abort girth instead of naming the file.
//! girth's reader handles each of these (see the tests in [`load`](mod@load)), keeps the
//! coordinates in `f64`, and is about 300 lines; the STL and OBJ parts are small enough that one
//! crate for STL/OBJ and another for DAE would not make the module simpler.

pub mod hull;
pub mod load;
pub mod obj;
pub mod triangle;

use std::path::PathBuf;

pub use hull::convex_hull;
pub use load::load;
pub use triangle::TriangleMesh;

/// Why a mesh file could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// The file could not be read.
    #[error("cannot read mesh {path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a mesh girth can read.
    #[error("cannot parse mesh {}{}: {why}", .path.display(), .line.map(|l| format!(":{l}")).unwrap_or_default())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The 1-based line at fault, for line-based formats.
        line: Option<usize>,
        /// What is wrong, with the element at fault.
        why: String,
    },
    /// The extension is none of `stl`, `obj`, `dae`.
    #[error("mesh {path}: unsupported format (girth reads .stl, .obj and .dae)")]
    Unsupported {
        /// The file.
        path: PathBuf,
    },
    /// The mesh has fewer than four vertices not in one plane, so it has no convex hull.
    #[error("mesh {path}: {vertices} vertices span no volume, so it has no convex hull")]
    Degenerate {
        /// The file.
        path: PathBuf,
        /// How many vertices it has.
        vertices: usize,
    },
}
