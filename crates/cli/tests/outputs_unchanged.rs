//! The bytes every command writes, pinned: a sample of commands over every stage runs on
//! deterministic inputs (a simulated stack, a virtual stereo capture, a real polarization mosaic
//! when `../shared/data` is there) and each output file's hash is compared with
//! `tests/snapshots/outputs.tsv`.
//!
//! A refactor must leave every line as it is. A change of a default or an algorithm on purpose
//! changes some lines: rerun with `HDRKIT_BLESS=1` to rewrite the file, and say in the commit
//! which outputs changed and why.

mod common;
use common::{hdrkit, simulated, stderr};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// FNV-1a, 64 bits: a stable hash with no dependency (the file is a change detector, not a
/// security check).
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs one command that must succeed.
fn run(dir: &Path, args: &[&str]) {
    let mut all = vec!["--threads", "2"];
    all.extend_from_slice(args);
    let o = hdrkit(&all, dir);
    assert!(o.status.success(), "hdrkit {args:?}: {}", stderr(&o));
}

/// Every file under `dir`, by path relative to `root`, with its hash.
fn hashes(root: &Path, dir: &Path, into: &mut BTreeMap<String, String>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            hashes(root, &p, into);
        } else {
            let name = p
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            let h = format!("{:016x}", fnv(&std::fs::read(&p).unwrap()));
            into.insert(name, h);
        }
    }
}

/// The stages' commands on the simulated stack and its products, all writing under `out`.
fn multi_exposure(dir: &Path, out: &Path) {
    let sim = simulated(dir);
    let exposures = sim.join("exposures.txt");
    let stack = |extra: &[&str]| {
        let mut v: Vec<String> = extra.iter().map(|x| x.to_string()).collect();
        v.extend(["--exposures".into(), s(&exposures).into()]);
        v
    };
    let o = |name: &str| s(&out.join(name)).to_string();
    let call = |args: Vec<String>| {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        run(dir, &a);
    };
    for method in ["debevec", "robertson", "mitsunaga", "auto"] {
        let mut a = vec!["calibrate".to_string(), "--method".into(), method.into()];
        a.extend(stack(&["-o", &o(&format!("response_{method}.csv"))]));
        call(a);
    }
    let response = o("response_debevec.csv");
    let mut a = vec!["merge".to_string()];
    a.extend(stack(&[
        "-o",
        &o("default.exr"),
        "--uncertainty",
        &o("default_uncertainty.exr"),
    ]));
    call(a);
    for (method, file) in [
        ("noise-optimal", "noise.pfm"),
        ("debevec", "debevec.hdr"),
        ("robertson", "robertson.pfm"),
        ("mertens", "mertens.png"),
    ] {
        let mut a = vec!["merge".to_string(), "--method".into(), method.into()];
        if method != "mertens" {
            a.extend(["--response".into(), response.clone()]);
        }
        a.extend(stack(&["-o", &o(file)]));
        call(a);
    }
    let map = o("debevec.hdr");
    for op in [
        "reinhard",
        "reinhard-local",
        "devlin",
        "drago",
        "mantiuk",
        "retina",
        "clahe",
        "exposure",
        "gamma",
    ] {
        call(vec![
            "tonemap".into(),
            "--operator".into(),
            op.into(),
            map.clone(),
            "-o".into(),
            o(&format!("tonemap_{op}.png")),
        ]);
    }
    call(vec!["convert".into(), map.clone(), o("convert.exr")]);
    call(vec![
        "reexpose".into(),
        map.clone(),
        "--response".into(),
        response.clone(),
        "--time".into(),
        "0.01".into(),
        "-o".into(),
        o("reexposed.png"),
    ]);
    for (kind, file) in [
        ("false-colour", "false_colour.png"),
        ("histogram", "histogram.png"),
    ] {
        call(vec![
            "picture".into(),
            kind.into(),
            map.clone(),
            "-o".into(),
            o(file),
        ]);
    }
    call(vec![
        "simulate".into(),
        "--scene".into(),
        "chart".into(),
        "--width".into(),
        "64".into(),
        "--height".into(),
        "48".into(),
        "--frames".into(),
        "3".into(),
        "--bits".into(),
        "12".into(),
        "--seed".into(),
        "5".into(),
        "--out".into(),
        o("simulate_chart"),
    ]);
}

