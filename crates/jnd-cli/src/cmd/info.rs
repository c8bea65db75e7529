//! `jnd info FILE`: what an image holds, per layer.

use std::path::PathBuf;

use jnd_image::{Format, GrayImage, ReadLimits};
use serde_json::json;

use crate::failure::Failure;

/// Flags of `jnd info`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The image (.exr, .hdr, .png, .jpg) or scene (.gltf, .glb).
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// The display PNG/JPEG values are shown on.
    #[command(flatten)]
    pub display: super::DisplayArgs,
}

struct LayerSummary {
    name: String,
    channels: &'static str,
    luminance: GrayImage,
    nan: usize,
    infinite: usize,
    first_bad: Option<(usize, usize)>,
    /// Depth pixels at [`jnd_image::MISS_DEPTH`]: rays that hit nothing, kept out of the
    /// statistics.
    misses: usize,
}

/// Runs `jnd info`.
pub fn run(args: &Args, limits: &ReadLimits, scenes: &jnd_scene::LoadOptions) -> Result<(), Failure> {
    let path = &args.file;
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("gltf" | "glb")) {
        return scene_info(args, scenes);
    }
    let format =
        Format::from_path(path).ok_or_else(|| jnd_image::ImageError::UnknownExtension { path: path.clone() })?;
    let display = args.display.model()?;
    let layers: Vec<LayerSummary> = if format == Format::Exr {
        jnd_image::read_exr_layers(path, limits)?
            .into_iter()
            .map(|l| {
                let nf = match &l.pixels {
                    jnd_image::LayerPixels::Rgb(i) => i.non_finite(),
                    jnd_image::LayerPixels::Gray(i) => i.non_finite(),
                };
                let channels = if matches!(l.pixels, jnd_image::LayerPixels::Rgb(_)) { "RGB" } else { "one channel" };
                summary(l.name, channels, l.pixels.to_gray(), nf)
            })
            .collect()
    } else {
        let img = jnd_image::read_image(path, limits)?;
        let nf = img.rgb.non_finite();
        vec![summary(String::new(), "RGB", img.luminance(&display), nf)]
    };
    let (w, h) = layers.first().map_or((0, 0), |l| (l.luminance.width(), l.luminance.height()));
    let units = if matches!(format, Format::Png | Format::Jpeg) {
        format!("cd/m² on a {} cd/m² display (black {} cd/m²)", display.peak_luminance, display.black_level)
    } else {
        "cd/m²".to_string()
    };
    if args.json {
        let layer_json: Vec<_> = layers
            .iter()
            .map(|l| {
                let s = l.luminance.luminance_stats();
                let ids = is_id_layer(&l.name);
                json!({
                    "name": l.name,
                    "channels": l.channels,
                    "min_luminance": s.map(|s| s.min),
                    "max_luminance": s.map(|s| s.max),
                    "mean_luminance": s.filter(|_| !ids).map(|s| s.mean),
                    "log_mean_luminance": s.filter(|_| !ids).map(|s| s.log_mean),
                    "distinct_ids": ids.then(|| distinct(&l.luminance)),
                    "nan_pixels": l.nan,
                    "infinite_pixels": l.infinite,
                    "first_non_finite": l.first_bad.map(|(x, y)| json!([x, y])),
                    "misses": l.misses,
                })
            })
            .collect();
        let out = json!({
            "file": path.display().to_string(),
            "format": format.label(),
            "width": w,
            "height": h,
            "units": units,
            "layers": layer_json,
        });
        println!("{out}");
        return Ok(());
    }
    println!("{}: {} image, {w} × {h} pixels, {} layer(s)", path.display(), format.label(), layers.len());
    for l in &layers {
        let name = if l.name.is_empty() { String::from("(unnamed)") } else { l.name.clone() };
        // A single channel may hold lux, metres or probabilities: its values are shown unnamed.
        let (quantity, unit) = if l.channels == "RGB" { ("luminance", units.as_str()) } else { ("values", "") };
        match l.luminance.luminance_stats() {
            Some(s) if is_id_layer(&l.name) => println!(
                "  {name} [{}]: ids {} to {}, {} distinct (0 is none)",
                l.channels,
                readable(s.min.into()),
                readable(s.max.into()),
                distinct(&l.luminance)
            ),
            Some(s) => println!(
                "  {name} [{}]: {quantity} min {}, max {}, mean {}, log-mean {} {unit}",
                l.channels,
                readable(s.min.into()),
                readable(s.max.into()),
                readable(s.mean),
                readable(s.log_mean)
            ),
            None => println!("  {name} [{}]: no finite pixels", l.channels),
        }
        println!(
            "    NaN pixels: {}, infinite pixels: {}{}{}",
            l.nan,
            l.infinite,
            l.first_bad.map(|(x, y)| format!(" (first at x={x}, y={y})")).unwrap_or_default(),
            if l.misses > 0 { format!(", rays that hit nothing: {}", l.misses) } else { String::new() }
        );
    }
    Ok(())
}

