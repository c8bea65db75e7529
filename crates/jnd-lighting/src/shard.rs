//! Photon tracing across machines: a DEPT run's batches split among `K` shards, each traced
//! alone and saved as a partial solution, merged into the solution one machine would have
//! made of the same batches, bit for bit.
//!
//! Batch `b` of a run draws its photons from its own streams (seeded by the run's seed and
//! `b`), so shard `I` of `K` traces the batches `b ≡ I (mod K)` without the others. What a
//! batch leaves is, per element and bucket (direct, indirect), the sum of its photons' flux
//! and their count ([`TracedBatch`]). The merge folds the batches into the sums in batch
//! order, exactly as [`Dept::run_batch`] does one after the other, and estimates the
//! vertices once: the floating-point additions are the same, in the same order, so the
//! merged solution is the one-machine solution's bytes.
//!
//! A partial file holds, little-endian:
//!
//! | field | bytes |
//! |---|---|
//! | magic `JNDSHARD`, format version (u32) | 12 |
//! | scene digest (u64), element size (f32), vertices (u32), elements (u32) | 20 |
//! | seed (u64), photons asked for (u64), photons per batch (u32), shard and shards (2 × u32) | 28 |
//! | the scene's path as given (u16 length, UTF-8) | 2 + length |
//! | batches (u32), each: index (u64), rays (u64), then direct and indirect buckets: count (u32), each element (u32), flux (3 × f64), photons (u64) | |
//! | CRC-32 of everything before | 4 |

use std::path::{Path, PathBuf};

use jnd_scene::Scene;

use crate::dept::{BucketSum, Dept, DeptConfig, TracedBatch};
use crate::ids::ElementId;
use crate::lighting_file::{
    HEADER_BYTES, LightingFileError, Provenance, Reader, read_checked, scene_digest, write_checked,
};
use crate::mesh::LightingMesh;

const MAGIC: &[u8; 8] = b"JNDSHARD";
/// The partial format this build writes and reads.
pub const PARTIAL_FORMAT_VERSION: u32 = 1;

/// One shard's share of a DEPT run: its batches' buckets and what they belong to.
#[derive(Debug, Clone, PartialEq)]
pub struct Partial {
    /// The scene's path as the shard was given it.
    pub scene: PathBuf,
    digest: u64,
    element_size: f32,
    vertices: u32,
    elements: u32,
    /// The run's seed.
    pub seed: u64,
    /// The photons the whole run traces.
    pub photons: u64,
    photons_per_batch: u32,
    /// This shard, from 0.
    pub shard: u32,
    /// The number of shards.
    pub shards: u32,
    batches: Vec<TracedBatch>,
}

/// The batches of a run of `photons` photons in batches of `per_batch`.
fn batch_count(photons: u64, per_batch: u32) -> u64 {
    photons.div_ceil(u64::from(per_batch.max(1)))
}

impl Partial {
    /// Traces shard `shard` of `shards` of a DEPT run of `photons` photons on `mesh` with
    /// `config` (as [`crate::Method::Dept`]'s solver would run it).
    ///
    /// # Errors
    /// [`crate::LightingError::NoLights`] when no light in the scene emits.
    pub fn trace(
        scene: &Scene,
        scene_path: &Path,
        mesh: &LightingMesh,
        config: DeptConfig,
        photons: u64,
        (shard, shards): (u32, u32),
    ) -> Result<Self, crate::LightingError> {
        let dept = Dept::new(scene, mesh, config)?;
        let batches = (0..batch_count(photons, config.photons_per_batch))
            .filter(|b| b % u64::from(shards) == u64::from(shard))
            .map(|b| dept.trace_batch(mesh, b))
            .collect();
        Ok(Self {
            scene: scene_path.to_path_buf(),
            digest: scene_digest(scene),
            element_size: mesh.element_size(),
            vertices: mesh.vertices().len() as u32,
            elements: mesh.elements().len() as u32,
            seed: config.seed,
            photons,
            photons_per_batch: config.photons_per_batch,
            shard,
            shards,
            batches,
        })
    }

