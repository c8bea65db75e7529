//! glTF import: transforms, lights, materials, and bad files.

use std::path::{Path, PathBuf};

use glam::{Quat, Vec2, Vec3};
use jnd_scene::{Light, Scene, SceneError};
use serde_json::{Value, json};

mod common;
use common::workspace_scene;

fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n =
            (u32::from(c[0]) << 16) | (u32::from(*c.get(1).unwrap_or(&0)) << 8) | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A glTF document with one mesh of `positions` (and `indices`), `extra` merged into the
/// root, the mesh's node carrying `node`.
fn document(positions: &[[f32; 3]], indices: &[u32], node: Value, extra: Value, buffer_uri: Option<&str>) -> Value {
    let mut bytes: Vec<u8> = positions.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
    let pos_len = bytes.len();
    bytes.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    let finite: Vec<&[f32; 3]> = positions.iter().filter(|p| p.iter().all(|v| v.is_finite())).collect();
    let min: Vec<f32> = (0..3).map(|k| finite.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min)).collect();
    let max: Vec<f32> = (0..3).map(|k| finite.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max)).collect();
    let uri =
        buffer_uri.map_or_else(|| format!("data:application/octet-stream;base64,{}", base64(&bytes)), String::from);
    let mut node = node;
    node["mesh"] = json!(0);
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [node],
        "meshes": [{"name": "walls", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "materials": [{"name": "grey", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}}],
        "buffers": [{"byteLength": bytes.len(), "uri": uri}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": pos_len},
            {"buffer": 0, "byteOffset": pos_len, "byteLength": bytes.len() - pos_len}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": positions.len(), "type": "VEC3", "min": min, "max": max},
            {"bufferView": 1, "componentType": 5125, "count": indices.len(), "type": "SCALAR"}
        ]
    });
    if let (Some(d), Some(e)) = (doc.as_object_mut(), extra.as_object()) {
        for (k, v) in e {
            d.insert(k.clone(), v.clone());
        }
    }
    doc
}

/// Adds a float vertex attribute (`VEC2`/`VEC3`) in a buffer of its own to the first primitive.
fn add_attribute(doc: &mut Value, name: &str, values: &[f32], kind: &str) {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let per = if kind == "VEC2" { 2 } else { 3 };
    let (buffer, view, accessor) = (
        doc["buffers"].as_array().unwrap().len(),
        doc["bufferViews"].as_array().unwrap().len(),
        doc["accessors"].as_array().unwrap().len(),
    );
    let uri = format!("data:application/octet-stream;base64,{}", base64(&bytes));
    doc["buffers"].as_array_mut().unwrap().push(json!({"byteLength": bytes.len(), "uri": uri}));
    doc["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": buffer, "byteLength": bytes.len()}));
    doc["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": view, "componentType": 5126, "count": values.len() / per, "type": kind}));
    doc["meshes"][0]["primitives"][0]["attributes"][name] = json!(accessor);
}

const TRI: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

fn write(dir: &Path, name: &str, doc: &Value) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_vec_pretty(doc).unwrap()).unwrap();
    p
}

#[test]
fn node_transforms_move_rotate_and_scale_and_normals_stay_perpendicular() {
    let dir = tempfile::tempdir().unwrap();
    let rotation = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
    let node = json!({"translation": [1.0, 2.0, 3.0], "rotation": rotation.to_array(), "scale": [2.0, 1.0, 0.5]});
    let doc = document(&TRI, &[0, 1, 2], node, json!({}), None);
    let scene = Scene::load(&write(dir.path(), "t.gltf", &doc)).unwrap();
    let t = scene.triangles()[0];
    // x' = R (S x) + T: (1,0,0) → scale (2,0,0) → rotate about y by 90° → (0,0,−2) → (1,2,1).
    let expect = [Vec3::new(1.0, 2.0, 3.0), Vec3::new(1.0, 2.0, 1.0), Vec3::new(1.0, 3.0, 3.0)];
    for (v, e) in t.vertices.iter().zip(expect) {
        assert!((*v - e).length() < 1e-5, "{v} vs {e}");
    }
    let n = t.geometric_normal();
    assert!(n.dot(t.vertices[1] - t.vertices[0]).abs() < 1e-5 && n.dot(t.vertices[2] - t.vertices[0]).abs() < 1e-5);
    assert!((t.normals[0] - n).length() < 1e-5);
}

