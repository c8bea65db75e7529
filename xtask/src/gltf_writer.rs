//! A small glTF 2.0 writer for the bundled scenes: one `.gltf` (JSON) and one `.bin`,
//! byte-for-byte the same on every run (no maps with random order, no timestamps).

use std::path::Path;

use anyhow::{Context, Result};
use serde_json::{Value, json};

/// A scene under construction.
#[derive(Default)]
pub struct GltfWriter {
    bin: Vec<u8>,
    buffer_views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    materials: Vec<Value>,
    nodes: Vec<Value>,
    animations: Vec<Value>,
    lights: Vec<Value>,
    ies_profiles: Vec<Value>,
    cameras: Vec<Value>,
    extensions_used: Vec<&'static str>,
}

impl GltfWriter {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.buffer_views.push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.buffer_views.len() - 1
    }

    /// A Lambertian material of linear RGB reflectance `rho`, optionally emitting luminance
    /// `emission` (cd/m²) through KHR_materials_emissive_strength.
    pub fn lambertian(&mut self, name: &str, rho: [f32; 3], emission: Option<f32>) -> usize {
        let mut m = json!({
            "name": name,
            "pbrMetallicRoughness": {"baseColorFactor": [rho[0], rho[1], rho[2], 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}
        });
        if let Some(l) = emission {
            m["emissiveFactor"] = json!([1.0, 1.0, 1.0]);
            m["extensions"] = json!({"KHR_materials_emissive_strength": {"emissiveStrength": l}});
            self.use_extension("KHR_materials_emissive_strength");
        }
        self.materials.push(m);
        self.materials.len() - 1
    }

    /// A perfect mirror of reflectance `r`.
    pub fn mirror(&mut self, name: &str, r: f32) -> usize {
        self.materials.push(json!({
            "name": name,
            "pbrMetallicRoughness": {"baseColorFactor": [r, r, r, 1.0], "metallicFactor": 1.0, "roughnessFactor": 0.0}
        }));
        self.materials.len() - 1
    }

    /// A glossy dielectric (metallic 0) of base colour `rho` and glTF `roughness`.
    pub fn glossy(&mut self, name: &str, rho: [f32; 3], roughness: f32) -> usize {
        self.materials.push(json!({
            "name": name,
            "pbrMetallicRoughness": {"baseColorFactor": [rho[0], rho[1], rho[2], 1.0], "metallicFactor": 0.0, "roughnessFactor": roughness}
        }));
        self.materials.len() - 1
    }

    /// An emitter of luminance `luminance` (cd/m²) and colour `colour` (unit luminance), with
    /// Lambertian reflectance `rho`.
    pub fn emitter(&mut self, name: &str, rho: [f32; 3], colour: [f32; 3], luminance: f32) -> usize {
        let m = self.lambertian(name, rho, Some(luminance));
        self.materials[m]["emissiveFactor"] = json!(colour);
        m
    }

    /// A spot light of `candela` on its axis at `position`, pointing along `direction`, with
    /// inner and outer cone half-angles in radians.
    pub fn spot_light(&mut self, name: &str, position: [f32; 3], direction: [f32; 3], candela: f32, cones: (f32, f32)) {
        self.use_extension("KHR_lights_punctual");
        self.lights.push(json!({"name": name, "type": "spot", "intensity": candela, "color": [1.0, 1.0, 1.0],
            "spot": {"innerConeAngle": cones.0, "outerConeAngle": cones.1}}));
        let rotation = rotation_from_minus_z(direction);
        self.nodes.push(json!({"name": name, "translation": position, "rotation": rotation,
            "extensions": {"KHR_lights_punctual": {"light": self.lights.len() - 1}}}));
    }

    /// A perspective camera at `position` looking along the −z axis of a node rotated by
    /// `rotation` (unit quaternion x, y, z, w), vertical field of view `yfov` radians.
    pub fn camera(&mut self, name: &str, position: [f32; 3], rotation: [f32; 4], yfov: f32) {
        self.cameras.push(json!({"name": name, "type": "perspective", "perspective": {"yfov": yfov, "znear": 0.01, "aspectRatio": 1.0}}));
        self.nodes.push(
            json!({"name": name, "translation": position, "rotation": rotation, "camera": self.cameras.len() - 1}),
        );
    }

    /// A camera moved by an animation: translation keys as a CUBICSPLINE with Catmull–Rom
    /// tangents through `positions`, rotation keys (unit quaternions) LINEAR, at `times` s.
    pub fn animated_camera(
        &mut self,
        name: &str,
        times: &[f32],
        positions: &[[f32; 3]],
        rotations: &[[f32; 4]],
        yfov: f32,
    ) {
        self.camera(name, positions[0], rotations[0], yfov);
        let node = self.nodes.len() - 1;
        let n = times.len();
        let tangent = |k: usize| -> [f32; 3] {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            std::array::from_fn(|c| (positions[b][c] - positions[a][c]) / (times[b] - times[a]))
        };
        let spline: Vec<[f32; 3]> = positions
            .iter()
            .enumerate()
            .flat_map(|(k, &p)| {
                let t = tangent(k);
                [t, p, t]
            })
            .collect();
        let floats = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let input = self.view(&floats(times));
        self.accessors.push(json!({"bufferView": input, "componentType": 5126, "count": n, "type": "SCALAR", "min": [times[0]], "max": [times[n - 1]]}));
        let input = self.accessors.len() - 1;
        let translation = self.view(&floats(&spline.concat()));
        self.accessors.push(json!({"bufferView": translation, "componentType": 5126, "count": 3 * n, "type": "VEC3"}));
        let translation = self.accessors.len() - 1;
        let rotation = self.view(&floats(&rotations.concat()));
        self.accessors.push(json!({"bufferView": rotation, "componentType": 5126, "count": n, "type": "VEC4"}));
        let rotation = self.accessors.len() - 1;
        self.animations.push(json!({
            "name": format!("{name} path"),
            "samplers": [
                {"input": input, "output": translation, "interpolation": "CUBICSPLINE"},
                {"input": input, "output": rotation, "interpolation": "LINEAR"}
            ],
            "channels": [
                {"sampler": 0, "target": {"node": node, "path": "translation"}},
                {"sampler": 1, "target": {"node": node, "path": "rotation"}}
            ]
        }));
    }

    fn use_extension(&mut self, e: &'static str) {
        if !self.extensions_used.contains(&e) {
            self.extensions_used.push(e);
        }
    }

    /// A mesh node from world-space triangles (flat normals), all of one material.
    pub fn mesh(&mut self, name: &str, triangles: &[[[f32; 3]; 3]], material: usize) {
        let mut positions = Vec::with_capacity(triangles.len() * 36);
        let mut normals = Vec::with_capacity(triangles.len() * 36);
        let (mut min, mut max) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for t in triangles {
            let e1 = [t[1][0] - t[0][0], t[1][1] - t[0][1], t[1][2] - t[0][2]];
            let e2 = [t[2][0] - t[0][0], t[2][1] - t[0][1], t[2][2] - t[0][2]];
            let n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            for v in t {
                for k in 0..3 {
                    positions.extend_from_slice(&v[k].to_le_bytes());
                    normals.extend_from_slice(&(n[k] / len).to_le_bytes());
                    min[k] = min[k].min(v[k]);
                    max[k] = max[k].max(v[k]);
                }
            }
        }
        let count = triangles.len() * 3;
        let pv = self.view(&positions);
        self.accessors.push(
            json!({"bufferView": pv, "componentType": 5126, "count": count, "type": "VEC3", "min": min, "max": max}),
        );
        let nv = self.view(&normals);
        self.accessors.push(json!({"bufferView": nv, "componentType": 5126, "count": count, "type": "VEC3"}));
        let (pa, na) = (self.accessors.len() - 2, self.accessors.len() - 1);
        self.meshes.push(
            json!({"name": name, "primitives": [{"attributes": {"POSITION": pa, "NORMAL": na}, "material": material}]}),
        );
        self.nodes.push(json!({"name": name, "mesh": self.meshes.len() - 1}));
    }

    /// An isotropic point light of `candela` at `position`.
    pub fn point_light(&mut self, name: &str, position: [f32; 3], candela: f32) {
        self.use_extension("KHR_lights_punctual");
        self.lights.push(json!({"name": name, "type": "point", "intensity": candela, "color": [1.0, 1.0, 1.0]}));
        self.nodes.push(json!({"name": name, "translation": position, "extensions": {"KHR_lights_punctual": {"light": self.lights.len() - 1}}}));
    }

    /// A goniometric light (EXT_lights_ies) at `position`, its node rotated by `rotation`
    /// (unit quaternion x, y, z, w; unrotated, the profile's nadir points down −z), with
    /// the profile at `uri` (relative to the scene) and the node's `multiplier`.
    pub fn ies_light(&mut self, name: &str, position: [f32; 3], rotation: [f32; 4], uri: &str, multiplier: f32) {
        self.use_extension("EXT_lights_ies");
        let profile = match self.ies_profiles.iter().position(|p| p["uri"] == uri) {
            Some(i) => i,
            None => {
                self.ies_profiles.push(json!({"uri": uri}));
                self.ies_profiles.len() - 1
            }
        };
        self.nodes.push(json!({"name": name, "translation": position, "rotation": rotation,
            "extensions": {"EXT_lights_ies": {"light": profile, "multiplier": multiplier}}}));
    }

    /// Writes `dir/name.gltf` and `dir/name.bin`.
    pub fn write(self, dir: &Path, name: &str, generator: &str) -> Result<()> {
        let bin_name = format!("{name}.bin");
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": generator},
            "scene": 0,
            "scenes": [{"nodes": (0..self.nodes.len()).collect::<Vec<_>>()}],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": self.materials,
            "accessors": self.accessors,
            "bufferViews": self.buffer_views,
            "buffers": [{"byteLength": self.bin.len(), "uri": bin_name}],
        });
        if !self.cameras.is_empty() {
            doc["cameras"] = json!(self.cameras);
        }
        if !self.animations.is_empty() {
            doc["animations"] = json!(self.animations);
        }
        if !self.extensions_used.is_empty() {
            doc["extensionsUsed"] = json!(self.extensions_used);
        }
        if !self.lights.is_empty() {
            doc["extensions"]["KHR_lights_punctual"] = json!({"lights": self.lights});
        }
        if !self.ies_profiles.is_empty() {
            doc["extensions"]["EXT_lights_ies"] = json!({"lights": self.ies_profiles});
        }
        let json_path = dir.join(format!("{name}.gltf"));
        let mut text = serde_json::to_string_pretty(&doc)?;
        text.push('\n');
        jnd_image::write_bytes_atomically(&dir.join(&bin_name), &self.bin)
            .with_context(|| format!("writing {bin_name}"))?;
        jnd_image::write_bytes_atomically(&json_path, text.as_bytes())
            .with_context(|| format!("writing {}", json_path.display()))?;
        Ok(())
    }
}

/// The unit quaternion (x, y, z, w) turning −z onto the unit vector `d`.
fn rotation_from_minus_z(d: [f32; 3]) -> [f32; 4] {
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let d = d.map(|v| v / len);
    // Half-way vector trick: q = (−z × d, 1 + (−z · d)), normalised.
    let (cx, cy, cz) = (d[1], -d[0], 0.0f32);
    let w = 1.0 - d[2];
    if w < 1e-6 {
        return [0.0, 1.0, 0.0, 0.0];
    }
    let n = (cx * cx + cy * cy + cz * cz + w * w).sqrt();
    [cx / n, cy / n, cz / n, w / n]
}