/// Item buffers (`object_id`, `material_id`…) hold labels: their mean is meaningless.
fn is_id_layer(name: &str) -> bool {
    name == "id" || name.ends_with("_id") || name.ends_with(".id")
}

fn distinct(ids: &GrayImage) -> usize {
    ids.pixels().iter().filter(|v| v.is_finite()).map(|v| v.to_bits()).collect::<std::collections::HashSet<_>>().len()
}

/// A number as a person reads it: four significant digits, in plain notation from 10⁻³ to
/// 10⁶ (`4.405`, `10091`, `0.0125`), in scientific notation beyond (`1.235e7`).
pub fn readable(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || !a.is_finite() {
        return format!("{x}");
    }
    if !(1e-3..1e6).contains(&a) {
        return format!("{x:.3e}");
    }
    let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
    let plain = format!("{x:.decimals$}");
    if plain.contains('.') { plain.trim_end_matches('0').trim_end_matches('.').to_string() } else { plain }
}

fn summary(
    name: String,
    channels: &'static str,
    luminance: GrayImage,
    nf: Option<jnd_image::NonFinite>,
) -> LayerSummary {
    let is_depth = name == "depth" || name.ends_with(".depth") || name == "Z";
    let misses = if is_depth { luminance.pixels().iter().filter(|&&d| d >= jnd_image::MISS_DEPTH).count() } else { 0 };
    let luminance =
        if misses > 0 { luminance.map(|d| if d >= jnd_image::MISS_DEPTH { f32::NAN } else { d }) } else { luminance };
    LayerSummary {
        name,
        channels,
        misses,
        luminance,
        nan: nf.map_or(0, |n| n.nan_pixels),
        infinite: nf.map_or(0, |n| n.infinite_pixels),
        first_bad: nf.map(|n| n.first),
    }
}

