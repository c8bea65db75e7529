//! glTF 2.0 import (`.gltf` with its buffers, or `.glb`).
//!
//! Meshes are flattened to world space through the node hierarchy; normals go through the
//! inverse transpose, and mirroring transforms flip the winding so geometric and shading
//! normals agree. Only triangle primitives are accepted: any other mode is an error naming
//! the mesh and primitive, because silently dropping geometry would change the light.
//! A `baseColorTexture` is sRGB-decoded and multiplies the base colour factor, and an
//! `emissiveTexture` the emissive factor, as the specification says, each with its
//! sampler's wrap modes and its KHR_texture_transform ([`crate::texture`]); a texture read
//! with another set than TEXCOORD_0 is refused rather than silently ignored. Perspective
//! and orthographic cameras are read (an orthographic one's rays start on its `znear`
//! plane, so a plan view can look down through a ceiling; `zfar` is not applied); a camera
//! jnd cannot use (a field of view outside (0, 3.1), a magnification of 0, a degenerate
//! transform) is skipped with a warning naming it ([`Scene::warnings`]), never a reason to
//! refuse the file.
//!
//! Extensions: KHR_lights_punctual (candela, lux), KHR_materials_emissive_strength
//! (luminance = emissiveFactor × strength, cd/m²), KHR_materials_transmission and
//! KHR_materials_ior (dielectrics), KHR_texture_transform, and EXT_lights_ies on nodes:
//! `{"EXT_lights_ies": {"light": i, "multiplier": m, "color": [r, g, b]}}` with the root's
//! `{"EXT_lights_ies": {"lights": [{"uri": "profile.ies"}]}}` (paths relative to the file)
//! or `{"bufferView": v, "mimeType": "application/x-ies-lm-63"}` (a profile inside the
//! binary, as `.glb` exporters write it). The light points down its node's local −Z; see
//! [`crate::ies`] for how the photometric web maps onto the node's axes. Data URIs for
//! profiles are not read.

use std::path::Path;
use std::sync::Arc;

use glam::{Mat3, Mat4, Quat, Vec2, Vec3};

use crate::camera_path::{CameraPath, Interpolation, Keyframes, NodeMotion};
use crate::scene::SurfaceMaterial;
use crate::{
    Camera, IesProfile, Light, LoadOptions, Material, Projection, Scene, SceneError, Texture, Triangle, Wrap,
    light_colour, scale, texture_transform,
};

/// The camera of glTF camera `cam` on a node with world transform `world`, or why jnd
/// cannot use it.
fn camera(name: String, cam: &gltf::Camera<'_>, world: Mat4) -> Result<Camera, String> {
    let camera = match cam.projection() {
        gltf::camera::Projection::Perspective(p) => {
            let yfov = p.yfov();
            if !(yfov.is_finite() && yfov > 0.0 && yfov < 3.1) {
                return Err(format!("its yfov {yfov} rad is outside (0, 3.1)"));
            }
            if let Some(a) = p.aspect_ratio().filter(|a| !(a.is_finite() && (0.01..=100.0).contains(a))) {
                return Err(format!("its aspectRatio {a} is outside [0.01, 100]"));
            }
            Camera::from_world(name, world, Projection::Perspective { vertical_fov: yfov }, p.aspect_ratio())
        }
        gltf::camera::Projection::Orthographic(o) => {
            let (xmag, ymag, znear) = (o.xmag(), o.ymag(), o.znear());
            if !(xmag.is_finite()
                && ymag.is_finite()
                && xmag > 0.0
                && ymag > 0.0
                && xmag / ymag <= 100.0
                && ymag / xmag <= 100.0)
            {
                return Err(format!(
                    "its xmag {xmag} and ymag {ymag} must be positive, within a factor of 100 of each other"
                ));
            }
            if !(znear.is_finite() && znear >= 0.0) {
                return Err(format!("its znear {znear} must be a distance of 0 or more"));
            }
            let mut camera =
                Camera::from_world(name, world, Projection::Orthographic { half_height: ymag }, Some(xmag / ymag));
            camera.position += znear * camera.forward;
            camera
        }
    };
    if !(camera.position.is_finite() && camera.forward.is_finite() && camera.up.is_finite()) {
        return Err("its transform is degenerate (a scale of 0?): it has no viewing direction".into());
    }
    Ok(camera)
}

