//! The house rules of `src/`, checked from the source text:
//!
//! - every top-level module has a place in [`LAYERS`], and imports (`use crate::…` or an inline
//!   `crate::…` path) only modules below it, so no import runs upward and no two modules import
//!   each other;
//! - inside a module, no two of its files import each other (a file may use its parent's items);
//! - every `tests/*.rs` file is a module of the one test binary (`tests/main.rs`).
//!
//! Test code (`#[cfg(test)]` items) is left out: a unit test may use a fixture from anywhere.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The library's modules, lowest first. A module may import only modules before it.
const LAYERS: &[&str] = &[
    "math",
    "draw",
    "camera",
    "io",
    "plane",
    "mesh",
    "container",
    "gripper",
    "segment",
    "measure",
    "collide",
    "grasp",
    "sim",
    "scene",
    "pipeline",
    "eval",
    "clear",
    "testing",
    "error",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The source without comments and without `#[cfg(test)]` items (a `mod x { … }` block, a
/// `mod x;` line or the one item that follows).
fn non_test_code(text: &str) -> String {
    let mut out = String::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let t = line.trim_start();
        if t.starts_with("//") {
            continue;
        }
        if t.starts_with("#[cfg(test)]") {
            // Skip the item: up to the line where its braces balance, or its `;`.
            let mut depth = 0i32;
            for l in lines.by_ref() {
                depth += l.matches('{').count() as i32 - l.matches('}').count() as i32;
                if depth <= 0 && (l.contains('}') || l.trim_end().ends_with(';')) {
                    break;
                }
            }
            continue;
        }
        let code = line.split("//").next().unwrap_or("");
        out.push_str(code);
        out.push('\n');
    }
    out
}

/// `a::{b, c::{d, e}}` → `a::b`, `a::c::d`, `a::c::e`.
fn expand(tree: &str) -> Vec<String> {
    let tree = tree.trim();
    let Some(open) = tree.find('{') else {
        return vec![tree.split(" as ").next().unwrap_or("").trim().to_string()];
    };
    let prefix = &tree[..open];
    let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
    let (mut parts, mut depth, mut start) = (Vec::new(), 0, 0);
    for (i, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&inner[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&inner[start..]);
    parts
        .into_iter()
        .filter(|p| !p.trim().is_empty())
        .flat_map(expand)
        .map(|p| format!("{prefix}{p}"))
        .collect()
}

/// Every path a file names: its `use` trees, expanded, and inline `crate::…` paths.
fn paths(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("use ") {
        let before = rest[..i].chars().last();
        let after = &rest[i + 4..];
        let end = after.find(';').unwrap_or(after.len());
        if before.is_none_or(|c| !c.is_alphanumeric() && c != '_') {
            out.extend(expand(&after[..end].split_whitespace().collect::<String>()));
        }
        rest = &after[end.min(after.len())..];
    }
    for (i, _) in code.match_indices("crate::") {
        let tail: String = code[i..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
            .collect();
        out.push(tail);
    }
    out
}

/// A file's module path below `src/`: `src/grasp/plan.rs` → `["grasp", "plan"]`,
/// `src/io/mod.rs` → `["io"]`.
fn module_of(file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(root().join("src")).unwrap();
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// The module path a `use`/inline path refers into, resolved from `here`.
fn target(here: &[String], path: &str) -> Option<Vec<String>> {
    let segs: Vec<&str> = path.split("::").filter(|s| !s.is_empty()).collect();
    let mut base: Vec<String>;
    let mut i = 0;
    match segs.first()? {
        &"crate" => {
            base = Vec::new();
            i = 1;
        }
        &"super" | &"self" => {
            // `here` is the file's module; `self` is it, each `super` one up.
            base = here.to_vec();
            while segs.get(i) == Some(&"super") || segs.get(i) == Some(&"self") {
                if segs[i] == "super" {
                    base.pop();
                }
                i += 1;
            }
        }
        _ => return None, // another crate
    }
    for s in &segs[i..] {
        base.push((*s).to_string());
    }
    Some(base)
}

#[test]
fn no_module_imports_one_above_it() {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    let mut wrong = Vec::new();
    // Within each top-level module: edges between its direct parts (file → part it names).
    let mut edges: BTreeMap<String, BTreeSet<(String, String)>> = BTreeMap::new();
    for f in &files {
        let here = module_of(f);
        let Some(top) = here.first().cloned() else {
            continue;
        };
        if top == "lib" || top == "main" || top == "cli" {
            continue; // the crate root and the binary
        }
        let Some(rank) = LAYERS.iter().position(|l| *l == top) else {
            wrong.push(format!(
                "{}: module `{top}` has no place in LAYERS (tests/layers.rs): add it where it belongs",
                f.display()
            ));
            continue;
        };
        let code = non_test_code(&std::fs::read_to_string(f).unwrap());
        for p in paths(&code) {
            let Some(t) = target(&here, &p) else { continue };
            let Some(other) = t.first() else { continue };
            if other == &top {
                // Inside one module: record part → part (a part using its parent's items is fine).
                if let (Some(a), Some(b)) = (here.get(1), t.get(1)) {
                    let is_part = |n: &str| {
                        let d = root().join("src").join(&top);
                        d.join(format!("{n}.rs")).is_file() || d.join(n).join("mod.rs").is_file()
                    };
                    if a != b && is_part(b) {
                        edges
                            .entry(top.clone())
                            .or_default()
                            .insert((a.clone(), b.clone()));
                    }
                }
                continue;
            }
            match LAYERS.iter().position(|l| l == other) {
                Some(r) if r < rank => {}
                Some(_) => wrong.push(format!(
                    "{}: `{top}` imports `{p}`, but `{other}` is not below `{top}` in LAYERS",
                    f.display()
                )),
                None if ["std", "core", "alloc"].contains(&other.as_str()) => {}
                None => {}
            }
        }
    }
    for (top, e) in &edges {
        for (a, b) in e {
            if a < b && e.contains(&(b.clone(), a.clone())) {
                wrong.push(format!("`{top}::{a}` and `{top}::{b}` import each other"));
            }
        }
    }
    assert!(wrong.is_empty(), "\n{}", wrong.join("\n"));
}

#[test]
fn the_checker_sees_an_upward_import_and_skips_test_code() {
    // The parser finds what it must, so the test above can fail.
    let code = non_test_code(
        "use crate::grasp::{plan::Plan, Gripper};\n// use crate::scene::x;\nfn f() { crate::io::load(); }\n#[cfg(test)]\nmod tests {\n    use crate::testing::analytic;\n}\nuse super::{a, b::{c, d}};\n",
    );
    let p = paths(&code);
    assert_eq!(
        p,
        [
            "crate::grasp::plan::Plan",
            "crate::grasp::Gripper",
            "super::a",
            "super::b::c",
            "super::b::d",
            "crate::grasp::",
            "crate::io::load",
        ]
    );
    let here = vec!["grasp".to_string(), "plan".to_string()];
    assert_eq!(target(&here, "super::b::c").unwrap(), ["grasp", "b", "c"]);
    assert_eq!(target(&here, "crate::io::x").unwrap(), ["io", "x"]);
}

#[test]
fn every_test_file_is_in_the_test_binary() {
    let main = std::fs::read_to_string(root().join("tests/main.rs")).unwrap();
    let declared: BTreeSet<String> = main
        .lines()
        .filter_map(|l| l.trim().strip_prefix("mod "))
        .map(|m| m.trim_end_matches(';').trim().to_string())
        .collect();
    let mut missing = Vec::new();
    for e in std::fs::read_dir(root().join("tests")).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        let is_module = (p.extension().is_some_and(|x| x == "rs") && name != "main")
            || p.join("mod.rs").is_file();
        if is_module && !declared.contains(&name) {
            missing.push(name);
        }
    }
    assert!(
        missing.is_empty(),
        "tests/{missing:?} not declared in tests/main.rs: they would never run"
    );
}