    /// The batches this shard traced.
    pub fn batches(&self) -> u64 {
        self.batches.len() as u64
    }

    /// Merges the partials of every shard of one run into its solution on `scene`: the
    /// mesh one machine's `--method dept --photons N` run leaves, with its provenance.
    ///
    /// # Errors
    /// When the partials are not every shard of one run of this scene, each once.
    pub fn merge(scene: &Scene, parts: &[(PathBuf, Partial)]) -> Result<(LightingMesh, Provenance), MergeError> {
        let Some((first_path, first)) = parts.first() else { return Err(MergeError::Empty) };
        let mismatch = |path: &Path, reason: String| MergeError::Mismatch { path: path.to_path_buf(), reason };
        let run =
            |p: &Partial| (p.element_size, p.vertices, p.elements, p.seed, p.photons, p.photons_per_batch, p.shards);
        let mut shards: Vec<Option<&PathBuf>> = vec![None; first.shards as usize];
        for (path, p) in parts {
            if p.digest != scene_digest(scene) {
                return Err(mismatch(path, "it was traced on another scene (or another version of it)".into()));
            }
            if run(p) != run(first) {
                let why = "element size, seed, photons or shards differ";
                return Err(mismatch(path, format!("it belongs to another run than {} ({why})", first_path.display())));
            }
            match &mut shards[p.shard as usize] {
                Some(other) => return Err(mismatch(path, format!("shard {} is also {}", p.shard, other.display()))),
                slot => *slot = Some(path),
            }
        }
        if let Some(missing) = shards.iter().position(Option::is_none) {
            return Err(MergeError::Missing { shard: missing as u32, shards: first.shards });
        }
        let mut mesh = LightingMesh::build(scene, first.element_size);
        if (mesh.vertices().len(), mesh.elements().len()) != (first.vertices as usize, first.elements as usize) {
            return Err(mismatch(first_path, "this scene's mesh has other elements".into()));
        }
        let mut config = crate::SolverConfig::for_mesh(&mesh, first.seed).dept;
        config.photons_per_batch = first.photons_per_batch;
        let mut batches: Vec<&TracedBatch> = parts.iter().flat_map(|(_, p)| &p.batches).collect();
        batches.sort_by_key(|b| b.index);
        let count = batch_count(first.photons, first.photons_per_batch);
        if batches.len() as u64 != count || batches.iter().enumerate().any(|(i, b)| b.index != i as u64) {
            return Err(mismatch(first_path, format!("the shards do not hold batches 0 to {} once each", count - 1)));
        }
        let mut dept = Dept::new(scene, &mesh, config).map_err(|e| mismatch(first_path, e.to_string()))?;
        for b in batches {
            dept.add_traced(b);
        }
        dept.update_vertices(&mut mesh);
        mesh.constrain_hanging_vertices();
        let photons = count * u64::from(first.photons_per_batch);
        Ok((mesh, Provenance { method: crate::Method::Dept.name().into(), photons, seed: first.seed }))
    }
}

/// Why partials cannot be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// No partial was given.
    #[error("no partial solutions to merge")]
    Empty,
    /// A shard of the run is not among the partials.
    #[error("shard {shard} of {shards} is missing")]
    Missing {
        /// The missing shard.
        shard: u32,
        /// The run's shards.
        shards: u32,
    },
    /// A partial does not fit with the others or the scene.
    #[error("{}: {reason}", path.display())]
    Mismatch {
        /// The partial.
        path: PathBuf,
        /// What does not fit.
        reason: String,
    },
}