/// The largest coordinate accepted (m), after the node transforms: far beyond any building,
/// and far enough below f32's range that bounding boxes and ray distances stay finite.
pub const MAX_COORDINATE: f32 = 1e9;

/// The largest light intensity accepted (cd; lux for directional lights): a thousand times
/// the brightest searchlight, far from the f32 overflow of the luminances it makes.
pub const MAX_LIGHT_INTENSITY: f32 = 1e12;

/// The extensions jnd reads; any other in `extensionsRequired` is refused.
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_texture_transform",
    "EXT_lights_ies",
];

impl Scene {
    /// Loads a `.gltf` or `.glb` file whose files lie in its folder.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        Self::load_with(path, &LoadOptions::default())
    }

    /// Loads a `.gltf` or `.glb` file, checking what it references first
    /// ([`crate::preflight`]).
    pub fn load_with(path: &Path, options: &LoadOptions) -> Result<Scene, SceneError> {
        let bytes = std::fs::read(path).map_err(|source| SceneError::Read { path: path.to_path_buf(), source })?;
        let gltf_err = |what: &str| {
            let path = path.to_path_buf();
            let what = what.to_string();
            move |source| SceneError::Gltf { path, what, source }
        };
        let bytes = strip_own_required_extensions(path, bytes)?;
        check_what_the_gltf_crate_assumes(path, &bytes)?;
        let gltf = gltf::Gltf::from_slice(&bytes).map_err(gltf_err("not a valid glTF 2.0 file"))?;
        let base = path.parent().unwrap_or(Path::new("."));
        crate::preflight::check_document(path, &gltf.document, options)?;
        let buffers = gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone())
            .map_err(gltf_err("cannot load a buffer"))?;
        crate::preflight::check_texture_sizes(path, &gltf.document, &buffers, options)?;
        let images = if gltf.document.textures().next().is_some() {
            gltf::import_images(&gltf.document, Some(base), &buffers).map_err(gltf_err("cannot load an image"))?
        } else {
            Vec::new()
        };
        Importer { path, options: *options, buffers: &buffers, images: &images, ies: Vec::new() }.scene(&gltf.document)
    }
}

/// Checks `extensionsRequired` against [`SUPPORTED_EXTENSIONS`] and removes the ones the
/// gltf crate does not know (EXT_lights_ies), which jnd reads itself: in the JSON of a
/// `.gltf`, or in the JSON chunk of a `.glb` (glTF 2.0 §4.4), whose other chunks are kept
/// as they are.
fn strip_own_required_extensions(path: &Path, bytes: Vec<u8>) -> Result<Vec<u8>, SceneError> {
    if !bytes.windows(18).any(|w| w == b"extensionsRequired") {
        return Ok(bytes);
    }
    if !bytes.starts_with(b"glTF") {
        return Ok(strip_from_json(path, &bytes)?.unwrap_or(bytes));
    }
    // The header (magic, version, length), then chunks of (length, type, data); the JSON
    // chunk comes first.
    let Some(chunk) = json_part(&bytes) else { return Ok(bytes) };
    let end = 20 + chunk.len();
    let Some(mut json) = strip_from_json(path, chunk)? else { return Ok(bytes) };
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let rest = &bytes[end..];
    let total = 20 + json.len() + rest.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&bytes[..8]);
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&bytes[16..20]);
    out.extend_from_slice(&json);
    out.extend_from_slice(rest);
    Ok(out)
}

/// The JSON of a `.gltf`, or the JSON chunk of a `.glb` (glTF 2.0 §4.4).
fn json_part(bytes: &[u8]) -> Option<&[u8]> {
    if !bytes.starts_with(b"glTF") {
        return Some(bytes);
    }
    let (json_length, kind) = (glb_word(bytes, 12)? as usize, glb_word(bytes, 16)?);
    (kind == 0x4E4F_534A).then(|| bytes.get(20..20usize.saturating_add(json_length))).flatten()
}

