//! docs/ARCHITECTURE.md's crate graph is the manifests' graph: every crate is in the table, with
//! exactly the hdrkit crates its `[dependencies]` name.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .parent()
        .unwrap()
}

/// The hdrkit crates a manifest's `[dependencies]` table names (without the `hdrkit-` prefix).
fn dependencies(manifest: &str) -> BTreeSet<String> {
    let mut inside = false;
    let mut deps = BTreeSet::new();
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            inside = line == "[dependencies]";
        } else if inside {
            if let Some(name) = line.strip_prefix("hdrkit-") {
                let name: String = name
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric())
                    .collect();
                deps.insert(name);
            } else if line.starts_with("hdrkit ") || line.starts_with("hdrkit.") {
                // The facade itself (the Python package binds it).
                deps.insert("hdrkit".into());
            }
        }
    }
    deps
}

/// The table's rows: crate → what it uses (core included, as the table writes it).
fn documented(doc: &str) -> BTreeMap<String, BTreeSet<String>> {
    let list = |cell: &str| -> BTreeSet<String> {
        cell.split(',')
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty() && s != "—")
            .collect()
    };
    let mut rows = BTreeMap::new();
    let table = doc
        .split("| crate | uses |")
        .nth(1)
        .expect("docs/ARCHITECTURE.md has the crate table");
    for line in table.lines().skip(2) {
        let cells: Vec<&str> = line.split('|').collect();
        if cells.len() < 4 {
            break;
        }
        for name in list(cells[1]) {
            rows.insert(name, list(cells[2]));
        }
    }
    rows
}

#[test]
fn the_documented_crate_graph_is_the_manifests() {
    let doc = std::fs::read_to_string(root().join("docs/ARCHITECTURE.md")).unwrap();
    let rows = documented(&doc);
    let mut crates = BTreeSet::new();
    for entry in std::fs::read_dir(root().join("crates")).unwrap() {
        let dir = entry.unwrap().path();
        let Ok(manifest) = std::fs::read_to_string(dir.join("Cargo.toml")) else {
            continue;
        };
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        let mut uses = dependencies(&manifest);
        let row = rows
            .get(&name)
            .unwrap_or_else(|| panic!("crate {name} is not in docs/ARCHITECTURE.md's table"));
        // The table writes core in every row but core's own.
        if name != "core" {
            uses.insert("core".into());
        }
        assert_eq!(row, &uses, "docs/ARCHITECTURE.md's arrows from {name}");
        crates.insert(name);
    }
    let extra: Vec<_> = rows.keys().filter(|k| !crates.contains(*k)).collect();
    assert!(
        extra.is_empty(),
        "the table names crates that do not exist: {extra:?}"
    );
}
