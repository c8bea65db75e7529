//! The animation quality metric at zero image velocity against the ModelFest thresholds:
//! the static limit of the spatiovelocity model, and the offset that calibrates its gain.
//!
//! Run with `cargo run --release -p jnd-validation --example aqm_modelfest`.

use jnd_hvs::AqmConfig;
use jnd_validation::modelfest;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let stimuli = modelfest::gabor_stimuli(false)?;
    let fit = modelfest::fit_aqm(AqmConfig::default(), &stimuli)?;
    println!("{:>3} {:<24} {:>9} {:>9} {:>7}", "#", "stimulus", "measured", "AQM", "error");
    for r in &fit.rows {
        println!(
            "{:>3} {:<24} {:>9.2} {:>9.2} {:>7.2}",
            r.stimulus.number, r.stimulus.name, r.stimulus.measured_db, r.predicted_db, r.error_db
        );
    }
    println!(
        "offset {:.2} dB (gain × {:.3}), RMSE {:.2} dB",
        fit.offset_db,
        10f64.powf(fit.offset_db / 20.0),
        fit.rmse_db
    );
    Ok(())
}