/// The little-endian 32-bit word at byte `at` of a GLB, if the file is that long.
fn glb_word(bytes: &[u8], at: usize) -> Option<u32> {
    bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Refuses what the gltf crate assumes without checking (and panics on): a GLB header whose
/// length is shorter than the header itself (it subtracts the header's 12 bytes), a
/// primitive whose POSITION names an accessor the file does not have (its validation indexes
/// with it), and an image with neither a `uri` nor a `bufferView`, or a `bufferView` without
/// the `mimeType` the specification requires with it.
fn check_what_the_gltf_crate_assumes(path: &Path, bytes: &[u8]) -> Result<(), SceneError> {
    // glTF 2.0 §4.4.2: magic, version, then the length of the whole file, header included.
    if let Some(length) = glb_word(bytes, 8).filter(|&l| l < 12 && bytes.starts_with(b"glTF")) {
        return Err(SceneError::Container {
            path: path.to_path_buf(),
            reason: format!("the header gives the file a length of {length} bytes, less than its own 12"),
        });
    }
    // The gltf crate skips unknown fields without checking their UTF-8, so a file with a
    // stray byte there is read here as the crate reads it: lossily.
    let parse = |j: &[u8]| {
        serde_json::from_slice::<serde_json::Value>(j)
            .or_else(|_| serde_json::from_str(&String::from_utf8_lossy(j)))
            .ok()
    };
    let Some(value) = json_part(bytes).and_then(parse) else {
        return Ok(());
    };
    let accessors = value.get("accessors").and_then(|a| a.as_array()).map_or(0, Vec::len);
    let meshes = value.get("meshes").and_then(|m| m.as_array()).map(Vec::as_slice).unwrap_or_default();
    for (m, mesh) in meshes.iter().enumerate() {
        let primitives = mesh.get("primitives").and_then(|p| p.as_array()).map(Vec::as_slice).unwrap_or_default();
        for (p, primitive) in primitives.iter().enumerate() {
            let Some(position) = primitive.get("attributes").and_then(|a| a.get("POSITION")) else { continue };
            if position.as_u64().is_none_or(|i| i >= accessors as u64) {
                return Err(SceneError::Primitive {
                    path: path.to_path_buf(),
                    mesh: mesh.get("name").and_then(|n| n.as_str()).map_or_else(|| format!("#{m}"), String::from),
                    primitive: p,
                    reason: format!("POSITION names accessor {position}, but the file has {accessors}"),
                });
            }
        }
    }
    let images = value.get("images").and_then(|i| i.as_array()).map(Vec::as_slice).unwrap_or_default();
    for (i, image) in images.iter().enumerate() {
        let has = |key: &str| image.get(key).is_some_and(|v| !v.is_null());
        let reason = match (has("uri"), has("bufferView"), has("mimeType")) {
            (false, false, _) => "has neither a uri nor a bufferView",
            (_, true, false) => "names a bufferView without the mimeType the specification requires with it",
            _ => continue,
        };
        return Err(SceneError::Uri { path: path.to_path_buf(), element: format!("image {i}"), reason: reason.into() });
    }
    Ok(())
}

/// Refuses attributes and indices of a type the specification does not allow for them, with
/// no elements, or with a stride shorter than an element: the gltf crate's readers assume
/// all three (a NORMAL of two components would be read with the stride of three).
fn check_attribute_types(prim: &gltf::Primitive<'_>) -> Result<(), String> {
    use gltf::accessor::{DataType, Dimensions};
    use gltf::mesh::Semantic;
    let expect = |name: &str, accessor: Option<gltf::Accessor<'_>>, dims: Dimensions, types: &[DataType]| {
        let Some(a) = accessor else { return Ok(()) };
        if a.dimensions() != dims || !types.contains(&a.data_type()) {
            return Err(format!(
                "{name} is {:?} of {:?}; the specification allows {dims:?} of {types:?}",
                a.dimensions(),
                a.data_type()
            ));
        }
        if a.count() == 0 {
            return Err(format!("{name} has no elements (an accessor's count must be at least 1)"));
        }
        match a.view().and_then(|v| v.stride()) {
            Some(stride) if stride < a.size() => {
                Err(format!("{name}'s byteStride {stride} is shorter than its {}-byte elements", a.size()))
            }
            _ => Ok(()),
        }
    };
    expect("POSITION", prim.get(&Semantic::Positions), Dimensions::Vec3, &[DataType::F32])?;
    expect("NORMAL", prim.get(&Semantic::Normals), Dimensions::Vec3, &[DataType::F32])?;
    expect(
        "TEXCOORD_0",
        prim.get(&Semantic::TexCoords(0)),
        Dimensions::Vec2,
        &[DataType::F32, DataType::U8, DataType::U16],
    )?;
    expect("indices", prim.indices(), Dimensions::Scalar, &[DataType::U8, DataType::U16, DataType::U32])
}

