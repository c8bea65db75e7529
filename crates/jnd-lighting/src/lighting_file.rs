//! A lighting solution on disk: solve once, render many views (a walkthrough's shards, a
//! re-render at another resolution) from the same mesh.
//!
//! The file does not store geometry. The mesh is rebuilt from the scene and the element
//! size, its refinement replayed from the list of split elements (splits number children and
//! midpoints in the order they happen, so the replay gives the same indices), and the
//! vertices' illuminance read back. Layout, little-endian:
//!
//! | field | bytes |
//! |---|---|
//! | magic `JNDLIGHT`, format version (u32) | 12 |
//! | scene digest (u64, FNV-1a over the triangles' corners and materials) | 8 |
//! | element size (f32), vertices (u32), elements (u32) | 12 |
//! | method (u8 length, UTF-8), photons (u64), seed (u64) | 17 + length |
//! | split elements (u32 count, u32 each, in the order they were split) | 4 + 4 n |
//! | per vertex, direct then indirect: lux (3 × f32), samples (u64), variance (f32) | 48 per vertex |
//! | CRC-32 of everything before | 4 |
//!
//! A file from another scene (digest), another format version, a damaged file (checksum) or
//! one whose splits do not replay on this scene is refused, naming the file.

use std::path::{Path, PathBuf};

use jnd_scene::Scene;

use crate::ids::ElementId;
use crate::mesh::{Estimate, LightingMesh, VertexIlluminance};

const MAGIC: &[u8; 8] = b"JNDLIGHT";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// Where a saved solution came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Provenance {
    /// The method's name.
    pub method: String,
    /// Photons traced.
    pub photons: u64,
    /// The seed of the random streams.
    pub seed: u64,
}

/// Why a lighting file cannot be read or written.
#[derive(Debug, thiserror::Error)]
pub enum LightingFileError {
    /// The file cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a lighting solution this build can use.
    #[error("{path}: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// A digest of what the mesh is built from: every triangle's corners and material.
pub fn scene_digest(scene: &Scene) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for t in scene.triangles() {
        for v in t.vertices {
            for c in v.to_array() {
                eat(&c.to_bits().to_le_bytes());
            }
        }
        eat(&t.material.to_le_bytes());
    }
    h
}

impl LightingMesh {
    /// Writes the solution to `path` (atomically), with its provenance.
    pub fn save(&self, scene: &Scene, provenance: &Provenance, path: &Path) -> Result<(), LightingFileError> {
        let mut out = Vec::with_capacity(64 + 48 * self.vertices().len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&scene_digest(scene).to_le_bytes());
        out.extend_from_slice(&self.element_size().to_le_bytes());
        out.extend_from_slice(&(self.vertices().len() as u32).to_le_bytes());
        out.extend_from_slice(&(self.elements().len() as u32).to_le_bytes());
        let method = provenance.method.as_bytes();
        out.push(method.len().min(255) as u8);
        out.extend_from_slice(&method[..method.len().min(255)]);
        out.extend_from_slice(&provenance.photons.to_le_bytes());
        out.extend_from_slice(&provenance.seed.to_le_bytes());
        let mut splits: Vec<(ElementId, ElementId)> = self
            .elements()
            .iter()
            .enumerate()
            .filter_map(|(i, e)| e.children.map(|c| (c[0], ElementId::from_index(i))))
            .collect();
        splits.sort_unstable();
        out.extend_from_slice(&(splits.len() as u32).to_le_bytes());
        for (_, e) in &splits {
            out.extend_from_slice(&e.0.to_le_bytes());
        }
        for v in self.illuminance() {
            for est in [&v.direct, &v.indirect] {
                for c in est.lux {
                    out.extend_from_slice(&c.to_le_bytes());
                }
                out.extend_from_slice(&est.samples.to_le_bytes());
                out.extend_from_slice(&est.variance.to_le_bytes());
            }
        }
        write_checked(path, out, "lighting solution")
    }

