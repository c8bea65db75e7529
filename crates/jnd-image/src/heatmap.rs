//! Heat maps of detection probability, the picture a person looks at first.
//!
//! [`heat_map`] colours a probability map (0…1) with a sequential palette that turns warm
//! where a difference becomes visible, blended over an optional dimmed grey copy of the
//! reference so that the differences can be located in the scene. Below the image a legend
//! strip shows the palette from 0 to 1 with marks at the VDP's two decision levels:
//! [`THRESHOLD_1JND`] (P = 0.75) and [`THRESHOLD_2JND`] (P = 0.9375).

use crate::{DisplayImage, GrayImage, Image, Rgb8};

/// Detection probability of one just-noticeable difference.
pub const THRESHOLD_1JND: f32 = 0.75;
/// Detection probability of two JNDs, `1 − (1 − 0.75)²`.
pub const THRESHOLD_2JND: f32 = 0.9375;

/// Palette stops (probability, sRGB colour): cool and dark where nothing is seen, yellow at
/// threshold, red at 2 JND and beyond.
const STOPS: [(f32, [f32; 3]); 6] = [
    (0.0, [30.0, 20.0, 80.0]),
    (0.375, [40.0, 110.0, 220.0]),
    (0.6, [40.0, 200.0, 160.0]),
    (THRESHOLD_1JND, [250.0, 220.0, 40.0]),
    (THRESHOLD_2JND, [230.0, 40.0, 20.0]),
    (1.0, [150.0, 0.0, 60.0]),
];

/// The palette colour of probability `p` (clamped to 0…1; NaN shows as 0).
pub fn probability_colour(p: f32) -> Rgb8 {
    between_stops(&STOPS, p)
}

/// The colour at `t` (clamped to 0…1; NaN as 0) of a palette given by its stops (position,
/// sRGB), interpolated linearly between them.
pub(crate) fn between_stops(stops: &[(f32, [f32; 3])], t: f32) -> Rgb8 {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let i = stops.iter().rposition(|s| s.0 <= t).unwrap_or(0).min(stops.len() - 2);
    let ((t0, c0), (t1, c1)) = (stops[i], stops[i + 1]);
    let f = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    std::array::from_fn(|k| (c0[k] + f * (c1[k] - c0[k])).round() as u8)
}

/// Height of the legend strip in pixels.
pub const LEGEND_HEIGHT: usize = 20;

/// Colours `probability`, over `background` when given, and appends the legend strip.
///
/// `background` holds display code values in [0, 1] (for example the tone-mapped
/// reference luminance) and must match the map's size; it is shown grey at half intensity,
/// and the palette covers it in proportion to the probability (fully from P = 0.5 on).
///
/// # Panics
/// When `background` differs in size from `probability`.
pub fn heat_map(probability: &GrayImage, background: Option<&GrayImage>) -> DisplayImage {
    if let Some(bg) = background {
        assert!(bg.same_size(probability), "heat map background must match the probability map");
    }
    let (w, h) = (probability.width(), probability.height());
    let mut out = Image::new(w, h + LEGEND_HEIGHT, [0u8; 3]);
    for y in 0..h {
        for x in 0..w {
            let p = probability[(x, y)];
            let colour = probability_colour(p);
            out[(x, y)] = match background {
                None => colour,
                Some(bg) => {
                    let grey = 0.5 * 255.0 * bg[(x, y)].clamp(0.0, 1.0);
                    let a = if p.is_nan() { 0.0 } else { (2.0 * p).clamp(0.0, 1.0) };
                    colour.map(|c| (grey + a * (f32::from(c) - grey)).round() as u8)
                }
            };
        }
    }
    draw_legend(&mut out, h);
    out
}

