//! The crate's module spine, checked from its sources: the modules' `crate::` references
//! (their unit tests included) form no cycle; every lighting method imports the method interface
//! and neither the solver, the schedule nor another method.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The files that implement a lighting method.
const METHODS: [&str; 4] = ["dept", "ddl", "shr", "hybrid"];

/// Each module of `src/` (lib.rs aside) and the modules its code, unit tests included, names
/// as `crate::module`.
fn module_graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut sources = BTreeMap::new();
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        if path.extension().is_some_and(|e| e == "rs") && name != "lib" {
            let text = std::fs::read_to_string(&path).unwrap();
            sources.insert(name, text);
        }
    }
    let modules: BTreeSet<String> = sources.keys().cloned().collect();
    sources
        .into_iter()
        .map(|(name, code)| {
            let uses = code
                .split("crate::")
                .skip(1)
                .map(|rest| rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect::<String>())
                .filter(|m| modules.contains(m) && *m != name)
                .collect();
            (name, uses)
        })
        .collect()
}

/// A cycle through `start`, if there is one: the modules along it.
fn cycle_from(graph: &BTreeMap<String, BTreeSet<String>>, start: &str) -> Option<Vec<String>> {
    let mut stack = vec![(start.to_owned(), vec![start.to_owned()])];
    let mut seen = BTreeSet::new();
    while let Some((at, path)) = stack.pop() {
        for next in &graph[&at] {
            if next == start {
                return Some([path.clone(), vec![next.clone()]].concat());
            }
            if seen.insert(next.clone()) {
                stack.push((next.clone(), [path.clone(), vec![next.clone()]].concat()));
            }
        }
    }
    None
}

#[test]
fn the_modules_form_no_cycle() {
    let graph = module_graph();
    assert!(graph.contains_key("method") && graph.contains_key("solver"), "{graph:?}");
    for module in graph.keys() {
        assert_eq!(cycle_from(&graph, module), None, "a cycle through {module}");
    }
}

#[test]
fn every_method_imports_the_interface_and_no_scheduler_or_other_method() {
    let graph = module_graph();
    for method in METHODS {
        let uses = &graph[method];
        assert!(uses.contains("method"), "{method} implements the interface in method.rs: {uses:?}");
        let forbidden: Vec<_> = uses
            .iter()
            .filter(|m| ["solver", "schedule"].contains(&m.as_str()) || METHODS.contains(&m.as_str()))
            .collect();
        assert!(forbidden.is_empty(), "{method} imports {forbidden:?}");
    }
}

/// The check itself sees a cycle when there is one.
#[test]
fn a_cycle_is_found() {
    let graph: BTreeMap<String, BTreeSet<String>> = [("a", "b"), ("b", "c"), ("c", "a")]
        .into_iter()
        .map(|(m, u)| (m.to_owned(), BTreeSet::from([u.to_owned()])))
        .collect();
    assert_eq!(cycle_from(&graph, "a"), Some(vec!["a".into(), "b".into(), "c".into(), "a".into()]));
}
