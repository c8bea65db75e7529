//! How the command fails: `error: …` with the cause chain on stderr, exit code 2 for bad
//! input or usage, 1 for internal failures, and never a panic trace.

use std::io::Write as _;
use std::process::ExitCode;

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
        Self::input(e)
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
