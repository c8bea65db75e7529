//! The minimum supported Rust version (the workspace's `rust-version`) holds for what jnd
//! builds on: no dependency of a jnd crate (normal or build, on this platform) declares a
//! newer one. The crates' own code is held to it by clippy's `incompatible_msrv` lint, which
//! reads the same field and runs in CI with `-D warnings`. One toolchain is on the machine,
//! so these two checks stand in for building with the old compiler.

use std::collections::{BTreeSet, HashMap};
use std::process::Command;

use serde_json::Value;

/// `1.88` or `1.88.0` as (major, minor, patch).
fn version(text: &str) -> (u64, u64, u64) {
    let mut parts = text.split('.').map(|p| p.parse::<u64>().expect("a numeric version"));
    let mut next = || parts.next().unwrap_or(0);
    (next(), next(), next())
}

fn cargo(args: &[&str]) -> String {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().expect("cargo runs");
    assert!(out.status.success(), "cargo {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn no_dependency_needs_a_newer_rust_than_the_workspace_declares() {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let rustc = String::from_utf8(Command::new(rustc).arg("-vV").output().expect("rustc runs").stdout).unwrap();
    let host = rustc.lines().find_map(|l| l.strip_prefix("host: ")).expect("the host triple");
    let metadata: Value =
        serde_json::from_str(&cargo(&["metadata", "--format-version", "1", "--locked", "--filter-platform", host]))
            .unwrap();
    let packages: HashMap<&str, &Value> =
        metadata["packages"].as_array().unwrap().iter().map(|p| (p["id"].as_str().unwrap(), p)).collect();
    let nodes: HashMap<&str, &Value> =
        metadata["resolve"]["nodes"].as_array().unwrap().iter().map(|n| (n["id"].as_str().unwrap(), n)).collect();
    let members: Vec<&str> =
        metadata["workspace_members"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
    let msrv = members
        .iter()
        .filter_map(|m| packages[m]["rust_version"].as_str())
        .map(version)
        .max()
        .expect("the workspace declares a rust-version");
    assert!(
        members.iter().all(|m| packages[m]["rust_version"].as_str().map(version) == Some(msrv)),
        "one MSRV for all"
    );

    // Everything a jnd crate builds on, but not the dev-dependencies of its tests and benches.
    let mut seen = BTreeSet::new();
    let mut stack = members.clone();
    while let Some(id) = stack.pop() {
        if !seen.insert(id) {
            continue;
        }
        for dep in nodes[id]["deps"].as_array().unwrap() {
            let kinds = dep["dep_kinds"].as_array().unwrap();
            if kinds.iter().any(|k| k["kind"].as_str() != Some("dev")) {
                stack.push(dep["pkg"].as_str().unwrap());
            }
        }
    }
    let newer: Vec<String> = seen
        .iter()
        .filter_map(|id| {
            let p = packages[id];
            let needs = p["rust_version"].as_str()?;
            (version(needs) > msrv).then(|| format!("{} {} needs Rust {needs}", p["name"], p["version"]))
        })
        .collect();
    assert!(seen.len() > members.len() + 50, "the graph was read: {} packages", seen.len());
    assert!(newer.is_empty(), "dependencies newer than the MSRV {msrv:?}: {newer:?}");
}
