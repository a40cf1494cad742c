//! The command line only translates (issue 14): no numeric default, no copy of a library enum
//! and no pixel loop may live in `crates/cli/src`. Each rule is a pattern a reviewer would look
//! for; a line may opt out with a `translation-only: allow` comment that says why.

use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// What a rule forbids, and whether a line breaks it.
type Rule = (&'static str, fn(&str) -> bool);

/// The rules.
fn rules() -> Vec<Rule> {
    fn numeric_default(l: &str) -> bool {
        [
            "default_value_t = ",
            "default_value = \"",
            "default_values_t = ",
        ]
        .iter()
        .any(|k| {
            l.split(k).skip(1).any(|rest| {
                let rest = rest.trim_start_matches(['[', '"', '-']);
                rest.starts_with(|c: char| c.is_ascii_digit())
            })
        })
    }
    vec![
        (
            "a numeric default (take it from the library)",
            numeric_default,
        ),
        ("a clap ValueEnum (parse the library's enum)", |l| {
            l.contains("ValueEnum")
        }),
        ("a loop over pixel values (a library function's job)", |l| {
            [
                ".data().iter",
                "data_mut()",
                "par_iter",
                "par_chunks",
                "chunks_exact(",
            ]
            .iter()
            .any(|k| l.contains(k))
        }),
    ]
}

#[test]
fn the_cli_holds_no_numeric_default_copied_enum_or_pixel_loop() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    assert!(files.len() > 10, "found only {} sources", files.len());
    let mut found = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (i, line) in text.lines().enumerate() {
            if line.contains("translation-only: allow") {
                continue;
            }
            for (what, hit) in rules() {
                if hit(line) {
                    found.push(format!(
                        "{}:{}: {what}: {}",
                        f.display(),
                        i + 1,
                        line.trim()
                    ));
                }
            }
        }
    }
    assert!(found.is_empty(), "\n{}", found.join("\n"));
}

#[test]
fn the_rules_catch_what_they_are_for() {
    let rules = rules();
    let caught = |l: &str| rules.iter().any(|(_, hit)| hit(l));
    assert!(caught("    #[arg(long, default_value_t = 16)]"));
    assert!(caught("    #[arg(long, default_value = \"0.05,0.95\")]"));
    assert!(caught("    #[arg(long, default_values_t = [0.2, 0.5])]"));
    assert!(caught("#[derive(Clone, Copy, ValueEnum)]"));
    assert!(caught(
        "    img.data_mut().iter_mut().for_each(|v| *v = 0.0);"
    ));
    assert!(caught("    for &v in f.data().iter() {"));
    assert!(!caught(
        "    #[arg(long, default_value_t = SpatialParams::default().vertical)]"
    ));
    assert!(!caught("    #[arg(long, default_value = \"auto\")]"));
}