/// `jnd info SCENE.gltf`.
fn scene_info(args: &Args, scenes: &jnd_scene::LoadOptions) -> Result<(), Failure> {
    use jnd_scene::{Kind, Light, Projection};
    let scene = super::load_scene(&args.file, scenes)?;
    let mut kinds = [0usize; 3];
    let mut emissive = 0;
    let used: std::collections::BTreeSet<u32> = scene.triangles().iter().map(|t| t.material).collect();
    for m in used.iter().map(|&i| &scene.materials()[i as usize]) {
        kinds[match m.material.kind() {
            Kind::Diffuse => 0,
            Kind::Specular => 1,
            Kind::Glossy => 2,
        }] += 1;
        emissive += usize::from(jnd_image::luminance(m.emission) > 0.0);
    }
    let names = ["point", "spot", "directional", "emissive", "goniometric"];
    let mut count = [0usize; 5];
    let mut lumens = [0f64; 5];
    let mut lux = 0f64;
    let mut emitters = std::collections::BTreeSet::new();
    for l in scene.lights() {
        let k = match l {
            Light::Point { .. } => 0,
            Light::Spot { .. } => 1,
            Light::Directional { illuminance, .. } => {
                lux += f64::from(jnd_image::luminance(*illuminance));
                2
            }
            Light::Area { triangle, .. } => {
                let t = &scene.triangles()[*triangle as usize];
                emitters.insert((t.object, t.material));
                3
            }
            Light::Goniometric { .. } => 4,
        };
        count[k] += 1;
        lumens[k] += l.flux().unwrap_or(0.0);
    }
    // An area light is an emissive object, however many triangles it has.
    count[3] = emitters.len();
    let each_light = light_list(&scene);
    let b = scene.bounds();
    let cameras: Vec<&str> = scene.cameras().iter().map(|c| c.name.as_str()).collect();
    let describe = |c: &jnd_scene::Camera| match c.projection {
        Projection::Perspective { vertical_fov } => {
            format!("perspective, {:.1}° vertical field of view", vertical_fov.to_degrees())
        }
        Projection::Orthographic { half_height } => format!("orthographic, {:.3} m high", 2.0 * half_height),
    };
    if args.json {
        let light_kinds: Vec<_> = (0..5)
            .filter(|&k| count[k] > 0)
            .map(|k| {
                if k == 2 {
                    json!({"kind": names[k], "count": count[k], "lux": lux})
                } else {
                    json!({"kind": names[k], "count": count[k], "lumens": lumens[k]})
                }
            })
            .collect();
        println!(
            "{}",
            json!({
                "file": args.file.display().to_string(),
                "triangles": scene.triangles().len(),
                "materials": {"diffuse": kinds[0], "specular": kinds[1], "glossy": kinds[2], "emissive": emissive},
                "lights": each_light.iter().map(|l| l.json.clone()).collect::<Vec<_>>(),
                "light_kinds": light_kinds,
                "total_lumens": scene.total_flux(),
                "cameras": cameras,
                "camera_views": scene.cameras().iter().map(|c| {
                    let mut v = json!({
                        "name": c.name,
                        "position": c.position.to_array(),
                        "forward": c.forward.to_array(),
                        "aspect_ratio": c.aspect_ratio,
                    });
                    match c.projection {
                        Projection::Perspective { vertical_fov } => {
                            v["kind"] = json!("perspective");
                            v["vertical_fov_deg"] = json!(vertical_fov.to_degrees());
                        }
                        Projection::Orthographic { half_height } => {
                            v["kind"] = json!("orthographic");
                            v["height_m"] = json!(2.0 * half_height);
                        }
                    }
                    v
                }).collect::<Vec<_>>(),
                "bounds": {"min": b.min.to_array(), "max": b.max.to_array()},
            })
        );
        return Ok(());
    }
    println!("{}: glTF scene, {} triangles", args.file.display(), scene.triangles().len());
    println!(
        "  materials in use: {} diffuse, {} specular, {} glossy ({} emissive)",
        kinds[0], kinds[1], kinds[2], emissive
    );
    for k in (0..5).filter(|&k| count[k] > 0) {
        if k == 2 {
            println!("  lights: {} directional, {lux:.1} lux in all", count[k]);
        } else {
            println!("  lights: {} {}, {:.1} lm in all", count[k], names[k], lumens[k]);
        }
    }
    for l in &each_light {
        println!("    {}", l.text);
    }
    println!("  total flux: {:.1} lm", scene.total_flux());
    if scene.cameras().is_empty() {
        println!("  cameras: none (a default camera frames the scene)");
    }
    for c in scene.cameras() {
        println!("  camera {:?}: {}", c.name, describe(c));
    }
    println!(
        "  bounds: ({:.3}, {:.3}, {:.3}) to ({:.3}, {:.3}, {:.3}) m",
        b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
    );
    Ok(())
}

/// One light as `info` lists it.
struct Listed {
    text: String,
    json: serde_json::Value,
}

