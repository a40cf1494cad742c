//! hdrkit's fuzz harness: deterministic mutation fuzzing of every parser hdrkit owns or
//! configures, on the stable toolchain (no `cargo fuzz`, no sanitizers, no coverage feedback).
//!
//! Each [target](targets::TARGETS) starts from seeds written by hdrkit's own writers (small
//! images, videos, lists, CSV and JSON) plus, when `../shared/data` is present, small real files
//! of its format. Every execution mutates a seed ([`mutate::Mutator`]), writes the bytes to a file
//! in a per-process folder on `/dev/shm` and calls the public path-based reader inside
//! [`std::panic::catch_unwind`]. A panic is a crash (its input is saved under
//! `crates/fuzz/regressions/<target>/`), an execution slower than [`Options::hang_ms`] is a hang.
//! The run sets tight [`Limits`] so that declared-huge inputs are refused cheaply.
//!
//! ```no_run
//! let target = hdrkit_fuzz::targets::find("rgbe").unwrap();
//! hdrkit_fuzz::set_fuzz_limits();
//! let report = hdrkit_fuzz::fuzz(target, &hdrkit_fuzz::Options::default());
//! assert_eq!(report.crash_count, 0);
//! ```

#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod mutate;
pub mod targets;

use std::cell::{Cell, RefCell};
use std::collections::{BTreeMap, HashSet};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Mutex, Once};
use std::time::{Duration, Instant};

use hdrkit_core::limits::Limits;

use crate::mutate::Mutator;
use crate::targets::Target;

/// Limits in force during a run: 4 megapixels and 256 MiB per image.
pub const FUZZ_LIMITS: Limits = Limits {
    max_pixels: 1 << 22,
    max_bytes: 256 << 20,
};

/// Largest parsed input kept to be mutated further.
const MAX_FOUND_BYTES: usize = 64 << 10;

/// Most real data files used as seeds per target (the smallest ones).
pub const MAX_REAL_SEEDS: usize = 4;

/// How a run is done.
#[derive(Clone, Debug)]
pub struct Options {
    /// Executions.
    pub execs: u64,
    /// Seed of the mutator.
    pub seed: u64,
    /// Use real data files as seeds when the data folder exists.
    pub real_data: bool,
    /// Largest real data file used as a seed.
    pub max_seed_bytes: u64,
    /// An execution slower than this is a hang.
    pub hang_ms: u64,
    /// Save crashing inputs under [`regressions_dir`].
    pub save: bool,
    /// Print a progress line to stderr this often (never when `None`).
    pub progress: Option<Duration>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            execs: 100_000,
            seed: 1,
            real_data: true,
            max_seed_bytes: 2 << 20,
            hang_ms: 2000,
            save: true,
            progress: None,
        }
    }
}

/// A panic: its message and where it was raised.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Panic {
    /// The panic message.
    pub message: String,
    /// `file:line:column`, or "unknown".
    pub location: String,
}

/// What one execution gave.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Exec {
    /// The input parsed.
    Ok,
    /// The reader refused the input with this message.
    Err(String),
    /// The reader panicked.
    Panic(Panic),
}

/// A crash found by a run.
#[derive(Clone, Debug)]
pub struct Crash {
    /// The panic.
    pub panic: Panic,
    /// The (truncation-minimised) input.
    pub input: Vec<u8>,
    /// Where the input was saved.
    pub saved: Option<PathBuf>,
}

/// What a run found.
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// The target's name.
    pub target: String,
    /// Executions done.
    pub execs: u64,
    /// Executions whose input parsed.
    pub ok: u64,
    /// Executions that panicked.
    pub crash_count: u64,
    /// One crash per distinct panic location.
    pub crashes: Vec<Crash>,
    /// Executions slower than [`Options::hang_ms`].
    pub hangs: u64,
    /// Panics caught inside hdrkit (a third-party decoder's, turned into an error naming the
    /// file), by location.
    pub contained: BTreeMap<String, u64>,
    /// Distinct error messages (digits folded, so "frame 3" and "frame 4" count once).
    pub distinct_errors: usize,
    /// Wall time of the run.
    pub seconds: f64,
    /// Slowest execution.
    pub slowest_ms: f64,
    /// Generated seeds used.
    pub seeds_generated: usize,
    /// Real data files used as seeds (`None`: the data folder is absent).
    pub seeds_real: Option<usize>,
}

