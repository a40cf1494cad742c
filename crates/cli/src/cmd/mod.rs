//! One module per subcommand.

pub mod calibrate;
pub mod demo;
pub mod info;
pub mod merge;
pub mod simulate;
pub mod tonemap;
