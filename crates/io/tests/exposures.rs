//! Exposure lists, the precedence of times / list / EXIF, and loading stacks.

use std::path::{Path, PathBuf};

use hdrkit_io::{load_stack, read_exposure_list, resolve_times, write_png8, IoError};

fn write(p: &Path, s: &str) {
    std::fs::write(p, s).unwrap();
}

#[test]
fn list_files_parse() {
    let d = tempfile::tempdir().unwrap();
    let list = d.path().join("list.txt");
    write(
        &list,
        "# path seconds\n\
         \n\
         a.png 1/30   # fast\n\
         \tsub/b.png\t0.5\n\
         /abs/c.png 2\n\
         \"with space.png\" 1 / 4\n\
         d.png 1e-3#no space before the comment\n",
    );
    let got = read_exposure_list(&list).unwrap();
    let want: Vec<(PathBuf, f64)> = vec![
        (d.path().join("a.png"), 1.0 / 30.0),
        (d.path().join("sub/b.png"), 0.5),
        (PathBuf::from("/abs/c.png"), 2.0),
        (d.path().join("with space.png"), 0.25),
        (d.path().join("d.png"), 0.001),
    ];
    assert_eq!(got, want);
    // An empty list is not an error here.
    write(&list, "# nothing\n\n");
    assert!(read_exposure_list(&list).unwrap().is_empty());
}

#[test]
fn list_file_errors_name_file_and_line() {
    let d = tempfile::tempdir().unwrap();
    let list = d.path().join("times.txt");
    for (body, line, what) in [
        ("a.png 1\nb.png\nc.png 3\n", 2, "missing exposure time"),
        ("# c\na.png 1\n\nb.png 0\n", 4, "positive"),
        ("a.png -1\n", 1, "positive"),
        ("a.png fast\n", 1, "\"fast\""),
        ("a.png 1/0\n", 1, "zero"),
        ("a.png nan\n", 1, "finite"),
        ("\"a.png 1\n", 1, "quoted"),
    ] {
        write(&list, body);
        let e = read_exposure_list(&list).unwrap_err();
        assert!(
            matches!(e, IoError::Exposures { line: l, .. } if l == line),
            "{body:?}: {e}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("times.txt:{line}")) && msg.contains(what),
            "{body:?}: {msg}"
        );
    }
    let e = read_exposure_list(&d.path().join("absent.txt")).unwrap_err();
    assert!(
        matches!(e, IoError::Io { .. }) && e.to_string().contains("absent.txt"),
        "{e}"
    );
}

#[test]
fn precedence_and_matching() {
    let d = tempfile::tempdir().unwrap();
    let shots = d.path().join("shots");
    std::fs::create_dir(&shots).unwrap();
    let list = shots.join("exposures.txt");
    write(&list, "x.png 1/4\ny.png 1\nz.png 4\n");
    // The images themselves live elsewhere: matched by file name, in the order of the images.
    let imgs = vec![d.path().join("z.png"), d.path().join("x.png")];

    // (1) --times wins over everything, in image order.
    let r = resolve_times(&imgs, Some("2, 1/2"), Some(&list)).unwrap();
    assert_eq!(r, vec![(imgs[0].clone(), 2.0), (imgs[1].clone(), 0.5)]);
    // ... and the list is then not even read.
    assert!(resolve_times(&imgs, Some("1,2"), Some(Path::new("/nonexistent/list.txt"))).is_ok());
    let e = resolve_times(&imgs, Some("1,2,3"), None).unwrap_err();
    assert!(
        e.to_string()
            .contains("3 exposure times given for 2 images"),
        "{e}"
    );
    // --times with only a list: the list's images in order.
    let r = resolve_times(&[], Some("1,2,3"), Some(&list)).unwrap();
    assert_eq!(
        r.iter().map(|(_, t)| *t).collect::<Vec<_>>(),
        vec![1.0, 2.0, 3.0]
    );
    assert_eq!(r[0].0, shots.join("x.png"));

    // (2) the list alone gives the images; with images, matching by file name.
    let r = resolve_times(&[], None, Some(&list)).unwrap();
    assert_eq!(
        r,
        vec![
            (shots.join("x.png"), 0.25),
            (shots.join("y.png"), 1.0),
            (shots.join("z.png"), 4.0)
        ]
    );
    let r = resolve_times(&imgs, None, Some(&list)).unwrap();
    assert_eq!(r, vec![(imgs[0].clone(), 4.0), (imgs[1].clone(), 0.25)]);
    let e = resolve_times(
        &[d.path().join("w.png"), imgs[0].clone()],
        None,
        Some(&list),
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("w.png") && e.to_string().contains("exposures.txt"),
        "{e}"
    );

    // Two entries with the same file name: the one with the same full path wins.
    let two = d.path().join("two.txt");
    write(&two, "a/x.png 1\nb/x.png 2\n");
    let r = resolve_times(&[d.path().join("b/x.png")], None, Some(&two)).unwrap();
    assert_eq!(r[0].1, 2.0);
    let e = resolve_times(&[d.path().join("c/x.png")], None, Some(&two)).unwrap_err();
    assert!(e.to_string().contains("x.png"), "{e}");

    // An empty list, and no source at all.
    let empty = d.path().join("empty.txt");
    write(&empty, "# none\n");
    assert!(resolve_times(&[], None, Some(&empty))
        .unwrap_err()
        .to_string()
        .contains("lists no images"));
    assert!(resolve_times(&[], None, None).is_err());
    assert!(resolve_times(&imgs, Some("1/0,1"), None)
        .unwrap_err()
        .to_string()
        .contains("1/0"));
}