#[test]
fn mirroring_transforms_keep_normals_consistent() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = document(&TRI, &[0, 1, 2], json!({"scale": [-1.0, 1.0, 1.0]}), json!({}), None);
    // Give the vertices shading normals +z, so the mirrored geometric normal must follow.
    add_attribute(&mut doc, "NORMAL", &[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0], "VEC3");
    let scene = Scene::load(&write(dir.path(), "m.gltf", &doc)).unwrap();
    let t = scene.triangles()[0];
    assert!(t.geometric_normal().dot(t.normals[0]) > 0.99, "{} vs {}", t.geometric_normal(), t.normals[0]);
}

#[test]
fn punctual_emissive_and_ies_lights_report_their_flux() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("down.ies"),
        "IESNA:LM-63-2002\nTILT=NONE\n1 -1 10 3 1 1 2 0 0 0\n1 1 10\n0 45 90\n0\n300 150 0\n",
    )
    .unwrap();
    let extra = json!({
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_emissive_strength", "EXT_lights_ies"],
        "extensionsRequired": ["EXT_lights_ies"],
        "extensions": {
            "KHR_lights_punctual": {"lights": [
                {"type": "point", "intensity": 100.0, "color": [1.0, 0.5, 0.25]},
                {"type": "spot", "intensity": 50.0, "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.6}},
                {"type": "directional", "intensity": 1000.0}
            ]},
            "EXT_lights_ies": {"lights": [{"uri": "down.ies"}]}
        }
    });
    let mut doc = document(&TRI, &[0, 1, 2], json!({}), extra, None);
    doc["materials"][0]["emissiveFactor"] = json!([1.0, 1.0, 1.0]);
    doc["materials"][0]["extensions"] = json!({"KHR_materials_emissive_strength": {"emissiveStrength": 200.0}});
    let nodes = doc["nodes"].as_array_mut().unwrap();
    nodes.push(json!({"translation": [0.0, 2.0, 0.0], "extensions": {"KHR_lights_punctual": {"light": 0}}}));
    nodes.push(json!({"extensions": {"KHR_lights_punctual": {"light": 1}}}));
    nodes.push(json!({"extensions": {"KHR_lights_punctual": {"light": 2}}}));
    nodes.push(
        json!({"translation": [0.0, 3.0, 0.0], "extensions": {"EXT_lights_ies": {"light": 0, "multiplier": 2.0}}}),
    );
    doc["scenes"][0]["nodes"] = json!([0, 1, 2, 3, 4]);
    let scene = Scene::load(&write(dir.path(), "lights.gltf", &doc)).unwrap();
    let pi = std::f64::consts::PI;
    let find = |f: fn(&Light) -> bool| scene.lights().iter().find(|l| f(l)).unwrap().clone();

    let point = find(|l| matches!(l, Light::Point { .. }));
    // The colour multiplies the intensity given for white (Khronos, glTF#2215): luminance
    // 0.2126 + 0.7152 · 0.5 + 0.0722 · 0.25 of 100 cd.
    let y = 0.2126 + 0.7152 * 0.5 + 0.0722 * 0.25;
    assert!((point.flux().unwrap() - 400.0 * pi * y).abs() < 1e-2, "{}", point.flux().unwrap());
    if let Light::Point { position, intensity } = point {
        assert_eq!(position, Vec3::new(0.0, 2.0, 0.0));
        assert!(intensity[0] > intensity[2], "the tint is kept");
    }
    let spot = find(|l| matches!(l, Light::Spot { .. }));
    let (ci, co) = (0.3f64.cos(), 0.6f64.cos());
    assert!((spot.flux().unwrap() - 2.0 * pi * 50.0 * ((1.0 - ci) + (ci - co) / 3.0)).abs() < 1e-3);
    assert!(find(|l| matches!(l, Light::Directional { .. })).flux().is_none());
    // The emissive triangle: Φ = π L A = π · 200 · 0.5.
    let area = find(|l| matches!(l, Light::Area { .. }));
    assert!((area.flux().unwrap() - pi * 100.0).abs() < 1e-3);
    // IES: I(γ) = 300 (1 − γ/45°) up to 45° then 150 (1 − (γ − 45°)/45°), ×10 ×2.
    let ies = find(|l| matches!(l, Light::Goniometric { .. }));
    let numeric: f64 = (0..9000)
        .map(|i| {
            let g = (i as f64 + 0.5) * 0.01f64;
            let c = if g < 45.0 { 300.0 - 150.0 * g / 45.0 } else { 150.0 - 150.0 * (g - 45.0) / 45.0 };
            c * 20.0 * 2.0 * pi * g.to_radians().sin() * 0.01f64.to_radians()
        })
        .sum();
    assert!((ies.flux().unwrap() - numeric).abs() / numeric < 0.005, "{} vs {numeric}", ies.flux().unwrap());
}

