//! `cargo run --release -p hdrkit-fuzz -- [--target NAME|all] [--execs N] [--seed S] [--json]`:
//! fuzzes hdrkit's parsers and prints, per target, the executions, crashes, hangs, speed, the
//! slowest execution and the number of distinct error messages. Exits 1 on any crash.
#![forbid(unsafe_code)]

use std::process::ExitCode;
use std::time::Duration;

use hdrkit_fuzz::targets::{self, TARGETS};
use hdrkit_fuzz::{fuzz, peak_rss_kib, set_fuzz_limits, Options};

const USAGE: &str =
    "usage: hdrkit-fuzz [--target NAME[,NAME..]|all] [--execs N] [--seed S] [--json] \
[--no-real-data] [--max-seed-bytes N] [--hang-ms N] [--no-save] [--progress SECONDS] [--list]";

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hdrkit-fuzz: {e}\n{USAGE}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<ExitCode, String> {
    let mut opts = Options::default();
    let mut names = String::from("all");
    let mut json = false;
    let mut args = std::env::args().skip(1);
    let num = |v: Option<String>, what: &str| -> Result<u64, String> {
        v.as_deref()
            .unwrap_or("")
            .replace('_', "")
            .parse()
            .map_err(|_| format!("{what} needs a whole number"))
    };
    while let Some(a) = args.next() {
        match a.as_str() {
            "--target" => names = args.next().ok_or("--target needs a name")?,
            "--execs" => opts.execs = num(args.next(), "--execs")?,
            "--seed" => opts.seed = num(args.next(), "--seed")?,
            "--max-seed-bytes" => opts.max_seed_bytes = num(args.next(), "--max-seed-bytes")?,
            "--hang-ms" => opts.hang_ms = num(args.next(), "--hang-ms")?,
            "--progress" => {
                opts.progress = Some(Duration::from_secs(num(args.next(), "--progress")?))
            }
            "--json" => json = true,
            "--no-real-data" => opts.real_data = false,
            "--no-save" => opts.save = false,
            "--list" => {
                for t in TARGETS {
                    println!("{:14} {}", t.name, t.about);
                }
                return Ok(ExitCode::SUCCESS);
            }
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(ExitCode::SUCCESS);
            }
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    let selected: Vec<_> = if names == "all" {
        TARGETS.iter().collect()
    } else {
        names
            .split(',')
            .map(|n| targets::find(n.trim()).ok_or(format!("unknown target {n:?} (see --list)")))
            .collect::<Result<_, _>>()?
    };
    set_fuzz_limits();
    let mut crashed = false;
    let mut reports = Vec::new();
    if !json {
        println!(
            "{:14} {:>10} {:>9} {:>7} {:>5} {:>9} {:>10} {:>7} {:>6} {:>9}",
            "target",
            "execs",
            "parsed",
            "crashes",
            "hangs",
            "execs/s",
            "slowest ms",
            "errors",
            "seeds",
            "contained"
        );
    }
    for t in selected {
        let r = fuzz(t, &opts);
        crashed |= r.crash_count > 0;
        if json {
            reports.push(r.to_json());
        } else {
            let seeds = match r.seeds_real {
                Some(n) => format!("{}+{n}", r.seeds_generated),
                None => format!("{}+-", r.seeds_generated),
            };
            println!(
                "{:14} {:>10} {:>9} {:>7} {:>5} {:>9.0} {:>10.1} {:>7} {:>6} {:>9}",
                r.target,
                r.execs,
                r.ok,
                r.crash_count,
                r.hangs,
                r.execs_per_sec(),
                r.slowest_ms,
                r.distinct_errors,
                seeds,
                r.contained.values().sum::<u64>()
            );
            if r.seeds_real.is_none() && opts.real_data {
                println!(
                    "  SKIPPED real-data seeds: {} is absent",
                    hdrkit_fuzz::data_dir().display()
                );
            }
            for c in &r.crashes {
                println!(
                    "  CRASH at {}: {}\n    input ({} bytes) saved to {}",
                    c.panic.location,
                    c.panic.message,
                    c.input.len(),
                    c.saved
                        .as_ref()
                        .map_or("(not saved)".into(), |p| p.display().to_string())
                );
            }
            for (loc, n) in &r.contained {
                println!("  contained panic ({n}x, turned into an error by hdrkit) at {loc}");
            }
        }
    }
    let rss = peak_rss_kib();
    if json {
        let out = serde_json::json!({
            "seed": opts.seed,
            "limits": { "max_pixels": hdrkit_fuzz::FUZZ_LIMITS.max_pixels, "max_bytes": hdrkit_fuzz::FUZZ_LIMITS.max_bytes },
            "peak_rss_kib": rss,
            "targets": reports,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?
        );
    } else if let Some(kib) = rss {
        println!("peak RSS {:.1} MiB", kib as f64 / 1024.0);
    }
    Ok(if crashed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