    /// Reads a solution written by [`save`](Self::save) for `scene`.
    pub fn load(scene: &Scene, path: &Path) -> Result<(LightingMesh, Provenance), LightingFileError> {
        let bad = |reason: String| LightingFileError::Invalid { path: path.to_path_buf(), reason };
        let body = read_checked(path, MAGIC, FORMAT_VERSION, "lighting solution")?;
        let body = body.as_slice();
        let mut r = Reader { bytes: body, at: HEADER_BYTES };
        let short = || bad("the file ends early".into());
        if r.u64().ok_or_else(short)? != scene_digest(scene) {
            return Err(bad("the solution was computed for another scene (or another version of this one)".into()));
        }
        let element_size = r.f32().ok_or_else(short)?;
        let (vertices, elements) = (r.u32().ok_or_else(short)? as usize, r.u32().ok_or_else(short)? as usize);
        let method_len = usize::from(r.take(1).ok_or_else(short)?[0]);
        let method = String::from_utf8_lossy(r.take(method_len).ok_or_else(short)?).into_owned();
        let provenance = Provenance { method, photons: r.u64().ok_or_else(short)?, seed: r.u64().ok_or_else(short)? };
        if !(element_size.is_finite() && element_size > 0.0) {
            return Err(bad(format!("element size {element_size} m")));
        }
        let splits = r.u32().ok_or_else(short)? as usize;
        if body.len() - r.at < 4 * splits + 48 * vertices {
            return Err(short());
        }
        let mut mesh = LightingMesh::build(scene, element_size);
        for _ in 0..splits {
            let e = ElementId(r.u32().ok_or_else(short)?);
            if mesh.elements().get(e.index()).is_none_or(|el| !el.is_leaf()) {
                return Err(bad(format!("split of element {e}, which this scene's mesh does not have as a leaf")));
            }
            mesh.split(e);
        }
        if mesh.vertices().len() != vertices || mesh.elements().len() != elements {
            return Err(bad(format!(
                "the refinement replays to {} vertices and {} elements, the file has {vertices} and {elements}",
                mesh.vertices().len(),
                mesh.elements().len()
            )));
        }
        for v in mesh.illuminance_mut() {
            let mut estimate = || -> Option<Estimate> {
                Some(Estimate { lux: [r.f32()?, r.f32()?, r.f32()?], samples: r.u64()?, variance: r.f32()? })
            };
            let (direct, indirect) = (estimate().ok_or_else(short)?, estimate().ok_or_else(short)?);
            *v = VertexIlluminance { direct, indirect };
        }
        if r.at != body.len() {
            return Err(bad(format!("{} bytes after the last vertex", body.len() - r.at)));
        }
        Ok((mesh, provenance))
    }
}

/// Magic and format version: where a checked file's own fields begin.
pub(crate) const HEADER_BYTES: usize = 12;

/// Appends the CRC-32 of `out` and writes it to `path` atomically; errors name `what`.
pub(crate) fn write_checked(path: &Path, mut out: Vec<u8>, what: &str) -> Result<(), LightingFileError> {
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    jnd_image::write_bytes_atomically(path, &out).map_err(|e| LightingFileError::Invalid {
        path: path.to_path_buf(),
        reason: format!("cannot write the {what}: {e}"),
    })
}

/// The body of a file that [`write_checked`] wrote (its checksum off), once it is a
/// regular file that starts with `magic` and `version` and whose checksum holds.
pub(crate) fn read_checked(
    path: &Path,
    magic: &[u8; 8],
    version: u32,
    what: &str,
) -> Result<Vec<u8>, LightingFileError> {
    let bad = |reason: String| LightingFileError::Invalid { path: path.to_path_buf(), reason };
    let io = |source| LightingFileError::Io { path: path.to_path_buf(), source };
    if !std::fs::metadata(path).map_err(io)?.is_file() {
        return Err(bad("not a regular file".into()));
    }
    let mut bytes = std::fs::read(path).map_err(io)?;
    if bytes.len() < HEADER_BYTES + 4 || &bytes[..8] != magic {
        let name = String::from_utf8_lossy(magic);
        return Err(bad(format!("not a jnd {what} (no {name} header)")));
    }
    let tail = bytes.split_off(bytes.len() - 4);
    if crc32fast::hash(&bytes).to_le_bytes()[..] != tail[..] {
        return Err(bad("the checksum does not match: the file is damaged or truncated".into()));
    }
    let found = u32::from_le_bytes(bytes[8..12].try_into().expect("four bytes"));
    if found != version {
        return Err(bad(format!("{what} format version {found}; this jnd reads version {version}")));
    }
    Ok(bytes)
}

/// Little-endian fields from a byte slice.
pub(crate) struct Reader<'a> {
    pub bytes: &'a [u8],
    pub at: usize,
}

impl Reader<'_> {
    pub fn take(&mut self, n: usize) -> Option<&[u8]> {
        let s = self.bytes.get(self.at..self.at.checked_add(n)?)?;
        self.at += n;
        Some(s)
    }
    pub fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    pub fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    pub fn f32(&mut self) -> Option<f32> {
        Some(f32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    pub fn f64(&mut self) -> Option<f64> {
        Some(f64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
}