fn load_err(dir: &Path, name: &str, doc: &Value) -> String {
    let path = write(dir, name, doc);
    let err = Scene::load(&path).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains(name), "the message must name the file: {msg}");
    msg
}

#[test]
fn bad_files_name_the_file_and_the_element() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let missing_bin = document(&TRI, &[0, 1, 2], json!({}), json!({}), Some("gone.bin"));
    let msg = load_err(d, "nobin.gltf", &missing_bin);
    assert!(msg.contains("buffer"), "{msg}");

    let mut lines = document(&TRI, &[0, 1, 2], json!({}), json!({}), None);
    lines["meshes"][0]["primitives"][0]["mode"] = json!(1);
    let msg = load_err(d, "lines.gltf", &lines);
    assert!(msg.contains("mesh \"walls\" primitive 0") && msg.contains("Lines"), "{msg}");

    let nan =
        document(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]], &[0, 1, 2], json!({}), json!({}), None);
    let msg = load_err(d, "nan.gltf", &nan);
    assert!(msg.contains("POSITION 1 is not finite"), "{msg}");

    let out_of_range = document(&TRI, &[0, 1, 7], json!({}), json!({}), None);
    let msg = load_err(d, "range.gltf", &out_of_range);
    assert!(msg.contains("index 7 is out of range"), "{msg}");

    let ext = document(
        &TRI,
        &[0, 1, 2],
        json!({}),
        json!({"extensionsUsed": ["KHR_draco_mesh_compression"], "extensionsRequired": ["KHR_draco_mesh_compression"]}),
        None,
    );
    let msg = load_err(d, "draco.gltf", &ext);
    assert!(msg.contains("KHR_draco_mesh_compression"), "{msg}");

    let err = Scene::load(&d.join("absent.gltf")).unwrap_err();
    assert!(matches!(err, SceneError::Read { .. }));
    std::fs::write(d.join("junk.gltf"), b"{ not json").unwrap();
    assert!(matches!(Scene::load(&d.join("junk.gltf")).unwrap_err(), SceneError::Gltf { .. }));
}

#[test]
fn a_scene_without_a_camera_gets_one_that_frames_it() {
    let dir = tempfile::tempdir().unwrap();
    let scene =
        Scene::load(&write(dir.path(), "c.gltf", &document(&TRI, &[0, 1, 2], json!({}), json!({}), None))).unwrap();
    assert!(scene.cameras().is_empty());
    let cam = scene.camera(None).unwrap();
    let centre = scene.bounds().centre();
    assert!((centre - cam.position).normalize().dot(cam.forward) > 0.999);
    assert!(scene.camera(Some("nope")).is_none());
}

/// A triangle with texture coordinates 0.25 … 0.75 across and the image `tex.png` in `dir`:
/// 2 × 1 texels, sRGB 255 (linear 1) on the left, sRGB 128 (linear 0.2159) on the right.
fn textured_triangle(dir: &Path) -> Value {
    let img = jnd_image::Image::from_pixels(2, 1, vec![[255u8; 3], [128u8; 3]]).unwrap();
    jnd_image::write_png(&dir.join("tex.png"), &img).unwrap();
    let mut doc = document(&TRI, &[0, 1, 2], json!({}), json!({}), None);
    add_attribute(&mut doc, "TEXCOORD_0", &[0.25, 0.5, 0.75, 0.5, 0.25, 0.5], "VEC2");
    doc["images"] = json!([{"uri": "tex.png"}]);
    doc
}

