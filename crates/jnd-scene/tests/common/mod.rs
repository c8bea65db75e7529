//! What the integration tests share.

use std::path::{Path, PathBuf};

/// A file of the workspace's bundled scenes, or `None` (and a note) when this crate is built
/// from its package alone, which does not carry them: the test is then skipped.
pub fn workspace_scene(name: &str) -> Option<PathBuf> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(name);
    let found = path.exists();
    if !found {
        eprintln!("skipped: {} is not here (the crate is built outside its workspace)", path.display());
    }
    found.then_some(path)
}
