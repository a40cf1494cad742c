//! `hdrkit`: the command-line face of the hdrkit library. Each subcommand is a thin layer over
//! library calls: parse options, load, call, write atomically, report (human text on stderr,
//! `--json` summary on stdout).
#![forbid(unsafe_code)]

mod cmd;
mod common;

use clap::{Parser, Subcommand};

/// Calibrated high-dynamic-range imaging: camera response recovery, exposure merging, tone mapping.
///
/// A typical session:
///
///   hdrkit calibrate --method debevec --exposures stack.txt -o response.csv --plot curve.png
///   hdrkit merge --response response.csv --exposures stack.txt -o scene.exr
///   hdrkit tonemap --operator reinhard scene.exr -o scene.png
///   hdrkit picture false-colour scene.exr -o luminance.png
///   hdrkit compare --json reference.exr scene.exr
///   hdrkit polar hdr mosaic.png --response response.csv --t0 0.01 -o single_shot.exr
///   hdrkit info scene.exr
///
/// Exposure times come from --times, then --exposures FILE, then the images' EXIF.
#[derive(Parser)]
#[command(
    name = "hdrkit",
    version,
    about,
    long_about,
    max_term_width = 100,
    verbatim_doc_comment
)]
struct Cli {
    /// Print a machine-readable JSON summary on stdout (human messages still go to stderr).
    #[arg(long, global = true)]
    json: bool,
    /// Worker threads (default: all cores). 1 runs single-threaded; more than 4 per core is
    /// capped there.
    #[arg(long, global = true, value_name = "N")]
    threads: Option<usize>,
    /// Largest image, in pixels, that any input may declare or any option may ask for (default
    /// 1073741824, or HDRKIT_MAX_PIXELS). Larger ones are refused before memory is taken.
    #[arg(long, global = true, value_name = "PIXELS", value_parser = clap::value_parser!(u64).range(1..))]
    max_pixels: Option<u64>,
    /// Most memory, in MiB, that one image's samples may need as f32 values (default 384, or
    /// HDRKIT_MAX_BYTES in bytes): 33-megapixel RGB, 100-megapixel mono. Raise it for larger
    /// frames (45-megapixel RGB: 600); commands need a few times this in all.
    #[arg(long, global = true, value_name = "MIB", value_parser = clap::value_parser!(u64).range(1..=(1u64 << 40)))]
    max_memory: Option<u64>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Calibrate(cmd::calibrate::Args),
    Merge(cmd::merge::Args),
    Batch(cmd::batch::Args),
    Tonemap(cmd::tonemap::Args),
    Compare(cmd::compare::Args),
    Picture(cmd::picture::Args),
    Polar(cmd::polar::Args),
    Photometric(cmd::photometric::Args),
    CheckStack(cmd::check_stack::Args),
    Reexpose(cmd::reexpose::Args),
    Info(cmd::info::Args),
    Convert(cmd::convert::Args),
    Simulate(cmd::simulate::Args),
    Capture(cmd::capture::Args),
    Stereo(cmd::stereo::Args),
    Video(cmd::video::Args),
    Demo(cmd::demo::Args),
    Bench(cmd::bench::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    // A decoder's panic on a hostile file is reported as an error naming the file.
    hdrkit_io::quiet_decoder_panics();
    let current = hdrkit_core::limits::Limits::current();
    let limits = hdrkit_core::limits::Limits {
        max_pixels: cli.max_pixels.unwrap_or(current.max_pixels),
        max_bytes: cli.max_memory.map_or(current.max_bytes, |m| m << 20),
    };
    if let Err(e) = limits.set() {
        eprintln!("hdrkit: error: {e}");
        return std::process::ExitCode::FAILURE;
    }
    if let Some(n) = cli.threads {
        // Threads past a few per core only add start-up time and memory.
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        let n = if n > 4 * cores {
            eprintln!(
                "hdrkit: warning: --threads {n} capped at {} (4 per core)",
                4 * cores
            );
            4 * cores
        } else {
            n.max(1)
        };
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("hdrkit: warning: cannot set {n} threads: {e}");
        }
    }
    // A command's outputs are all-or-nothing: they are renamed into place together when it
    // succeeds, and an error, a panic or a SIGINT/SIGTERM removes them and the folders it made.
    if let Err(e) = ctrlc::set_handler(|| {
        hdrkit_io::abort_outputs();
        eprintln!("hdrkit: interrupted; unfinished outputs removed");
        std::process::exit(130);
    }) {
        eprintln!("hdrkit: warning: cannot install the interrupt handler: {e}");
    }
    let outputs = hdrkit_io::OutputTransaction::begin();
    let ctx = common::Ctx::new(cli.json);
    let result = match cli.command {
        Command::Calibrate(a) => cmd::calibrate::run(&ctx, a),
        Command::Merge(a) => cmd::merge::run(&ctx, a),
        Command::Batch(a) => cmd::batch::run(&ctx, a),
        Command::Tonemap(a) => cmd::tonemap::run(&ctx, a),
        Command::Compare(a) => cmd::compare::run(&ctx, a),
        Command::Picture(a) => cmd::picture::run(&ctx, a),
        Command::Polar(a) => cmd::polar::run(&ctx, a),
        Command::Photometric(a) => cmd::photometric::run(&ctx, a),
        Command::CheckStack(a) => cmd::check_stack::run(&ctx, a),
        Command::Reexpose(a) => cmd::reexpose::run(&ctx, a),
        Command::Info(a) => cmd::info::run(&ctx, a),
        Command::Convert(a) => cmd::convert::run(&ctx, a),
        Command::Simulate(a) => cmd::simulate::run(&ctx, a),
        Command::Capture(a) => cmd::capture::run(&ctx, a),
        Command::Stereo(a) => cmd::stereo::run(&ctx, a),
        Command::Video(a) => cmd::video::run(&ctx, a),
        Command::Demo(a) => cmd::demo::run(&ctx, a),
        Command::Bench(a) => cmd::bench::run(&ctx, a),
    };
    match result.and_then(|()| Ok(outputs.commit()?)) {
        Ok(()) => {
            ctx.print_summaries();
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            // The cause chain, without repeating a cause that a message already quotes.
            let mut msg = e.to_string();
            for cause in e.chain().skip(1) {
                let c = cause.to_string();
                if !msg.contains(&c) {
                    msg = format!("{msg}: {c}");
                }
            }
            eprintln!("hdrkit: error: {msg}");
            std::process::ExitCode::FAILURE
        }
    }
}
