//! Raw radiance video: round trip, truncation, bad headers, inconsistent sizes.

use std::io::Cursor;

use hdrkit_core::Radiance;
use hdrkit_video::rawvideo::{FILE_HEADER_BYTES, FRAME_HEADER_BYTES};
use hdrkit_video::{read_raw_video, RawVideoInfo, RawVideoReader, RawVideoWriter, VideoError};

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

fn frame(k: u32) -> Radiance {
    let data = (0..5 * 3 * 3)
        .map(|i| (i as f32 + 0.25) * 10f32.powi(k as i32 - 2))
        .collect();
    Radiance::from_vec(5, 3, 3, data).unwrap()
}

fn write(path: &std::path::Path, frames: u32) {
    let mut w = RawVideoWriter::create(path, info(frames)).unwrap();
    for k in 0..frames {
        w.write_frame(&frame(k)).unwrap();
    }
    w.finish().unwrap();
}

fn leftovers(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn round_trip_frame_by_frame() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v.hkrv");
    write(&path, 4);
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(bytes.len() as u64, info(4).file_bytes().unwrap());
    assert_eq!(
        bytes.len(),
        FILE_HEADER_BYTES + 4 * (FRAME_HEADER_BYTES + 5 * 3 * 3 * 4)
    );
    assert_eq!(&bytes[0..4], b"HKRV");
    // First frame header, little-endian: height 3, width 5, frame 0, 4 frames, 2 exposures, id 1.
    let h: Vec<u32> = bytes[16..40]
        .chunks(4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    assert_eq!(h, [3, 5, 0, 4, 2, 1]);
    // Planar: the first sample after the header is pixel 0 channel 0, the next is pixel 1 channel 0.
    let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    assert_eq!(f(40), frame(0).data()[0]);
    assert_eq!(f(44), frame(0).data()[3]);

    let mut r = RawVideoReader::open(&path).unwrap();
    let mut k = 0;
    while let Some(fr) = r.next_frame().unwrap() {
        assert_eq!(fr.header.frame_number, k);
        assert_eq!(fr.header.camera_id, 1);
        assert_eq!(fr.image, frame(k), "frame {k} bit-exact");
        k += 1;
    }
    assert_eq!(k, 4);
    assert_eq!(r.info(), Some(info(4)));
    let (i, all) = read_raw_video(&path).unwrap();
    assert_eq!(i, info(4));
    assert_eq!(all.len(), 4);
    assert!(leftovers(dir.path()).is_empty());
}

#[test]
fn seed_frame_size() {
    let i = RawVideoInfo {
        width: 1024,
        height: 768,
        channels: 3,
        frames: 1,
        exposures: 2,
        camera_id: 0,
    };
    assert_eq!(i.frame_bytes(), Some(9_437_184 + 24));
}

#[test]
fn truncated_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v.hkrv");
    write(&path, 3);
    let bytes = std::fs::read(&path).unwrap();
    let frame_len = FRAME_HEADER_BYTES + 5 * 3 * 3 * 4;
    // Cut inside a plane, inside a header, at a frame boundary, inside the file header.
    for cut in [
        bytes.len() - 7,
        FILE_HEADER_BYTES + frame_len + 10,
        FILE_HEADER_BYTES + 2 * frame_len,
        10,
    ] {
        let mut r = RawVideoReader::new(Cursor::new(bytes[..cut].to_vec())).and_then(|mut r| {
            while r.next_frame()?.is_some() {}
            Ok(r)
        });
        match r.as_mut() {
            Err(VideoError::Truncated(msg)) => assert!(!msg.is_empty()),
            other => panic!("cut at {cut}: expected Truncated, got {other:?}"),
        }
    }
    // Frames before the cut are still delivered.
    let mut r = RawVideoReader::new(Cursor::new(bytes[..bytes.len() - 7].to_vec())).unwrap();
    assert!(r.next_frame().unwrap().is_some());
    assert!(r.next_frame().unwrap().is_some());
    assert!(matches!(r.next_frame(), Err(VideoError::Truncated(_))));
    assert!(r.next_frame().unwrap().is_none());
}

