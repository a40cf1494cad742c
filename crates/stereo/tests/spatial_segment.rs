//! Over-segmentation (§3.4.4) against square blocks on a two-colour image with a slanted edge.

use hdrkit_core::Image;
use hdrkit_stereo::{oversegment, Regions, SegmentParams};

const A: [u8; 3] = [40, 70, 90];
const B: [u8; 3] = [190, 170, 150];

/// Colour A left of the line x = 40 + 0.45·y, B right of it, with a little deterministic noise.
fn slanted(w: usize, h: usize) -> (Image<u8>, Vec<bool>) {
    let mut data = Vec::with_capacity(w * h * 3);
    let mut side = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let a = (x as f64) < 40.0 + 0.45 * y as f64;
            side.push(a);
            let base = if a { A } else { B };
            for (c, &v) in base.iter().enumerate() {
                let n = ((x * 7 + y * 13 + c * 5) as u32).wrapping_mul(2654435761) >> 29;
                data.push(v + n as u8);
            }
        }
    }
    (Image::from_vec(w, h, 3, data).unwrap(), side)
}

/// Fraction of pixels whose segment's majority colour is their own.
fn purity(r: &Regions, side: &[bool]) -> f64 {
    let mut a = vec![0usize; r.count()];
    for (&l, &s) in r.labels().iter().zip(side) {
        a[l as usize] += s as usize;
    }
    let good: usize = (0..r.count()).map(|s| a[s].max(r.size(s) - a[s])).sum();
    good as f64 / side.len() as f64
}

fn connected(r: &Regions, s: usize) -> bool {
    let (w, h) = (r.width(), r.height());
    let start = r.runs(s)[0];
    let mut seen = vec![false; w * h];
    let mut stack = vec![(start.x0 as usize, start.y as usize)];
    seen[start.y as usize * w + start.x0 as usize] = true;
    let mut n = 0;
    while let Some((x, y)) = stack.pop() {
        n += 1;
        let mut go = |x: usize, y: usize| {
            if r.label(x, y) as usize == s && !seen[y * w + x] {
                seen[y * w + x] = true;
                stack.push((x, y));
            }
        };
        if x > 0 {
            go(x - 1, y);
        }
        if x + 1 < w {
            go(x + 1, y);
        }
        if y > 0 {
            go(x, y - 1);
        }
        if y + 1 < h {
            go(x, y + 1);
        }
    }
    n == r.size(s)
}

#[test]
fn segments_follow_a_slanted_edge_that_blocks_straddle() {
    let (w, h) = (150, 120);
    let (img, side) = slanted(w, h);
    let p = SegmentParams::default();
    let seg = oversegment(&img, &p).unwrap();
    let grid = Regions::grid(w, h, 15).unwrap();
    let (ps, pg) = (purity(&seg, &side), purity(&grid, &side));
    println!(
        "purity: segments {ps:.4} ({} regions), 15x15 grid {pg:.4}",
        seg.count()
    );
    assert!(ps >= 0.98, "segments straddle the edge: {ps}");
    assert!(pg < 0.98, "the grid should straddle the edge: {pg}");
    assert!(ps > pg);
    // Every pixel labelled, every region one connected piece of reasonable size.
    assert_eq!((0..seg.count()).map(|s| seg.size(s)).sum::<usize>(), w * h);
    for s in 0..seg.count() {
        assert!(connected(&seg, s), "region {s} is not connected");
        assert!(seg.size(s) >= p.min_region(), "region {s} is tiny");
    }
    // Deterministic.
    assert_eq!(oversegment(&img, &p).unwrap(), seg);
}

#[test]
fn textured_images_get_cell_sized_regions() {
    let (w, h) = (90, 60);
    let data = (0..w * h)
        .map(|i| ((i as u32).wrapping_mul(2654435761) >> 24) as u8)
        .collect();
    let img = Image::from_vec(w, h, 1, data).unwrap();
    let seg = oversegment(&img, &SegmentParams::default()).unwrap();
    let mean = (w * h) as f64 / seg.count() as f64;
    assert!(
        (50.0..=700.0).contains(&mean),
        "mean region size {mean} on noise"
    );
    let empty = Image::<u8>::from_vec(0, 0, 1, vec![]);
    if let Ok(e) = empty {
        assert!(oversegment(&e, &SegmentParams::default()).is_err());
    }
}
