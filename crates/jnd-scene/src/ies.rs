//! Goniometric diagrams from IES LM-63-2002 files.
//!
//! The file gives luminous intensity (candela) on a grid of vertical angles γ (0° at nadir,
//! 180° at zenith) and horizontal angles C (type C photometry). The horizontal angles also
//! say the symmetry: a single angle 0° is rotational symmetry, a last angle of 90° is
//! quadrant symmetry, 180° bilateral symmetry about the 0°–180° plane, 360° none.
//! Intensities between grid points are interpolated bilinearly; outside the vertical range
//! they are zero. The file's candela multiplier and ballast factor both scale the table,
//! as LM-63 defines them (and as Radiance's `ies2rad` applies them); the "future use" field
//! (LM-63-1995's ballast-lamp photometric factor, 1 in later files) and the TILT table are
//! read and not applied. Of LM-63-1995's horizontal ranges, 90°–270° (bilateral symmetry
//! about the 90°–270° plane) is accepted too.
//!
//! Orientation, as EXT_lights_ies maps the photometric web ("Coordinate System Mapping"):
//! nadir (γ = 0) is the light's local −Z axis, the local X/Y plane is the horizontal
//! photometric plane, C = 0° lies along local +X and C = 90° along local +Y (type C angles
//! run counter-clockwise seen from above the luminaire, that is from +Z), which is also how
//! `ies2rad` orients Radiance's luminaires.

use glam::Vec3;

