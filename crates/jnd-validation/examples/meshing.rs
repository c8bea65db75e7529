//! Prints the meshing study on a bundled scene: elements and visible difference per
//! criterion.
//!
//! `cargo run --release -p jnd-validation --example meshing -- [SCENE.gltf]`

use jnd_validation::{Effort, meshing};

fn main() -> Result<(), jnd_validation::ValidationError> {
    let scene = std::env::args().nth(1).unwrap_or_else(|| "cornell-box.gltf".into());
    let scenes = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let effort = Effort { quick: false, scenes, seed: 1, merl: None };
    let study = meshing::study(&effort, &scene, 8_000_000)?;
    println!("{}: uniform mesh {} elements, reference {}", study.scene, study.base_elements, study.reference_elements);
    for r in &study.rows {
        println!(
            "{:<40} {:<16} {:>9} elements {:>7.2} %",
            r.criterion, r.parameter, r.elements, r.percent_above_threshold
        );
    }
    Ok(())
}
