//! Preview video through ffmpeg (skipped when ffmpeg is absent) and the PNG sequence fallback.

use std::ffi::OsStr;
use std::path::Path;
use std::process::Command;

use hdrkit_video::{
    open_preview, PngSequenceWriter, PreviewSink, PreviewWriter, VideoError, FFMPEG_MISSING,
};

fn have(program: &str) -> bool {
    Command::new(program)
        .arg("-version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

fn gradient(w: usize, h: usize, k: usize) -> Vec<u8> {
    (0..w * h * 3)
        .map(|i| ((i / 3 % w) * 255 / w + k * 8) as u8)
        .collect()
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

#[test]
fn preview_video_through_ffmpeg() {
    if !have("ffmpeg") {
        eprintln!("skipping: ffmpeg is not on PATH");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    // An odd size is padded to an even one for yuv420p.
    for (w, h) in [(64, 48), (63, 47)] {
        let out = tmp.path().join(format!("preview_{w}.mp4"));
        let mut p = PreviewWriter::start(&out, w, h, 30.0).unwrap();
        eprintln!("preview encoder: {}", p.encoder());
        for k in 0..12 {
            p.write_rgb8(&gradient(w, h, k)).unwrap();
        }
        assert!(p.write_rgb8(&[0; 5]).is_err(), "wrong frame size");
        assert_eq!(p.frames_written(), 12);
        p.finish().unwrap();
        assert!(
            p.write_rgb8(&gradient(w, h, 0)).is_err(),
            "write after finish"
        );
        let bytes = std::fs::read(&out).unwrap();
        assert!(bytes.len() > 100);
        assert_eq!(&bytes[4..8], b"ftyp", "an MP4 file");
        if have("ffprobe") {
            let o = Command::new("ffprobe")
                .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
                .args(["-show_entries", "stream=nb_read_frames,width,height"])
                .args(["-of", "csv=p=0"])
                .arg(&out)
                .output()
                .unwrap();
            let s = String::from_utf8_lossy(&o.stdout);
            let f: Vec<usize> = s.trim().split(',').map(|v| v.parse().unwrap()).collect();
            assert_eq!(f, vec![w + w % 2, h + h % 2, 12], "{s}");
        }
    }
    assert_eq!(files(tmp.path()), ["preview_63.mp4", "preview_64.mp4"]);
    // Dropping an unfinished writer leaves nothing; so does finishing with no frames.
    let out = tmp.path().join("dropped.mp4");
    let mut p = PreviewWriter::start(&out, 32, 32, 25.0).unwrap();
    p.write_rgb8(&gradient(32, 32, 1)).unwrap();
    drop(p);
    let mut p = PreviewWriter::start(&out, 32, 32, 25.0).unwrap();
    assert!(p.finish().is_err());
    drop(p);
    assert_eq!(files(tmp.path()).len(), 2, "{:?}", files(tmp.path()));
    // ffmpeg failing (a folder that does not exist) is an error with its message.
    let bad = tmp.path().join("no/such/dir/x.mp4");
    let r = PreviewWriter::start(&bad, 32, 32, 25.0).and_then(|mut p| {
        for k in 0..50 {
            p.write_rgb8(&gradient(32, 32, k))?;
        }
        p.finish()
    });
    let e = r.unwrap_err();
    assert!(matches!(e, VideoError::Encoder(_)), "{e:?}");
    assert!(!bad.exists());
    // A path with an extension picks the video.
    let mut sink = open_preview(&tmp.path().join("o.mkv"), "p", 16, 16, 10.0).unwrap();
    sink.write_rgb8(&gradient(16, 16, 0)).unwrap();
    sink.finish().unwrap();
    assert!(tmp.path().join("o.mkv").exists());
}

#[test]
fn missing_ffmpeg_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("p.mp4");
    let e = PreviewWriter::start_with(OsStr::new("hdrkit-no-such-ffmpeg"), &out, 8, 8, 30.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("not found") && e.contains("apt install ffmpeg"),
        "{e}"
    );
    let e = PreviewWriter::start_with(OsStr::new("/no/such/dir/ffmpeg"), &out, 8, 8, 30.0)
        .unwrap_err()
        .to_string();
    assert_eq!(e, FFMPEG_MISSING);
    assert!(FFMPEG_MISSING.starts_with("ffmpeg not found"));
    assert!(PreviewWriter::start(&out, 0, 8, 30.0).is_err());
    assert!(PreviewWriter::start(&out, 8, 8, 0.0).is_err());
    assert!(PreviewWriter::start(&out, 8, 8, f64::NAN).is_err());
    assert!(files(tmp.path()).is_empty());
}

#[test]
fn png_sequence_preview() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("preview");
    let mut sink = open_preview(&dir, "left", 10, 6, 30.0).unwrap();
    for k in 0..3 {
        sink.write_rgb8(&gradient(10, 6, k)).unwrap();
    }
    assert!(sink.write_rgb8(&[1, 2, 3]).is_err());
    sink.finish().unwrap();
    assert!(sink.write_rgb8(&gradient(10, 6, 0)).is_err());
    assert_eq!(
        files(&dir),
        ["left_00000.png", "left_00001.png", "left_00002.png"]
    );
    let back = hdrkit_io::read_codes(&dir.join(PngSequenceWriter::frame_name("left", 2))).unwrap();
    let want = gradient(10, 6, 2);
    assert!((0..want.len()).all(|i| back.data().get(i) == want[i] as u16));
    assert!(PngSequenceWriter::create(&dir, "", 4, 4).is_err());
}
