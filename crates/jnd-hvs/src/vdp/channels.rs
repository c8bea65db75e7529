//! The VDP's second stage: the channel loop. Each channel of the decomposition is cut out of
//! the pair's spectrum, transformed back on its level's grid, and handed row by row to a
//! [`ChannelSink`], which turns band values into detection exponents and adds them up.
//!
//! The loop knows nothing of CSFs or masking: the VDP's sink applies a sensitivity that
//! varies with the local adaptation luminance, the animation quality metric's a sensitivity
//! that varies with the local retinal velocity, both per band and pixel. Channels run one
//! after another, each one's transform and rows spread over the threads, so each pixel's
//! exponent is summed in a fixed order (the same bits at any thread count) and peak memory
//! is one channel buffer.

use rayon::prelude::*;
use rustfft::num_complex::Complex32;

use super::plan::{BandPlan, Level, Plan, Workspace};
use crate::fft2::OutRows;

/// What a metric does with each channel's band values.
pub(crate) trait ChannelSink: Sync {
    /// Adds the detection exponents of `lines[k][x0..x0 + out.len()]` — row `y` of the
    /// level's grid of channel `channels.first + k` — the reference's band value in the real
    /// part and the test's in the imaginary part — to `out`, channel by channel in that
    /// order.
    fn accumulate_rows(&self, channels: Channels<'_>, y: usize, lines: &[&[Complex32]], x0: usize, out: &mut [f32]);

    /// Whether the sink needs each band whole (for a spatial filter across rows) rather
    /// than row by row.
    fn needs_whole_band(&self) -> bool {
        false
    }

    /// Adds the exponents of a whole band of channel `channel.first` (`values`, the level's
    /// grid, row-major) to `out`, whose rows are the level's rows `out.first_row..` and
    /// columns the level's `x0..`.
    fn accumulate_band(&self, _channel: Channels<'_>, _values: &[Complex32], _out: OutRows<'_, f32>, _x0: usize) {
        unreachable!("a sink that asks for whole bands implements accumulate_band")
    }
}

/// Consecutive channels of one band handed to a sink: the first's index into the plan's
/// channels, their band and its level.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Channels<'a> {
    /// The first channel's index into the plan's channels.
    pub first: usize,
    /// The band of all of them.
    pub band: &'a BandPlan,
    /// The band's level.
    pub level: &'a Level,
}

/// Runs every channel of `plan` through `sink`, leaving the summed exponent of the image
/// region in `image_exponent` (`width × height`, zeroed here). Where the plan pairs
/// channels ([`Plan::pairs`]), two orientations of one band are transformed
/// together, so each row of exponents is read and written once for both; the sum per pixel
/// runs in channel order either way, so the result does not depend on it.
pub(crate) fn run_channels(plan: &Plan, ws: &mut Workspace, image_exponent: &mut [f32], sink: &impl ChannelSink) {
    image_exponent.fill(0.0);
    ws.coarse_exponent.iter_mut().for_each(|e| e.fill(0.0));
    let Workspace { spectrum, channel, second_channel, coarse_exponent } = ws;
    let whole = sink.needs_whole_band();
    let mut band_values: Vec<Complex32> =
        if whole { vec![Complex32::default(); plan.pw * plan.ph] } else { Vec::new() };
    for group in channel_groups(plan, plan.pairs && !whole) {
        let c = group.start;
        let cp = &plan.channels[c];
        let band = &plan.bands[cp.band];
        let level = &plan.levels[band.level];
        let (qw, qh) = (level.fft.width, level.fft.height);
        // Level 0 writes only the image's rows and columns; a decimated level its whole grid,
        // upsampled afterwards.
        let (out, out_width, x0, y0): (&mut [f32], usize, usize, usize) = if band.level == 0 {
            (&mut *image_exponent, plan.width, plan.mx, plan.my)
        } else {
            (&mut coarse_exponent[band.level - 1], qw, 0, 0)
        };
        let prepare = |g: usize, kx, row: Option<&mut [Complex32]>, mirror: Option<&mut [Complex32]>| {
            plan.fill_rows(&plan.channels[c + g], kx, row, mirror, spectrum)
        };
        let buffers = [&mut channel[..], &mut second_channel[..]];
        let channels = Channels { first: c, band, level };
        let out = OutRows { values: out, width: out_width, first_row: y0 };
        if whole {
            let values = &mut band_values[..qw * qh];
            let grid = OutRows { values: &mut *values, width: qw, first_row: 0 };
            inverse_group(plan, group, buffers, prepare, grid, |_, lines, o| o.copy_from_slice(lines[0]));
            sink.accumulate_band(channels, values, out, x0);
        } else {
            inverse_group(plan, group, buffers, prepare, out, |y, lines, o| {
                sink.accumulate_rows(channels, y, lines, x0, o)
            });
        }
    }
    for (level, e) in plan.levels.iter().skip(1).zip(coarse_exponent.iter()) {
        upsample_add(e, level, image_exponent, plan);
    }
}

