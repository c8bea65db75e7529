//! How the command fails: `error: …` with the cause chain on stderr, exit code 2 for bad
//! input or usage, 1 for internal failures, 130 when interrupted, and never a panic trace.
//!
//! **Interrupts.** The first SIGINT, SIGTERM or SIGHUP asks the run to finish early: the
//! lighting simulation stops with the light computed so far, and `render` and `lux` still
//! write their outputs from it; a walkthrough stops after the frame it is on. The command
//! then exits with code 130. A second signal stops at once, removing the temporary files
//! of the writes under way, so no `.NAME.XXXXXX.tmp` is left behind and no target is
//! touched.

use std::io::Write as _;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// A failed run and its exit code.
#[derive(Debug)]
pub struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl Failure {
    /// Bad input or usage: exit code 2.
    pub fn input(error: impl Into<anyhow::Error>) -> Self {
        Self { code: 2, error: error.into() }
    }

    /// Interrupted by a signal: exit code 130 (128 + SIGINT), as shells report it.
    pub fn interrupted(what: impl std::fmt::Display) -> Self {
        Self { code: 130, error: anyhow::anyhow!("interrupted: {what}") }
    }

    /// Prints the error and its causes (if stderr is still open); returns the exit code.
    pub fn report(self) -> ExitCode {
        let mut err = std::io::stderr().lock();
        let _ = writeln!(err, "error: {}", self.error);
        for cause in self.error.chain().skip(1) {
            let _ = writeln!(err, "  caused by: {cause}");
        }
        ExitCode::from(self.code)
    }
}

/// Everything the libraries report about the user's files is bad input.
impl From<jnd_image::ImageError> for Failure {
    fn from(e: jnd_image::ImageError) -> Self {
        match e {
            jnd_image::ImageError::OverMemory { .. } => {
                Self::input(anyhow::anyhow!("{e}: {}", crate::memory::hint("use a smaller image")))
            }
            e => Self::input(e),
        }
    }
}

/// A scene file that cannot be used is bad input.
impl From<jnd_scene::SceneError> for Failure {
    fn from(e: jnd_scene::SceneError) -> Self {
        Self::input(e)
    }
}

/// Unclassified errors are internal failures.
impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Self {
        Self { code: 1, error }
    }
}

/// Shorthand for a usage error with a message.
pub fn usage(message: impl std::fmt::Display) -> Failure {
    Failure::input(anyhow::anyhow!("{message}"))
}

/// A panic is a bug: report it on one line and exit with code 1. A reader that closed its
/// end of the pipe (`jnd info big.exr | head -1`) is not one: the command ends quietly with
/// code 0, as Unix tools do.
pub fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        let message = info
            .payload()
            .downcast_ref::<&str>()
            .map(ToString::to_string)
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        if message.starts_with("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(0);
        }
        let at = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        // With stderr closed too, there is nobody to tell.
        let _ = writeln!(std::io::stderr(), "error: internal failure: {message}{at}");
        std::process::exit(1);
    }));
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Whether a signal asked the run to finish early.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}

/// Handles SIGINT, SIGTERM and SIGHUP as the module documents.
pub fn install_interrupt_handler() {
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, Ordering::Relaxed) {
            jnd_image::remove_pending_outputs();
            std::process::exit(130);
        }
        let _ = writeln!(
            std::io::stderr(),
            "jnd: interrupted: finishing with what is computed so far (interrupt again to stop at once)"
        );
    });
}
