//! A partition of the image into regions (the seed's "blocks" S_s, or the segments of an
//! over-segmentation, §3.4.4), stored as horizontal runs so per-region work reads contiguous
//! memory.

use crate::error::{Result, StereoError};

/// A horizontal run of pixels `x0..x1` on row `y`, all in one region.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Run {
    /// Row.
    pub y: u32,
    /// First column.
    pub x0: u32,
    /// One past the last column.
    pub x1: u32,
}

impl Run {
    /// Number of pixels.
    pub fn len(&self) -> usize {
        (self.x1 - self.x0) as usize
    }
    /// True for an empty run (never stored).
    pub fn is_empty(&self) -> bool {
        self.x1 == self.x0
    }
}

/// Regions labelled `0..count`, each pixel in exactly one.
#[derive(Clone, Debug, PartialEq)]
pub struct Regions {
    width: usize,
    height: usize,
    labels: Vec<u32>,
    count: usize,
    /// Runs of region `s` are `runs[offsets[s]..offsets[s + 1]]`, in row order.
    runs: Vec<Run>,
    offsets: Vec<usize>,
    sizes: Vec<usize>,
}

impl Regions {
    /// Square blocks of `block` × `block` pixels (smaller at the right and bottom edges), the
    /// seed's partition into N_s disjoint blocks (§3.4.1).
    pub fn grid(width: usize, height: usize, block: usize) -> Result<Regions> {
        if block == 0 || width == 0 || height == 0 {
            return Err(StereoError::Parameter(format!(
                "a {width}x{height} grid of {block}-pixel blocks is empty"
            )));
        }
        let bx = width.div_ceil(block);
        let labels = (0..height)
            .flat_map(|y| (0..width).map(move |x| ((y / block) * bx + x / block) as u32))
            .collect();
        Regions::from_labels(width, height, labels)
    }

    /// Regions from one label per pixel (any values; relabelled `0..count` in order of first
    /// appearance).
    pub fn from_labels(width: usize, height: usize, mut labels: Vec<u32>) -> Result<Regions> {
        if labels.len() != width * height || labels.is_empty() {
            return Err(StereoError::Mismatch(format!(
                "{} labels for a {width}x{height} image",
                labels.len()
            )));
        }
        // Compact relabelling in order of first appearance.
        let max = *labels.iter().max().unwrap_or(&0) as usize;
        let mut map = vec![u32::MAX; max + 1];
        let mut count = 0u32;
        for l in labels.iter_mut() {
            let m = &mut map[*l as usize];
            if *m == u32::MAX {
                *m = count;
                count += 1;
            }
            *l = *m;
        }
        let count = count as usize;
        // Runs in raster order, then a counting sort by region (stable: rows stay ordered).
        let mut raster = Vec::new();
        for y in 0..height {
            let row = &labels[y * width..(y + 1) * width];
            let mut x0 = 0;
            for x in 1..=width {
                if x == width || row[x] != row[x0] {
                    raster.push((
                        row[x0],
                        Run {
                            y: y as u32,
                            x0: x0 as u32,
                            x1: x as u32,
                        },
                    ));
                    x0 = x;
                }
            }
        }
        let mut offsets = vec![0usize; count + 1];
        let mut sizes = vec![0usize; count];
        for (l, r) in &raster {
            offsets[*l as usize + 1] += 1;
            sizes[*l as usize] += r.len();
        }
        for s in 0..count {
            offsets[s + 1] += offsets[s];
        }
        let mut fill = offsets.clone();
        let mut runs = vec![Run { y: 0, x0: 0, x1: 0 }; raster.len()];
        for (l, r) in raster {
            runs[fill[l as usize]] = r;
            fill[l as usize] += 1;
        }
        Ok(Regions {
            width,
            height,
            labels,
            count,
            runs,
            offsets,
            sizes,
        })
    }

    /// Image width.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Image height.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Number of regions.
    pub fn count(&self) -> usize {
        self.count
    }
    /// The label of every pixel, row-major.
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }
    /// Region of pixel (x, y).
    pub fn label(&self, x: usize, y: usize) -> u32 {
        self.labels[y * self.width + x]
    }
    /// The runs of region `s`, in row order.
    pub fn runs(&self, s: usize) -> &[Run] {
        &self.runs[self.offsets[s]..self.offsets[s + 1]]
    }
    /// Pixels in region `s`.
    pub fn size(&self, s: usize) -> usize {
        self.sizes[s]
    }

    /// The 4-connected neighbours of every region, as sorted lists.
    pub fn adjacency(&self) -> Vec<Vec<u32>> {
        let (w, h) = (self.width, self.height);
        let mut pairs = Vec::new();
        for y in 0..h {
            let row = &self.labels[y * w..(y + 1) * w];
            for x in 0..w {
                let a = row[x];
                if x + 1 < w && row[x + 1] != a {
                    pairs.push((a, row[x + 1]));
                }
                if y + 1 < h {
                    let b = self.labels[(y + 1) * w + x];
                    if b != a {
                        pairs.push((a, b));
                    }
                }
            }
        }
        let mut adj = vec![Vec::new(); self.count];
        for (a, b) in pairs {
            adj[a as usize].push(b);
            adj[b as usize].push(a);
        }
        for n in &mut adj {
            n.sort_unstable();
            n.dedup();
        }
        adj
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_blocks_cover_the_image_once() {
        let r = Regions::grid(10, 7, 4).unwrap();
        assert_eq!(r.count(), 3 * 2);
        let total: usize = (0..r.count()).map(|s| r.size(s)).sum();
        assert_eq!(total, 70);
        assert_eq!(r.size(0), 16);
        assert_eq!(r.size(5), 2 * 3, "bottom-right block is cut by both edges");
        for s in 0..r.count() {
            for run in r.runs(s) {
                for x in run.x0..run.x1 {
                    assert_eq!(r.label(x as usize, run.y as usize), s as u32);
                }
            }
        }
        let adj = r.adjacency();
        assert_eq!(adj[0], vec![1, 3]);
        assert_eq!(adj[4], vec![1, 3, 5]);
        assert!(Regions::grid(10, 7, 0).is_err());
    }

    #[test]
    fn arbitrary_labels_are_compacted_into_runs() {
        // A ring region 9 around region 4, with a separate region 7 on the last row.
        let labels = vec![9, 9, 9, 9, 4, 9, 7, 7, 7];
        let r = Regions::from_labels(3, 3, labels).unwrap();
        assert_eq!(r.count(), 3);
        assert_eq!(r.labels(), &[0, 0, 0, 0, 1, 0, 2, 2, 2]);
        assert_eq!(r.runs(0).len(), 3, "one run on row 0, two on row 1");
        assert_eq!((r.size(0), r.size(1), r.size(2)), (5, 1, 3));
        assert_eq!(r.adjacency()[1], vec![0, 2]);
        assert!(Regions::from_labels(3, 2, vec![0; 5]).is_err());
    }
}