#[test]
fn exif_is_the_last_resort() {
    let d = tempfile::tempdir().unwrap();
    if let Some(dir) = hdrkit_core::testdata::dir("colour_hdri_tests_datasets") {
        let f = dir.join("frobisher_001");
        let imgs: Vec<PathBuf> = ["IMG_2602.jpg", "IMG_2600.jpg", "IMG_2601.jpg"]
            .iter()
            .map(|n| f.join(n))
            .collect();
        let r = resolve_times(&imgs, None, None).unwrap();
        assert_eq!(
            r.iter().map(|(_, t)| *t).collect::<Vec<_>>(),
            vec![8.0, 0.125, 1.0]
        );
        let stack = load_stack(&r).unwrap();
        assert_eq!(
            (stack.len(), stack.width(), stack.height(), stack.bits()),
            (3, 640, 426, 8)
        );

        // An image without EXIF time among them is named.
        let plain = d.path().join("plain.png");
        write_png8(&plain, 640, 426, 3, &vec![0; 640 * 426 * 3]).unwrap();
        let e = resolve_times(&[imgs[0].clone(), plain.clone()], None, None).unwrap_err();
        assert!(
            e.to_string().contains("plain.png") && e.to_string().contains("no exposure time"),
            "{e}"
        );
        assert!(!e.to_string().contains("IMG_2602"), "{e}");
    }
    let e = resolve_times(&[d.path().join("gone.jpg")], None, None).unwrap_err();
    assert!(e.to_string().contains("gone.jpg"), "{e}");
}

#[test]
fn load_memorial_stack_from_its_list() {
    let Some(dir) = hdrkit_core::testdata::dir("debevec_memorial") else {
        return;
    };
    let list = read_exposure_list(&dir.join("exposures.txt")).unwrap();
    assert_eq!(list.len(), 16);
    assert_eq!(list[0], (dir.join("memorial0061.png"), 32.0));
    assert_eq!(list[15], (dir.join("memorial0076.png"), 1.0 / 1024.0));
    let stack = load_stack(&list).unwrap();
    assert_eq!(
        (stack.len(), stack.width(), stack.height(), stack.channels()),
        (16, 512, 768, 3)
    );
    assert_eq!(
        stack.frames()[3].name,
        dir.join("memorial0064.png").display().to_string()
    );
}

#[test]
fn load_stack_errors_name_the_frame() {
    let d = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        d.path().join("a.png"),
        d.path().join("b.png"),
        d.path().join("c.png"),
    );
    write_png8(&a, 4, 4, 1, &[9; 16]).unwrap();
    write_png8(&b, 4, 4, 1, &[10; 16]).unwrap();
    write_png8(&c, 5, 4, 1, &[11; 20]).unwrap();
    assert_eq!(
        load_stack(&[(a.clone(), 1.0), (b.clone(), 2.0)])
            .unwrap()
            .len(),
        2
    );
    let e = load_stack(&[(a.clone(), 1.0), (c.clone(), 2.0)]).unwrap_err();
    assert!(
        matches!(e, IoError::Core(_)) && e.to_string().contains("c.png"),
        "{e}"
    );
    let e = load_stack(&[(a.clone(), 1.0), (b.clone(), 1.0)]).unwrap_err();
    assert!(e.to_string().contains("b.png"), "{e}");
    let e = load_stack(&[(a, 1.0), (d.path().join("missing.png"), 2.0)]).unwrap_err();
    assert!(
        matches!(e, IoError::Io { .. }) && e.to_string().contains("missing.png"),
        "{e}"
    );
}