#[test]
fn a_base_colour_texture_multiplies_the_factor() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = textured_triangle(dir.path());
    doc["textures"] = json!([{"source": 0}]);
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 0});
    let scene = Scene::load(&write(dir.path(), "tex.gltf", &doc)).unwrap();
    let t = scene.triangles()[0];
    let m = &scene.materials()[t.material as usize];
    let refl = |u: f32, v: f32| match m.at(t.uv(u, v)) {
        jnd_scene::Material::Lambertian { reflectance } => reflectance[0],
        other => panic!("{other:?}"),
    };
    // Vertex 0 samples the left texel, vertex 1 the right one; the factor is 0.5.
    assert!((refl(0.0, 0.0) - 0.5).abs() < 1e-5, "{}", refl(0.0, 0.0));
    assert!((refl(1.0, 0.0) - 0.5 * 0.215_861).abs() < 1e-4, "{}", refl(1.0, 0.0));

    // Its header is read before it is decoded: above the pixel limit it is refused, from a
    // file and from a buffer view alike.
    let small = jnd_scene::LoadOptions { max_texture_pixels: 1, ..Default::default() };
    let err = Scene::load_with(&dir.path().join("tex.gltf"), &small).unwrap_err().to_string();
    assert!(err.contains("tex.gltf") && err.contains("image 0") && err.contains("2 × 1"), "{err}");
    let png = std::fs::read(dir.path().join("tex.png")).unwrap();
    let (buffer, view) = (doc["buffers"].as_array().unwrap().len(), doc["bufferViews"].as_array().unwrap().len());
    doc["buffers"].as_array_mut().unwrap().push(json!({
        "byteLength": png.len(),
        "uri": format!("data:application/octet-stream;base64,{}", base64(&png))
    }));
    doc["bufferViews"]
        .as_array_mut()
        .unwrap()
        .push(json!({"buffer": buffer, "byteOffset": 0, "byteLength": png.len()}));
    doc["images"] = json!([{"bufferView": view, "mimeType": "image/png"}]);
    let viewed = write(dir.path(), "viewed.gltf", &doc);
    if let Err(e) = Scene::load(&viewed) {
        panic!("{e}");
    }
    let err = Scene::load_with(&viewed, &small).unwrap_err().to_string();
    assert!(err.contains("viewed.gltf") && err.contains("image 0") && err.contains("2 × 1"), "{err}");
    doc["images"] = json!([{"uri": format!("data:image/png;base64,{}", base64(&png))}]);
    let inline = write(dir.path(), "inline.gltf", &doc);
    if let Err(e) = Scene::load(&inline) {
        panic!("{e}");
    }
    let err = Scene::load_with(&inline, &small).unwrap_err().to_string();
    assert!(err.contains("inline.gltf") && err.contains("image 0") && err.contains("2 × 1"), "{err}");
}

/// Samplers' wrap modes and KHR_texture_transform are applied, an emissive texture
/// multiplies the emission (its area light emits the texture's mean over the triangle), and
/// what jnd cannot honour (a second UV set) is refused by name.
#[test]
fn samplers_texture_transforms_and_emissive_textures_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = textured_triangle(dir.path());
    doc["samplers"] = json!([{"wrapS": 33071, "wrapT": 33648}]);
    doc["textures"] = json!([{"source": 0, "sampler": 0}]);
    doc["extensionsUsed"] = json!(["KHR_texture_transform"]);
    let shifted = json!({"index": 0, "extensions": {"KHR_texture_transform": {"offset": [0.5, 0.0]}}});
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = shifted;
    doc["materials"][0]["emissiveTexture"] = json!({"index": 0});
    doc["materials"][0]["emissiveFactor"] = json!([2.0, 2.0, 2.0]);
    let scene = Scene::load(&write(dir.path(), "sampled.gltf", &doc)).unwrap();
    let m = &scene.materials()[scene.triangles()[0].material as usize];
    let reflectance = |u: f32| match m.at(Some(Vec2::new(u, 0.5))) {
        jnd_scene::Material::Lambertian { reflectance } => reflectance[0] / 0.5,
        other => panic!("{other:?}"),
    };
    const DARK: f32 = 0.215_861;
    // Offset ½: u = 0.25 reads the right texel; clamped, u = 1.75 (2.25) stays on it.
    assert!((reflectance(0.25) - DARK).abs() < 1e-4, "{}", reflectance(0.25));
    assert!((reflectance(1.75) - DARK).abs() < 1e-4, "{}", reflectance(1.75));
    assert!((reflectance(-0.25) - 1.0).abs() < 1e-4, "clamped to the left texel: {}", reflectance(-0.25));
    // The emissive texture has no transform: u = 0.25 is the left texel.
    assert!((m.emission_at(Some(Vec2::new(0.25, 0.5)))[1] - 2.0).abs() < 1e-5);
    assert!((m.emission_at(Some(Vec2::new(0.75, 0.5)))[1] - 2.0 * DARK).abs() < 1e-4);
    // The texture is linear in the first barycentric coordinate, whose mean is ⅓.
    let Some(Light::Area { luminance, .. }) = scene.lights().first() else { panic!("no area light") };
    let mean = 2.0 * (1.0 - (1.0 - DARK) / 3.0);
    assert!((luminance[0] - mean).abs() < 1e-4, "{luminance:?} against {mean}");

    let mut second = doc.clone();
    second["materials"][0]["emissiveTexture"] = json!({"index": 0, "texCoord": 1});
    let err = Scene::load(&write(dir.path(), "second.gltf", &second)).unwrap_err().to_string();
    assert!(err.contains("second.gltf") && err.contains("TEXCOORD_1"), "{err}");
}

