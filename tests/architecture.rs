//! The library's module rules, read from the source: scene → model → (cpu | gpu)
//! → outputs, one way. The CPU path, the GPU path and the outputs share physics
//! through `physics/`, never through each other; the library has no CLI types.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const SRC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/src");

/// Every .rs file under `dir`.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let p = e.expect("dir entry").path();
        if p.is_dir() {
            out.extend(rust_files(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// The library's top-level module a file belongs to (`cpu` for src/cpu/p2g.rs,
/// `model` for src/model.rs); `None` for the crate root and the binary.
fn module_of(file: &Path) -> Option<String> {
    let rel = file.strip_prefix(SRC).expect("under src");
    let first = rel.components().next()?.as_os_str().to_str()?.to_string();
    match first.strip_suffix(".rs") {
        Some("lib") | Some("main") => None,
        Some(m) => Some(m.to_string()),
        None => Some(first),
    }
}

/// Code without comments, so a doc link or a remark is not an import.
fn code(text: &str) -> String {
    text.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

/// `crate::X` references per top-level module.
fn imports() -> BTreeMap<String, BTreeSet<String>> {
    let mut map: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in rust_files(Path::new(SRC)) {
        let Some(m) = module_of(&f) else { continue };
        let text = code(&std::fs::read_to_string(&f).expect("read source"));
        let entry = map.entry(m.clone()).or_default();
        for (i, _) in text.match_indices("crate::") {
            let name: String = text[i + 7..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            if name != m && !name.is_empty() {
                entry.insert(name);
            }
        }
    }
    map
}

#[test]
fn paths_and_outputs_share_physics_never_each_other() {
    let map = imports();
    let forbidden: &[(&str, &[&str])] = &[
        ("cpu", &["gpu", "output", "sim"]),
        ("gpu", &["cpu", "output", "sim"]),
        ("output", &["cpu", "gpu"]),
        ("physics", &["cpu", "gpu", "output", "sim", "solver"]),
        ("model", &["cpu", "gpu", "output", "sim", "solver", "physics"]),
        ("scene", &["cpu", "gpu", "output", "sim", "solver", "physics", "model"]),
        ("solver", &["cpu", "gpu", "output", "sim"]),
        ("error", &["cpu", "gpu", "output", "sim"]),
    ];
    let mut bad = Vec::new();
    for (module, never) in forbidden {
        assert!(map.contains_key(*module), "src/{module} is gone: update this test's rules");
        for n in *never {
            if map[*module].contains(*n) {
                bad.push(format!("{module} imports {n}"));
            }
        }
    }
    assert!(bad.is_empty(), "module rules broken: {bad:?}\nall imports: {map:#?}");
}

#[test]
fn no_import_circles_between_modules() {
    let map = imports();
    // Depth-first search for a back edge.
    fn visit(m: &str, map: &BTreeMap<String, BTreeSet<String>>, stack: &mut Vec<String>, done: &mut BTreeSet<String>) -> Option<Vec<String>> {
        if let Some(i) = stack.iter().position(|s| s == m) {
            let mut cycle = stack[i..].to_vec();
            cycle.push(m.to_string());
            return Some(cycle);
        }
        if done.contains(m) {
            return None;
        }
        stack.push(m.to_string());
        for n in map.get(m).into_iter().flatten() {
            if let Some(c) = visit(n, map, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for m in map.keys() {
        if let Some(cycle) = visit(m, &map, &mut Vec::new(), &mut done) {
            panic!("import circle: {}", cycle.join(" -> "));
        }
    }
}

#[test]
fn the_solver_library_has_no_cli_types() {
    for f in rust_files(Path::new(SRC)) {
        if module_of(&f).is_none() && f.ends_with("main.rs") {
            continue;
        }
        let text = code(&std::fs::read_to_string(&f).expect("read source"));
        assert!(
            !text.contains("clap::") && !text.contains("use clap"),
            "{} uses clap: CLI types belong in the binary",
            f.display()
        );
    }
}