#[test]
fn bad_headers_and_trailing_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v.hkrv");
    write(&path, 2);
    let good = std::fs::read(&path).unwrap();
    let read_all = |b: Vec<u8>| -> Result<usize, VideoError> {
        let mut r = RawVideoReader::new(Cursor::new(b))?;
        let mut n = 0;
        while r.next_frame()?.is_some() {
            n += 1;
        }
        Ok(n)
    };
    assert_eq!(read_all(good.clone()).unwrap(), 2);
    let mut b = good.clone();
    b[0] = b'X';
    assert!(matches!(read_all(b), Err(VideoError::BadHeader(_))));
    let mut b = good.clone();
    b[4] = 9; // version
    assert!(matches!(read_all(b), Err(VideoError::BadHeader(_))));
    let mut b = good.clone();
    b[8..12].copy_from_slice(&0u32.to_le_bytes()); // channels
    assert!(matches!(read_all(b), Err(VideoError::BadHeader(_))));
    let mut b = good.clone();
    b[16..20].copy_from_slice(&0u32.to_le_bytes()); // height of frame 0
    assert!(matches!(read_all(b), Err(VideoError::BadHeader(_))));
    // Second frame claims another width, another camera, a wrong frame number.
    let f1 = FILE_HEADER_BYTES + FRAME_HEADER_BYTES + 5 * 3 * 3 * 4;
    for (off, v) in [(4, 6u32), (20, 7), (8, 5)] {
        let mut b = good.clone();
        b[f1 + off..f1 + off + 4].copy_from_slice(&v.to_le_bytes());
        assert!(
            matches!(read_all(b), Err(VideoError::Inconsistent(_))),
            "field at {off}"
        );
    }
    // A lying header is refused before any allocation: past the memory limit it is a bad
    // header, within it a truncation once the data runs out.
    let mut b = good.clone();
    b[16..20].copy_from_slice(&60_000u32.to_le_bytes());
    b[20..24].copy_from_slice(&60_000u32.to_le_bytes());
    assert!(matches!(read_all(b), Err(VideoError::BadHeader(m)) if m.contains("limit")));
    let mut b = good.clone();
    b[16..20].copy_from_slice(&4_000u32.to_le_bytes());
    b[20..24].copy_from_slice(&4_000u32.to_le_bytes());
    assert!(matches!(read_all(b), Err(VideoError::Truncated(_))));
    let mut b = good.clone();
    b.push(0);
    assert!(matches!(read_all(b), Err(VideoError::Inconsistent(_))));
}

#[test]
fn wrong_size_is_rejected_and_nothing_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v.hkrv");
    write(&path, 1);
    let before = std::fs::read(&path).unwrap();

    let mut w = RawVideoWriter::create(&path, info(2)).unwrap();
    w.write_frame(&frame(0)).unwrap();
    let small = Radiance::from_vec(4, 3, 3, vec![1.0; 36]).unwrap();
    assert!(matches!(
        w.write_frame(&small),
        Err(VideoError::Inconsistent(_))
    ));
    let grey = Radiance::from_vec(5, 3, 1, vec![1.0; 15]).unwrap();
    assert!(matches!(
        w.write_frame(&grey),
        Err(VideoError::Inconsistent(_))
    ));
    let mut nan = frame(1);
    nan.data_mut()[4] = f32::NAN;
    assert!(matches!(w.write_frame(&nan), Err(VideoError::Parameter(_))));
    assert_eq!(w.frames_written(), 1);
    // Fewer frames than declared: finish fails, the old file is untouched, no temporary is left.
    assert!(matches!(w.finish(), Err(VideoError::Inconsistent(_))));
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert!(leftovers(dir.path()).is_empty());

    // More frames than declared.
    let mut w = RawVideoWriter::create(&path, info(1)).unwrap();
    w.write_frame(&frame(0)).unwrap();
    assert!(matches!(
        w.write_frame(&frame(1)),
        Err(VideoError::Inconsistent(_))
    ));
    drop(w);
    assert!(leftovers(dir.path()).is_empty());

    // Bad shared fields.
    for bad in [
        RawVideoInfo {
            width: 0,
            ..info(1)
        },
        RawVideoInfo {
            channels: 0,
            ..info(1)
        },
        RawVideoInfo {
            frames: 0,
            ..info(1)
        },
        RawVideoInfo {
            exposures: 0,
            ..info(1)
        },
    ] {
        assert!(RawVideoWriter::create(&path, bad).is_err());
    }
    assert!(leftovers(dir.path()).is_empty());
}