impl Report {
    /// Executions per second.
    pub fn execs_per_sec(&self) -> f64 {
        self.execs as f64 / self.seconds.max(1e-9)
    }

    /// The report as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "target": self.target,
            "execs": self.execs,
            "ok": self.ok,
            "crashes": self.crash_count,
            "crash_sites": self.crashes.iter().map(|c| serde_json::json!({
                "message": c.panic.message,
                "location": c.panic.location,
                "saved": c.saved.as_ref().map(|p| p.display().to_string()),
                "bytes": c.input.len(),
            })).collect::<Vec<_>>(),
            "hangs": self.hangs,
            "contained_panics": self.contained,
            "distinct_errors": self.distinct_errors,
            "seconds": self.seconds,
            "execs_per_sec": self.execs_per_sec(),
            "slowest_ms": self.slowest_ms,
            "seeds_generated": self.seeds_generated,
            "seeds_real": self.seeds_real,
        })
    }
}

thread_local! {
    static IN_EXEC: Cell<bool> = const { Cell::new(false) };
    static LAST_PANIC: RefCell<Option<Panic>> = const { RefCell::new(None) };
}

/// Executions in progress in this process (panics on unnamed worker threads are silent then).
static ACTIVE: AtomicUsize = AtomicUsize::new(0);
/// The last panic raised on a worker thread during an execution.
static WORKER_PANIC: Mutex<Option<Panic>> = Mutex::new(None);
static HOOK: Once = Once::new();

/// Installs (once) a panic hook that is silent during executions and records the panic's
/// message and location; outside executions the previous hook runs as usual.
pub fn install_panic_hook() {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let in_exec = IN_EXEC.with(Cell::get);
            let worker =
                ACTIVE.load(Ordering::Relaxed) > 0 && std::thread::current().name().is_none();
            if !in_exec && !worker {
                return previous(info);
            }
            let p = Panic {
                message: payload_message(info.payload()),
                location: info.location().map_or("unknown".into(), |l| {
                    format!("{}:{}:{}", l.file(), l.line(), l.column())
                }),
            };
            if in_exec {
                LAST_PANIC.with(|c| *c.borrow_mut() = Some(p));
            } else if let Ok(mut w) = WORKER_PANIC.lock() {
                *w = Some(p);
            }
        }));
    });
}

fn payload_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "non-string panic payload".into())
}

/// Sets [`FUZZ_LIMITS`] for the rest of the process.
pub fn set_fuzz_limits() {
    FUZZ_LIMITS.set().expect("positive limits");
}

/// A folder of its own for one run (on `/dev/shm` when it exists), removed on drop.
#[derive(Debug)]
pub struct Scratch {
    dir: PathBuf,
}

