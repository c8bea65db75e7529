//! Checks made on a glTF document before any of its data is read: where its files are, and
//! how much memory its accessors claim.
//!
//! A scene is data from elsewhere, and a few bytes of JSON can point anywhere or claim
//! anything. Before the gltf crate reads buffers and images, and before jnd reads IES
//! profiles and measured BRDFs:
//! - every external URI must be valid percent-encoding, and resolve inside the scene's
//!   folder (no absolute paths, schemes or `..` escapes) unless the caller allows external
//!   paths ([`LoadOptions::allow_external_paths`]);
//! - it must name a regular file (not `/dev/zero`, not a directory) of at most
//!   [`MAX_FILE_BYTES`];
//! - every accessor must fit in its buffer view, and one without a view (all zeros, or
//!   sparse) may claim at most [`MAX_VIEWLESS_COUNT`] elements.

use std::path::{Component, Path, PathBuf};

use crate::SceneError;

/// The largest file a scene may reference (4 GiB).
pub const MAX_FILE_BYTES: u64 = 4 << 30;

/// The most elements an accessor without a buffer view may claim (its data is made up).
pub const MAX_VIEWLESS_COUNT: usize = 1 << 24;

/// How a scene is loaded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoadOptions {
    /// Let URIs name files outside the scene's folder (absolute paths, `..`).
    pub allow_external_paths: bool,
    /// Refuse textures whose headers declare more pixels than this (2²⁸ by default: a
    /// decoded texture keeps 16 bytes per pixel).
    pub max_texture_pixels: u64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self { allow_external_paths: false, max_texture_pixels: 1 << 28 }
    }
}

/// The bytes of a `data:[type];base64,…` URI, the only data URIs glTF allows.
fn data_uri_bytes(uri: &str) -> Option<Vec<u8>> {
    use base64::Engine as _;
    let (header, payload) = uri.strip_prefix("data:")?.split_once(',')?;
    header.ends_with(";base64").then_some(())?;
    base64::engine::general_purpose::STANDARD.decode(payload).ok()
}

/// Refuses, before any is decoded, a texture whose header declares more than
/// `options.max_texture_pixels`: images in files (by URI), in data URIs and in buffer views.
pub fn check_texture_sizes(
    path: &Path,
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    options: &LoadOptions,
) -> Result<(), SceneError> {
    for image in doc.images() {
        let what = format!("image {}", image.index());
        let bad = |reason: String| SceneError::Uri { path: path.to_path_buf(), element: what.clone(), reason };
        let dimensions = match image.source() {
            gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
                let file = resolve(path, uri, &what, options)?;
                image::ImageReader::open(&file)
                    .and_then(|r| r.with_guessed_format())
                    .map_err(|e| bad(format!("cannot read {}: {e}", file.display())))?
                    .into_dimensions()
            }
            gltf::image::Source::Uri { uri, .. } => {
                let bytes = data_uri_bytes(uri).ok_or_else(|| bad("its data URI is not base64 data".into()))?;
                image::ImageReader::new(std::io::Cursor::new(bytes))
                    .with_guessed_format()
                    .map_err(|e| bad(e.to_string()))?
                    .into_dimensions()
            }
            gltf::image::Source::View { view, .. } => {
                let start = view.offset();
                let bytes = buffers
                    .get(view.buffer().index())
                    .and_then(|b| b.get(start..start + view.length()))
                    .ok_or_else(|| bad("its buffer view runs past its buffer".into()))?;
                image::ImageReader::new(std::io::Cursor::new(bytes))
                    .with_guessed_format()
                    .map_err(|e| bad(e.to_string()))?
                    .into_dimensions()
            }
        };
        let (w, h) = dimensions.map_err(|e| bad(format!("not an image jnd reads: {e}")))?;
        let pixels = u64::from(w) * u64::from(h);
        if pixels > options.max_texture_pixels {
            return Err(bad(format!(
                "a {w} × {h} texture ({pixels} pixels) is larger than --max-pixels {}",
                options.max_texture_pixels
            )));
        }
    }
    Ok(())
}

/// Where a URI of the scene at `scene` points, checked as the module says; `what` names the
/// referring element in errors.
pub fn resolve(scene: &Path, uri: &str, what: &str, options: &LoadOptions) -> Result<PathBuf, SceneError> {
    let bad = |reason: String| SceneError::Uri { path: scene.to_path_buf(), element: what.to_string(), reason };
    let decoded = percent_decode(uri).ok_or_else(|| bad(format!("URI {uri:?} is not valid percent-encoding")))?;
    let relative = Path::new(&decoded);
    let scheme =
        decoded.split_once(':').is_some_and(|(s, _)| s.len() > 1 && s.chars().all(|c| c.is_ascii_alphanumeric()));
    let escapes = relative.is_absolute() || scheme || relative.components().any(|c| c == Component::ParentDir);
    if escapes && !options.allow_external_paths {
        return Err(bad(format!(
            "URI {uri:?} points outside the scene's folder (allow it with --allow-external-paths)"
        )));
    }
    let base = scene.parent().unwrap_or(Path::new("."));
    let file = base.join(relative);
    let meta = std::fs::metadata(&file).map_err(|e| bad(format!("{}: {e}", file.display())))?;
    if !meta.is_file() {
        return Err(bad(format!("{} is not a regular file", file.display())));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(bad(format!(
            "{} holds {} bytes, more than the {MAX_FILE_BYTES} a scene may reference",
            file.display(),
            meta.len()
        )));
    }
    Ok(file)
}

/// Checks every buffer and image URI and every accessor of `doc` (the scene at `path`).
pub fn check_document(path: &Path, doc: &gltf::Document, options: &LoadOptions) -> Result<(), SceneError> {
    for buffer in doc.buffers() {
        if let gltf::buffer::Source::Uri(uri) = buffer.source()
            && !uri.starts_with("data:")
        {
            resolve(path, uri, &format!("buffer {}", buffer.index()), options)?;
        }
    }
    for image in doc.images() {
        if let gltf::image::Source::Uri { uri, .. } = image.source()
            && !uri.starts_with("data:")
        {
            resolve(path, uri, &format!("image {}", image.index()), options)?;
        }
    }
    for accessor in doc.accessors() {
        let bad = |reason: String| SceneError::Uri {
            path: path.to_path_buf(),
            element: format!("accessor {}", accessor.index()),
            reason,
        };
        let count = accessor.count();
        let element = accessor.size();
        match accessor.view() {
            None if count > MAX_VIEWLESS_COUNT => {
                return Err(bad(format!("claims {count} elements without data (at most {MAX_VIEWLESS_COUNT})")));
            }
            None => {}
            Some(view) => {
                let stride = view.stride().unwrap_or(element);
                let needed = count
                    .checked_sub(1)
                    .map_or(Some(0), |n| n.checked_mul(stride)?.checked_add(element)?.checked_add(accessor.offset()));
                if needed.is_none_or(|n| n > view.length()) {
                    return Err(bad(format!(
                        "claims {count} elements of {element} bytes, more than its buffer view's {} bytes hold",
                        view.length()
                    )));
                }
            }
        }
    }
    Ok(())
}

/// `%XX`-decoding into UTF-8; `None` for a malformed escape or invalid UTF-8.
fn percent_decode(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding_takes_valid_escapes_and_refuses_the_rest() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("%ff%fe.bin"), None);
        assert_eq!(percent_decode("bad%2"), None);
        assert_eq!(percent_decode("bad%zz"), None);
    }
}
