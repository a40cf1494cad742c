//! Raw radiance video storage (the seed's §3.9, Fig. 3.23).
//!
//! # Byte layout (version 1)
//!
//! All integers are unsigned 32-bit **little-endian**; all samples are IEEE-754 32-bit floats,
//! little-endian.
//!
//! ```text
//! file header (16 bytes, ours):
//!   0  magic     b"HKRV"
//!   4  version   u32 = 1
//!   8  channels  u32, 1..=16 (planes per frame; 3 for RGB as in the seed)
//!  12  reserved  u32 = 0
//! then, per frame (the seed's header and planes):
//!   0  height            u32 > 0
//!   4  width             u32 > 0
//!   8  frame number      u32, 0 for the first frame, +1 per frame
//!  12  number of frames  u32 > 0 (the N_f of Fig. 3.23)
//!  16  number of exposures u32 > 0 (N_exp: exposures per HDR frame / exposure cycle)
//!  20  camera id         u32
//!  24  `channels` planes, each height × width f32, rows top to bottom, columns left to right
//! ```
//!
//! A frame takes `24 + 4·height·width·channels` bytes: 9 437 208 bytes for the seed's
//! 1024 × 768 RGB frames.
//!
//! **From the seed**: the six header fields and their order, 4 bytes each, and the float planes
//! (one per colour channel, `height·width·4` bytes each) after the header of every frame. The seed
//! quotes the header as "6·4 = 20 bytes"; six 4-byte fields are 24 bytes, which is what is stored.
//! **Ours** (the seed leaves them open): the little-endian byte order, the unsigned field type,
//! the file header with magic, version and channel count (the seed's files are always RGB), the
//! plane order (channel 0 first) and the rules below.
//!
//! # Rules checked by the reader
//!
//! Every frame repeats the first frame's height, width, number of frames, number of exposures
//! and camera id, and its frame number is its position in the file; the file holds exactly the
//! declared number of frames and nothing after them. A file that ends inside a header or a plane,
//! or before the declared number of frames, is [`VideoError::Truncated`]; a wrong magic, version
//! or field value is [`VideoError::BadHeader`]; fields that disagree between frames, or bytes after
//! the last frame, are [`VideoError::Inconsistent`].

use std::fs::File;
use std::io::{BufReader, ErrorKind, Read, Write};
use std::path::{Path, PathBuf};

use hdrkit_core::Radiance;
use hdrkit_io::AtomicWriter;

use crate::error::{Result, VideoError};

/// The four magic bytes at the start of a raw video file.
pub const MAGIC: [u8; 4] = *b"HKRV";
/// The format version written and read.
pub const VERSION: u32 = 1;
/// Bytes of the file header.
pub const FILE_HEADER_BYTES: usize = 16;
/// Bytes of each frame header (the seed's six 4-byte fields).
pub const FRAME_HEADER_BYTES: usize = 24;
/// Most planes (channels) per frame.
pub const MAX_CHANNELS: u32 = 16;

/// What every frame of a raw video shares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawVideoInfo {
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Channels (float planes) per frame.
    pub channels: u32,
    /// Number of frames in the file.
    pub frames: u32,
    /// Number of exposures (per HDR frame, or the exposure cycle length).
    pub exposures: u32,
    /// Id of the camera (view) the frames belong to.
    pub camera_id: u32,
}

impl RawVideoInfo {
    fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(VideoError::BadHeader(format!(
                "frame size {} x {} is empty",
                self.width, self.height
            )));
        }
        if self.channels == 0 || self.channels > MAX_CHANNELS {
            return Err(VideoError::BadHeader(format!(
                "{} channels, expected 1..={MAX_CHANNELS}",
                self.channels
            )));
        }
        if self.frames == 0 {
            return Err(VideoError::BadHeader("number of frames is 0".into()));
        }
        if self.exposures == 0 {
            return Err(VideoError::BadHeader("number of exposures is 0".into()));
        }
        self.samples_per_frame()?;
        Ok(())
    }

    /// Float samples per frame, `width·height·channels`, checked against overflow.
    fn samples_per_frame(&self) -> Result<usize> {
        (self.width as usize)
            .checked_mul(self.height as usize)
            .and_then(|n| n.checked_mul(self.channels as usize))
            .filter(|n| n.checked_mul(4).is_some())
            .ok_or_else(|| {
                VideoError::BadHeader(format!(
                    "frame size {} x {} x {} overflows",
                    self.width, self.height, self.channels
                ))
            })
    }

    /// Bytes of one frame, header included.
    pub fn frame_bytes(&self) -> Option<u64> {
        (self.width as u64)
            .checked_mul(self.height as u64)?
            .checked_mul(self.channels as u64)?
            .checked_mul(4)?
            .checked_add(FRAME_HEADER_BYTES as u64)
    }

    /// Bytes of the whole file.
    pub fn file_bytes(&self) -> Option<u64> {
        self.frame_bytes()?
            .checked_mul(self.frames as u64)?
            .checked_add(FILE_HEADER_BYTES as u64)
    }
}

