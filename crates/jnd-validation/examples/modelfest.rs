//! Prints the VDP's predicted ModelFest thresholds against the measured ones.
//!
//! `cargo run --release -p jnd-validation --example modelfest`

use jnd_hvs::VdpConfig;
use jnd_validation::modelfest;

fn main() -> Result<(), jnd_validation::ValidationError> {
    let fit = modelfest::fit(VdpConfig::default(), &modelfest::stimuli()?)?;
    println!("{:>3} {:<14} {:>9} {:>9} {:>7}", "#", "stimulus", "measured", "predicted", "error");
    for r in &fit.rows {
        println!(
            "{:>3} {:<14} {:>9.2} {:>9.2} {:>7.2}",
            r.stimulus.number, r.stimulus.name, r.stimulus.measured_db, r.predicted_db, r.error_db
        );
    }
    println!("offset {:.2} dB, RMSE {:.2} dB", fit.offset_db, fit.rmse_db);
    Ok(())
}
