//! Compositing two warped keyframes into an inbetween frame, with occlusion by depth
//! (K. Myszkowski, "Perception-based global illumination, rendering, and animation
//! techniques", 2002, §2.3.1, step 5a).
//!
//! Where both warps cover a pixel, the nearer surface wins; on the same surface (distances
//! within [`SAME_SURFACE`]) the two are blended with weights
//! `1 − s` and `s`, s the frame's position between the keyframes, so the frame nearer a
//! keyframe takes more of it and the sequence does not jump. Where only one warp covers a
//! pixel it is taken, unless the other warp has a silhouette in front of it there (an empty
//! pixel with a nearer depth); where neither does, the pixel stays a hole for the tracer.

use crate::warp::{SAME_SURFACE, Warped};

/// Composites `a` (the earlier keyframe warped) and `b` (the later one) at position
/// `s ∈ [0, 1]` between them. Both must be warped into the same camera and size.
pub fn composite(a: &Warped, b: &Warped, s: f32) -> Warped {
    let mut out = a.clone();
    for i in 0..a.filled.len() {
        let (fa, fb) = (a.filled[i], b.filled[i]);
        let take_b = || (b.colour.pixels()[i], b.depth.pixels()[i], b.item.pixels()[i]);
        let (da, db) = (a.depth.pixels()[i], b.depth.pixels()[i]);
        // An empty pixel with a depth is a silhouette of its keyframe: what the other warp
        // puts behind it is hidden there, and the pixel stays a hole.
        let hidden = |d: f32, edge: f32| d > edge * (1.0 + SAME_SURFACE);
        let (colour, depth, item) = match (fa, fb) {
            (false, false) => continue,
            (true, false) => {
                if hidden(da, db) {
                    out.filled[i] = false;
                    out.colour.pixels_mut()[i] = [0.0; 3];
                    out.depth.pixels_mut()[i] = db;
                }
                continue;
            }
            (false, true) if hidden(db, da) => continue,
            (false, true) => take_b(),
            (true, true) => {
                let same = (da.is_infinite() && db.is_infinite()) || (da - db).abs() <= SAME_SURFACE * da.min(db);
                if same {
                    let (ca, cb) = (a.colour.pixels()[i], b.colour.pixels()[i]);
                    let mixed = std::array::from_fn(|k| (1.0 - s) * ca[k] + s * cb[k]);
                    (mixed, da.min(db), if s < 0.5 { a.item.pixels()[i] } else { b.item.pixels()[i] })
                } else if db < da {
                    take_b()
                } else {
                    continue;
                }
            }
        };
        out.colour.pixels_mut()[i] = colour;
        out.depth.pixels_mut()[i] = depth;
        out.item.pixels_mut()[i] = item;
        out.filled[i] = true;
    }
    out
}