/// An orthographic camera is read (its half-height, aspect and znear plane); a camera jnd
/// cannot use is skipped with a warning naming it, and the file still loads.
#[test]
fn orthographic_cameras_are_read_and_unusable_cameras_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = textured_triangle(dir.path());
    doc["cameras"] = json!([
        {"type": "orthographic", "orthographic": {"xmag": 2.0, "ymag": 1.0, "znear": 0.5, "zfar": 10.0}},
        {"type": "perspective", "perspective": {"yfov": 0.0, "znear": 0.1}},
    ]);
    let nodes = doc["nodes"].as_array_mut().unwrap();
    nodes.push(json!({"camera": 0, "name": "plan view", "translation": [0.0, 0.0, 5.0]}));
    nodes.push(json!({"camera": 1, "name": "broken"}));
    doc["scenes"][0]["nodes"].as_array_mut().unwrap().extend([json!(1), json!(2)]);
    let scene = Scene::load(&write(dir.path(), "ortho.gltf", &doc)).unwrap();
    let plan = scene.camera(Some("plan view")).expect("the orthographic camera is kept");
    assert_eq!(plan.projection, jnd_scene::Projection::Orthographic { half_height: 1.0 });
    assert_eq!(plan.aspect_ratio, Some(2.0));
    assert!((plan.position - Vec3::new(0.0, 0.0, 4.5)).length() < 1e-6, "rays start on the znear plane");
    let ray = plan.ray(0.0, 50.0, 200, 100);
    assert!((ray.origin - Vec3::new(-2.0, 0.0, 4.5)).length() < 1e-5 && (ray.direction - Vec3::NEG_Z).length() < 1e-6);
    assert!(scene.camera(Some("broken")).is_none());
    assert_eq!(scene.warnings().len(), 1, "{:?}", scene.warnings());
    assert!(
        scene.warnings()[0].contains("\"broken\"") && scene.warnings()[0].contains("yfov"),
        "{:?}",
        scene.warnings()
    );
}

/// A MERL file of a constant BRDF ρ/π (the format's channel scales undone).
fn constant_merl(rho: f32) -> Vec<u8> {
    let mut bytes: Vec<u8> = [90i32, 90, 180].iter().flat_map(|d| d.to_le_bytes()).collect();
    for scale in [1.0f64 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0] {
        let raw = (f64::from(rho) / std::f64::consts::PI / scale).to_le_bytes();
        for _ in 0..90 * 90 * 180 {
            bytes.extend_from_slice(&raw);
        }
    }
    bytes
}

#[test]
fn a_merl_file_named_in_extras_becomes_a_measured_material() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("paint.binary"), constant_merl(0.4)).unwrap();
    let mut doc = document(&TRI, &[0, 1, 2], json!({}), json!({}), None);
    doc["materials"][0]["extras"] = json!({"jnd": {"merl": "paint.binary"}});
    let scene = Scene::load(&write(dir.path(), "merl.gltf", &doc)).unwrap();
    match &scene.materials()[0].material {
        jnd_scene::Material::Measured { diffuse, specular, .. } => {
            assert!((diffuse[0] - 0.4).abs() < 1e-3 && specular[0] < 1e-3, "{diffuse:?} {specular:?}");
        }
        other => panic!("{other:?}"),
    }
    doc["materials"][0]["extras"] = json!({"jnd": {"merl": "missing.binary"}});
    let msg = load_err(dir.path(), "nomerl.gltf", &doc);
    assert!(msg.contains("material \"grey\"") && msg.contains("missing.binary"), "{msg}");
}