impl Scratch {
    /// Creates a new, empty folder.
    pub fn new(label: &str) -> std::io::Result<Scratch> {
        static N: AtomicU64 = AtomicU64::new(0);
        let base = Path::new("/dev/shm");
        let base = if base.is_dir() {
            base.to_path_buf()
        } else {
            std::env::temp_dir()
        };
        let dir = base.join(format!(
            "hdrkit-fuzz-{}-{label}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir)?;
        Ok(Scratch { dir })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Runs `target` once on `input` (its parameter bytes first, then the file content), with the
/// file written as `dir/input.<ext>`.
pub fn exec(target: &Target, dir: &Path, input: &[u8]) -> Exec {
    exec_timed(target, dir, input).0
}

/// [`exec`], with the execution's duration and any panic caught inside hdrkit.
fn exec_timed(target: &Target, dir: &Path, input: &[u8]) -> (Exec, Duration, Option<Panic>) {
    install_panic_hook();
    let split = target.params.min(input.len());
    let mut params = input[..split].to_vec();
    params.resize(target.params, 0);
    let path = dir.join(format!("input.{}", target.ext));
    if let Err(e) = std::fs::write(&path, &input[split..]) {
        return (
            Exec::Err(format!("harness: cannot write the input: {e}")),
            Duration::ZERO,
            None,
        );
    }
    LAST_PANIC.with(|c| c.borrow_mut().take());
    IN_EXEC.with(|c| c.set(true));
    ACTIVE.fetch_add(1, Ordering::Relaxed);
    let start = Instant::now();
    let r = catch_unwind(AssertUnwindSafe(|| (target.run)(&path, &params)));
    let took = start.elapsed();
    ACTIVE.fetch_sub(1, Ordering::Relaxed);
    IN_EXEC.with(|c| c.set(false));
    let recorded = LAST_PANIC
        .with(|c| c.borrow_mut().take())
        .or_else(|| WORKER_PANIC.lock().ok().and_then(|mut w| w.take()));
    match r {
        Ok(Ok(())) => (Exec::Ok, took, recorded),
        Ok(Err(e)) => (Exec::Err(e), took, recorded),
        Err(payload) => {
            let p = recorded.unwrap_or_else(|| Panic {
                message: payload_message(payload.as_ref()),
                location: "unknown (raised on another thread)".into(),
            });
            (Exec::Panic(p), took, None)
        }
    }
}

/// The seeds made by the target's writers.
pub fn generated_seeds(target: &Target) -> Vec<Vec<u8>> {
    let scratch = Scratch::new("seeds").expect("a scratch folder");
    (target.seeds)(scratch.path())
}

/// The shared data folder: `HDRKIT_DATA`, else `../shared/data` beside the workspace root
/// ([`hdrkit_core::testdata::root`]).
pub fn data_dir() -> PathBuf {
    hdrkit_core::testdata::root()
}

/// Where the crashing inputs of `target` are kept: `crates/fuzz/regressions/<target>`.
pub fn regressions_dir(target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("regressions")
        .join(target)
}

/// The saved regression inputs of `target`, sorted by name.
pub fn regression_inputs(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(regressions_dir(target))
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.is_file());
    files.sort();
    files
        .into_iter()
        .filter_map(|p| std::fs::read(&p).ok().map(|b| (p, b)))
        .collect()
}

/// The smallest [`MAX_REAL_SEEDS`] real data files of the target's format of at most
/// `max_bytes`, as seeds; `None` when the data folder is absent.
pub fn real_seeds(target: &Target, max_bytes: u64) -> Option<Vec<(PathBuf, Vec<u8>)>> {
    let root = data_dir();
    if !root.is_dir() {
        return None;
    }
    let mut files = Vec::new();
    let mut stack = vec![root];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            match e.metadata() {
                Ok(m) if m.is_dir() => stack.push(p),
                Ok(m) if m.len() <= max_bytes => files.push((m.len(), p)),
                _ => {}
            }
        }
    }
    files.sort();
    let mut out = Vec::new();
    for (_, p) in files {
        if out.len() == MAX_REAL_SEEDS {
            break;
        }
        if let Some(b) = (target.real)(&p) {
            out.push((p, b));
        }
    }
    Some(out)
}

/// FNV-1a of `bytes`, as the regression file's name.
pub fn hash_hex(bytes: &[u8]) -> String {
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    format!("{h:016x}")
}

/// Peak resident memory of this process (VmHWM), KiB.
pub fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Digits folded to `#`, so that messages differing only in numbers count once.
fn fold_digits(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut in_num = false;
    for c in s.chars() {
        if c.is_ascii_digit() {
            if !in_num {
                out.push('#');
            }
            in_num = true;
        } else {
            in_num = false;
            out.push(c);
        }
    }
    out
}

/// Shortens a crashing input by truncation while it still panics at the same place.
fn minimise(target: &Target, dir: &Path, input: &[u8], location: &str) -> Vec<u8> {
    let mut best = input.to_vec();
    let mut tries = 0;
    'outer: while tries < 200 && best.len() > target.params {
        let n = best.len();
        for cut in [
            n / 2,
            n * 3 / 4,
            n * 7 / 8,
            n.saturating_sub(64),
            n.saturating_sub(8),
            n - 1,
        ] {
            if cut < target.params || cut >= n {
                continue;
            }
            tries += 1;
            if let Exec::Panic(p) = exec(target, dir, &best[..cut]) {
                if p.location == location {
                    best.truncate(cut);
                    continue 'outer;
                }
            }
        }
        break;
    }
    best
}

