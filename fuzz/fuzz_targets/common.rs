//! What the file-reading targets share: the input written to a file in a folder of the
//! process's own (the readers take paths, as the command does), beside a small buffer file
//! that relative URIs may name.

use std::path::PathBuf;
use std::sync::OnceLock;

/// Writes `data` as `name` in this process's folder and returns its path.
pub fn as_file(name: &str, data: &[u8]) -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    let dir = DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("jnd-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("scene.bin"), [0u8; 1024]).unwrap();
        dir
    });
    let path = dir.join(name);
    std::fs::write(&path, data).unwrap();
    path
}

/// Small limits, so that a declared size is refused rather than allocated.
pub const MAX_PIXELS: u64 = 1 << 20;