#[test]
fn the_bundled_walkthrough_moves_its_camera_through_the_keys() {
    let Some(path) = workspace_scene("walkthrough.gltf") else { return };
    let scene = Scene::load(&path).unwrap();
    let walk = scene.camera_path(None).expect("an animated camera");
    assert_eq!(walk.frame_count(25.0), 201);
    let start = walk.at(0.0);
    let end = walk.at(8.0);
    assert!((start.position - glam::Vec3::new(4.4, 1.6, 3.7)).length() < 1e-5);
    assert!((end.position - glam::Vec3::new(1.3, 1.5, 1.0)).length() < 1e-5);
    // The cubic spline passes through its inner keys, and the path has no jumps: a frame
    // moves the camera at most 5 cm.
    assert!((walk.at(2.5).position - glam::Vec3::new(2.6, 1.55, 3.6)).length() < 1e-5);
    let steps: Vec<f32> =
        (1..201).map(|f| (walk.frame(f, 25.0).position - walk.frame(f - 1, 25.0).position).length()).collect();
    assert!(steps.iter().all(|&s| s > 0.0 && s < 0.05), "{:?}", steps.iter().cloned().fold(0.0, f32::max));
    // It ends turned 60° to the right of −Z.
    let yaw = end.forward.x.atan2(-end.forward.z).to_degrees();
    assert!((yaw - 60.0).abs() < 0.5, "{yaw}");
}

#[test]
fn node_cycles_are_refused_and_impossible_cameras_skipped_naming_the_node() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A node that is its own child, and two nodes that are each other's.
    let mut own = document(&TRI, &[0, 1, 2], json!({"name": "loop"}), json!({}), None);
    own["nodes"][0]["children"] = json!([0]);
    let msg = load_err(d, "own.gltf", &own);
    assert!(msg.contains("\"loop\"") && msg.contains("cycle"), "{msg}");
    let mut pair = document(&TRI, &[0, 1, 2], json!({"children": [1]}), json!({}), None);
    pair["nodes"].as_array_mut().unwrap().push(json!({"name": "b", "children": [0]}));
    let msg = load_err(d, "pair.gltf", &pair);
    assert!(msg.contains("cycle"), "{msg}");

    let camera = |perspective: Value, node: Value| {
        let mut doc = document(
            &TRI,
            &[0, 1, 2],
            json!({}),
            json!({"cameras": [{"type": "perspective", "perspective": perspective}]}),
            None,
        );
        let mut n = node;
        n["camera"] = json!(0);
        doc["nodes"].as_array_mut().unwrap().push(n);
        doc["scenes"][0]["nodes"] = json!([0, 1]);
        doc
    };
    // A camera jnd cannot use is skipped with a warning naming it; the file still loads.
    let skipped = |name: &str, doc: &Value| {
        let scene = Scene::load(&write(d, name, doc)).unwrap();
        assert!(scene.cameras().is_empty(), "{name}");
        assert_eq!(scene.warnings().len(), 1, "{name}: {:?}", scene.warnings());
        scene.warnings()[0].clone()
    };
    for (name, yfov) in [("zero", 0.0), ("negative", -1.0), ("pi", std::f64::consts::PI), ("huge", 1e39)] {
        let doc = camera(json!({"yfov": yfov, "znear": 0.1}), json!({"name": "cam"}));
        let msg = skipped(&format!("yfov-{name}.gltf"), &doc);
        assert!(msg.contains("\"cam\"") && msg.contains("yfov"), "{msg}");
    }
    for (name, aspect) in [("tiny", 1e-6), ("negative", -1.0)] {
        let doc = camera(json!({"yfov": 0.8, "znear": 0.1, "aspectRatio": aspect}), json!({"name": "cam"}));
        let msg = skipped(&format!("aspect-{name}.gltf"), &doc);
        assert!(msg.contains("aspectRatio"), "{msg}");
    }
    let doc = camera(json!({"yfov": 0.8, "znear": 0.1}), json!({"name": "flat", "scale": [0.0, 0.0, 0.0]}));
    let msg = skipped("scale0.gltf", &doc);
    assert!(msg.contains("\"flat\"") && msg.contains("degenerate"), "{msg}");
}