/// Why an IES file could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IesError {
    /// The first line is not an LM-63 header and no `TILT=` line follows.
    #[error("no TILT= line: not an IES LM-63 photometric file")]
    NoTilt,
    /// A number was expected.
    #[error("expected a number, found {0:?}")]
    NotANumber(String),
    /// The file ends early.
    #[error("the file ends before {0}")]
    Truncated(&'static str),
    /// Only type C photometry is supported.
    #[error("photometric type {0} is not supported (only type C, 1)")]
    UnsupportedType(i64),
    /// Angles must increase.
    #[error("{0} angles must be increasing")]
    Unordered(&'static str),
    /// A scale factor or intensity is negative or not finite.
    #[error("{0} must be a finite number ≥ 0")]
    Negative(&'static str),
}

/// A luminaire's intensity distribution.
#[derive(Debug, Clone)]
pub struct IesProfile {
    /// Vertical angles, degrees, increasing.
    pub vertical: Vec<f64>,
    /// Horizontal angles, degrees, increasing.
    pub horizontal: Vec<f64>,
    /// Candela, `candela[h][v]` for horizontal index h and vertical index v, with the
    /// file's candela multiplier and ballast factor applied.
    pub candela: Vec<Vec<f64>>,
    /// Built on first use by [`IesProfile::sample_direction`].
    emission: std::sync::OnceLock<EmissionTable>,
}

impl PartialEq for IesProfile {
    fn eq(&self, other: &Self) -> bool {
        self.vertical == other.vertical && self.horizontal == other.horizontal && self.candela == other.candela
    }
}

/// Cells of 0.5° in γ by 2° in C, each weighted by an upper bound of its flux (the largest
/// intensity at its corners and centre times its solid angle), with their running sum.
#[derive(Debug, Clone, PartialEq)]
struct EmissionTable {
    bound: Vec<f64>,
    cumulative: Vec<f64>,
}

const CELLS_GAMMA: usize = 360;
const CELLS_C: usize = 180;

impl IesProfile {
    /// Parses the text of an LM-63 file.
    pub fn parse(text: &str) -> Result<Self, IesError> {
        let tilt_at = text.lines().position(|l| l.trim_start().starts_with("TILT=")).ok_or(IesError::NoTilt)?;
        let tilt_line = text.lines().nth(tilt_at).unwrap_or_default().trim();
        let mut tokens = text.lines().skip(tilt_at + 1).flat_map(|l| l.split(|c: char| c.is_whitespace() || c == ','));
        let mut tokens = tokens.by_ref().filter(|t| !t.is_empty());
        let mut next = |what: &'static str| -> Result<f64, IesError> {
            let t = tokens.next().ok_or(IesError::Truncated(what))?;
            t.parse::<f64>().map_err(|_| IesError::NotANumber(t.to_string()))
        };
        if tilt_line == "TILT=INCLUDE" {
            let _geometry = next("the tilt geometry")?;
            let pairs = next("the tilt angle count")? as usize;
            for _ in 0..2 * pairs {
                next("the tilt table")?;
            }
        }
        let _lamps = next("the lamp count")?;
        let _lumens = next("the lamp lumens")?;
        let multiplier = next("the candela multiplier")?;
        let n_vertical = next("the vertical angle count")? as usize;
        let n_horizontal = next("the horizontal angle count")? as usize;
        let kind = next("the photometric type")? as i64;
        if kind != 1 {
            return Err(IesError::UnsupportedType(kind));
        }
        for what in ["the units type", "the width", "the length", "the height"] {
            next(what)?;
        }
        let ballast_factor = next("the ballast factor")?;
        let _future_use = next("the future-use field")?;
        let _watts = next("the input watts")?;
        let scale = multiplier * ballast_factor;
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(IesError::Negative("the candela multiplier times the ballast factor"));
        }
        let vertical = (0..n_vertical).map(|_| next("the vertical angles")).collect::<Result<Vec<_>, _>>()?;
        let horizontal = (0..n_horizontal).map(|_| next("the horizontal angles")).collect::<Result<Vec<_>, _>>()?;
        let mut candela = Vec::with_capacity(n_horizontal);
        for _ in 0..n_horizontal {
            candela.push(
                (0..n_vertical)
                    .map(|_| next("the candela values").map(|c| c * scale))
                    .collect::<Result<Vec<_>, _>>()?,
            );
        }
        if vertical.windows(2).any(|w| w[1] <= w[0]) || vertical.is_empty() {
            return Err(IesError::Unordered("vertical"));
        }
        if horizontal.windows(2).any(|w| w[1] <= w[0]) || horizontal.is_empty() {
            return Err(IesError::Unordered("horizontal"));
        }
        if candela.iter().flatten().any(|c| !(c.is_finite() && *c >= 0.0)) {
            return Err(IesError::Negative("every candela value"));
        }
        Ok(Self { vertical, horizontal, candela, emission: std::sync::OnceLock::new() })
    }

    /// Folds a horizontal angle (degrees) into the range the file covers, by its symmetry.
    fn fold_horizontal(&self, c: f64) -> f64 {
        let c = c.rem_euclid(360.0);
        let (first, last) = (self.horizontal[0], *self.horizontal.last().expect("validated non-empty"));
        if self.horizontal.len() == 1 {
            self.horizontal[0]
        } else if first == 90.0 && last == 270.0 {
            // Symmetric about the 90°–270° plane: C and 180° − C are alike.
            if (90.0..=270.0).contains(&c) { c } else { (180.0 - c).rem_euclid(360.0) }
        } else if last <= 90.0 {
            let q = c % 180.0;
            if q > 90.0 { 180.0 - q } else { q }
        } else if last <= 180.0 {
            if c > 180.0 { 360.0 - c } else { c }
        } else {
            c
        }
    }

    /// Linear interpolation position of `x` in increasing `grid`: (index, weight of index+1).
    fn locate(grid: &[f64], x: f64) -> Option<(usize, f64)> {
        if grid.len() == 1 {
            return (x == grid[0]).then_some((0, 0.0));
        }
        if x < grid[0] || x > grid[grid.len() - 1] {
            return None;
        }
        let i = grid.partition_point(|&g| g <= x).saturating_sub(1).min(grid.len() - 2);
        Some((i, (x - grid[i]) / (grid[i + 1] - grid[i])))
    }

    /// Intensity (cd) at vertical angle `gamma` and horizontal angle `c`, both degrees.
    pub fn candela_at(&self, gamma: f64, c: f64) -> f64 {
        let Some((v, tv)) = Self::locate(&self.vertical, gamma) else { return 0.0 };
        let along = |h: usize| {
            let row = &self.candela[h];
            if tv == 0.0 { row[v] } else { row[v] * (1.0 - tv) + row[v + 1] * tv }
        };
        let c = self.fold_horizontal(c);
        match Self::locate(&self.horizontal, c) {
            Some((h, th)) if th > 0.0 => along(h) * (1.0 - th) + along(h + 1) * th,
            Some((h, _)) => along(h),
            None => 0.0,
        }
    }

    /// The largest intensity (cd) in the table, which interpolation never exceeds.
    pub fn max_candela(&self) -> f64 {
        self.candela.iter().flatten().copied().fold(0.0, f64::max)
    }

    /// Intensity (cd) towards local direction `d` (unit; nadir −Z, C = 0° along +X, C = 90°
    /// along +Y).
    pub fn candela_towards(&self, d: Vec3) -> f64 {
        let (gamma, c) = photometric_angles(d);
        self.candela_at(gamma, c)
    }

    /// Total luminous flux (lm): `∫ I dω`, by the midpoint rule on a 0.25° × 1° grid.
    pub fn flux(&self) -> f64 {
        let (nv, nh) = (720, 360);
        let (dg, dc) = (180.0 / nv as f64, 360.0 / nh as f64);
        let mut sum = 0.0;
        for i in 0..nv {
            let g = (i as f64 + 0.5) * dg;
            let band = (g.to_radians()).sin() * dg.to_radians() * dc.to_radians();
            let row: f64 = (0..nh).map(|j| self.candela_at(g, (j as f64 + 0.5) * dc)).sum();
            sum += row * band;
        }
        sum
    }

    fn emission_table(&self) -> &EmissionTable {
        self.emission.get_or_init(|| {
            let (dg, dc) = (180.0 / CELLS_GAMMA as f64, 360.0 / CELLS_C as f64);
            let mut bound = Vec::with_capacity(CELLS_GAMMA * CELLS_C);
            let mut cumulative = Vec::with_capacity(CELLS_GAMMA * CELLS_C);
            let mut total = 0.0;
            for i in 0..CELLS_GAMMA {
                let (g0, g1) = (i as f64 * dg, (i + 1) as f64 * dg);
                let solid = (g0.to_radians().cos() - g1.to_radians().cos()) * dc.to_radians();
                for j in 0..CELLS_C {
                    let (c0, c1) = (j as f64 * dc, (j + 1) as f64 * dc);
                    let peak = [(g0, c0), (g1, c0), (g0, c1), (g1, c1), (0.5 * (g0 + g1), 0.5 * (c0 + c1))]
                        .iter()
                        .map(|&(g, c)| self.candela_at(g, c))
                        .fold(0.0, f64::max);
                    bound.push(peak);
                    total += peak * solid;
                    cumulative.push(total);
                }
            }
            EmissionTable { bound, cumulative }
        })
    }

    /// A direction (local frame) distributed like the luminaire's flux, from three uniform
    /// numbers, and the flux (lm) a photon in that direction carries if it is the only one:
    /// `I(ω) / pdf(ω)`. Cells are chosen by their flux bound and sampled uniformly in solid
    /// angle, so photons carry nearly equal flux (exactly the bound's total where the
    /// intensity is flat within a cell).
    pub fn sample_direction(&self, u: [f32; 3]) -> (Vec3, f64) {
        let t = self.emission_table();
        let total = *t.cumulative.last().unwrap_or(&0.0);
        if total <= 0.0 {
            return (Vec3::NEG_Z, 0.0);
        }
        let target = f64::from(u[0]) * total;
        let cell = t.cumulative.partition_point(|&c| c <= target).min(t.cumulative.len() - 1);
        let (i, j) = (cell / CELLS_C, cell % CELLS_C);
        let (dg, dc) = (180.0 / CELLS_GAMMA as f64, 360.0 / CELLS_C as f64);
        let (cos0, cos1) = ((i as f64 * dg).to_radians().cos(), ((i + 1) as f64 * dg).to_radians().cos());
        let cos_g = cos0 + f64::from(u[1]) * (cos1 - cos0);
        let c = (j as f64 + f64::from(u[2])) * dc;
        let gamma = cos_g.clamp(-1.0, 1.0).acos().to_degrees();
        let sin_g = (1.0 - cos_g * cos_g).max(0.0).sqrt();
        let d = Vec3::new((sin_g * c.to_radians().cos()) as f32, (sin_g * c.to_radians().sin()) as f32, -cos_g as f32);
        // pdf(ω) = bound / total within the cell, so I / pdf = I · total / bound.
        (d, self.candela_at(gamma, c) * total / t.bound[cell])
    }
}

