//! `jnd completions SHELL` and `jnd man`: the shell's view of the command, generated from
//! the same definitions that parse it, so neither can drift from the flags.

use std::path::PathBuf;

use anyhow::anyhow;

use crate::failure::Failure;

/// Flags of `jnd completions`.
#[derive(Debug, clap::Args)]
pub struct CompletionArgs {
    /// The shell to complete for.
    pub shell: clap_complete::Shell,
}

/// Flags of `jnd man`.
#[derive(Debug, clap::Args)]
pub struct ManArgs {
    /// Write `jnd.1` and a `jnd-SUBCOMMAND.1` per subcommand into this folder instead of
    /// printing `jnd.1`.
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
}

/// Prints the completion script on standard output.
pub fn completions(args: &CompletionArgs, mut command: clap::Command) -> Result<(), Failure> {
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut command, "jnd", &mut script);
    super::write_stdout(&script)
}

/// Prints `jnd.1`, or writes every page into `--out-dir`.
pub fn man(args: &ManArgs, command: clap::Command) -> Result<(), Failure> {
    let Some(dir) = &args.out_dir else {
        return super::write_stdout(&page(command)?);
    };
    if dir.exists() && !dir.is_dir() {
        return Err(crate::failure::usage(format!("{}: not a folder", dir.display())));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::input(anyhow!("{}: cannot create the folder: {e}", dir.display())))?;
    for sub in command.get_subcommands() {
        // `jnd-render.1`, whose synopsis reads `jnd render …`.
        let name = format!("jnd-{}", sub.get_name());
        let sub = sub.clone().display_name(&name).bin_name(format!("jnd {}", sub.get_name()));
        jnd_image::write_bytes_atomically(&dir.join(format!("{name}.1")), &page(sub)?)?;
    }
    jnd_image::write_bytes_atomically(&dir.join("jnd.1"), &page(command)?)?;
    Ok(())
}

fn page(command: clap::Command) -> Result<Vec<u8>, Failure> {
    let mut roff = Vec::new();
    let source = format!("jnd {}", env!("CARGO_PKG_VERSION"));
    clap_mangen::Man::new(command).source(source).render(&mut roff).map_err(|e| Failure::from(anyhow!(e)))?;
    Ok(roff)
}