/// The glTF JSON `json` with EXT_lights_ies taken out of `extensionsRequired`, after
/// refusing any requirement jnd cannot honour; `None` when there is nothing to change (or
/// it is not JSON, which the gltf crate will report).
fn strip_from_json(path: &Path, json: &[u8]) -> Result<Option<Vec<u8>>, SceneError> {
    let Ok(mut value) = serde_json::from_slice::<serde_json::Value>(json) else { return Ok(None) };
    let Some(required) = value.get_mut("extensionsRequired").and_then(|r| r.as_array_mut()) else { return Ok(None) };
    for ext in required.iter() {
        let name = ext.as_str().unwrap_or_default();
        if !SUPPORTED_EXTENSIONS.contains(&name) {
            return Err(SceneError::UnsupportedExtension { path: path.to_path_buf(), extension: name.to_string() });
        }
    }
    required.retain(|e| e.as_str() != Some("EXT_lights_ies"));
    Ok(serde_json::to_vec(&value).ok())
}

struct Importer<'a> {
    path: &'a Path,
    options: LoadOptions,
    buffers: &'a [gltf::buffer::Data],
    images: &'a [gltf::image::Data],
    ies: Vec<Option<Arc<IesProfile>>>,
}

impl Importer<'_> {
    fn scene(mut self, doc: &gltf::Document) -> Result<Scene, SceneError> {
        let materials = doc.materials().map(|m| self.material(&m)).collect::<Result<Vec<_>, _>>()?;
        let default_material = materials.len() as u32;
        let mut materials = materials;
        materials.push(SurfaceMaterial {
            name: "default".into(),
            material: Material::Lambertian { reflectance: [0.5; 3] },
            emission: [0.0; 3],
            base_colour_texture: None,
            emissive_texture: None,
        });
        self.ies = self.ies_profiles(doc)?;

        let mut triangles = Vec::new();
        let mut lights = Vec::new();
        let mut cameras = Vec::new();
        let mut warnings = Vec::new();
        let mut light_names = Vec::new();
        let roots: Vec<gltf::Node<'_>> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(s) => s.nodes().collect(),
            // Without a scene, every node that is nobody's child.
            None => {
                let children: std::collections::HashSet<usize> =
                    doc.nodes().flat_map(|n| n.children().map(|c| c.index()).collect::<Vec<_>>()).collect();
                doc.nodes().filter(|n| !children.contains(&n.index())).collect()
            }
        };
        let mut stack: Vec<(gltf::Node<'_>, Mat4)> = roots.into_iter().map(|n| (n, Mat4::IDENTITY)).collect();
        // glTF nodes form a forest: one parent at most, no cycles. A node met twice is its own
        // ancestor (or has two parents), and following it would never end.
        let mut visited = vec![false; doc.nodes().len()];
        let mut objects = 0u32;
        while let Some((node, parent)) = stack.pop() {
            let node_error = |reason: &str| SceneError::Node {
                path: self.path.to_path_buf(),
                node: node.name().map_or_else(|| node.index().to_string(), |n| format!("{n:?}")),
                reason: reason.to_string(),
            };
            if std::mem::replace(&mut visited[node.index()], true) {
                return Err(node_error("is reached twice: the node hierarchy has a cycle or a node with two parents"));
            }
            let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
            if let Some(mesh) = node.mesh() {
                self.mesh(&mesh, world, default_material, objects, &mut triangles)?;
                objects += 1;
            }
            let named = |own: Option<&str>| {
                node.name().or(own).map_or_else(|| format!("light at node {}", node.index()), String::from)
            };
            if let Some(light) = node.light() {
                lights.push(self.punctual(&light, &node, world)?);
                light_names.push(named(light.name()));
            }
            if let Some(l) = self.ies_light(&node, world)? {
                lights.push(l);
                light_names.push(named(None));
            }
            if let Some(cam) = node.camera() {
                let name = node.name().or(cam.name()).map_or_else(|| format!("camera {}", node.index()), String::from);
                match camera(name.clone(), &cam, world) {
                    Ok(camera) => cameras.push((node.index(), camera)),
                    Err(reason) => warnings.push(format!("camera {name:?} skipped: {reason}")),
                }
            }
            stack.extend(node.children().map(|c| (c, world)));
        }
        if triangles.is_empty() {
            return Err(SceneError::NoGeometry { path: self.path.to_path_buf() });
        }
        let paths = self.camera_paths(doc, &cameras)?;
        Ok(Scene::new(triangles, materials, lights, cameras.into_iter().map(|(_, c)| c).collect())
            .with_camera_paths(paths)
            .with_warnings(warnings)
            .with_light_names(light_names))
    }

    /// The cameras whose node chain is animated, with the channels of the file's animations
    /// that move the chain's nodes.
    fn camera_paths(&self, doc: &gltf::Document, cameras: &[(usize, Camera)]) -> Result<Vec<CameraPath>, SceneError> {
        let mut parent = vec![None; doc.nodes().len()];
        for node in doc.nodes() {
            for child in node.children() {
                parent[child.index()] = Some(node.index());
            }
        }
        let nodes: Vec<gltf::Node<'_>> = doc.nodes().collect();
        let mut motions: Vec<NodeMotion> = nodes
            .iter()
            .map(|n| {
                let (t, r, s) = n.transform().decomposed();
                NodeMotion {
                    rest: (Vec3::from(t), Quat::from_array(r), Vec3::from(s)),
                    translation: None,
                    rotation: None,
                    scale: None,
                }
            })
            .collect();
        for animation in doc.animations() {
            for channel in animation.channels() {
                let target = channel.target().node().index();
                let sampler = channel.sampler();
                let interpolation = match sampler.interpolation() {
                    gltf::animation::Interpolation::Step => Interpolation::Step,
                    gltf::animation::Interpolation::Linear => Interpolation::Linear,
                    gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
                };
                let reader = channel.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
                let bad = |reason: &str| SceneError::Animation {
                    path: self.path.to_path_buf(),
                    animation: animation.name().map_or_else(|| animation.index().to_string(), String::from),
                    reason: reason.to_string(),
                };
                let times: Vec<f32> =
                    reader.read_inputs().ok_or_else(|| bad("its key times cannot be read"))?.collect();
                use gltf::animation::util::ReadOutputs;
                let outputs = reader.read_outputs().ok_or_else(|| bad("its values cannot be read"))?;
                let motion = &mut motions[target];
                match outputs {
                    ReadOutputs::Translations(v) => {
                        motion.translation =
                            Some(Keyframes { times, values: v.map(Vec3::from).collect(), interpolation });
                    }
                    ReadOutputs::Scales(v) => {
                        motion.scale = Some(Keyframes { times, values: v.map(Vec3::from).collect(), interpolation });
                    }
                    ReadOutputs::Rotations(v) => {
                        let values = v.into_f32().map(Quat::from_array).collect();
                        motion.rotation = Some(Keyframes { times, values, interpolation });
                    }
                    ReadOutputs::MorphTargetWeights(_) => continue,
                }
                let consistent = motion.translation.as_ref().is_none_or(Keyframes::is_consistent)
                    && motion.rotation.as_ref().is_none_or(Keyframes::is_consistent)
                    && motion.scale.as_ref().is_none_or(Keyframes::is_consistent);
                if !consistent {
                    return Err(bad("its key times do not increase or its values do not match them"));
                }
            }
        }
        let mut paths = Vec::new();
        for (index, camera) in cameras {
            let mut chain = vec![*index];
            while let Some(p) = parent[*chain.last().expect("the chain holds the camera")] {
                if chain.len() > nodes.len() {
                    break;
                }
                chain.push(p);
            }
            let chain: Vec<NodeMotion> = chain.iter().rev().map(|&i| motions[i].clone()).collect();
            let path = CameraPath { camera: camera.clone(), chain };
            if path.is_animated() {
                paths.push(path);
            }
        }
        Ok(paths)
    }

    /// A material; `{"jnd": {"merl": "file.binary"}}` in its extras replaces the
    /// metallic–roughness model by the measured BRDF.
    fn material(&self, m: &gltf::Material<'_>) -> Result<SurfaceMaterial, SceneError> {
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, _] = pbr.base_color_factor();
        let transmission = m.transmission().map_or(0.0, |t| t.transmission_factor());
        let ior = m.ior().unwrap_or(1.5);
        let strength = m.emissive_strength().unwrap_or(1.0);
        let name = m.name().map_or_else(|| format!("material {}", m.index().unwrap_or(0)), String::from);
        let merl = m
            .extras()
            .as_ref()
            .and_then(|raw| serde_json::from_str::<serde_json::Value>(raw.get()).ok())
            .and_then(|v| v.get("jnd")?.get("merl")?.as_str().map(String::from));
        let material = match merl {
            Some(file) => {
                let brdf = crate::preflight::resolve(self.path, &file, &format!("material {name:?}"), &self.options)?;
                let measured = crate::MerlBrdf::load(&brdf).map_err(|source| SceneError::Brdf {
                    path: self.path.to_path_buf(),
                    material: name.clone(),
                    brdf,
                    source,
                })?;
                Material::measured(measured)
            }
            None => Material::from_metallic_roughness(
                [r, g, b],
                pbr.metallic_factor(),
                pbr.roughness_factor(),
                transmission,
                ior,
            ),
        };
        Ok(SurfaceMaterial {
            name,
            material,
            emission: scale(m.emissive_factor(), strength),
            base_colour_texture: pbr.base_color_texture().map(|info| self.texture(&info)).transpose()?,
            emissive_texture: m.emissive_texture().map(|info| self.texture(&info)).transpose()?,
        })
    }

    /// An 8-bit texture image as linear reflectance (16-bit and float images are not read).
    /// A base-colour texture: 8- or 16-bit sRGB; any other format is refused, not dropped.
    /// The texture a material references, with its sampler's wrap modes and its
    /// KHR_texture_transform. jnd reads one set of texture coordinates, TEXCOORD_0.
    fn texture(&self, info: &gltf::texture::Info<'_>) -> Result<Arc<Texture>, SceneError> {
        use gltf::image::Format;
        use gltf::texture::WrappingMode;
        let texture = info.texture();
        let bad = |reason: String| SceneError::Uri {
            path: self.path.to_path_buf(),
            element: format!("texture {}", texture.index()),
            reason,
        };
        let data = self.images.get(texture.source().index()).ok_or_else(|| bad("its image was not loaded".into()))?;
        let (w, h) = (data.width as usize, data.height as usize);
        let made = match data.format {
            Format::R8 => Texture::from_srgb8(w, h, 1, &data.pixels),
            Format::R8G8 => Texture::from_srgb8(w, h, 2, &data.pixels),
            Format::R8G8B8 => Texture::from_srgb8(w, h, 3, &data.pixels),
            Format::R8G8B8A8 => Texture::from_srgb8(w, h, 4, &data.pixels),
            Format::R16 => Texture::from_srgb16(w, h, 1, &data.pixels),
            Format::R16G16 => Texture::from_srgb16(w, h, 2, &data.pixels),
            Format::R16G16B16 => Texture::from_srgb16(w, h, 3, &data.pixels),
            Format::R16G16B16A16 => Texture::from_srgb16(w, h, 4, &data.pixels),
            other => {
                return Err(bad(format!("pixel format {other:?} is not supported as a colour (8- or 16-bit only)")));
            }
        };
        let made = made.ok_or_else(|| bad(format!("its {w} × {h} pixels do not match the image data")))?;
        let transform = info.texture_transform();
        let set = transform.as_ref().and_then(|t| t.tex_coord()).unwrap_or(info.tex_coord());
        if set != 0 {
            return Err(bad(format!("it is read with TEXCOORD_{set}; jnd reads TEXCOORD_0 only")));
        }
        let wrap = |mode: WrappingMode| match mode {
            WrappingMode::Repeat => Wrap::Repeat,
            WrappingMode::ClampToEdge => Wrap::ClampToEdge,
            WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        };
        let sampler = texture.sampler();
        let transform =
            transform.map_or(glam::Affine2::IDENTITY, |t| texture_transform(t.offset(), t.rotation(), t.scale()));
        if !transform.is_finite() {
            return Err(bad("its KHR_texture_transform is not finite".into()));
        }
        Ok(Arc::new(made.with_sampling([wrap(sampler.wrap_s()), wrap(sampler.wrap_t())], transform)))
    }

    fn mesh(
        &self,
        mesh: &gltf::Mesh<'_>,
        world: Mat4,
        default_material: u32,
        object: u32,
        out: &mut Vec<Triangle>,
    ) -> Result<(), SceneError> {
        let mesh_name = mesh.name().map_or_else(|| format!("#{}", mesh.index()), String::from);
        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        let mirrored = Mat3::from_mat4(world).determinant() < 0.0;
        for (pi, prim) in mesh.primitives().enumerate() {
            let bad = |reason: String| SceneError::Primitive {
                path: self.path.to_path_buf(),
                mesh: mesh_name.clone(),
                primitive: pi,
                reason,
            };
            if prim.mode() != gltf::mesh::Mode::Triangles {
                return Err(bad(format!("mode {:?} is not supported (only triangles)", prim.mode())));
            }
            check_attribute_types(&prim).map_err(bad)?;
            let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| bad("has no POSITION attribute".into()))?
                .map(Vec3::from)
                .collect();
            if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
                return Err(bad(format!("POSITION {i} is not finite: {}", positions[i])));
            }
            if let Some(i) =
                positions.iter().position(|p| world.transform_point3(*p).abs().max_element() > MAX_COORDINATE)
            {
                return Err(bad(format!(
                    "POSITION {i} lies {:e} m from the origin; jnd takes coordinates within {MAX_COORDINATE:e} m",
                    world.transform_point3(positions[i]).abs().max_element()
                )));
            }
            let normals: Option<Vec<Vec3>> = reader.read_normals().map(|n| n.map(Vec3::from).collect());
            let uvs: Option<Vec<Vec2>> = reader.read_tex_coords(0).map(|t| t.into_f32().map(Vec2::from).collect());
            for (name, len) in [("NORMAL", normals.as_ref().map(Vec::len)), ("TEXCOORD_0", uvs.as_ref().map(Vec::len))]
            {
                if let Some(n) = len.filter(|&n| n != positions.len()) {
                    return Err(bad(format!("{name} has {n} entries for {} positions", positions.len())));
                }
            }
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            if !indices.len().is_multiple_of(3) {
                return Err(bad(format!("{} indices do not make whole triangles", indices.len())));
            }
            if let Some(&i) = indices.iter().find(|&&i| i as usize >= positions.len()) {
                return Err(bad(format!("index {i} is out of range ({} vertices)", positions.len())));
            }
            let material = prim.material().index().map_or(default_material, |i| i as u32);
            for tri in indices.chunks_exact(3) {
                let mut idx = [tri[0] as usize, tri[1] as usize, tri[2] as usize];
                if mirrored {
                    idx.swap(1, 2);
                }
                let vertices = idx.map(|i| world.transform_point3(positions[i]));
                let mut t = Triangle { object, ..Triangle::flat(vertices, material) };
                if t.area() == 0.0 {
                    continue;
                }
                if let Some(n) = &normals {
                    t.normals = idx.map(|i| (normal_matrix * n[i]).normalize_or(t.geometric_normal()));
                }
                t.uvs = uvs.as_ref().map(|uv| idx.map(|i| uv[i]));
                out.push(t);
            }
        }
        Ok(())
    }

    fn punctual(
        &self,
        light: &gltf::khr_lights_punctual::Light<'_>,
        node: &gltf::Node<'_>,
        world: Mat4,
    ) -> Result<Light, SceneError> {
        use gltf::khr_lights_punctual::Kind;
        let element = format!("node {:?} light {}", node.name().unwrap_or(""), light.index());
        let intensity = light.intensity();
        if !(intensity.is_finite() && intensity >= 0.0) {
            return Err(SceneError::Light {
                path: self.path.to_path_buf(),
                element,
                reason: format!("intensity {intensity} is not a non-negative number"),
            });
        }
        if intensity > MAX_LIGHT_INTENSITY {
            return Err(SceneError::Light {
                path: self.path.to_path_buf(),
                element,
                reason: format!(
                    "intensity {intensity:e} (cd, or lux for a directional light) is beyond any real source \
                     ({MAX_LIGHT_INTENSITY:e}): luminances would overflow"
                ),
            });
        }
        let colour = scale(light_colour(light.color()), intensity);
        let position = world.transform_point3(Vec3::ZERO);
        let direction = world.transform_vector3(Vec3::NEG_Z).normalize();
        Ok(match light.kind() {
            Kind::Point => Light::Point { position, intensity: colour },
            Kind::Directional => Light::Directional { direction, illuminance: colour },
            Kind::Spot { inner_cone_angle, outer_cone_angle }
                if !(0.0 <= inner_cone_angle
                    && inner_cone_angle < outer_cone_angle
                    && outer_cone_angle <= std::f32::consts::FRAC_PI_2) =>
            {
                return Err(SceneError::Light {
                    path: self.path.to_path_buf(),
                    element,
                    reason: format!(
                        "spot cone angles inner {inner_cone_angle} and outer {outer_cone_angle} rad: KHR_lights_punctual \
                         asks for 0 ≤ inner < outer ≤ π/2 (in Blender, a spot's Blend above 0)"
                    ),
                });
            }
            Kind::Spot { inner_cone_angle, outer_cone_angle } => Light::Spot {
                position,
                direction,
                intensity: colour,
                cos_inner: inner_cone_angle.cos(),
                cos_outer: outer_cone_angle.cos(),
            },
        })
    }

    fn ies_profiles(&self, doc: &gltf::Document) -> Result<Vec<Option<Arc<IesProfile>>>, SceneError> {
        let Some(list) = doc.extension_value("EXT_lights_ies").and_then(|v| v.get("lights")).and_then(|l| l.as_array())
        else {
            return Ok(Vec::new());
        };
        list.iter()
            .enumerate()
            .map(|(i, entry)| {
                let (text, ies_path) = if let Some(uri) = entry.get("uri").and_then(|u| u.as_str()) {
                    let ies_path = crate::preflight::resolve(self.path, uri, "EXT_lights_ies profile", &self.options)?;
                    let text = std::fs::read_to_string(&ies_path).map_err(|e| SceneError::Ies {
                        path: self.path.to_path_buf(),
                        ies: ies_path.clone(),
                        source: Box::new(e),
                    })?;
                    (text, ies_path)
                } else if let Some(view) = entry.get("bufferView").and_then(|v| v.as_u64()) {
                    let ies_path = std::path::PathBuf::from(format!("in bufferView {view}"));
                    let bytes = self.buffer_view_bytes(doc, view as usize).ok_or_else(|| SceneError::Light {
                        path: self.path.to_path_buf(),
                        element: format!("EXT_lights_ies light {i}"),
                        reason: format!("bufferView {view} does not exist or lies outside its buffer"),
                    })?;
                    let text = String::from_utf8_lossy(bytes).into_owned();
                    (text, ies_path)
                } else {
                    return Ok(None);
                };
                let profile = IesProfile::parse(&text).map_err(|e| SceneError::Ies {
                    path: self.path.to_path_buf(),
                    ies: ies_path,
                    source: Box::new(e),
                })?;
                Ok(Some(Arc::new(profile)))
            })
            .collect()
    }

    /// The bytes of buffer view `index`, if it lies within its buffer.
    fn buffer_view_bytes(&self, doc: &gltf::Document, index: usize) -> Option<&[u8]> {
        let view = doc.views().nth(index)?;
        let buffer = self.buffers.get(view.buffer().index())?;
        buffer.0.get(view.offset()..view.offset().checked_add(view.length())?)
    }

    fn ies_light(&self, node: &gltf::Node<'_>, world: Mat4) -> Result<Option<Light>, SceneError> {
        let Some(ext) = node.extension_value("EXT_lights_ies") else { return Ok(None) };
        let element = format!("node {:?} EXT_lights_ies", node.name().unwrap_or(""));
        let index = ext.get("light").and_then(|l| l.as_u64()).ok_or_else(|| SceneError::Light {
            path: self.path.to_path_buf(),
            element: element.clone(),
            reason: "has no \"light\" index".into(),
        })? as usize;
        let profile = self.ies.get(index).cloned().flatten().ok_or_else(|| SceneError::Light {
            path: self.path.to_path_buf(),
            element,
            reason: format!("light {index} is not in the root's EXT_lights_ies list"),
        })?;
        let multiplier = ext.get("multiplier").and_then(|m| m.as_f64()).unwrap_or(1.0) as f32;
        if !(multiplier.is_finite() && (0.0..=MAX_LIGHT_INTENSITY).contains(&multiplier)) {
            return Err(SceneError::Light {
                path: self.path.to_path_buf(),
                element: format!("node {:?} EXT_lights_ies", node.name().unwrap_or("")),
                reason: format!("multiplier {multiplier} is not a number from 0 to {:e}", MAX_LIGHT_INTENSITY),
            });
        }
        let colour = ext
            .get("color")
            .and_then(|c| c.as_array())
            .map(|c| std::array::from_fn(|k| c.get(k).and_then(|v| v.as_f64()).unwrap_or(1.0) as f32))
            .unwrap_or([1.0; 3]);
        let orientation = Mat3::from_mat4(world);
        let orientation = Mat3::from_cols(
            orientation.x_axis.normalize(),
            orientation.y_axis.normalize(),
            orientation.z_axis.normalize(),
        );
        Ok(Some(Light::Goniometric {
            position: world.transform_point3(Vec3::ZERO),
            orientation,
            profile,
            tint: scale(light_colour(colour), multiplier),
        }))
    }
}
