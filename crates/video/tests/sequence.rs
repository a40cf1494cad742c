//! Frame sequences in (folders, patterns, times files and cycles, with their errors) and HDR
//! sequences out (EXR sequence and raw video behind one sink).

use std::path::{Path, PathBuf};

use hdrkit_core::{CodeData, CodeImage, Radiance};
use hdrkit_video::{
    list_frames, open_sink, read_raw_video, ExrSequenceWriter, FrameSequence, FramesSpec, HdrSink,
    RawVideoInfo, TimesSpec, VideoError,
};

fn frame(i: u8, w: usize, h: usize, c: usize) -> CodeImage {
    let data = (0..w * h * c)
        .map(|k| (k as u8).wrapping_mul(7).wrapping_add(i))
        .collect();
    CodeImage::from_u8(w, h, c, data).unwrap()
}

/// Writes frames `names` (8-bit RGB 6x4, frame k's codes offset by k) into `dir`.
fn write_frames(dir: &Path, names: &[&str]) -> Vec<CodeImage> {
    names
        .iter()
        .enumerate()
        .map(|(k, n)| {
            let img = frame(k as u8, 6, 4, 3);
            hdrkit_io::write_codes(&dir.join(n), &img).unwrap();
            img
        })
        .collect()
}

fn write_text(path: &Path, s: &str) -> PathBuf {
    std::fs::write(path, s).unwrap();
    path.to_path_buf()
}

#[test]
fn folder_with_times_file_round_trips() {
    let tmp = tempfile::tempdir().unwrap();
    let cam = tmp.path().join("left");
    std::fs::create_dir(&cam).unwrap();
    // Natural order: 2 before 10; a non-image file and a hidden temp file are ignored.
    let names = [
        "f_1.png", "f_2.png", "f_3.png", "f_4.png", "f_5.png", "f_6.png", "f_7.png", "f_8.png",
        "f_9.png", "f_10.png",
    ];
    let imgs = write_frames(&cam, &names);
    write_text(&cam.join("notes.txt"), "not a frame");
    write_text(&cam.join(".f_11.png.tmp"), "partial");
    let times = write_text(
        &tmp.path().join("times.txt"),
        "# left camera\n1/240\n1/60\n1/240\n1/60\n0.004166666666666667\n1/60\n1/240\n1/60\n\
         1/240\n1/60 # last\n",
    );
    let seq = FrameSequence::open(
        "left",
        &FramesSpec::Folder(cam.clone()),
        &TimesSpec::File(times),
        None,
    )
    .unwrap();
    assert_eq!(seq.camera(), "left");
    assert_eq!(seq.len(), 10);
    assert_eq!(seq.cycle_len(), 2, "times {:?}", seq.times());
    assert_eq!(seq.paths()[1], cam.join("f_2.png"));
    assert_eq!(seq.paths()[9], cam.join("f_10.png"));
    for (i, f) in seq.frames().enumerate() {
        let (codes, t) = f.unwrap();
        assert_eq!(codes, imgs[i]);
        assert_eq!(t, if i % 2 == 0 { 1.0 / 240.0 } else { 1.0 / 60.0 });
    }
    assert_eq!(seq.check_frames().unwrap().width, 6);
    // The same frames through a stated cycle, a printf pattern and a glob.
    let c = TimesSpec::parse_cycle("1/240, 1/60").unwrap();
    let by_cycle =
        FrameSequence::open("left", &FramesSpec::Folder(cam.clone()), &c, Some(2)).unwrap();
    assert_eq!(by_cycle.times(), seq.times());
    let pat = FramesSpec::parse(cam.join("f_%d.png").to_str().unwrap());
    assert!(matches!(pat, FramesSpec::Pattern(_)));
    assert_eq!(list_frames(&pat).unwrap(), seq.paths());
    let glob = FramesSpec::parse(cam.join("f_*.png").to_str().unwrap());
    assert_eq!(list_frames(&glob).unwrap(), seq.paths());
    assert!(matches!(
        FramesSpec::parse(cam.to_str().unwrap()),
        FramesSpec::Folder(_)
    ));
    // An exposure list file (`PATH SECONDS`) is accepted as a times file.
    let list = write_text(
        &tmp.path().join("list.txt"),
        &names
            .iter()
            .enumerate()
            .map(|(i, n)| format!("left/{n} {}\n", if i % 2 == 0 { "1/240" } else { "1/60" }))
            .collect::<String>(),
    );
    let by_list = FrameSequence::open(
        "left",
        &FramesSpec::Folder(cam),
        &TimesSpec::File(list),
        None,
    )
    .unwrap();
    assert_eq!(by_list.times(), seq.times());
}