#[test]
fn short_attributes_and_far_coordinates_are_refused_not_panicked_on() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut short_normals = document(&TRI, &[0, 1, 2], json!({}), json!({}), None);
    add_attribute(&mut short_normals, "NORMAL", &[0.0, 0.0, 1.0, 0.0, 0.0, 1.0], "VEC3");
    let msg = load_err(d, "normals.gltf", &short_normals);
    assert!(msg.contains("NORMAL has 2 entries for 3 positions"), "{msg}");
    let mut short_uvs = document(&TRI, &[0, 1, 2], json!({}), json!({}), None);
    add_attribute(&mut short_uvs, "TEXCOORD_0", &[0.0, 0.0], "VEC2");
    let msg = load_err(d, "uvs.gltf", &short_uvs);
    assert!(msg.contains("TEXCOORD_0 has 1 entries"), "{msg}");
    let far = document(&[[0.0, 0.0, 0.0], [1.5e38, 0.0, 0.0], [0.0, 1.0, 0.0]], &[0, 1, 2], json!({}), json!({}), None);
    let msg = load_err(d, "far.gltf", &far);
    assert!(msg.contains("POSITION 1 lies"), "{msg}");
    // Within range but scaled out of it by the node.
    let scaled = document(&TRI, &[0, 1, 2], json!({"scale": [1e30, 1.0, 1.0]}), json!({}), None);
    let msg = load_err(d, "scaled.gltf", &scaled);
    assert!(msg.contains("POSITION 1 lies"), "{msg}");
}