/// The seed's per-frame header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameHeader {
    /// Frame height, pixels.
    pub height: u32,
    /// Frame width, pixels.
    pub width: u32,
    /// Position of the frame in the file, from 0.
    pub frame_number: u32,
    /// Number of frames in the file.
    pub frames: u32,
    /// Number of exposures.
    pub exposures: u32,
    /// Camera id.
    pub camera_id: u32,
}

impl FrameHeader {
    fn to_bytes(self) -> [u8; FRAME_HEADER_BYTES] {
        let mut b = [0u8; FRAME_HEADER_BYTES];
        let fields = [
            self.height,
            self.width,
            self.frame_number,
            self.frames,
            self.exposures,
            self.camera_id,
        ];
        for (chunk, v) in b.chunks_exact_mut(4).zip(fields) {
            chunk.copy_from_slice(&v.to_le_bytes());
        }
        b
    }

    fn from_bytes(b: &[u8; FRAME_HEADER_BYTES]) -> FrameHeader {
        let f = |i: usize| u32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]]);
        FrameHeader {
            height: f(0),
            width: f(1),
            frame_number: f(2),
            frames: f(3),
            exposures: f(4),
            camera_id: f(5),
        }
    }
}

/// One frame read back: its header and its radiance (interleaved, as [`Radiance`] stores it).
#[derive(Clone, Debug, PartialEq)]
pub struct RawFrame {
    /// The frame's header.
    pub header: FrameHeader,
    /// The frame's samples.
    pub image: Radiance,
}

/// Writes a raw video frame by frame into a temporary file beside the destination (an
/// [`hdrkit_io::AtomicWriter`]), renamed over it by [`RawVideoWriter::finish`] once every
/// declared frame is written. Dropping the writer without finishing (or a failed finish) removes
/// the temporary file and leaves any existing file at the destination untouched.
#[derive(Debug)]
pub struct RawVideoWriter {
    info: RawVideoInfo,
    dest: PathBuf,
    out: Option<AtomicWriter>,
    written: u32,
    plane: Vec<u8>,
}

impl RawVideoWriter {
    /// Starts a raw video at `path` with the given shared fields.
    pub fn create(path: &Path, info: RawVideoInfo) -> Result<RawVideoWriter> {
        info.validate()?;
        let mut w = RawVideoWriter {
            info,
            dest: path.to_path_buf(),
            out: Some(AtomicWriter::create(path)?),
            written: 0,
            plane: Vec::new(),
        };
        let mut head = [0u8; FILE_HEADER_BYTES];
        head[0..4].copy_from_slice(&MAGIC);
        head[4..8].copy_from_slice(&VERSION.to_le_bytes());
        head[8..12].copy_from_slice(&info.channels.to_le_bytes());
        put(&mut w.out, &w.dest, &head)?;
        Ok(w)
    }

    /// The shared fields.
    pub fn info(&self) -> RawVideoInfo {
        self.info
    }

    /// Frames written so far.
    pub fn frames_written(&self) -> u32 {
        self.written
    }