/// Fuzzes `target` for `opts.execs` executions.
pub fn fuzz(target: &Target, opts: &Options) -> Report {
    install_panic_hook();
    let scratch = Scratch::new(target.name).expect("a scratch folder");
    let dir = scratch.path();
    let generated = generated_seeds(target);
    let real: Option<Vec<Vec<u8>>> = opts
        .real_data
        .then(|| real_seeds(target, opts.max_seed_bytes))
        .flatten()
        .map(|v| v.into_iter().map(|(_, b)| b).collect());
    let mut report = Report {
        target: target.name.into(),
        seeds_generated: generated.len(),
        seeds_real: real.as_ref().map(Vec::len),
        ..Report::default()
    };
    let real = real.unwrap_or_default();
    let all: Vec<Vec<u8>> = generated.iter().chain(&real).cloned().collect();
    // Inputs that parsed after mutation: mutating them further reaches deeper code.
    let mut found: Vec<Vec<u8>> = Vec::new();
    let mut errors: HashSet<String> = HashSet::new();
    let mut m = Mutator::new(opts.seed ^ fnv(target.name));
    let start = Instant::now();
    let mut last_progress = Instant::now();
    let max_len = (opts.max_seed_bytes as usize).max(1 << 16) * 2;
    for i in 0..opts.execs {
        let base: &[u8] = match m.below(8) {
            0 if !real.is_empty() => &real[m.below(real.len())],
            1 | 2 if !found.is_empty() => &found[m.below(found.len())],
            _ if !all.is_empty() => &all[m.below(generated.len().max(1)).min(all.len() - 1)],
            _ => &[],
        };
        // The first executions replay every seed unmutated.
        let input = if (i as usize) < all.len() {
            all[i as usize].clone()
        } else {
            m.mutate(base, &all, target.kind, max_len)
        };
        let (r, took, contained) = exec_timed(target, dir, &input);
        let ms = took.as_secs_f64() * 1e3;
        report.execs += 1;
        report.slowest_ms = report.slowest_ms.max(ms);
        if ms > opts.hang_ms as f64 {
            report.hangs += 1;
            if opts.save && report.hangs <= 5 {
                save(target.name, "slow-", &input);
            }
        }
        if let Some(p) = contained {
            *report.contained.entry(p.location).or_default() += 1;
        }
        match r {
            Exec::Ok => {
                report.ok += 1;
                // Small inputs only: the pool must not hold hundreds of megabyte-sized copies.
                if input.len() <= MAX_FOUND_BYTES {
                    if found.len() < 256 {
                        found.push(input);
                    } else {
                        let k = m.below(found.len());
                        found[k] = input;
                    }
                }
            }
            Exec::Err(e) => {
                if errors.len() < 100_000 {
                    errors.insert(fold_digits(&e));
                }
            }
            Exec::Panic(p) => {
                report.crash_count += 1;
                if !report
                    .crashes
                    .iter()
                    .any(|c| c.panic.location == p.location)
                {
                    let small = minimise(target, dir, &input, &p.location);
                    let saved = opts.save.then(|| save(target.name, "", &small)).flatten();
                    report.crashes.push(Crash {
                        panic: p,
                        input: small,
                        saved,
                    });
                }
            }
        }
        if let Some(every) = opts.progress {
            if last_progress.elapsed() >= every {
                last_progress = Instant::now();
                eprintln!(
                    "[{}] {} / {} execs, {:.0}/s, {} crashes, {} hangs",
                    target.name,
                    report.execs,
                    opts.execs,
                    report.execs as f64 / start.elapsed().as_secs_f64(),
                    report.crash_count,
                    report.hangs
                );
            }
        }
    }
    report.seconds = start.elapsed().as_secs_f64();
    report.distinct_errors = errors.len();
    report
}

fn fnv(s: &str) -> u64 {
    u64::from_str_radix(&hash_hex(s.as_bytes()), 16).unwrap_or(0)
}

/// Saves `input` as `regressions/<target>/<prefix><hash>.bin`.
fn save(target: &str, prefix: &str, input: &[u8]) -> Option<PathBuf> {
    let dir = regressions_dir(target);
    std::fs::create_dir_all(&dir).ok()?;
    let p = dir.join(format!("{prefix}{}.bin", hash_hex(input)));
    std::fs::write(&p, input).ok()?;
    Some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digits_fold() {
        assert_eq!(fold_digits("frame 12 of 3x4"), "frame # of #x#");
    }
}