#[test]
fn uris_stay_in_the_scene_folder_and_accessors_in_their_buffers() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (name, uri, says) in [
        ("percent.gltf", "%ff%fe.bin", "percent-encoding"),
        ("zero.gltf", "/dev/zero", "outside the scene's folder"),
        ("parent.gltf", "../secret.bin", "outside the scene's folder"),
        ("scheme.gltf", "file:///etc/passwd", "outside the scene's folder"),
    ] {
        let doc = document(&TRI, &[0, 1, 2], json!({}), json!({}), Some(uri));
        let msg = load_err(d, name, &doc);
        assert!(msg.contains("buffer 0") && msg.contains(says), "{msg}");
    }
    // Allowed out of the folder, a device is still not a file to read.
    let doc = document(&TRI, &[0, 1, 2], json!({}), json!({}), Some("/dev/zero"));
    let path = write(d, "device.gltf", &doc);
    let err = Scene::load_with(&path, &jnd_scene::LoadOptions { allow_external_paths: true, ..Default::default() })
        .unwrap_err();
    assert!(err.to_string().contains("not a regular file"), "{err}");

    // An accessor claiming 10⁹ elements without data, and one running past its view.
    let mut huge = document(&TRI, &[0, 1, 2], json!({}), json!({}), None);
    let sparse = json!({"count": 1, "indices": {"bufferView": 1, "componentType": 5125}, "values": {"bufferView": 0}});
    huge["accessors"][0] = json!({"componentType": 5126, "count": 1_000_000_000u64, "type": "VEC3",
        "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0], "sparse": sparse});
    let msg = load_err(d, "huge.gltf", &huge);
    assert!(msg.contains("accessor 0") && msg.contains("without data"), "{msg}");
    let mut long = document(&TRI, &[0, 1, 2], json!({}), json!({}), None);
    long["accessors"][1]["count"] = json!(1_000_000_000u64);
    let msg = load_err(d, "long.gltf", &long);
    assert!(msg.contains("accessor 1") && msg.contains("buffer view"), "{msg}");
}

#[test]
fn an_ies_light_points_down_its_nodes_minus_z_with_c_counter_clockwise_about_z() {
    // I = 100 + γ/10 + (10 C/22.5) γ/90 cd on a full web: every quadrant different, one
    // value at the nadir. The profile sits in a bufferView, as a .glb exporter writes it.
    let profile = |g: f64, c: f64| 100.0 + g / 10.0 + 10.0 * c / 22.5 * g / 90.0;
    let gammas = [0.0, 30.0, 60.0, 90.0];
    let cs: Vec<f64> = (0..=16).map(|i| 22.5 * f64::from(i)).collect();
    let rows: Vec<String> = cs
        .iter()
        .map(|c| gammas.iter().map(|g| format!("{}", profile(*g, *c))).collect::<Vec<_>>().join(" "))
        .collect();
    let ies = format!(
        "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 4 17 1 2 0 0 0\n1 1 10\n0 30 60 90\n{}\n{}\n",
        cs.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" "),
        rows.join("\n")
    );
    let dir = tempfile::tempdir().unwrap();
    let extra = json!({
        "extensionsUsed": ["EXT_lights_ies"],
        "extensions": {"EXT_lights_ies": {"lights": [{"bufferView": 2, "mimeType": "application/x-ies-lm-63"}]}}
    });
    let mut doc = document(&TRI, &[0, 1, 2], json!({}), extra, None);
    doc["buffers"].as_array_mut().unwrap().push(json!({
        "byteLength": ies.len(),
        "uri": format!("data:application/octet-stream;base64,{}", base64(ies.as_bytes()))
    }));
    doc["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 1, "byteOffset": 0, "byteLength": ies.len()}));
    // Nadir turned down world −Y (−90° about x), then 30° about the vertical.
    let rotation = Quat::from_rotation_y(30f32.to_radians()) * Quat::from_rotation_x(-90f32.to_radians());
    let position = Vec3::new(1.0, 3.0, -2.0);
    let r = rotation.to_array();
    doc["nodes"].as_array_mut().unwrap().push(json!({
        "translation": position.to_array(),
        "rotation": r,
        "extensions": {"EXT_lights_ies": {"light": 0, "multiplier": 0.5, "color": [1.0, 1.0, 1.0]}}
    }));
    doc["scenes"][0]["nodes"] = json!([0, 1]);
    let scene = Scene::load(&write(dir.path(), "ies.gltf", &doc)).unwrap();
    let light = scene.lights().iter().find(|l| matches!(l, Light::Goniometric { .. })).unwrap();
    for (gamma, c) in [(30.0f32, 45.0f32), (30.0, 135.0), (60.0, 225.0), (60.0, 315.0), (0.0, 0.0)] {
        let (g, cr) = (gamma.to_radians(), c.to_radians());
        let local = Vec3::new(g.sin() * cr.cos(), g.sin() * cr.sin(), -g.cos());
        let receiver = position + 2.0 * (rotation * local);
        // E⊥ = I / d² at d = 2 m.
        let candela = 4.0 * light.sample_towards(receiver, [0.5, 0.5]).illuminance[1];
        let expect = 0.5 * profile(f64::from(gamma), f64::from(c)) as f32;
        assert!((candela - expect).abs() < 1e-3 * expect, "γ {gamma}°, C {c}°: {candela} cd, expected {expect}");
    }
    // Straight down the world's −Y is the nadir.
    let below = 4.0 * light.sample_towards(position - 2.0 * Vec3::Y, [0.5, 0.5]).illuminance[1];
    assert!((below - 50.0).abs() < 1e-2, "{below}");

    // The same scene requiring the extension loads alike as .gltf and as .glb.
    doc["extensionsRequired"] = json!(["EXT_lights_ies"]);
    for scene in [
        Scene::load(&write(dir.path(), "required.gltf", &doc)),
        Scene::load(&write_glb(dir.path(), "required.glb", &doc)),
    ] {
        let scene = scene.unwrap();
        let glb_light = scene.lights().iter().find(|l| matches!(l, Light::Goniometric { .. })).unwrap();
        let candela = 4.0 * glb_light.sample_towards(position - 2.0 * Vec3::Y, [0.5, 0.5]).illuminance[1];
        assert!((candela - 50.0).abs() < 1e-2, "{candela}");
    }
    doc["extensionsRequired"] = json!(["EXT_lights_ies", "KHR_draco_mesh_compression"]);
    let err = Scene::load(&write_glb(dir.path(), "draco.glb", &doc)).unwrap_err();
    assert!(err.to_string().contains("KHR_draco_mesh_compression") && err.to_string().contains("draco.glb"), "{err}");
}

/// `doc` written as a binary glTF (glTF 2.0 §4.4): the header and one JSON chunk.
fn write_glb(dir: &Path, name: &str, doc: &Value) -> PathBuf {
    let mut json = serde_json::to_vec(doc).unwrap();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut bytes = b"glTF".to_vec();
    bytes.extend_from_slice(&2u32.to_le_bytes());
    bytes.extend_from_slice(&(20 + json.len() as u32).to_le_bytes());
    bytes.extend_from_slice(&(json.len() as u32).to_le_bytes());
    bytes.extend_from_slice(b"JSON");
    bytes.extend_from_slice(&json);
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}