/// The legend: a palette bar, ticks at 0.75 and 0.9375, and their values where they fit.
fn draw_legend(out: &mut DisplayImage, top: usize) {
    let w = out.width();
    if w < 2 {
        return;
    }
    let x_of = |p: f32| ((p * (w - 1) as f32).round() as usize).min(w - 1);
    for y in top..top + LEGEND_HEIGHT {
        for x in 0..w {
            out[(x, y)] = [16, 16, 16];
        }
    }
    for y in top + 2..top + 10 {
        for x in 0..w {
            out[(x, y)] = probability_colour(x as f32 / (w - 1) as f32);
        }
    }
    for p in [THRESHOLD_1JND, THRESHOLD_2JND] {
        for y in top + 1..top + 12 {
            out[(x_of(p), y)] = [255, 255, 255];
        }
    }
    let labels = [(0.0, "0"), (THRESHOLD_1JND, "0.75"), (THRESHOLD_2JND, "0.9375"), (1.0, "1")];
    let mut next_free = 0usize;
    for (p, text) in labels {
        let width = text.len() * 4 - 1;
        let x = x_of(p).saturating_sub(width / 2).min(w.saturating_sub(width));
        if x < next_free || x + width > w {
            continue;
        }
        draw_text(out, x, top + 13, text);
        next_free = x + width + 4;
    }
}

/// 3×5 pixel glyphs for digits, the decimal point and the letters of the units, one row
/// per 3-bit number.
fn glyph(c: char) -> [u8; 5] {
    match c {
        ' ' => [0, 0, 0, 0, 0],
        'l' => [4, 4, 4, 4, 6],
        'x' => [0, 5, 2, 5, 5],
        'c' => [0, 7, 4, 4, 7],
        'd' => [1, 1, 7, 5, 7],
        'm' => [0, 7, 7, 5, 5],
        '/' => [1, 1, 2, 4, 4],
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        _ => [0, 0, 0, 0, 2],
    }
}

/// Writes `text` in white from (x0, y0), 4 pixels per character.
pub(crate) fn draw_text(out: &mut DisplayImage, x0: usize, y0: usize, text: &str) {
    for (i, c) in text.chars().enumerate() {
        for (row, bits) in glyph(c).iter().enumerate() {
            for col in 0..3 {
                let (x, y) = (x0 + 4 * i + col, y0 + row);
                if bits & (4 >> col) != 0 && x < out.width() && y < out.height() {
                    out[(x, y)] = [255, 255, 255];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palette_passes_through_its_stops_and_warms_with_probability() {
        assert_eq!(probability_colour(THRESHOLD_1JND), [250, 220, 40]);
        assert_eq!(probability_colour(THRESHOLD_2JND), [230, 40, 20]);
        assert_eq!(probability_colour(f32::NAN), probability_colour(0.0));
        // cool (blue above red) where nothing is seen, warm (red over twice blue) from threshold on
        for i in 0..=100 {
            let p = i as f32 / 100.0;
            let [r, _, b] = probability_colour(p).map(i32::from);
            if p < 0.5 {
                assert!(b > r, "P = {p}: {r} {b}");
            } else if p >= THRESHOLD_1JND {
                assert!(r > 2 * b, "P = {p}: {r} {b}");
            }
        }
    }

    #[test]
    fn legend_is_appended_with_ticks() {
        let map = heat_map(&GrayImage::new(200, 50, 0.0), None);
        assert_eq!((map.width(), map.height()), (200, 50 + LEGEND_HEIGHT));
        let x = (0.75f32 * 199.0).round() as usize;
        assert_eq!(map[(x, 50 + 5)], [255, 255, 255]);
    }

    #[test]
    fn zero_probability_shows_the_dimmed_background() {
        let bg = GrayImage::new(8, 8, 1.0);
        let map = heat_map(&GrayImage::new(8, 8, 0.0), Some(&bg));
        assert_eq!(map[(3, 3)], [128, 128, 128]);
        let hot = heat_map(&GrayImage::new(8, 8, 1.0), Some(&bg));
        assert_eq!(hot[(3, 3)], probability_colour(1.0));
    }
}