#[test]
fn zero_padded_pattern() {
    let tmp = tempfile::tempdir().unwrap();
    write_frames(
        tmp.path(),
        &[
            "left_0000.png",
            "left_0001.png",
            "left_0002.png",
            "right_0000.png",
        ],
    );
    let pat = FramesSpec::Pattern(tmp.path().join("left_%04d.png").to_string_lossy().into());
    let seq = FrameSequence::open("left", &pat, &TimesSpec::List(vec![0.01; 3]), None).unwrap();
    assert_eq!(seq.len(), 3);
    assert_eq!(seq.cycle_len(), 1);
    let bad = FramesSpec::Pattern(tmp.path().join("left_%s.png").to_string_lossy().into());
    assert!(matches!(list_frames(&bad), Err(VideoError::Sequence(_))));
    let none = FramesSpec::Pattern(tmp.path().join("top_%04d.png").to_string_lossy().into());
    let e = list_frames(&none).unwrap_err().to_string();
    assert!(e.contains("no frames found"), "{e}");
}

#[test]
fn missing_frame_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    write_frames(tmp.path(), &["c_0000.png", "c_0001.png", "c_0003.png"]);
    let spec = FramesSpec::Folder(tmp.path().to_path_buf());
    match list_frames(&spec) {
        Err(VideoError::MissingFrame {
            index,
            source_name,
            first,
            last,
        }) => {
            assert_eq!((index, first, last), (2, 0, 3));
            assert!(source_name.contains(&tmp.path().display().to_string()));
        }
        r => panic!("expected a missing frame, got {r:?}"),
    }
    let pat = FramesSpec::Pattern(tmp.path().join("c_%04d.png").to_string_lossy().into());
    let e = list_frames(&pat).unwrap_err().to_string();
    assert!(e.contains("frame 2 is missing from pattern"), "{e}");
    // Two files with the same number, and a file without a number among numbered ones.
    write_frames(tmp.path(), &["c_02.png", "c_002.png"]);
    let e = list_frames(&spec).unwrap_err().to_string();
    assert!(
        e.contains("c_02.png") && e.contains("frame number 2"),
        "{e}"
    );
    std::fs::remove_file(tmp.path().join("c_02.png")).unwrap();
    write_frames(tmp.path(), &["cover.png"]);
    let e = list_frames(&spec).unwrap_err().to_string();
    assert!(e.contains("cover.png has no frame number"), "{e}");
}

#[test]
fn times_count_must_match_frames() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("cam");
    std::fs::create_dir(&dir).unwrap();
    write_frames(&dir, &["a1.png", "a2.png", "a3.png"]);
    let times = write_text(&tmp.path().join("t.txt"), "1/60\n1/30\n");
    let e = FrameSequence::open(
        "cam",
        &FramesSpec::Folder(dir.clone()),
        &TimesSpec::File(times),
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("2 exposure times for 3 frames"), "{e}");
    let e = FrameSequence::open(
        "cam",
        &FramesSpec::Folder(dir),
        &TimesSpec::List(vec![0.01; 4]),
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("4 exposure times for 3 frames"), "{e}");
}

