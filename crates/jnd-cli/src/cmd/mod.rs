//! One module per subcommand.

pub mod info;
pub mod tonemap;
pub mod vdp;
