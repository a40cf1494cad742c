//! Replays every saved regression input and every seed through its target, asserting that none
//! panics, then a short deterministic fuzz run of every target.

use hdrkit_fuzz::targets::TARGETS;
use hdrkit_fuzz::{
    data_dir, exec, fuzz, generated_seeds, real_seeds, regression_inputs, set_fuzz_limits, Exec,
    Options, Scratch,
};

/// Executions per target in the smoke run.
const SMOKE_EXECS: u64 = 3000;

#[test]
fn regressions_do_not_panic() {
    set_fuzz_limits();
    let mut replayed = 0;
    for t in TARGETS {
        let scratch = Scratch::new("replay").unwrap();
        for (path, input) in regression_inputs(t.name) {
            if let Exec::Panic(p) = exec(t, scratch.path(), &input) {
                panic!(
                    "{}: {} panics at {}: {}",
                    t.name,
                    path.display(),
                    p.location,
                    p.message
                );
            }
            replayed += 1;
        }
    }
    println!("replayed {replayed} regression inputs");
}

#[test]
fn generated_seeds_parse() {
    set_fuzz_limits();
    for t in TARGETS {
        let scratch = Scratch::new("seeds").unwrap();
        let seeds = generated_seeds(t);
        assert!(!seeds.is_empty(), "{}: no generated seeds", t.name);
        for (i, s) in seeds.iter().enumerate() {
            match exec(t, scratch.path(), s) {
                Exec::Ok => {}
                Exec::Err(e) => panic!("{}: generated seed {i} is refused: {e}", t.name),
                Exec::Panic(p) => {
                    panic!(
                        "{}: generated seed {i} panics at {}: {}",
                        t.name, p.location, p.message
                    )
                }
            }
        }
    }
}

#[test]
fn real_data_seeds_do_not_panic() {
    set_fuzz_limits();
    let mut n = 0;
    for t in TARGETS {
        let Some(seeds) = real_seeds(t, Options::default().max_seed_bytes) else {
            println!(
                "SKIPPED real-data seeds: {} is absent (the generated seeds still run)",
                data_dir().display()
            );
            return;
        };
        let scratch = Scratch::new("real").unwrap();
        for (path, s) in seeds {
            if let Exec::Panic(p) = exec(t, scratch.path(), &s) {
                panic!(
                    "{}: {} panics at {}: {}",
                    t.name,
                    path.display(),
                    p.location,
                    p.message
                );
            }
            n += 1;
        }
    }
    println!("replayed {n} real-data seeds");
}

#[test]
fn smoke_run_finds_no_crash() {
    set_fuzz_limits();
    for t in TARGETS {
        let opts = Options {
            execs: SMOKE_EXECS,
            seed: 1,
            save: false,
            ..Options::default()
        };
        let r = fuzz(t, &opts);
        if r.seeds_real.is_none() {
            println!(
                "SKIPPED real-data seeds for {}: {} is absent",
                t.name,
                data_dir().display()
            );
        }
        assert_eq!(r.execs, SMOKE_EXECS);
        let crashes: Vec<String> = r
            .crashes
            .iter()
            .map(|c| {
                format!(
                    "{} ({} bytes): {}",
                    c.panic.location,
                    c.input.len(),
                    c.panic.message
                )
            })
            .collect();
        assert_eq!(r.crash_count, 0, "{}: {crashes:#?}", t.name);
        println!(
            "{}: {} execs, {} parsed, {:.0} execs/s, slowest {:.1} ms",
            t.name,
            r.execs,
            r.ok,
            r.execs_per_sec(),
            r.slowest_ms
        );
    }
}