/// The photometric angles (γ, C) in degrees of the local unit direction `d`: γ from the
/// nadir −Z, C counter-clockwise about +Z from +X.
pub fn photometric_angles(d: Vec3) -> (f64, f64) {
    let gamma = f64::from(-d.z).clamp(-1.0, 1.0).acos().to_degrees();
    let c = f64::from(d.y).atan2(f64::from(d.x)).to_degrees().rem_euclid(360.0);
    (gamma, c)
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;

    /// A rotationally symmetric downlight, I(γ) = 200 cos γ below the horizon, written the
    /// way photometric labs do (wrapped lines, a multiplier of 2).
    fn cosine_downlight() -> String {
        let angles: Vec<f64> = (0..=18).map(|i| 5.0 * i as f64).collect();
        let candela: Vec<String> = angles.iter().map(|g| format!("{:.4}", 100.0 * g.to_radians().cos())).collect();
        let angle_text: Vec<String> = angles.iter().map(|a| format!("{a}")).collect();
        format!(
            "IESNA:LM-63-2002\n[TEST] jnd unit test\n[MANUFAC] none\nTILT=NONE\n1 -1 2.0 {} 1 1 2 0.1 0.1 0.0\n1.0 1.0 20\n{}\n{}\n0\n{}\n{}\n",
            angles.len(),
            angle_text[..10].join(" "),
            angle_text[10..].join(" "),
            candela[..9].join(" "),
            candela[9..].join(" ")
        )
    }

    #[test]
    fn a_cosine_downlight_is_read_and_interpolated() {
        let p = IesProfile::parse(&cosine_downlight()).unwrap();
        assert_eq!(p.vertical.len(), 19);
        assert!((p.candela_at(0.0, 0.0) - 200.0).abs() < 1e-9);
        assert!((p.candela_at(60.0, 123.0) - 100.0).abs() < 1e-3);
        // Between grid points, linear: γ = 62.5° lies between cos 60° and cos 65° (the file
        // rounds to 4 decimals, doubled by the multiplier).
        let expect = 100.0 * (60f64.to_radians().cos() + 65f64.to_radians().cos());
        assert!((p.candela_at(62.5, 0.0) - expect).abs() < 2e-4);
        assert_eq!(p.candela_at(120.0, 0.0), 0.0);
        assert!((p.candela_towards(Vec3::NEG_Z) - 200.0).abs() < 1e-6);
        assert_eq!(p.candela_towards(Vec3::Z), 0.0);
    }

    #[test]
    fn the_flux_of_a_cosine_downlight_is_pi_times_its_peak() {
        // Φ = ∫₀^{π/2} I₀ cos γ · 2π sin γ dγ = π I₀.
        let p = IesProfile::parse(&cosine_downlight()).unwrap();
        let flux = p.flux();
        let exact = PI * 200.0;
        assert!((flux - exact).abs() / exact < 0.005, "{flux} vs {exact}");
    }

    #[test]
    fn photons_follow_the_diagram_and_carry_its_flux() {
        let p = IesProfile::parse(&cosine_downlight()).unwrap();
        let (k, mut flux, mut below_45) = (200, 0.0, 0.0);
        for a in 0..k {
            for b in 0..k {
                let u = [(a as f32 + 0.5) / k as f32, (b as f32 + 0.37) / k as f32, (a * 7 % k) as f32 / k as f32];
                let (d, f) = p.sample_direction(u);
                assert!(d.z <= 1e-6, "a downlight emits down −z: {d}");
                flux += f;
                if d.z < -(45f32.to_radians().cos()) {
                    below_45 += f;
                }
            }
        }
        let n = (k * k) as f64;
        let exact = PI * 200.0;
        assert!((flux / n - exact).abs() / exact < 0.005, "{} vs {exact}", flux / n);
        // Share of a cosine source's flux within 45° of nadir: sin² 45° = 1/2.
        assert!((below_45 / flux - 0.5).abs() < 0.01, "{}", below_45 / flux);
    }

    /// A profile with every quadrant different: `I = 100 + 10 C/22.5 + γ/10` cd on a full
    /// 0°–360° web (γ 0°–90° by 30°, C by 22.5°), multiplier 2 and ballast factor 0.75.
    fn asymmetric() -> IesProfile {
        let gammas = [0.0, 30.0, 60.0, 90.0];
        let cs: Vec<f64> = (0..=16).map(|i| 22.5 * f64::from(i)).collect();
        let rows: Vec<String> = cs
            .iter()
            .map(|c| {
                gammas.iter().map(|g| format!("{}", 100.0 + 10.0 * c / 22.5 + g / 10.0)).collect::<Vec<_>>().join(" ")
            })
            .collect();
        let text = format!(
            "IESNA:LM-63-2002\nTILT=NONE\n1 -1 2 4 17 1 2 0 0 0\n0.75 1 10\n0 30 60 90\n{}\n{}\n",
            cs.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" "),
            rows.join("\n")
        );
        IesProfile::parse(&text).unwrap()
    }

    #[test]
    fn the_web_maps_onto_local_axes_as_the_extension_says() {
        let p = asymmetric();
        // Multiplier 2 × ballast factor 0.75 = 1.5 times the table.
        let table = |g: f64, c: f64| 1.5 * (100.0 + 10.0 * c / 22.5 + g / 10.0);
        for (gamma, c) in [(30.0f64, 45.0f64), (30.0, 135.0), (60.0, 225.0), (60.0, 315.0), (90.0, 90.0), (0.0, 0.0)] {
            let (g, cr) = (gamma.to_radians(), c.to_radians());
            // γ from −Z, C counter-clockwise about +Z from +X.
            let d = Vec3::new((g.sin() * cr.cos()) as f32, (g.sin() * cr.sin()) as f32, -g.cos() as f32);
            let got = p.candela_towards(d);
            let expect = if gamma == 0.0 { p.candela_at(0.0, 0.0) } else { table(gamma, c) };
            assert!((got - expect).abs() < 1e-3 * expect, "γ {gamma}, C {c}: {got} vs {expect}");
            let (g2, c2) = photometric_angles(d);
            assert!((g2 - gamma).abs() < 1e-4 && (gamma == 0.0 || (c2 - c).abs() < 1e-4), "{g2} {c2}");
        }
        // The four quadrants differ, and C = 90° is local +Y, not −Y.
        let towards = |x: f32, y: f32| p.candela_towards(Vec3::new(x, y, -1.0).normalize());
        let quadrants = [towards(1.0, 1.0), towards(-1.0, 1.0), towards(-1.0, -1.0), towards(1.0, -1.0)];
        assert!(quadrants.windows(2).all(|w| w[1] > w[0] + 10.0), "{quadrants:?}");
    }

    #[test]
    fn the_lm63_1995_range_90_to_270_mirrors_about_its_plane() {
        let text = "IESNA:LM-63-1995\nTILT=NONE\n1 -1 1 1 3 1 2 0 0 0\n1 1 1\n0\n90 180 270\n10 20 30\n";
        let p = IesProfile::parse(text).unwrap();
        assert!((p.candela_at(0.0, 0.0) - 20.0).abs() < 1e-9, "C = 0° mirrors to 180°");
        assert!((p.candela_at(0.0, 45.0) - 15.0).abs() < 1e-9, "C = 45° mirrors to 135°");
        assert!((p.candela_at(0.0, 315.0) - 25.0).abs() < 1e-9, "C = 315° mirrors to 225°");
    }

    #[test]
    fn symmetries_fold_horizontal_angles() {
        let text = "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 3 1 2 0 0 0\n1 1 1\n0 90\n0 45 90\n10 10 20 20 30 30\n";
        let p = IesProfile::parse(text).unwrap();
        // Quadrant symmetry: C = 135° mirrors to 45°, 270° to 90°.
        assert!((p.candela_at(0.0, 135.0) - 20.0).abs() < 1e-9);
        assert!((p.candela_at(0.0, 270.0) - 30.0).abs() < 1e-9);
        assert!((p.candela_at(0.0, 22.5) - 15.0).abs() < 1e-9);
    }

    #[test]
    fn bad_files_are_refused() {
        assert_eq!(IesProfile::parse("hello"), Err(IesError::NoTilt));
        assert!(matches!(IesProfile::parse("TILT=NONE\n1 -1 1 2"), Err(IesError::Truncated(_))));
        assert!(matches!(IesProfile::parse("TILT=NONE\n1 -1 1 x"), Err(IesError::NotANumber(_))));
        assert_eq!(IesProfile::parse("TILT=NONE\n1 -1 1 1 1 2 2 0 0 0 1 1 1 0 0 5"), Err(IesError::UnsupportedType(2)));
        assert!(matches!(
            IesProfile::parse("TILT=NONE\n1 -1 1 1 1 1 2 0 0 0 1 1 1 0 0 -5"),
            Err(IesError::Negative(_))
        ));
        assert!(matches!(
            IesProfile::parse("TILT=NONE\n1 -1 1 1 1 1 2 0 0 0 -1 1 1 0 0 5"),
            Err(IesError::Negative(_))
        ));
    }
}