#[test]
fn broken_cycle_names_the_first_bad_frame() {
    let tmp = tempfile::tempdir().unwrap();
    let names = ["x_0.png", "x_1.png", "x_2.png", "x_3.png", "x_4.png"];
    write_frames(tmp.path(), &names);
    let times = write_text(
        &tmp.path().join("t.txt"),
        "1/240\n1/60\n1/240\n1/30\n1/240\n",
    );
    let spec = FramesSpec::Pattern(tmp.path().join("x_%d.png").to_string_lossy().into());
    let e = FrameSequence::open("x", &spec, &TimesSpec::File(times.clone()), Some(2)).unwrap_err();
    assert!(matches!(e, VideoError::Times(_)));
    let e = e.to_string();
    assert!(e.contains("frame 3") && e.contains("x_3.png"), "{e}");
    // Without a stated cycle, the smallest period of the times (frame 4 repeats frame 0).
    let seq = FrameSequence::open("x", &spec, &TimesSpec::File(times), None).unwrap();
    assert_eq!(seq.cycle_len(), 4);
    let seq = FrameSequence::open(
        "x",
        &spec,
        &TimesSpec::List(vec![0.1, 0.2, 0.3, 0.4, 0.5]),
        None,
    )
    .unwrap();
    assert_eq!(seq.cycle_len(), 5, "no repetition: one cycle of all frames");
    // A stated cycle longer than the sequence.
    let e = FrameSequence::open(
        "x",
        &spec,
        &TimesSpec::List(vec![0.1, 0.2, 0.3, 0.4, 0.5]),
        Some(6),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("cycle of 6 needs at least 6 frames"), "{e}");
    // A given cycle whose length differs from the stated one.
    let c = TimesSpec::Cycle(vec![0.01, 0.02, 0.04]);
    assert!(FrameSequence::open("x", &spec, &c, Some(2)).is_err());
    assert!(FrameSequence::open("x", &spec, &TimesSpec::List(vec![0.01; 5]), Some(0)).is_err());
}

#[test]
fn bad_times_are_errors() {
    let tmp = tempfile::tempdir().unwrap();
    write_frames(tmp.path(), &["y_0.png", "y_1.png"]);
    let spec = FramesSpec::Folder(tmp.path().to_path_buf());
    for (text, what) in [
        ("1/60\n0\n", ":2:"),
        ("1/60\n-0.01\n", ":2:"),
        ("1/0\n1/60\n", ":1:"),
        ("fast\n1/60\n", ":1:"),
        ("1/60,1/30\n", ":1:"),
        ("# nothing\n", "no exposure times"),
    ] {
        let f = write_text(&tmp.path().join("t.txt"), text);
        let e = FrameSequence::open("y", &spec, &TimesSpec::File(f), None).unwrap_err();
        assert!(matches!(e, VideoError::Times(_)), "{text:?}: {e:?}");
        assert!(e.to_string().contains(what), "{text:?}: {e}");
    }
    assert!(TimesSpec::parse_cycle("1/240,-1/60").is_err());
    assert!(TimesSpec::parse_cycle("1/240,0").is_err());
    let e = FrameSequence::open("y", &spec, &TimesSpec::List(vec![0.01, -1.0]), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("frame 1") && e.contains("y_1.png"), "{e}");
    assert!(FrameSequence::open("y", &spec, &TimesSpec::Cycle(vec![]), None).is_err());
    assert!(FrameSequence::open("y", &spec, &TimesSpec::List(vec![0.01, f64::NAN]), None).is_err());
}

#[test]
fn frames_of_another_format_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    hdrkit_io::write_codes(&d.join("z_0.png"), &frame(0, 6, 4, 3)).unwrap();
    hdrkit_io::write_codes(&d.join("z_1.png"), &frame(1, 6, 4, 3)).unwrap();
    hdrkit_io::write_codes(&d.join("z_2.png"), &frame(2, 5, 4, 3)).unwrap();
    hdrkit_io::write_codes(&d.join("z_3.png"), &frame(3, 6, 4, 1)).unwrap();
    let wide = CodeImage::new(6, 4, 3, 16, CodeData::U16(vec![300; 72])).unwrap();
    hdrkit_io::write_codes(&d.join("z_4.png"), &wide).unwrap();
    let seq = FrameSequence::open(
        "z",
        &FramesSpec::Folder(d.to_path_buf()),
        &TimesSpec::Cycle(vec![0.01]),
        None,
    )
    .unwrap();
    assert!(seq.load(0).is_ok() && seq.load(1).is_ok());
    for (i, what) in [(2, "5x4"), (3, "1 channel"), (4, "16 bits")] {
        match seq.load(i) {
            Err(VideoError::FrameFormat { path, msg }) => {
                assert_eq!(path, d.join(format!("z_{i}.png")));
                assert!(msg.contains(what), "{msg}");
            }
            r => panic!("frame {i}: {r:?}"),
        }
    }
    let e = seq.check_frames().unwrap_err().to_string();
    assert!(e.contains("z_2.png"), "{e}");
    assert!(seq.load(9).is_err());
    // An unreadable frame is an hdrkit-io error naming it.
    write_text(&d.join("z_5.png"), "not a png");
    let seq = FrameSequence::open(
        "z",
        &FramesSpec::Folder(d.to_path_buf()),
        &TimesSpec::Cycle(vec![0.01]),
        None,
    )
    .unwrap();
    let e = seq.load(5).unwrap_err();
    assert!(matches!(e, VideoError::Image(_)));
    assert!(e.to_string().contains("z_5.png"), "{e}");
}

