//! Mosaic input and Stokes maps against polanalyser (PyPI `polanalyser`, run at test time on the
//! same files) and OpenCV, the AoP convention pinned on synthetic Malus mosaics, and the raw reader.
//!
//! AoP convention (both here and in polanalyser): `AoP = ½·atan2(S2, S1)` wrapped to [0, π), in
//! the frame of the polarizer labels (0 at the 0° polarizer, towards 45°), array coordinates with
//! y down. Angles are compared as differences modulo π, only where the light is polarized enough
//! for the angle to mean something (DoP-weighted means, or masked at a DoP floor).
//!
//! Borders: polanalyser's planes come from OpenCV's Bayer bilinear code, which copies the second
//! row/column over the first and the last-but-one over the last; we mirror (Reflect101). The
//! comparisons therefore exclude the outer one-pixel frame (one cell of the super-pixel planes).

use hdrkit_core::{testdata, CodeData, CodeImage, Radiance};
use hdrkit_io::{
    raw_bytes_per_sample, read_angle_set, read_mosaic, read_raw, read_raw_with, write_raw,
    MosaicFormat,
};
use hdrkit_polar::*;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// Peer plumbing

/// A `python3` that imports `modules`, or `None` after printing SKIPPED naming the missing peer.
fn python(test: &str, modules: &[&str]) -> Option<PathBuf> {
    let py = std::env::var_os("HDRKIT_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| "python3".into());
    let probe = format!("import {}", modules.join(", "));
    match Command::new(&py).args(["-c", &probe]).output() {
        Ok(o) if o.status.success() => Some(py),
        _ => {
            eprintln!(
                "SKIPPED {test}: needs python3 with {} (python3 -m pip install polanalyser \
                 matplotlib opencv-python-headless numpy)",
                modules.join(", ")
            );
            None
        }
    }
}

fn run_python(py: &Path, script: &str, args: &[&Path]) -> String {
    let out = Command::new(py)
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("run python3");
    assert!(
        out.status.success(),
        "python peer failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// A raw little-endian f32 file the peer wrote.
fn read_f32(path: &Path, n: usize) -> Vec<f32> {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(b.len(), n * 4, "{}", path.display());
    b.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// Indices of the interior of a `w × h` image (without a frame of `b` pixels).
fn interior(w: usize, h: usize, b: usize) -> impl Iterator<Item = usize> {
    (b..h - b).flat_map(move |y| (b..w - b).map(move |x| y * w + x))
}

/// Angle difference modulo π, in [0, π/2].
fn ang(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(PI);
    d.min(PI - d)
}

#[derive(Debug, Default)]
struct Stats {
    n: usize,
    max: f64,
    sum: f64,
}
impl Stats {
    fn add(&mut self, d: f64) {
        self.n += 1;
        self.sum += d;
        self.max = self.max.max(d);
    }
    fn mean(&self) -> f64 {
        self.sum / self.n.max(1) as f64
    }
}
impl std::fmt::Display for Stats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "max {:.3e} mean {:.3e} (n {})",
            self.max,
            self.mean(),
            self.n
        )
    }
}

/// max/mean |a − b| over `idx`.
fn absdiff(a: &[f32], b: &[f32], idx: impl Iterator<Item = usize>) -> Stats {
    let mut s = Stats::default();
    for i in idx {
        s.add((f64::from(a[i]) - f64::from(b[i])).abs());
    }
    s
}

/// polanalyser on one mosaic: `pa.demosaicing(raw, COLOR_PolarMono)` planes and
/// `pa.calcStokes` / `cvtStokesToDoLP` / `cvtStokesToAoLP` on them (full resolution, `bil_*`),
/// and the same Stokes functions on the planes sampled at their own sites (the super-pixel
/// planes, `sp_*`, with polanalyser's documented cell: (0,0) 90°, (0,1) 45°, (1,0) 135°,
/// (1,1) 0°); and the full-resolution maps of the mosaic scaled by 256 into 16 bits (`bil16_*`,
/// S0..S2 divided back), where OpenCV's integer rounding no longer matters. Prints the seconds
/// its Stokes+DoLP+AoLP took at full and at super-pixel resolution.
const PA_SCRIPT: &str = r#"
import sys, time, numpy as np, cv2, polanalyser as pa
raw = cv2.imread(sys.argv[1], cv2.IMREAD_UNCHANGED)
out = sys.argv[2]
assert raw.ndim == 2 and raw.dtype == np.uint8
angles = np.deg2rad([0, 45, 90, 135])
planes = pa.demosaicing(raw, pa.COLOR_PolarMono)
sites = [(1, 1), (0, 1), (0, 0), (1, 0)]
sp = [p[r::2, c::2] for p, (r, c) in zip(planes, sites)]
def emit(tag, imgs, scale, planes_too):
    t = time.perf_counter()
    st = pa.calcStokes(imgs, angles)
    dolp = pa.cvtStokesToDoLP(st)
    aolp = pa.cvtStokesToAoLP(st)
    dt = time.perf_counter() - t
    with np.errstate(all='ignore'):
        if planes_too:
            for k, p in enumerate(imgs):
                np.ascontiguousarray(p / scale, np.float32).tofile(f'{out}/{tag}_I{k}.f32')
        for name, a in (('s0', st[..., 0] / scale), ('s1', st[..., 1] / scale),
                        ('s2', st[..., 2] / scale), ('dolp', dolp), ('aolp', aolp)):
            np.ascontiguousarray(a, np.float32).tofile(f'{out}/{tag}_{name}.f32')
    return dt
times = [emit('bil', planes, 1, True), emit('sp', sp, 1, True)]
# The same mosaic scaled by 256 into 16 bits: OpenCV's rounding then costs 1/256 code.
emit('bil16', pa.demosaicing(raw.astype(np.uint16) * 256, pa.COLOR_PolarMono), 256, False)
print(times[0], times[1])
"#;

struct PaMaps {
    planes: [Vec<f32>; 4],
    s0: Vec<f32>,
    s1: Vec<f32>,
    s2: Vec<f32>,
    dolp: Vec<f32>,
    aolp: Vec<f32>,
}

fn pa_maps(dir: &Path, tag: &str, n: usize, planes: bool) -> PaMaps {
    let r = |name: &str| read_f32(&dir.join(format!("{tag}_{name}.f32")), n);
    PaMaps {
        planes: if planes {
            [r("I0"), r("I1"), r("I2"), r("I3")]
        } else {
            Default::default()
        },
        s0: r("s0"),
        s1: r("s1"),
        s2: r("s2"),
        dolp: r("dolp"),
        aolp: r("aolp"),
    }
}

/// Our maps against polanalyser's over `idx` (S0 > 0 for DoP, DoP-weighted for AoP, and the
/// largest AoP difference where DoP ≥ `dop_floor`).
struct MapDiff {
    s0: Stats,
    s1: Stats,
    s2: Stats,
    dop: Stats,
    aop_weighted_mean: f64,
    aop_max_polarized: f64,
    pa_dolp_above_one: usize,
    ours_clamped: usize,
}

fn compare_maps(m: &StokesMaps, pa: &PaMaps, idx: &[usize], dop_floor: f64) -> MapDiff {
    let mut dop = Stats::default();
    let (mut wsum, mut wang, mut amax) = (0.0, 0.0, 0f64);
    let (mut above, mut clamped) = (0, 0);
    for &i in idx {
        let pd = f64::from(pa.dolp[i]);
        if pa.s0[i] > 0.0 {
            dop.add((f64::from(m.dop.data()[i]) - pd.min(1.0)).abs());
            above += usize::from(pd > 1.0);
        }
        clamped += usize::from(m.flags[i] & FLAG_DOP_CLAMPED != 0);
        if pa.s0[i] > 0.0 && pd.is_finite() {
            let a = ang(f64::from(m.aop.data()[i]), f64::from(pa.aolp[i]));
            let w = pd.min(1.0);
            wsum += w;
            wang += w * a;
            // The angle of (S1, S2) = (0, 0) is arbitrary: polanalyser's pseudo-inverse leaves
            // ±1e-14 there. Cells with any polarization have |(S1, S2)| ≥ ½.
            let mag = f64::from(pa.s1[i]).hypot(f64::from(pa.s2[i]));
            if pd >= dop_floor && mag >= 0.5 {
                amax = amax.max(a);
            }
        }
    }
    MapDiff {
        s0: absdiff(m.s0.data(), &pa.s0, idx.iter().copied()),
        s1: absdiff(m.s1.data(), &pa.s1, idx.iter().copied()),
        s2: absdiff(m.s2.data(), &pa.s2, idx.iter().copied()),
        dop,
        aop_weighted_mean: wang / wsum.max(1e-300),
        aop_max_polarized: amax,
        pa_dolp_above_one: above,
        ours_clamped: clamped,
    }
}

fn planes_of(r: &AngleRadiance) -> [&[f32]; 4] {
    r.planes().each_ref().map(|p| p.data())
}

fn f32_planes(pa: &PaMaps, w: usize, h: usize) -> AngleRadiance {
    AngleRadiance::new(
        pa.planes
            .clone()
            .map(|p| Radiance::from_vec(w, h, 1, p).unwrap()),
    )
    .unwrap()
}

const MOSAICS: [&str; 4] = [
    "camera_IMX250MZR.png",
    "carps_IMX250MZR.png",
    "fruits_IMX250MZR.png",
    "polarizer_IMX250MZR.png",
];

// ---------------------------------------------------------------------------------------------
// polanalyser parity on the four real IMX250MZR mosaics

#[test]
fn planes_and_stokes_agree_with_polanalyser() {
    let Some(dir) = testdata::dir("polanalyser") else {
        return;
    };
    let Some(py) = python("polanalyser parity", &["polanalyser", "cv2", "numpy"]) else {
        return;
    };
    let layout = MosaicLayout::default();
    let params = StokesParams::default();
    for name in MOSAICS {
        let path = dir.join(name);
        let tmp = tempfile::tempdir().unwrap();
        let t = run_python(&py, PA_SCRIPT, &[&path, tmp.path()]);
        let pa_secs: Vec<f64> = t.split_whitespace().map(|s| s.parse().unwrap()).collect();
        let mosaic = read_mosaic(&path, &MosaicFormat::default()).unwrap();
        let (w, h) = (mosaic.width(), mosaic.height());
        assert_eq!((w, h, mosaic.bits()), (2448, 2048, 8));

        // --- super-pixel: planes are the samples themselves, exactly polanalyser's on its
        // own sites (inside the one-cell frame OpenCV's border copy overwrites).
        let t0 = Instant::now();
        let sp = split_superpixel(&mosaic, &layout).unwrap();
        let t_split = t0.elapsed();
        let t0 = Instant::now();
        let ours_sp = stokes_codes(&sp, None, &params).unwrap();
        let t_stokes = t0.elapsed();
        let (pw, ph) = (w / 2, h / 2);
        let pa_sp = pa_maps(tmp.path(), "sp", pw * ph, true);
        let idx_sp: Vec<usize> = interior(pw, ph, 1).collect();
        let sp_f = codes_to_radiance(&sp, None).unwrap();
        for (k, (o, p)) in planes_of(&sp_f).iter().zip(&pa_sp.planes).enumerate() {
            let d = absdiff(o, p, idx_sp.iter().copied());
            assert_eq!(
                d.max, 0.0,
                "{name}: super-pixel plane {}°: {d}",
                ANGLES_DEG[k]
            );
        }
        let d_sp = compare_maps(&ours_sp, &pa_sp, &idx_sp, 0.0);
        eprintln!(
            "{name} super-pixel: S0 {} | S1 {} | S2 {} | DoLP {} | AoLP DoP-weighted mean {:.2e} \
             max {:.2e} rad | DoLP>1: polanalyser {} ours flagged {}",
            d_sp.s0,
            d_sp.s1,
            d_sp.s2,
            d_sp.dop,
            d_sp.aop_weighted_mean,
            d_sp.aop_max_polarized,
            d_sp.pa_dolp_above_one,
            d_sp.ours_clamped
        );
        // Same inputs, same formulas: f32 against polanalyser's float64 least squares.
        assert!(
            d_sp.s0.max <= 1e-4 && d_sp.s1.max <= 1e-4 && d_sp.s2.max <= 1e-4,
            "{name}"
        );
        assert!(d_sp.dop.max <= 1e-5, "{name}: DoLP {}", d_sp.dop);
        // AoP of every cell with any polarization (S1, S2 are integers here, so |(S1,S2)| ≥ 1
        // wherever DoP > 0): within f32 atan2 rounding.
        assert!(
            d_sp.aop_max_polarized <= 1e-5,
            "{name}: AoLP {}",
            d_sp.aop_max_polarized
        );
        // DoLP above 1 (misregistration at edges, clipping): flagged exactly where polanalyser
        // leaves it unclamped, give or take values within f32 rounding of 1.
        assert!(
            d_sp.pa_dolp_above_one.abs_diff(d_sp.ours_clamped) <= d_sp.pa_dolp_above_one / 100 + 2,
            "{name}: {} vs {}",
            d_sp.pa_dolp_above_one,
            d_sp.ours_clamped
        );

        // --- bilinear: our f32 planes vs OpenCV's rounded ones inside the one-pixel frame.
        let t0 = Instant::now();
        let bil = demosaic_bilinear(&mosaic, &layout).unwrap();
        let t_bil = t0.elapsed();
        let pa_bil = pa_maps(tmp.path(), "bil", w * h, true);
        let idx: Vec<usize> = interior(w, h, 1).collect();
        for (k, (o, p)) in planes_of(&bil).iter().zip(&pa_bil.planes).enumerate() {
            let d = absdiff(o, p, idx.iter().copied());
            // OpenCV rounds half up: (a+b+1)>>1, (a+b+c+d+2)>>2.
            let exact = idx.iter().all(|&i| (o[i] + 0.5).floor() == p[i]);
            assert!(
                d.max <= 0.5 && exact,
                "{name}: bilinear plane {}°: {d}, rounds to OpenCV's: {exact}",
                ANGLES_DEG[k]
            );
        }
        // Our Stokes maths on polanalyser's own planes: exact to f32.
        let m_pa = stokes(&f32_planes(&pa_bil, w, h), &params).unwrap();
        let d_math = compare_maps(&m_pa, &pa_bil, &idx, 0.0);
        assert!(d_math.s0.max <= 1e-4 && d_math.s1.max <= 1e-4 && d_math.s2.max <= 1e-4);
        assert!(
            d_math.dop.max <= 1e-5 && d_math.aop_max_polarized <= 1e-5,
            "{name}"
        );
        // Our whole pipeline (unrounded planes) vs polanalyser's (rounded to 8 bits): each
        // plane differs by at most ½, so S0 by at most 1 and S1, S2 by at most 1; DoLP and AoLP
        // move by about that over S0 — small in the mean, large in the darkest pixels.
        let m = stokes(&bil, &params).unwrap();
        let d = compare_maps(&m, &pa_bil, &idx, 0.2);
        eprintln!(
            "{name} bilinear, polanalyser at 8 bits: S0 {} | S1 {} | S2 {} | DoLP {} | AoLP \
             DoP-weighted mean {:.2e} rad",
            d.s0, d.s1, d.s2, d.dop, d.aop_weighted_mean
        );
        assert!(
            d.s0.max <= 1.0 && d.s1.max <= 1.0 && d.s2.max <= 1.0,
            "{name}"
        );
        assert!(d.dop.mean() <= 1e-2, "{name}: DoLP {}", d.dop);
        assert!(
            d.aop_weighted_mean <= 0.05,
            "{name}: {}",
            d.aop_weighted_mean
        );
        // The same with polanalyser given the mosaic ×256 in 16 bits: the pipelines agree.
        let pa16 = pa_maps(tmp.path(), "bil16", w * h, false);
        let d = compare_maps(&m, &pa16, &idx, 0.0);
        eprintln!(
            "{name} bilinear, polanalyser at 16 bits: S0 {} | S1 {} | S2 {} | DoLP {} | AoLP \
             DoP-weighted mean {:.2e} rad, max {:.2e} rad",
            d.s0, d.s1, d.s2, d.dop, d.aop_weighted_mean, d.aop_max_polarized
        );
        // Both are exact here (×256 makes every OpenCV average an integer): f32 against f64.
        assert!(
            d.s0.max <= 1e-4 && d.s1.max <= 1e-4 && d.s2.max <= 1e-4,
            "{name}"
        );
        assert!(d.dop.max <= 1e-5, "{name}: DoLP {}", d.dop);
        assert!(
            d.aop_max_polarized <= 1e-5,
            "{name}: {}",
            d.aop_max_polarized
        );
        eprintln!(
            "{name} timing: split {:.2} ms, Stokes+DoP+AoP (super-pixel) {:.2} ms, bilinear \
             demosaic {:.1} ms; polanalyser calcStokes+DoLP+AoLP {:.1} ms super-pixel, {:.1} ms \
             full resolution",
            t_split.as_secs_f64() * 1e3,
            t_stokes.as_secs_f64() * 1e3,
            t_bil.as_secs_f64() * 1e3,
            pa_secs[1] * 1e3,
            pa_secs[0] * 1e3
        );
    }
}

/// polanalyser's colour path (`COLOR_PolarRGB`: each polarizer sub-lattice `raw[j::2, i::2]`
/// demosaiced with OpenCV `BayerBG`) on an IMX250MYR-style mosaic built from the four
/// `polarization_hdr_xie2023` angle files (each one angle plane, Bayer BG): its output at each
/// angle's own sites must be our colour super-pixel plane, rounded. Also our Bayer bilinear
/// against `cv2.cvtColor(raw, COLOR_BayerBG2RGB)` on one real file.
#[test]
fn colour_planes_agree_with_polanalyser_and_opencv() {
    let Some(dir) = testdata::dir("polarization_hdr_xie2023") else {
        return;
    };
    let Some(py) = python(
        "colour polarization parity",
        &["polanalyser", "cv2", "numpy"],
    ) else {
        return;
    };
    let files: Vec<PathBuf> = [0, 45, 90, 135]
        .iter()
        .map(|a| dir.join(format!("window/18895_{a}.raw")))
        .collect();
    let fmt = MosaicFormat {
        width: Some(1224),
        height: Some(1024),
        bits: Some(8),
        big_endian: false,
    };
    let set = AngleCodes::new(
        read_angle_set([&files[0], &files[1], &files[2], &files[3]], &fmt).unwrap(),
    )
    .unwrap();
    let (w, h) = (set.width(), set.height());
    let rgb = demosaic_angle_bayer(&set, BayerPattern::Rggb).unwrap();

    // Interleave the four angle planes into a colour polarization mosaic (default layout).
    let layout = MosaicLayout::default();
    let (mw, mh) = (2 * w, 2 * h);
    let mut m = vec![0u8; mw * mh];
    for (k, p) in set.planes().iter().enumerate() {
        let (r, c) = layout.offset(k);
        let CodeData::U8(v) = p.data() else { panic!() };
        for y in 0..h {
            for x in 0..w {
                m[(2 * y + r) * mw + 2 * x + c] = v[y * w + x];
            }
        }
    }
    let mosaic = CodeImage::from_u8(mw, mh, 1, m).unwrap();
    let ours = split_colour_superpixel(&mosaic, &layout, BayerPattern::Rggb).unwrap();
    assert_eq!(
        ours, rgb,
        "the split of the interleaved mosaic is the per-file set"
    );

    let tmp = tempfile::tempdir().unwrap();
    let mosaic_path = tmp.path().join("myr.raw");
    write_raw(&mosaic_path, &mosaic, false).unwrap();
    let script = r#"
import sys, numpy as np, cv2, polanalyser as pa
w, h = int(sys.argv[3]), int(sys.argv[4])
raw = np.fromfile(sys.argv[1], np.uint8).reshape(2 * h, 2 * w)
out = sys.argv[2]
planes = pa.demosaicing(raw, pa.COLOR_PolarRGB)
sites = [(1, 1), (0, 1), (0, 0), (1, 0)]
for k, (p, (r, c)) in enumerate(zip(planes, sites)):
    rgb = p[r::2, c::2, ::-1]  # BGR -> RGB at the angle's own sites
    np.ascontiguousarray(rgb, np.float32).tofile(f'{out}/pa_{k}.f32')
one = np.fromfile(sys.argv[5], np.uint8).reshape(h, w)
np.ascontiguousarray(cv2.cvtColor(one, cv2.COLOR_BayerBG2RGB), np.float32).tofile(f'{out}/cv.f32')
"#;
    let (ws, hs) = (PathBuf::from(w.to_string()), PathBuf::from(h.to_string()));
    run_python(
        &py,
        script,
        &[&mosaic_path, tmp.path(), &ws, &hs, &files[0]],
    );

    // Interior in plane pixels, times 3 channels: one pixel of OpenCV's Bayer frame, plus one
    // more because polanalyser's polarization step then uses OpenCV's frame copy at the
    // mosaic's borders too.
    let idx: Vec<usize> = interior(w, h, 2)
        .flat_map(|p| [3 * p, 3 * p + 1, 3 * p + 2])
        .collect();
    for (k, deg) in ANGLES_DEG.iter().enumerate() {
        let pa = read_f32(&tmp.path().join(format!("pa_{k}.f32")), w * h * 3);
        let o = ours.planes()[k].data();
        let d = absdiff(o, &pa, idx.iter().copied());
        let exact = idx.iter().all(|&i| (o[i] + 0.5).floor() == pa[i]);
        eprintln!("colour plane {deg}°: {d}, rounds to polanalyser's: {exact}");
        assert!(d.max <= 0.5 && exact, "plane {deg}°");
    }
    let cv = read_f32(&tmp.path().join("cv.f32"), w * h * 3);
    let o = rgb.planes()[0].data();
    let idx1: Vec<usize> = interior(w, h, 1)
        .flat_map(|p| [3 * p, 3 * p + 1, 3 * p + 2])
        .collect();
    let d = absdiff(o, &cv, idx1.iter().copied());
    let exact = idx1.iter().all(|&i| (o[i] + 0.5).floor() == cv[i]);
    eprintln!("Bayer RGGB vs cv2 COLOR_BayerBG2RGB: {d}, rounds to OpenCV's: {exact}");
    assert!(d.max <= 0.5 && exact);
}

// ---------------------------------------------------------------------------------------------
// Synthetic truth: Malus' law through the mosaic

/// A 16-bit mosaic of ideal polarizers (Malus, seed Eq. 1) under light of DoP `d` and angle
/// `theta(cx, cy)` per cell, `I(α) = ½ I (1 + d cos(2θ − 2α))`, laid out by `layout`.
fn malus_mosaic(
    cw: usize,
    ch: usize,
    layout: &MosaicLayout,
    d: f64,
    theta: impl Fn(usize, usize) -> f64,
) -> CodeImage {
    let (w, h) = (2 * cw, 2 * ch);
    let i0 = 60000.0;
    let v: Vec<u16> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let a = layout.angle_deg_at(y, x).to_radians();
            let th = theta(x / 2, y / 2);
            (0.5 * i0 * (1.0 + d * (2.0 * th - 2.0 * a).cos())).round() as u16
        })
        .collect();
    CodeImage::new(w, h, 1, 16, CodeData::U16(v)).unwrap()
}

