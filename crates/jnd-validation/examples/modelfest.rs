//! Prints the VDP's predicted ModelFest thresholds against the measured ones.
//!
//! `cargo run --release -p jnd-validation --example modelfest`

use jnd_hvs::VdpConfig;
use jnd_validation::modelfest;

fn main() -> Result<(), jnd_validation::ValidationError> {
    let stimuli = if std::env::var("QUICK").is_ok() { modelfest::quick_stimuli()? } else { modelfest::stimuli()? };
    let env = |k: &str, d: f64| std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d);
    let mut config = VdpConfig::default();
    config.adaptation_sigma_deg = env("SIGMA_L", config.adaptation_sigma_deg);
    config.pooling.channel_exponent = env("BETA_C", config.pooling.channel_exponent);
    config.pooling.exponent = env("BETA_S", config.pooling.exponent);
    config.pooling.aperture_sigma_deg = env("APERTURE", config.pooling.aperture_sigma_deg);
    if env("BARTEN", 0.0) > 0.0 {
        config.csf = jnd_hvs::CsfModel::Barten;
    }
    if env("GLOBAL", 0.0) > 0.0 {
        config.adaptation = jnd_hvs::Adaptation::Global;
        config.contrast = jnd_hvs::Contrast::Global;
    }
    let fit = modelfest::fit(config, &stimuli)?;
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
