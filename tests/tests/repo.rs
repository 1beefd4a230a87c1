//! Checks of the repository itself: the module layers of the `no_std`
//! crates and of the flat `std` libraries (delta-link,
//! delta-research): no module imports one that imports it back. (The examples of
//! the README and the book are checked where their loader lives:
//! `host-sim/src/params.rs`.)

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The workspace root (this crate is `tests/`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// The code of a module file without comments and without its
/// `#[cfg(test)]` tail (unit tests may reach anywhere).
fn code_of(source: &str) -> String {
    let body = source.split("#[cfg(test)]").next().unwrap_or_default();
    body.lines()
        .map(|l| l.split("//").next().unwrap_or_default())
        .collect::<Vec<_>>()
        .join("\n")
}

/// The identifiers following `prefix` (`crate::`, `super::`) in `code`,
/// with those of a braced group (`crate::{a, b::C}`).
fn paths_after(code: &str, prefix: &str) -> Vec<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    for (i, _) in code.match_indices(prefix) {
        let before = code[..i].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$') {
            continue;
        }
        let rest = &code[i + prefix.len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let inner = group.split('}').next().unwrap_or_default();
            out.extend(
                inner
                    .split(',')
                    .map(|p| ident(p.trim()))
                    .filter(|p| !p.is_empty()),
            );
        } else {
            out.push(ident(rest));
        }
    }
    out
}

/// The module graph of a flat crate (`src/lib.rs` and `src/NAME.rs`): an
/// edge from each module to every module it names through `crate::` (or
/// through a name the crate root re-exports from it).
fn module_graph(crate_dir: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let src = crate_dir.join("src");
    let mut modules = BTreeSet::new();
    for entry in std::fs::read_dir(&src).expect("src/") {
        let path = entry.expect("entry").path();
        assert!(
            !path.is_dir(),
            "{}: nested modules are not covered by this check",
            path.display()
        );
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string();
        if path.extension().is_some_and(|e| e == "rs") && name != "lib" {
            modules.insert(name);
        }
    }
    // `pub use module::{A, B};` in lib.rs: which module a root name is from.
    let lib = code_of(&read(&src.join("lib.rs")));
    let mut reexported: BTreeMap<String, String> = BTreeMap::new();
    for stmt in lib.split(';') {
        let Some(path) = stmt.trim().strip_prefix("pub use ") else {
            continue;
        };
        let Some((module, names)) = path.split_once("::") else {
            continue;
        };
        if !modules.contains(module.trim()) {
            continue;
        }
        let names = names.trim().trim_start_matches('{').trim_end_matches('}');
        for name in names.split(',') {
            let name = name.trim().rsplit("::").next().unwrap_or_default().to_string();
            if !name.is_empty() {
                reexported.insert(name, module.trim().to_string());
            }
        }
    }
    modules
        .iter()
        .map(|m| {
            let code = code_of(&read(&src.join(format!("{m}.rs"))));
            let deps = paths_after(&code, "crate::")
                .into_iter()
                .chain(paths_after(&code, "super::"))
                .filter_map(|p| {
                    if modules.contains(&p) {
                        Some(p)
                    } else {
                        reexported.get(&p).cloned()
                    }
                })
                .filter(|d| d != m)
                .collect();
            (m.clone(), deps)
        })
        .collect()
}

/// A cycle of the graph (`a -> b -> a`), if any.
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        done: &mut BTreeSet<String>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|p| p == node) {
            let mut cycle = path[at..].to_vec();
            cycle.push(node.to_string());
            return Some(cycle);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(c) = visit(next, graph, done, path) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(node.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|n| visit(n, graph, &mut done, &mut Vec::new()))
}

#[test]
fn the_cycle_finder_finds_cycles() {
    let g = |edges: &[(&str, &str)]| {
        let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (a, b) in edges {
            g.entry(a.to_string()).or_default().insert(b.to_string());
            g.entry(b.to_string()).or_default();
        }
        g
    };
    assert_eq!(find_cycle(&g(&[("a", "b"), ("b", "c")])), None);
    assert_eq!(
        find_cycle(&g(&[("a", "b"), ("b", "c"), ("c", "a")])),
        Some(vec!["a".into(), "b".into(), "c".into(), "a".into()])
    );
    assert_eq!(
        paths_after(
            "use crate::{app::App, fault};\nlet x = crate::kinematics::f();",
            "crate::"
        ),
        ["app", "fault", "kinematics"]
    );
}

#[test]
fn no_module_of_the_no_std_crates_imports_one_that_imports_it_back() {
    for krate in ["delta-core", "delta-proto", "delta-controller"] {
        let graph = module_graph(&root().join("crates").join(krate));
        assert!(graph.len() > 5, "{krate}: only {} modules found", graph.len());
        if let Some(cycle) = find_cycle(&graph) {
            panic!("{krate}: import circle {}", cycle.join(" -> "));
        }
    }
}

#[test]
fn no_module_of_the_std_libraries_imports_one_that_imports_it_back() {
    for krate in ["delta-link", "delta-research"] {
        let graph = module_graph(&root().join("crates").join(krate));
        assert!(graph.len() > 2, "{krate}: only {} modules found", graph.len());
        if let Some(cycle) = find_cycle(&graph) {
            panic!("{krate}: import circle {}", cycle.join(" -> "));
        }
    }
}
