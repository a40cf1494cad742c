//! One module per subcommand.

pub mod batch;
pub mod bench;
pub mod calibrate;
pub mod capture;
pub mod check_stack;
pub mod compare;
pub mod convert;
pub mod demo;
pub mod info;
pub mod merge;
pub mod merge_raw;
pub mod photometric;
pub mod picture;
pub mod polar;
pub mod reexpose;
pub mod simulate;
pub mod stereo;
pub mod tonemap;
pub mod video;