    /// Appends the next frame. Its size and channel count must match the video's, its samples
    /// must be finite, and no more than the declared number of frames may be written.
    pub fn write_frame(&mut self, image: &Radiance) -> Result<()> {
        let info = self.info;
        if self.written >= info.frames {
            return Err(VideoError::Inconsistent(format!(
                "the video declares {} frames; no more can be written",
                info.frames
            )));
        }
        if image.width() != info.width as usize
            || image.height() != info.height as usize
            || image.channels() != info.channels as usize
        {
            return Err(VideoError::Inconsistent(format!(
                "frame {} is {} x {} x {}, the video is {} x {} x {}",
                self.written,
                image.width(),
                image.height(),
                image.channels(),
                info.width,
                info.height,
                info.channels
            )));
        }
        if let Some((x, y, v)) = image.first_non_finite() {
            return Err(VideoError::Parameter(format!(
                "frame {}: sample at pixel ({x}, {y}) is {v}, not finite",
                self.written
            )));
        }
        let header = FrameHeader {
            height: info.height,
            width: info.width,
            frame_number: self.written,
            frames: info.frames,
            exposures: info.exposures,
            camera_id: info.camera_id,
        };
        put(&mut self.out, &self.dest, &header.to_bytes())?;
        let ch = info.channels as usize;
        for c in 0..ch {
            self.plane.clear();
            self.plane.extend(
                image
                    .data()
                    .iter()
                    .skip(c)
                    .step_by(ch)
                    .flat_map(|v| v.to_le_bytes()),
            );
            put(&mut self.out, &self.dest, &self.plane)?;
        }
        self.written += 1;
        Ok(())
    }

    /// Flushes and syncs the temporary file and renames it over the destination. Fails (and
    /// removes the temporary file) when fewer frames than declared were written.
    pub fn finish(mut self) -> Result<()> {
        if self.written != self.info.frames {
            return Err(VideoError::Inconsistent(format!(
                "{} of the {} declared frames were written",
                self.written, self.info.frames
            )));
        }
        let mut out = self
            .out
            .take()
            .ok_or_else(|| VideoError::Parameter("the writer has failed earlier".into()))?;
        out.flush().map_err(|e| VideoError::Io {
            path: self.dest.clone(),
            source: e,
        })?;
        Ok(out.finish()?)
    }
}

/// Writes to the writer's output; a failure drops the output so later writes fail too.
fn put(out: &mut Option<AtomicWriter>, dest: &Path, bytes: &[u8]) -> Result<()> {
    let w = out
        .as_mut()
        .ok_or_else(|| VideoError::Parameter("the writer has failed earlier".into()))?;
    if let Err(e) = w.write_all(bytes) {
        *out = None;
        return Err(VideoError::Io {
            path: dest.to_path_buf(),
            source: e,
        });
    }
    Ok(())
}

/// Reads a raw video frame by frame from any byte stream.
#[derive(Debug)]
pub struct RawVideoReader<R: Read> {
    input: R,
    channels: u32,
    info: Option<RawVideoInfo>,
    next: u32,
    done: bool,
}

impl RawVideoReader<BufReader<File>> {
    /// Opens a raw video file.
    pub fn open(path: &Path) -> Result<Self> {
        let f = hdrkit_io::inputs::open(path).map_err(|e| VideoError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        RawVideoReader::new(BufReader::with_capacity(1 << 16, f))
    }
}

/// Reads up to `buf.len()` bytes; returns how many were read (fewer only at the end of data).
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return Err(VideoError::Stream(e)),
        }
    }
    Ok(got)
}

impl<R: Read> RawVideoReader<R> {
    /// Reads and checks the file header.
    pub fn new(mut input: R) -> Result<Self> {
        let mut head = [0u8; FILE_HEADER_BYTES];
        let got = read_full(&mut input, &mut head)?;
        if got < 4 || head[0..4] != MAGIC {
            return Err(VideoError::BadHeader(
                "not a raw radiance video (no HKRV magic)".into(),
            ));
        }
        if got < FILE_HEADER_BYTES {
            return Err(VideoError::Truncated(format!(
                "the file header has {got} of {FILE_HEADER_BYTES} bytes"
            )));
        }
        let word = |i: usize| u32::from_le_bytes([head[i], head[i + 1], head[i + 2], head[i + 3]]);
        let version = word(4);
        if version != VERSION {
            return Err(VideoError::BadHeader(format!(
                "version {version}, this reader knows {VERSION}"
            )));
        }
        let channels = word(8);
        if channels == 0 || channels > MAX_CHANNELS {
            return Err(VideoError::BadHeader(format!(
                "{channels} channels, expected 1..={MAX_CHANNELS}"
            )));
        }
        if word(12) != 0 {
            return Err(VideoError::BadHeader("reserved field is not 0".into()));
        }
        Ok(RawVideoReader {
            input,
            channels,
            info: None,
            next: 0,
            done: false,
        })
    }

    /// Channels per frame (from the file header).
    pub fn channels(&self) -> u32 {
        self.channels
    }

    /// The shared fields, known once the first frame header has been read.
    pub fn info(&self) -> Option<RawVideoInfo> {
        self.info
    }

