//! The coarse-to-fine matcher against the exhaustive reference (`match_regions`).

use hdrkit_core::Image;
use hdrkit_stereo::{
    match_regions, match_regions_coarse_to_fine, oversegment, Cost, Regions, Search, SegmentParams,
};

/// Smooth value noise (lattice every 4 px) plus a little fine texture, 3 channels.
fn texture(w: usize, h: usize, seed: u32) -> Image<u8> {
    let hash = |x: usize, y: usize, c: usize| {
        ((x as u32).wrapping_mul(73856093)
            ^ (y as u32).wrapping_mul(19349663)
            ^ (c as u32).wrapping_mul(83492791)
            ^ seed)
            .wrapping_mul(2654435761)
            >> 24
    };
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                let (gx, gy) = (x / 4, y / 4);
                let (a, b) = ((x % 4) as f32 / 4.0, (y % 4) as f32 / 4.0);
                let v = (1.0 - b)
                    * ((1.0 - a) * hash(gx, gy, c) as f32 + a * hash(gx + 1, gy, c) as f32)
                    + b * ((1.0 - a) * hash(gx, gy + 1, c) as f32
                        + a * hash(gx + 1, gy + 1, c) as f32);
                data.push((0.8 * v + 0.2 * hash(x, y, c + 3) as f32) as u8);
            }
        }
    }
    Image::from_vec(w, h, 3, data).unwrap()
}

/// The left view reads the right one at x − d: right(x, y) = left(x + d, y + v).
fn shifted(img: &Image<u8>, d: usize, v: i32) -> Image<u8> {
    let (w, h) = (img.width(), img.height());
    let mut out = Image::new(w, h, 3);
    for y in 0..h {
        for x in 0..w {
            let (xs, ys) = (
                (x + d).min(w - 1),
                (y as i32 + v).clamp(0, h as i32 - 1) as usize,
            );
            let p = img.pixel(xs, ys).to_vec();
            out.data_mut()[(y * w + x) * 3..(y * w + x + 1) * 3].copy_from_slice(&p);
        }
    }
    out
}

fn agreement(a: &[Option<hdrkit_stereo::Match>], b: &[Option<hdrkit_stereo::Match>]) -> f64 {
    let same = a
        .iter()
        .zip(b)
        .filter(|(a, b)| a.map(|m| (m.dx, m.dy)) == b.map(|m| (m.dx, m.dy)))
        .count();
    same as f64 / a.len() as f64
}

#[test]
fn coarse_to_fine_agrees_with_the_exhaustive_search() {
    let (w, h) = (160, 96);
    let left = texture(w, h, 1);
    let search = Search {
        dx: (-20, 0),
        dy: (-2, 2),
    };
    for (d, v) in [(7usize, 0i32), (12, 1), (3, -1)] {
        let right = shifted(&left, d, v);
        for regions in [
            Regions::grid(w, h, 8).unwrap(),
            oversegment(&left, &SegmentParams::default()).unwrap(),
        ] {
            let full = match_regions(&regions, &left, &right, &search, Cost::Sad, None).unwrap();
            let fast =
                match_regions_coarse_to_fine(&regions, &left, &right, &search, Cost::Sad, None)
                    .unwrap();
            let f = agreement(&full, &fast);
            println!(
                "shift ({d}, {v}), {} regions: same offset {f:.4}",
                regions.count()
            );
            assert!(f >= 0.9, "{f}");
            // Where both agree, the cost is the reference cost.
            for (a, b) in full.iter().zip(&fast) {
                let (a, b) = (a.unwrap(), b.unwrap());
                if (a.dx, a.dy) == (b.dx, b.dy) {
                    assert_eq!(a.cost, b.cost);
                }
            }
            // Regions whose true match lies inside the other view (at x − d, y − v) find it;
            // the right view repeats its last column, so stay clear of that too.
            let ok = (0..regions.count())
                .filter(|&s| {
                    regions
                        .runs(s)
                        .iter()
                        .all(|r| r.x0 as usize >= d && (r.x1 as usize) + d < w)
                })
                .all(|s| {
                    let m = fast[s].unwrap();
                    let ok = (m.dx, m.dy) == (-(d as i32), -v);
                    if !ok {
                        println!(
                            "region {s} {:?}: fast {m:?}, full {:?}",
                            regions.runs(s)[0],
                            full[s]
                        );
                    }
                    ok
                });
            assert!(ok, "shift ({d}, {v})");
        }
    }
}

#[test]
fn selection_tiny_images_and_errors_follow_the_reference() {
    let img = texture(9, 5, 2);
    let regions = Regions::grid(9, 5, 3).unwrap();
    let search = Search {
        dx: (0, 3),
        dy: (0, 0),
    };
    let sel: Vec<bool> = (0..regions.count()).map(|s| s % 2 == 0).collect();
    let fast =
        match_regions_coarse_to_fine(&regions, &img, &img, &search, Cost::Ncc, Some(&sel)).unwrap();
    let full = match_regions(&regions, &img, &img, &search, Cost::Ncc, Some(&sel)).unwrap();
    assert_eq!(fast, full);
    // An odd-only range has no even coarse offsets: the full search decides.
    let odd = Search {
        dx: (1, 1),
        dy: (0, 0),
    };
    assert_eq!(
        match_regions_coarse_to_fine(&regions, &img, &img, &odd, Cost::Sad, None).unwrap(),
        match_regions(&regions, &img, &img, &odd, Cost::Sad, None).unwrap()
    );
    let one = Image::from_vec(1, 1, 3, vec![1u8, 2, 3]).unwrap();
    let r1 = Regions::grid(1, 1, 1).unwrap();
    assert!(match_regions_coarse_to_fine(&r1, &one, &one, &search, Cost::Sad, None).is_ok());
    let small = texture(8, 5, 3);
    assert!(
        match_regions_coarse_to_fine(&regions, &img, &small, &search, Cost::Sad, None).is_err()
    );
    assert!(match_regions_coarse_to_fine(
        &regions,
        &img,
        &img,
        &search,
        Cost::Sad,
        Some(&sel[..2])
    )
    .is_err());
}