fn radiance(k: usize) -> Radiance {
    Radiance::from_vec(
        5,
        3,
        3,
        (0..45).map(|i| (i * 10 + k) as f32 * 0.37).collect(),
    )
    .unwrap()
}

fn info(frames: u32) -> RawVideoInfo {
    RawVideoInfo {
        width: 5,
        height: 3,
        channels: 3,
        frames,
        exposures: 2,
        camera_id: 1,
    }
}

#[test]
fn hdr_sinks_round_trip() {
    let tmp = tempfile::tempdir().unwrap();
    let frames: Vec<Radiance> = (0..4).map(radiance).collect();
    // A folder path → EXR sequence; a .hkrv path → raw video.
    let dir = tmp.path().join("hdr");
    let raw = tmp.path().join("left.hkrv");
    for out in [&dir, &raw] {
        let mut sink = open_sink(out, "left", info(4), false).unwrap();
        for f in &frames {
            sink.write(f).unwrap();
        }
        assert_eq!(sink.frames_written(), 4);
        sink.finish().unwrap();
        assert!(sink.write(&frames[0]).is_err(), "write after finish");
    }
    for (i, f) in frames.iter().enumerate() {
        let p = dir.join(ExrSequenceWriter::frame_name("left", i as u64));
        assert_eq!(&hdrkit_io::read_radiance(&p).unwrap(), f);
    }
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names.len(), 4, "no temporary files left: {names:?}");
    let (i, back) = read_raw_video(&raw).unwrap();
    assert_eq!(i, info(4));
    assert_eq!(back.len(), 4);
    assert_eq!(back[3].image, frames[3]);

    // Existing outputs are refused unless overwriting; overwriting a longer sequence removes
    // the stale frames.
    assert!(open_sink(&dir, "left", info(4), false).is_err());
    assert!(open_sink(&raw, "left", info(4), false).is_err());
    let mut sink = ExrSequenceWriter::create(&dir, "left", true).unwrap();
    sink.write(&frames[1]).unwrap();
    sink.write(&frames[1]).unwrap();
    assert!(sink.write(&Radiance::new(2, 2, 3)).is_err(), "size change");
    sink.finish().unwrap();
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
    // Another prefix in the same folder is independent.
    assert!(ExrSequenceWriter::create(&dir, "right", false).is_ok());
    assert!(ExrSequenceWriter::create(&dir, "", false).is_err());
    // Unsupported extensions.
    let e = open_sink(&tmp.path().join("x.mp4"), "p", info(1), false)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("unsupported"), "{e}");
    // A raw video finished early leaves nothing behind.
    let short = tmp.path().join("short.raw");
    let mut sink = open_sink(&short, "p", info(3), false).unwrap();
    sink.write(&frames[0]).unwrap();
    assert!(sink.finish().is_err());
    assert!(!short.exists());
}

#[test]
fn hdr_sequence_folders_list_in_frame_number_order() {
    use hdrkit_video::sequence::RADIANCE_EXTENSIONS;
    let tmp = tempfile::tempdir().unwrap();
    for n in [
        "hdr_10.exr",
        "hdr_9.exr",
        "hdr_8.pfm",
        "notes.txt",
        "hdr_11.png",
    ] {
        write_text(&tmp.path().join(n), "");
    }
    let spec = FramesSpec::Folder(tmp.path().to_path_buf());
    let names: Vec<String> = hdrkit_video::list_frames_with(&spec, &RADIANCE_EXTENSIONS)
        .unwrap()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["hdr_8.pfm", "hdr_9.exr", "hdr_10.exr"],
        "not name order, no PNG"
    );
    std::fs::remove_file(tmp.path().join("hdr_9.exr")).unwrap();
    let e = hdrkit_video::list_frames_with(&spec, &RADIANCE_EXTENSIONS).unwrap_err();
    assert!(e.to_string().contains('9'), "{e}");
}