    /// Reads the next frame; `Ok(None)` after the last declared frame (when the data also ends
    /// there). After an error the reader returns no more frames.
    pub fn next_frame(&mut self) -> Result<Option<RawFrame>> {
        if self.done {
            return Ok(None);
        }
        let res = self.read_frame();
        if !matches!(res, Ok(Some(_))) {
            self.done = true;
        }
        res
    }

    fn read_frame(&mut self) -> Result<Option<RawFrame>> {
        let index = self.next;
        if let Some(info) = self.info {
            if index >= info.frames {
                let mut probe = [0u8; 1];
                return if read_full(&mut self.input, &mut probe)? == 0 {
                    Ok(None)
                } else {
                    Err(VideoError::Inconsistent(format!(
                        "bytes after the {} declared frames",
                        info.frames
                    )))
                };
            }
        }
        let mut hb = [0u8; FRAME_HEADER_BYTES];
        let got = read_full(&mut self.input, &mut hb)?;
        if got < FRAME_HEADER_BYTES {
            let declared = self
                .info
                .map_or("an unknown number of".to_string(), |i| i.frames.to_string());
            return Err(VideoError::Truncated(if got == 0 {
                format!("the data ends after {index} of {declared} frames")
            } else {
                format!("frame {index}: header has {got} of {FRAME_HEADER_BYTES} bytes")
            }));
        }
        let h = FrameHeader::from_bytes(&hb);
        let info = match self.info {
            None => {
                let info = RawVideoInfo {
                    width: h.width,
                    height: h.height,
                    channels: self.channels,
                    frames: h.frames,
                    exposures: h.exposures,
                    camera_id: h.camera_id,
                };
                info.validate()?;
                self.info = Some(info);
                info
            }
            Some(info) => {
                let mut diffs = Vec::new();
                let checks = [
                    ("height", h.height, info.height),
                    ("width", h.width, info.width),
                    ("number of frames", h.frames, info.frames),
                    ("number of exposures", h.exposures, info.exposures),
                    ("camera id", h.camera_id, info.camera_id),
                ];
                for (name, got, want) in checks {
                    if got != want {
                        diffs.push(format!("{name} {got} (first frame: {want})"));
                    }
                }
                if !diffs.is_empty() {
                    return Err(VideoError::Inconsistent(format!(
                        "frame {index}: {}",
                        diffs.join(", ")
                    )));
                }
                info
            }
        };
        if h.frame_number != index {
            return Err(VideoError::Inconsistent(format!(
                "frame {index} has frame number {}",
                h.frame_number
            )));
        }
        hdrkit_core::limits::check_image(
            info.width as usize,
            info.height as usize,
            info.channels as usize,
            4,
            "the frame header",
        )
        .map_err(|e| VideoError::BadHeader(e.to_string()))?;
        let n = info.samples_per_frame()?;
        let want = n * 4;
        // Grows with the data actually present, so a lying header cannot force a huge allocation.
        let mut bytes = Vec::new();
        (&mut self.input)
            .take(want as u64)
            .read_to_end(&mut bytes)
            .map_err(VideoError::Stream)?;
        if bytes.len() < want {
            return Err(VideoError::Truncated(format!(
                "frame {index}: {} of {want} sample bytes",
                bytes.len()
            )));
        }
        let ch = info.channels as usize;
        let plane = n / ch;
        let mut data = vec![0f32; n];
        for (c, pb) in bytes.chunks_exact(plane * 4).enumerate() {
            for (p, b) in pb.chunks_exact(4).enumerate() {
                data[p * ch + c] = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            }
        }
        let image = Radiance::from_vec(info.width as usize, info.height as usize, ch, data)
            .map_err(|e| VideoError::Inconsistent(e.to_string()))?;
        self.next += 1;
        Ok(Some(RawFrame { header: h, image }))
    }
}

impl<R: Read> Iterator for RawVideoReader<R> {
    type Item = Result<RawFrame>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_frame().transpose()
    }
}

/// Reads a whole raw video file.
pub fn read_raw_video(path: &Path) -> Result<(RawVideoInfo, Vec<RawFrame>)> {
    let mut r = RawVideoReader::open(path)?;
    let mut frames = Vec::new();
    while let Some(f) = r.next_frame()? {
        frames.push(f);
    }
    let info = r
        .info()
        .ok_or_else(|| VideoError::Truncated("no frames".into()))?;
    Ok((info, frames))
}