impl Partial {
    /// Writes the partial to `path` (atomically).
    ///
    /// # Errors
    /// When the file cannot be written.
    pub fn save(&self, path: &Path) -> Result<(), LightingFileError> {
        let mut out = Vec::new();
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&PARTIAL_FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&self.digest.to_le_bytes());
        out.extend_from_slice(&self.element_size.to_le_bytes());
        out.extend_from_slice(&self.vertices.to_le_bytes());
        out.extend_from_slice(&self.elements.to_le_bytes());
        out.extend_from_slice(&self.seed.to_le_bytes());
        out.extend_from_slice(&self.photons.to_le_bytes());
        out.extend_from_slice(&self.photons_per_batch.to_le_bytes());
        out.extend_from_slice(&self.shard.to_le_bytes());
        out.extend_from_slice(&self.shards.to_le_bytes());
        let scene = self.scene.to_string_lossy();
        let scene = &scene.as_bytes()[..scene.len().min(usize::from(u16::MAX))];
        out.extend_from_slice(&(scene.len() as u16).to_le_bytes());
        out.extend_from_slice(scene);
        out.extend_from_slice(&(self.batches.len() as u32).to_le_bytes());
        for b in &self.batches {
            out.extend_from_slice(&b.index.to_le_bytes());
            out.extend_from_slice(&b.rays.to_le_bytes());
            for buckets in [&b.direct, &b.indirect] {
                out.extend_from_slice(&(buckets.len() as u32).to_le_bytes());
                for s in buckets {
                    out.extend_from_slice(&s.element.0.to_le_bytes());
                    for f in s.flux {
                        out.extend_from_slice(&f.to_le_bytes());
                    }
                    out.extend_from_slice(&s.photons.to_le_bytes());
                }
            }
        }
        write_checked(path, out, "partial solution")
    }

    /// Reads a partial written by [`Partial::save`].
    ///
    /// # Errors
    /// When the file cannot be read, is not a partial of this format, or is damaged.
    pub fn load(path: &Path) -> Result<Self, LightingFileError> {
        let bad = |reason: String| LightingFileError::Invalid { path: path.to_path_buf(), reason };
        let body = read_checked(path, MAGIC, PARTIAL_FORMAT_VERSION, "partial solution")?;
        let body = body.as_slice();
        let mut r = Reader { bytes: body, at: HEADER_BYTES };
        let short = || bad("the file ends early".into());
        let (digest, element_size) = (r.u64().ok_or_else(short)?, r.f32().ok_or_else(short)?);
        let (vertices, elements) = (r.u32().ok_or_else(short)?, r.u32().ok_or_else(short)?);
        let (seed, photons, photons_per_batch) =
            (r.u64().ok_or_else(short)?, r.u64().ok_or_else(short)?, r.u32().ok_or_else(short)?);
        let (shard, shards) = (r.u32().ok_or_else(short)?, r.u32().ok_or_else(short)?);
        if shards == 0 || shard >= shards || photons_per_batch == 0 {
            return Err(bad(format!("shard {shard} of {shards}, {photons_per_batch} photons per batch")));
        }
        let length = u16::from_le_bytes(r.take(2).ok_or_else(short)?.try_into().expect("two bytes"));
        let scene = PathBuf::from(String::from_utf8_lossy(r.take(usize::from(length)).ok_or_else(short)?).into_owned());
        let count = r.u32().ok_or_else(short)?;
        let mut batches = Vec::new();
        for _ in 0..count {
            let (index, rays) = (r.u64().ok_or_else(short)?, r.u64().ok_or_else(short)?);
            let mut buckets = || -> Option<Vec<BucketSum>> {
                let n = r.u32()?;
                (0..n)
                    .map(|_| {
                        let element = ElementId(r.u32()?);
                        let flux = [r.f64()?, r.f64()?, r.f64()?];
                        Some(BucketSum { element, flux, photons: r.u64()? })
                    })
                    .collect()
            };
            let direct = buckets().ok_or_else(short)?;
            let indirect = buckets().ok_or_else(short)?;
            if direct.iter().chain(&indirect).any(|s| s.element.0 >= elements) {
                return Err(bad(format!("batch {index} deposits on an element beyond the mesh's {elements}")));
            }
            batches.push(TracedBatch { index, rays, direct, indirect });
        }
        if r.at != body.len() {
            return Err(bad(format!("{} bytes after the last batch", body.len() - r.at)));
        }
        Ok(Self {
            scene,
            digest,
            element_size,
            vertices,
            elements,
            seed,
            photons,
            photons_per_batch,
            shard,
            shards,
            batches,
        })
    }
}