#[test]
fn aop_convention_pinned_by_a_rotating_polarizer() {
    // Polarizer angles from −90° to +180°, including ones outside [0°, 180°) that must wrap.
    let degs: Vec<f64> = (0..25).map(|k| -90.0 + 11.25 * k as f64).collect();
    for layout_s in ["90,45,135,0", "0,45,135,90", "135,90,0,45"] {
        let layout = MosaicLayout::parse(layout_s).unwrap();
        for d in [0.1, 0.5, 1.0] {
            let m = malus_mosaic(degs.len(), 3, &layout, d, |cx, _| degs[cx].to_radians());
            let sp = split_superpixel(&m, &layout).unwrap();
            let maps = stokes_codes(&sp, None, &StokesParams::default()).unwrap();
            for (i, &deg) in degs.iter().enumerate().chain([(25 + 3, &degs[3])]) {
                let got = f64::from(maps.aop.data()[i]);
                let want = deg.to_radians().rem_euclid(PI);
                // Rounding the codes to integers moves AoP by about 1/(I·d) rad.
                assert!(
                    ang(got, want) < 1e-3 / d,
                    "{layout_s} d {d} θ {deg}°: AoP {got}"
                );
                assert!((0.0..PI).contains(&got));
                let dop = f64::from(maps.dop.data()[i]);
                assert!(
                    (dop - d).abs() < 1e-4,
                    "{layout_s} θ {deg}°: DoP {dop} vs {d}"
                );
            }
            // Uniform angle: the bilinear planes are exact away from nothing — everywhere.
            let m = malus_mosaic(4, 3, &layout, d, |_, _| 1.2);
            let bil = demosaic_bilinear(&m, &layout).unwrap();
            let maps = stokes(&bil, &StokesParams::default()).unwrap();
            for (a, p) in maps.aop.data().iter().zip(maps.dop.data()) {
                assert!(ang(f64::from(*a), 1.2) < 1e-3 / d && (f64::from(*p) - d).abs() < 1e-4);
            }
        }
    }
}