/// The plan's channels in the groups that are transformed together: pairs of consecutive
/// channels of one band where `pairs`, else one at a time.
pub(crate) fn channel_groups(plan: &Plan, pairs: bool) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
    let mut next = 0;
    std::iter::from_fn(move || {
        let c = next;
        let channels = &plan.channels;
        (c < channels.len()).then(|| {
            let paired = pairs && channels.get(c + 1).is_some_and(|n| n.band == channels[c].band);
            next = c + 1 + usize::from(paired);
            c..next
        })
    })
}

/// The inverse transforms of the channels of `group` (one, or two of one band, in the first
/// and second of `buffers`), through [`crate::fft2::Fft2::inverse_fused`] on their level's
/// grid: `prepare(g, kx, row, mirror)` fills the group's channel g, and
/// `finish(y, lines, out_row)` takes row y of each.
pub(crate) fn inverse_group<T: Send>(
    plan: &Plan,
    group: std::ops::Range<usize>,
    buffers: [&mut [Complex32]; 2],
    prepare: impl Fn(usize, usize, Option<&mut [Complex32]>, Option<&mut [Complex32]>) + Sync,
    out: OutRows<'_, T>,
    finish: impl Fn(usize, &[&[Complex32]], &mut [T]) + Sync,
) {
    let [first, second] = buffers;
    let level = &plan.levels[plan.bands[plan.channels[group.start].band].level];
    let rows = |c: usize| &plan.channels[c].rows[..];
    let fft = &level.fft;
    if group.len() == 2 {
        let rows = [rows(group.start), rows(group.start + 1)];
        fft.inverse_fused([first, second], rows, prepare, out, |y, l, o| finish(y, &l, o));
    } else {
        fft.inverse_fused([first], [rows(group.start)], prepare, out, |y, l, o| finish(y, &l, o));
    }
}

/// Adds the bilinear (periodic) upsampling of a level's exponents to the image region.
fn upsample_add(coarse: &[f32], level: &Level, image: &mut [f32], plan: &Plan) {
    let (qw, qh, d) = (level.fft.width, level.fft.height, level.d);
    let inv = 1.0 / d as f32;
    let xs: Vec<(usize, usize, f32)> =
        (plan.mx..plan.mx + plan.width).map(|x| (x / d, (x / d + 1) % qw, (x % d) as f32 * inv)).collect();
    image.par_chunks_mut(plan.width).enumerate().for_each(|(row, out_row)| {
        let y = row + plan.my;
        let (v0, fv) = (y / d, (y % d) as f32 * inv);
        let v1 = (v0 + 1) % qh;
        let (r0, r1) = (&coarse[v0 * qw..][..qw], &coarse[v1 * qw..][..qw]);
        for (out, &(u0, u1, fu)) in out_row.iter_mut().zip(&xs) {
            let top = r0[u0] + fu * (r0[u1] - r0[u0]);
            let bottom = r1[u0] + fu * (r1[u1] - r1[u0]);
            *out += top + fv * (bottom - top);
        }
    });
}
