//! Where a URDF's mesh files are: `package://` URLs resolved as ROS tools resolve them, and
//! paths relative to the URDF.
//!
//! `package://PKG/REST` is looked up in each directory of a *search path*, in order, the way
//! `rospack` does: a directory that is the package (named `PKG`, or whose `package.xml` names
//! it), or holds it up to three levels down. The search path is an argument, never read from the
//! environment here: the CLI builds it from `--package-path` (first) and `ROS_PACKAGE_PATH`
//! with [`search_path`]. `file:///abs` and absolute paths are taken as they are; other paths are
//! relative to the URDF's directory.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// The `package://` search path: `explicit` directories first, then the entries of a
/// `ROS_PACKAGE_PATH` value (`:`-separated on Unix; empty entries skipped).
pub fn search_path(explicit: &[PathBuf], ros_package_path: Option<&OsStr>) -> Vec<PathBuf> {
    let mut out = explicit.to_vec();
    if let Some(rpp) = ros_package_path {
        out.extend(std::env::split_paths(rpp).filter(|p| !p.as_os_str().is_empty()));
    }
    out
}

/// Where a URDF mesh `filename` is, and every path tried on the way (for error messages).
///
/// `package://` names are looked up in the directories of `search_path`, in order (build it with
/// [`search_path`]). See the module docs for the rules.
pub fn resolve(
    filename: &str,
    urdf_dir: &Path,
    search_path: &[PathBuf],
) -> Result<PathBuf, Vec<PathBuf>> {
    if let Some(rest) = filename.strip_prefix("package://") {
        let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
        let mut tried = Vec::new();
        for root in search_path {
            let dirs = package_dirs(root, pkg, 3);
            if dirs.is_empty() {
                tried.push(root.join(pkg).join(rel));
            }
            for dir in dirs {
                let p = dir.join(rel);
                if p.is_file() {
                    return Ok(p);
                }
                tried.push(p);
            }
        }
        return Err(tried);
    }
    let p = match filename.strip_prefix("file://") {
        Some(abs) => PathBuf::from(abs),
        None if Path::new(filename).is_absolute() => PathBuf::from(filename),
        None => clean(&urdf_dir.join(filename)),
    };
    if p.is_file() { Ok(p) } else { Err(vec![p]) }
}

/// `p` without its `.` components (`a/./b` → `a/b`); `..` is kept, as symlinks make it unsafe to fold.
fn clean(p: &Path) -> PathBuf {
    p.components()
        .filter(|c| !matches!(c, std::path::Component::CurDir))
        .collect()
}

/// Directories under `root` (itself included, `depth` levels down) that are package `pkg`: named
/// `pkg`, or holding a `package.xml` whose `<name>` is `pkg`.
fn package_dirs(root: &Path, pkg: &str, depth: usize) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let is_pkg = |d: &Path| {
        d.file_name().is_some_and(|n| n == pkg)
            || std::fs::read_to_string(d.join("package.xml"))
                .is_ok_and(|x| x.contains(&format!("<name>{pkg}</name>")))
    };
    if root.is_dir() && is_pkg(root) {
        out.push(root.to_path_buf());
    }
    if depth > 0
        && let Ok(rd) = std::fs::read_dir(root)
    {
        let mut subs: Vec<PathBuf> = rd
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_dir())
            .collect();
        subs.sort();
        for s in subs {
            out.extend(package_dirs(&s, pkg, depth - 1));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn package_paths_resolve_by_directory_name_and_package_xml() {
        let tmp = tempfile::tempdir().unwrap();
        let pkg = tmp.path().join("ws/src/my_desc_dir");
        std::fs::create_dir_all(pkg.join("meshes")).unwrap();
        std::fs::write(
            pkg.join("package.xml"),
            "<package><name>my_desc</name></package>",
        )
        .unwrap();
        std::fs::write(pkg.join("meshes/a.stl"), "solid").unwrap();
        let found = resolve(
            "package://my_desc/meshes/a.stl",
            Path::new("/nowhere"),
            &[tmp.path().join("ws")],
        )
        .unwrap();
        assert_eq!(found, pkg.join("meshes/a.stl"));
        let rpp =
            std::env::join_paths([tmp.path().join("none"), tmp.path().join("ws/src")]).unwrap();
        assert_eq!(
            resolve(
                "package://my_desc/meshes/a.stl",
                Path::new("/"),
                &search_path(&[], Some(&rpp))
            )
            .unwrap(),
            pkg.join("meshes/a.stl")
        );
        let err = resolve(
            "package://other/x.stl",
            Path::new("/"),
            &[tmp.path().to_path_buf()],
        )
        .unwrap_err();
        assert_eq!(err, vec![tmp.path().join("other/x.stl")]);
        assert_eq!(
            resolve("m/x.stl", Path::new("/u"), &[]).unwrap_err(),
            vec![PathBuf::from("/u/m/x.stl")]
        );
    }

    #[test]
    fn the_search_path_puts_explicit_directories_before_ros_package_path() {
        let rpp = std::env::join_paths(["/a", "", "/b"]).unwrap();
        let sp = search_path(&[PathBuf::from("/x")], Some(&rpp));
        assert_eq!(sp, ["/x", "/a", "/b"].map(PathBuf::from));
        assert_eq!(search_path(&[], None), Vec::<PathBuf>::new());
    }
}