#[test]
fn default_layout_assignment_matches_reference() {
    // REFERENCE §4: values 10/20/30/40 at (0,0)/(0,1)/(1,0)/(1,1) give 0°←40, 45°←20, 90°←10,
    // 135°←30 (what polanalyser returned for the same cell).
    let cell = [10u8, 20, 30, 40];
    let v: Vec<u8> = (0..16)
        .map(|i| cell[((i / 4) % 2) * 2 + (i % 4) % 2])
        .collect();
    let m = CodeImage::from_u8(4, 4, 1, v).unwrap();
    let sp = split_superpixel(&m, &MosaicLayout::default()).unwrap();
    let got: Vec<u16> = sp.planes().iter().map(|p| p.code(3, 0)).collect();
    assert_eq!(got, [40, 20, 10, 30]);
    let bil = demosaic_bilinear(&m, &MosaicLayout::default()).unwrap();
    for (p, want) in bil.planes().iter().zip([40.0, 20.0, 10.0, 30.0]) {
        assert!(p.data().iter().all(|&x| x == want));
    }
}

// ---------------------------------------------------------------------------------------------
// Raw reader

#[test]
fn raw_round_trip_and_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let (w, h) = (6usize, 4usize);
    for (bits, big) in [
        (8u8, false),
        (10, false),
        (12, true),
        (16, false),
        (16, true),
    ] {
        let max = (1u32 << bits) - 1;
        let v: Vec<u16> = (0..w * h)
            .map(|i| ((i as u32).wrapping_mul(2654435761) % (max + 1)) as u16)
            .collect();
        let data = if bits <= 8 {
            CodeData::U8(v.iter().map(|&c| c as u8).collect())
        } else {
            CodeData::U16(v)
        };
        let img = CodeImage::new(w, h, 1, bits, data).unwrap();
        let p = tmp.path().join(format!("f{bits}{big}.raw"));
        write_raw(&p, &img, big).unwrap();
        assert_eq!(
            std::fs::metadata(&p).unwrap().len() as usize,
            w * h * raw_bytes_per_sample(bits)
        );
        assert_eq!(read_raw_with(&p, w, h, bits, big).unwrap(), img);
        let fmt = MosaicFormat {
            width: Some(w),
            height: Some(h),
            bits: Some(bits),
            big_endian: big,
        };
        assert_eq!(read_mosaic(&p, &fmt).unwrap(), img);
    }

    let name = |p: &Path| p.file_name().unwrap().to_string_lossy().into_owned();
    let p8 = tmp.path().join("f8false.raw");
    // Wrong size: the message names the file and both sizes.
    let e = read_raw(&p8, 7, 4, 8).unwrap_err().to_string();
    assert!(
        e.contains(&name(&p8)) && e.contains("28 bytes") && e.contains("24"),
        "{e}"
    );
    let e = read_raw(&p8, w, h, 12).unwrap_err().to_string();
    assert!(
        e.contains(&name(&p8)) && e.contains("48 bytes") && e.contains("8 bits"),
        "{e}"
    );
    // Codes above the declared depth (12-bit file read as 10-bit; 16-bit little-endian read
    // as 12-bit).
    let p12 = tmp.path().join("f12true.raw");
    let e = read_raw_with(&p12, w, h, 10, true).unwrap_err().to_string();
    assert!(
        e.contains(&name(&p12)) && e.contains("above the declared 10-bit range"),
        "{e}"
    );
    let p16 = tmp.path().join("f16false.raw");
    let e = read_raw(&p16, w, h, 12).unwrap_err().to_string();
    assert!(e.contains("at pixel (") && e.contains("big-endian"), "{e}");
    // Missing file, missing dimensions, bad depth.
    let missing = tmp.path().join("nope.raw");
    let e = read_raw(&missing, w, h, 8).unwrap_err().to_string();
    assert!(e.contains("nope.raw"), "{e}");
    let e = read_mosaic(&p8, &MosaicFormat::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&name(&p8)) && e.contains("width and height"),
        "{e}"
    );
    let e = read_raw(&p8, w, h, 0).unwrap_err().to_string();
    assert!(e.contains(&name(&p8)) && e.contains("1..=16"), "{e}");

    // PNG input: declared depth, channel count and size checks name the file.
    let png = tmp.path().join("m.png");
    let codes = CodeImage::new(
        w,
        h,
        1,
        16,
        CodeData::U16((0..24).map(|i| i * 100).collect()),
    )
    .unwrap();
    hdrkit_io::write_codes(&png, &codes).unwrap();
    let twelve = MosaicFormat {
        bits: Some(12),
        ..Default::default()
    };
    assert_eq!(read_mosaic(&png, &twelve).unwrap().bits(), 12);
    let ten = MosaicFormat {
        bits: Some(10),
        ..Default::default()
    };
    let e = read_mosaic(&png, &ten).unwrap_err().to_string();
    assert!(e.contains("m.png") && e.contains("10-bit"), "{e}");
    let wrong = MosaicFormat {
        width: Some(8),
        ..Default::default()
    };
    let e = read_mosaic(&png, &wrong).unwrap_err().to_string();
    assert!(
        e.contains("m.png") && e.contains("width is 6, 8 was given"),
        "{e}"
    );
    let rgb = tmp.path().join("rgb.png");
    let c3 = CodeImage::from_u8(2, 2, 3, vec![7; 12]).unwrap();
    hdrkit_io::write_codes(&rgb, &c3).unwrap();
    let e = read_mosaic(&rgb, &MosaicFormat::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("rgb.png") && e.contains("one channel"), "{e}");

    // A set whose 90° frame differs from the 0° one is named.
    let small = tmp.path().join("small.png");
    hdrkit_io::write_codes(&small, &CodeImage::from_u8(2, 2, 1, vec![1; 4]).unwrap()).unwrap();
    let a = tmp.path().join("a.png");
    hdrkit_io::write_codes(&a, &CodeImage::from_u8(w, h, 1, vec![1; 24]).unwrap()).unwrap();
    let f = MosaicFormat::default();
    assert_eq!(read_angle_set([&a, &a, &a, &a], &f).unwrap()[2].width(), w);
    let e = read_angle_set([&a, &a, &small, &a], &f)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("small.png") && e.contains("90° frame is 2x2"),
        "{e}"
    );
    // Odd-sized mosaic for the super-pixel split: a clear error.
    let odd = read_raw(&tmp.path().join("f8false.raw"), 3, 8, 8).unwrap();
    let e = split_superpixel(&odd, &MosaicLayout::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("3x8") && e.contains("even"), "{e}");
}