/// A virtual stereo rig and both stereo modes.
fn stereo(dir: &Path, out: &Path) {
    let rig = dir.join("rig");
    for (mode, rig) in [
        ("spatial", rig.join("spatial")),
        ("temporal", rig.join("temporal")),
    ] {
        run(
            dir,
            &[
                "capture",
                "--virtual",
                "--width",
                "96",
                "--height",
                "64",
                "--mode",
                mode,
                "--times",
                "1/150,1/37",
                "--frames",
                "3",
                "--out",
                s(&rig),
            ],
        );
        run(
            dir,
            &[
                "stereo",
                mode,
                "--left",
                s(&rig.join("left")),
                "--right",
                s(&rig.join("right")),
                "--out",
                s(&out.join(format!("stereo_{mode}"))),
                "--raw",
                "--preview",
                s(&out.join(format!("stereo_{mode}_preview"))),
            ],
        );
    }
    let video = out.join("stereo_spatial").join("left.hkrv");
    for operator in ["exposure", "retina"] {
        run(
            dir,
            &[
                "video",
                "preview",
                s(&video),
                "--operator",
                operator,
                "-o",
                s(&out.join(format!("video_preview_{operator}"))),
            ],
        );
    }
}

/// Polarization commands on a real mosaic, when the shared data is there.
fn polar(dir: &Path, out: &Path) -> bool {
    let Some(data) = hdrkit_core::testdata::dir("polanalyser") else {
        println!("SKIPPED polar outputs: ../shared/data/polanalyser is absent");
        return false;
    };
    let mosaic = data.join("carps_IMX250MZR.png");
    let o = |name: &str| s(&out.join(name)).to_string();
    run(
        dir,
        &["polar", "split", s(&mosaic), "-o", &o("polar_split")],
    );
    run(
        dir,
        &[
            "polar",
            "stokes",
            s(&mosaic),
            "--stokes",
            &o("polar_stokes"),
            "--dop",
            &o("polar_dop.png"),
            "--aop",
            &o("polar_aop.png"),
        ],
    );
    for method in ["eq16", "eq13", "hybrid"] {
        run(
            dir,
            &[
                "polar",
                "hdr",
                s(&mosaic),
                "--t0",
                "0.01",
                "--method",
                method,
                "-o",
                &o(&format!("polar_hdr_{method}.pfm")),
            ],
        );
    }
    true
}

#[test]
fn every_sampled_command_writes_the_pinned_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    std::fs::create_dir(&out).unwrap();
    multi_exposure(tmp.path(), &out);
    stereo(tmp.path(), &out);
    let with_polar = polar(tmp.path(), &out);
    let mut got = BTreeMap::new();
    hashes(&out, &out, &mut got);
    let pinned = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/outputs.tsv");
    if std::env::var_os("HDRKIT_BLESS").is_some() {
        assert!(
            with_polar,
            "bless with ../shared/data present so polar's lines are pinned too"
        );
        let text: String = got.iter().map(|(k, v)| format!("{k}\t{v}\n")).collect();
        std::fs::create_dir_all(pinned.parent().unwrap()).unwrap();
        std::fs::write(&pinned, text).unwrap();
        println!("wrote {} hashes to {}", got.len(), pinned.display());
        return;
    }
    let text = std::fs::read_to_string(&pinned).expect("tests/snapshots/outputs.tsv");
    let want: BTreeMap<String, String> = text
        .lines()
        .filter_map(|l| l.split_once('\t'))
        .filter(|(k, _)| with_polar || !k.starts_with("polar_"))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let changed: Vec<String> = want
        .iter()
        .filter(|(k, v)| got.get(*k) != Some(v))
        .map(|(k, _)| {
            format!(
                "{k} ({})",
                if got.contains_key(k) {
                    "changed"
                } else {
                    "missing"
                }
            )
        })
        .chain(
            got.keys()
                .filter(|k| !want.contains_key(*k))
                .map(|k| format!("{k} (new)")),
        )
        .collect();
    assert!(
        changed.is_empty(),
        "{} of {} outputs differ from tests/snapshots/outputs.tsv (rerun with HDRKIT_BLESS=1 if \
         on purpose): {}",
        changed.len(),
        want.len(),
        changed.join(", ")
    );
}
