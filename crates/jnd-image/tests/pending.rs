//! The temporary files of writes under way are removed on request (a process about to exit
//! from a signal handler), and their targets kept. Its own test binary: the removal is
//! process-wide and would take other tests' writes with it.

use std::io::Write as _;

use jnd_image::{ImageError, remove_pending_outputs, write_atomically};

#[test]
fn pending_outputs_are_removed_on_request_and_the_target_kept() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("out.exr");
    std::fs::write(&target, b"good").unwrap();
    let r = write_atomically(&target, |w| {
        w.write_all(b"partial").unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "the target and its temporary file");
        remove_pending_outputs();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "the temporary file is gone");
        Ok::<(), ImageError>(())
    });
    assert!(r.is_err(), "nothing is left to rename");
    assert_eq!(std::fs::read(&target).unwrap(), b"good");
}