/// Every light of `scene` one by one (name, kind, position, aim, candela, lumens, colour),
/// and every emissive object as one emitter.
fn light_list(scene: &jnd_scene::Scene) -> Vec<Listed> {
    use jnd_scene::Light;
    let v3 = |v: glam::Vec3| format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z);
    let split = |rgb: [f32; 3]| {
        let y = jnd_image::luminance(rgb);
        (y, if y > 0.0 { rgb.map(|c| c / y) } else { [1.0; 3] })
    };
    let tint = |colour: [f32; 3]| {
        if colour.iter().all(|c| (c - 1.0).abs() < 1e-3) {
            String::new()
        } else {
            format!(", colour ({:.2}, {:.2}, {:.2})", colour[0], colour[1], colour[2])
        }
    };
    let mut listed = Vec::new();
    let mut emitters: std::collections::BTreeMap<(u32, u32), (usize, f64, f64)> = Default::default();
    for (i, light) in scene.lights().iter().enumerate() {
        let name = scene.light_name(i).map_or_else(|| format!("light {i}"), String::from);
        let lumens = light.flux();
        let lm = lumens.map_or(String::new(), |f| format!(", {f:.1} lm"));
        let (text, json) = match light {
            Light::Point { position, intensity } => {
                let (cd, colour) = split(*intensity);
                (
                    format!("light {name:?}: point at {} m, {cd:.1} cd{lm}{}", v3(*position), tint(colour)),
                    json!({"name": name, "kind": "point", "position": position.to_array(), "candela": cd, "lumens": lumens, "colour": colour}),
                )
            }
            Light::Spot { position, direction, intensity, cos_inner, cos_outer } => {
                let (cd, colour) = split(*intensity);
                let (inner, outer) = (cos_inner.acos().to_degrees(), cos_outer.acos().to_degrees());
                (
                    format!(
                        "light {name:?}: spot at {} m aimed {}, {cd:.1} cd on its axis, cone {inner:.1}° to {outer:.1}°{lm}{}",
                        v3(*position),
                        v3(*direction),
                        tint(colour)
                    ),
                    json!({"name": name, "kind": "spot", "position": position.to_array(), "direction": direction.to_array(),
                           "candela": cd, "inner_cone_deg": inner, "outer_cone_deg": outer, "lumens": lumens, "colour": colour}),
                )
            }
            Light::Directional { direction, illuminance } => {
                let (lux, colour) = split(*illuminance);
                (
                    format!("light {name:?}: directional towards {}, {lux:.1} lx{}", v3(*direction), tint(colour)),
                    json!({"name": name, "kind": "directional", "direction": direction.to_array(), "lux": lux, "colour": colour}),
                )
            }
            Light::Goniometric { position, orientation, tint: t, .. } => {
                let (_, colour) = split(*t);
                let aim = (*orientation * glam::Vec3::NEG_Z).normalize();
                let cd = light.max_intensity();
                (
                    format!(
                        "light {name:?}: IES profile at {} m aimed {}, {cd:.1} cd at most{lm}{}",
                        v3(*position),
                        v3(aim),
                        tint(colour)
                    ),
                    json!({"name": name, "kind": "goniometric", "position": position.to_array(), "direction": aim.to_array(),
                           "max_candela": cd, "lumens": lumens, "colour": colour, "ies": true}),
                )
            }
            Light::Area { triangle, luminance, .. } => {
                let t = &scene.triangles()[*triangle as usize];
                let e = emitters.entry((t.object, t.material)).or_default();
                let area = f64::from(t.area());
                *e = (e.0 + 1, e.1 + f64::from(jnd_image::luminance(*luminance)) * area, e.2 + area);
                continue;
            }
        };
        listed.push(Listed { text, json });
    }
    for ((_, material), (triangles, weighted, area)) in emitters {
        let name = scene.materials()[material as usize].name.clone();
        let luminance = weighted / area.max(1e-30);
        let lumens = std::f64::consts::PI * weighted;
        listed.push(Listed {
            text: format!(
                "emissive {name:?}: {triangles} triangles, {area:.3} m², {luminance:.1} cd/m² on average, {lumens:.1} lm"
            ),
            json: json!({"name": name, "kind": "emissive", "triangles": triangles, "area_m2": area, "luminance": luminance, "lumens": lumens}),
        });
    }
    listed
}

#[cfg(test)]
mod tests {
    use super::readable;

    #[test]
    fn numbers_read_as_a_person_writes_them() {
        let cases = [
            (4.4051, "4.405"),
            (10091.2, "10091"),
            (0.0125, "0.0125"),
            (2.0, "2"),
            (32.0, "32"),
            (0.65340, "0.6534"),
            (-1.5, "-1.5"),
            (0.0, "0"),
            (12_345_678.0, "1.235e7"),
            (0.000_2, "2.000e-4"),
        ];
        for (x, text) in cases {
            assert_eq!(readable(x), text, "{x}");
        }
    }
}
