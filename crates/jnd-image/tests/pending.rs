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

/// A process killed outright leaves its temporary file behind; the next write of the same
/// target removes it when its process no longer runs, and leaves everything else alone.
#[test]
fn the_next_write_removes_temporary_files_of_processes_that_are_gone() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("out.exr");
    // Linux process ids stay below 2²² (pid_max): 999999999 never runs.
    let stale = dir.path().join(".out.exr.999999999.a1B2c3.tmp");
    let own = dir.path().join(format!(".out.exr.{}.zzzzzz.tmp", std::process::id()));
    let other = dir.path().join(".other.exr.999999999.a1B2c3.tmp");
    for f in [&stale, &own, &other] {
        std::fs::write(f, b"partial").unwrap();
    }
    write_atomically(&target, |w| {
        w.write_all(b"new").map_err(|e| ImageError::Write { path: target.clone(), source: e })
    })
    .unwrap();
    assert_eq!(std::fs::read(&target).unwrap(), b"new");
    assert_eq!(!stale.exists(), cfg!(target_os = "linux"), "the killed process's file");
    assert!(own.exists() && other.exists(), "a running process's file and another target's");
}
