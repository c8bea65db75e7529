//! False-colour pictures of a photometric quantity with a legend, as Radiance's `falsecolor`
//! draws them: a palette from dark blue through cyan, green and yellow to red over a linear
//! or logarithmic scale, isolines at chosen levels, the legend's ticks labelled in the
//! quantity's unit, and for a plan a scale bar.

use crate::heatmap::{between_stops, draw_text};
use crate::{DisplayImage, GrayImage, Image, Rgb8};

/// Palette stops (position on the scale 0…1, sRGB).
const STOPS: [(f32, [f32; 3]); 6] = [
    (0.0, [40.0, 20.0, 100.0]),
    (0.2, [30.0, 90.0, 220.0]),
    (0.4, [30.0, 190.0, 200.0]),
    (0.6, [80.0, 200.0, 60.0]),
    (0.8, [240.0, 220.0, 40.0]),
    (1.0, [220.0, 30.0, 30.0]),
];

/// Where a value is not known (a grid point inside an object).
pub const NO_VALUE: Rgb8 = [128, 128, 128];

/// Colour of an isoline.
pub const ISOLINE: Rgb8 = [255, 255, 255];

/// Height of the legend strip (palette bar, ticks, labels) and of the scale bar's strip.
pub const FALSE_COLOUR_LEGEND_HEIGHT: usize = 20;

/// The quantity shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Illuminance, lux.
    Illuminance,
    /// Luminance, cd/m².
    Luminance,
}

impl Quantity {
    /// The unit as the legend writes it.
    pub fn unit(self) -> &'static str {
        match self {
            Self::Illuminance => "lx",
            Self::Luminance => "cd/m2",
        }
    }
}

/// A scale from `low` to `high` of `quantity`, linear or logarithmic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FalseColourScale {
    /// The value at the palette's start.
    pub low: f32,
    /// The value at its end.
    pub high: f32,
    /// Logarithmic (each decade the same length) rather than linear.
    pub logarithmic: bool,
    /// What the values are.
    pub quantity: Quantity,
}

impl FalseColourScale {
    /// A linear scale from 0 to a round number at or above `max` (1, 2 or 5 times a power of
    /// ten), as lighting plans use.
    pub fn linear_to(max: f32, quantity: Quantity) -> Self {
        Self { low: 0.0, high: round_up(max.max(1e-6)), logarithmic: false, quantity }
    }

    /// A logarithmic scale over whole decades around `min … max`.
    pub fn logarithmic_over(min: f32, max: f32, quantity: Quantity) -> Self {
        let low = 10f32.powf(min.max(1e-6).log10().floor());
        let high = 10f32.powf(max.max(low * 10.0).log10().ceil());
        Self { low, high, logarithmic: true, quantity }
    }

    /// Where `value` lies on the scale, 0…1 (clamped).
    pub fn position(&self, value: f32) -> f32 {
        let t = if self.logarithmic {
            (value.max(self.low).ln() - self.low.ln()) / (self.high.ln() - self.low.ln())
        } else {
            (value - self.low) / (self.high - self.low)
        };
        if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) }
    }

    /// The value at position `t` (0…1).
    pub fn value_at(&self, t: f32) -> f32 {
        if self.logarithmic {
            (self.low.ln() + t * (self.high.ln() - self.low.ln())).exp()
        } else {
            self.low + t * (self.high - self.low)
        }
    }

    /// The colour of `value`.
    pub fn colour(&self, value: f32) -> Rgb8 {
        palette(self.position(value))
    }

    /// Round values between the ends for the legend's ticks: each decade's start on a
    /// logarithmic scale, five steps of a round size on a linear one.
    pub fn ticks(&self) -> Vec<f32> {
        if self.logarithmic {
            let (a, b) = (self.low.log10().round() as i32, self.high.log10().round() as i32);
            (a..=b).map(|e| 10f32.powi(e)).collect()
        } else {
            let step = round_up((self.high - self.low) / 5.0);
            (0..).map(|k| self.low + k as f32 * step).take_while(|&v| v <= self.high * (1.0 + 1e-6)).collect()
        }
    }
}

/// The smallest of 1, 2, 5 × 10^k at or above `x` (> 0).
fn round_up(x: f32) -> f32 {
    let decade = 10f32.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * decade).find(|&v| v >= x * (1.0 - 1e-6)).unwrap_or(10.0 * decade)
}

/// The palette at position `t` (0…1).
pub fn palette(t: f32) -> Rgb8 {
    between_stops(&STOPS, t)
}

