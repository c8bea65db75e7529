//! Prints the meshing study on a bundled scene (elements and visible difference per
//! criterion) and writes its report, with pictures of the meshes, into a directory.
//!
//! `cargo run --release -p jnd-validation --example meshing -- [SCENE.gltf] [REPORT_DIR] [sparse] [exact-direct]`
//!
//! `sparse` tries every other setting of each criterion ([`meshing::Sweep::Sparse`]);
//! `exact-direct` compares with the view's exact direct light instead of a finer mesh
//! ([`meshing::Reference::ExactDirect`]).

use jnd_validation::report::{Report, write_report};
use jnd_validation::{Effort, meshing};

fn main() -> Result<(), jnd_validation::ValidationError> {
    let mut args = std::env::args().skip(1);
    let scene = args.next().unwrap_or_else(|| "cornell-box.gltf".into());
    let dir = args.next().unwrap_or_else(|| "target/meshing".into());
    let options: Vec<String> = args.collect();
    let sweep = if options.iter().any(|o| o == "sparse") { meshing::Sweep::Sparse } else { meshing::Sweep::Full };
    let reference = if options.iter().any(|o| o == "exact-direct") {
        meshing::Reference::ExactDirect
    } else {
        meshing::Reference::FinerMesh
    };
    let scenes = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let effort = Effort { quick: false, scenes, seed: 1, merl: None };
    let study = meshing::study(&effort, &scene, 8_000_000, (sweep, reference), &mut |r| {
        println!(
            "{:<40} {:<16} {:>9} elements {:>7.2} %",
            r.criterion, r.parameter, r.elements, r.percent_above_threshold
        )
    })?;
    let report = Report::meshing("jnd meshing study", std::slice::from_ref(&study));
    println!("wrote {}", write_report(std::path::Path::new(&dir), &report)?.display());
    Ok(())
}
