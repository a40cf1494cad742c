//! Transition artefacts: what a merge does where an exposure drops out.
//!
//! Where a frame clips, its weight must go to zero; if it does so abruptly, neighbouring pixels
//! take their radiance from different frames — each with its own response error, in-camera
//! processing and JPEG noise — and the map shows speckle and coloured bands along every clip
//! contour. [`transition_chroma_noise`] measures that: the chroma noise of a radiance map in a band
//! around each frame's clip contour.

use hdrkit_core::{ExposureStack, Radiance};

/// The band around the clip contours of `stack`: pixels not clipped in some frame (other than the
/// shortest) but within `radius` pixels of one that is (any channel at the top code).
pub fn clip_band(stack: &ExposureStack, radius: usize) -> Vec<bool> {
    let (w, h, ch) = (stack.width(), stack.height(), stack.channels());
    let top = (stack.levels() - 1) as u16;
    let mut order: Vec<usize> = (0..stack.len()).collect();
    order.sort_by(|&a, &b| stack.frames()[a].time.total_cmp(&stack.frames()[b].time));
    let mut band = vec![false; w * h];
    for &j in &order[1..] {
        let img = &stack.frames()[j].image;
        let clipped: Vec<bool> = (0..w * h)
            .map(|p| (0..ch).any(|c| img.code(p, c) >= top))
            .collect();
        let r = radius as isize;
        for y in 0..h {
            for x in 0..w {
                if clipped[y * w + x] {
                    continue;
                }
                let near = (-r..=r).any(|dy| {
                    (-r..=r).any(|dx| {
                        let (xx, yy) = (x as isize + dx, y as isize + dy);
                        xx >= 0
                            && yy >= 0
                            && (xx as usize) < w
                            && (yy as usize) < h
                            && clipped[yy as usize * w + xx as usize]
                    })
                });
                band[y * w + x] |= near;
            }
        }
    }
    band
}

/// Mean chroma noise of `radiance` (3 channels) over `band`: per pixel the distance of its
/// chromaticity `(r, g)/(r + g + b)` from the median chromaticity of its 3×3 neighbourhood.
/// Speckle and one-pixel colour flips raise it; smooth colour gradients do not. `None` when the
/// band is empty or the map has no colour.
pub fn chroma_noise(radiance: &Radiance, band: &[bool]) -> Option<f64> {
    if radiance.channels() != 3 {
        return None;
    }
    let (w, h) = (radiance.width(), radiance.height());
    let chroma = |x: usize, y: usize| -> Option<[f64; 2]> {
        let p = radiance.pixel(x, y);
        let s = p[0] as f64 + p[1] as f64 + p[2] as f64;
        (s.is_finite() && s > 0.0).then(|| [p[0] as f64 / s, p[1] as f64 / s])
    };
    let (mut sum, mut n) = (0.0, 0usize);
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            if !band[y * w + x] {
                continue;
            }
            let Some(c) = chroma(x, y) else { continue };
            let mut rs = Vec::with_capacity(9);
            let mut gs = Vec::with_capacity(9);
            for yy in y - 1..=y + 1 {
                for xx in x - 1..=x + 1 {
                    if let Some(k) = chroma(xx, yy) {
                        rs.push(k[0]);
                        gs.push(k[1]);
                    }
                }
            }
            rs.sort_by(f64::total_cmp);
            gs.sort_by(f64::total_cmp);
            let (mr, mg) = (rs[rs.len() / 2], gs[gs.len() / 2]);
            sum += ((c[0] - mr).powi(2) + (c[1] - mg).powi(2)).sqrt();
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// [`chroma_noise`] of `radiance` in the 2-pixel band around `stack`'s clip contours.
pub fn transition_chroma_noise(stack: &ExposureStack, radiance: &Radiance) -> Option<f64> {
    chroma_noise(radiance, &clip_band(stack, 2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speckle_raises_the_chroma_noise_and_flat_colour_does_not() {
        let flat = Radiance::from_vec(8, 8, 3, [0.5f32, 0.3, 0.2].repeat(64)).unwrap();
        let band = vec![true; 64];
        assert!(chroma_noise(&flat, &band).unwrap() < 1e-12);
        let mut speckled = flat.clone();
        for p in [9usize, 20, 35, 50] {
            speckled.data_mut()[3 * p..3 * p + 3].copy_from_slice(&[0.2, 0.3, 0.5]);
        }
        assert!(chroma_noise(&speckled, &band).unwrap() > 0.01);
    }
}
