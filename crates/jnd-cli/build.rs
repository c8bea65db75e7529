//! Tells the end-to-end tests whether they are built inside the jnd workspace, whose bundled
//! scenes, fuzz corpora and `docs/bad-inputs.md` they use (`cfg(jnd_workspace)`). Built from
//! its package alone, the crate compiles those tests to nothing.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(jnd_workspace)");
    println!("cargo::rerun-if-changed=build.rs");
    let workspace = std::path::Path::new("../../scenes/cornell-box.gltf");
    println!("cargo::rerun-if-changed={}", workspace.display());
    if workspace.is_file() {
        println!("cargo::rustc-cfg=jnd_workspace");
    }
}