/// `values` in false colour on `scale` (NaN shows as [`NO_VALUE`]), with [`ISOLINE`]s where
/// neighbouring pixels straddle one of `isolines`, the legend strip below, and, when
/// `metres_per_pixel` is given (a plan), a strip with a scale bar under it.
pub fn false_colour(
    values: &GrayImage,
    scale: &FalseColourScale,
    isolines: &[f32],
    metres_per_pixel: Option<f32>,
) -> DisplayImage {
    let (w, h) = (values.width(), values.height());
    let strips = 1 + usize::from(metres_per_pixel.is_some());
    let mut out = Image::new(w, h + strips * FALSE_COLOUR_LEGEND_HEIGHT, [16u8; 3]);
    let crosses = |a: f32, b: f32| isolines.iter().any(|&l| (a < l) != (b < l)) && a.is_finite() && b.is_finite();
    for y in 0..h {
        for x in 0..w {
            let v = values[(x, y)];
            let right = x + 1 < w && crosses(v, values[(x + 1, y)]);
            let below = y + 1 < h && crosses(v, values[(x, y + 1)]);
            out[(x, y)] = if !v.is_finite() {
                NO_VALUE
            } else if right || below {
                ISOLINE
            } else {
                scale.colour(v)
            };
        }
    }
    draw_legend(&mut out, h, scale);
    if let Some(mpp) = metres_per_pixel {
        draw_scale_bar(&mut out, h + FALSE_COLOUR_LEGEND_HEIGHT, mpp);
    }
    out
}

/// The legend: the palette bar (its pixel x shows the value at `x / (w − 1)`), ticks and
/// their labels, and the unit at the right end.
fn draw_legend(out: &mut DisplayImage, top: usize, scale: &FalseColourScale) {
    let w = out.width();
    if w < 2 {
        return;
    }
    for y in top + 2..top + 10 {
        for x in 0..w {
            out[(x, y)] = palette(x as f32 / (w - 1) as f32);
        }
    }
    let unit = scale.quantity.unit();
    let unit_x = w.saturating_sub(unit.len() * 4);
    let mut next_free = 0usize;
    for v in scale.ticks() {
        let x = ((scale.position(v) * (w - 1) as f32).round() as usize).min(w - 1);
        for y in top + 10..top + 12 {
            out[(x, y)] = [255, 255, 255];
        }
        let text = label(v);
        let width = text.len() * 4 - 1;
        let at = x.saturating_sub(width / 2).min(w.saturating_sub(width));
        if at >= next_free && at + width + 4 <= unit_x {
            draw_text(out, at, top + 13, &text);
            next_free = at + width + 4;
        }
    }
    draw_text(out, unit_x, top + 13, unit);
}

/// A round length of at most a third of the image, drawn as a bar and labelled in metres.
fn draw_scale_bar(out: &mut DisplayImage, top: usize, metres_per_pixel: f32) {
    let w = out.width();
    let longest = w as f32 / 3.0 * metres_per_pixel;
    if !(longest > 0.0 && longest.is_finite()) {
        return;
    }
    let decade = 10f32.powf(longest.log10().floor());
    let metres = [5.0, 2.0, 1.0].into_iter().map(|m| m * decade).find(|&v| v <= longest).unwrap_or(decade);
    let pixels = ((metres / metres_per_pixel).round() as usize).clamp(1, w.saturating_sub(2).max(1));
    for y in top + 4..top + 8 {
        for x in 2..2 + pixels {
            if x < w {
                out[(x, y)] = [255, 255, 255];
            }
        }
    }
    draw_text(out, 2, top + 11, &format!("{} m", label(metres)));
}

/// A tick's label: as few digits as it needs.
fn label(v: f32) -> String {
    if v >= 100.0 || v == v.round() { format!("{v:.0}") } else { format!("{v}") }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_place_values_and_round_their_ends() {
        let linear = FalseColourScale::linear_to(530.0, Quantity::Illuminance);
        assert_eq!(linear.high, 1000.0);
        assert_eq!(linear.ticks(), vec![0.0, 200.0, 400.0, 600.0, 800.0, 1000.0]);
        assert!((linear.position(250.0) - 0.25).abs() < 1e-6);
        let log = FalseColourScale::logarithmic_over(3.0, 4600.0, Quantity::Luminance);
        assert_eq!((log.low, log.high), (1.0, 10_000.0));
        assert!((log.position(100.0) - 0.5).abs() < 1e-6);
        assert!((log.value_at(0.75) - 1000.0).abs() < 0.1);
        assert_eq!(palette(0.0), [40, 20, 100]);
        assert_eq!(palette(1.0), [220, 30, 30]);
    }

    #[test]
    fn isolines_run_where_the_values_cross_a_level() {
        let ramp = GrayImage::from_fn(100, 10, |x, _| x as f32 * 10.0);
        let scale = FalseColourScale::linear_to(1000.0, Quantity::Illuminance);
        let picture = false_colour(&ramp, &scale, &[500.0], Some(0.1));
        assert_eq!(picture.height(), 10 + 2 * FALSE_COLOUR_LEGEND_HEIGHT);
        // 490 | 500: the line is on x = 49, and only there.
        for x in 0..100 {
            assert_eq!(picture[(x, 5)] == ISOLINE, x == 49, "x = {x}");
        }
        assert_eq!(picture[(20, 5)], scale.colour(200.0));
        // The legend's bar shows the scale: x = 99 · t is the value at t.
        assert_eq!(picture[(99, 10 + 5)], palette(1.0));
        // The scale bar: 1 m of 0.1 m pixels is 10 pixels... at most a third of 100 pixels
        // is 3.33 m: 2 m, 20 pixels long.
        let bar = (0..100).filter(|&x| picture[(x, 10 + FALSE_COLOUR_LEGEND_HEIGHT + 5)] == [255, 255, 255]).count();
        assert_eq!(bar, 20);
    }
}
