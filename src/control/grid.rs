//! A uniform spatial grid over points in the plane, rebuilt every control
//! tick (counting sort into cells), for "who is within r of p" queries on
//! drones and obstacles, so a tick for N drones costs O(N) instead of O(N²).
//! Owns only index bookkeeping: it never moves a point and knows nothing of
//! what the points are. Allocation-free once its buffers have grown.

use nalgebra::Vector2;

/// Never more cells than this many per point (plus a floor), so a cell size
/// far below the points' spread cannot blow up memory.
const CELLS_PER_POINT: usize = 4;
const MIN_CELLS: usize = 64;

/// Points bucketed into square cells; query with [`Grid::for_each_within`].
#[derive(Debug, Clone, Default)]
pub struct Grid {
    origin: Vector2<f64>,
    cell_m: f64,
    nx: usize,
    ny: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `items` for cell c.
    cell_start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
}

impl Grid {
    pub fn new() -> Self {
        Self::default()
    }

    /// Bucket `points` (indices into that slice) into cells of at least
    /// `cell_m` metres; non-finite points are left out. `cell_m` should be
    /// the largest query radius that will be used (smaller radii work too).
    pub fn rebuild(&mut self, points: &[Vector2<f64>], cell_m: f64) {
        self.items.clear();
        self.cell_of.clear();
        let mut lo = Vector2::repeat(f64::INFINITY);
        let mut hi = Vector2::repeat(f64::NEG_INFINITY);
        for p in points.iter().filter(|p| is_finite(p)) {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if !lo.x.is_finite() {
            self.nx = 0;
            self.ny = 0;
            self.cell_start.clear();
            self.cell_start.push(0);
            return;
        }
        let span = hi - lo;
        let max_cells = MIN_CELLS.max(CELLS_PER_POINT * points.len());
        let mut cell = if cell_m.is_finite() && cell_m > 0.0 {
            cell_m
        } else {
            span.max().max(1.0)
        };
        // Grow the cells until the grid is small enough.
        loop {
            let nx = (span.x / cell).floor() as usize + 1;
            let ny = (span.y / cell).floor() as usize + 1;
            if nx.saturating_mul(ny) <= max_cells {
                self.nx = nx;
                self.ny = ny;
                break;
            }
            cell *= 2.0;
        }
        self.origin = lo;
        self.cell_m = cell;
        let cells = self.nx * self.ny;
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        for p in points {
            let c = if is_finite(p) {
                let (ix, iy) = self.cell_xy(p);
                (iy * self.nx + ix) as u32
            } else {
                u32::MAX
            };
            self.cell_of.push(c);
            if c != u32::MAX {
                self.cell_start[c as usize + 1] += 1;
            }
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        let total = self.cell_start[cells] as usize;
        self.items.resize(total, 0);
        // Fill using cell_start[c] as a cursor, then shift back.
        for (i, &c) in self.cell_of.iter().enumerate() {
            if c == u32::MAX {
                continue;
            }
            let slot = &mut self.cell_start[c as usize];
            self.items[*slot as usize] = i as u32;
            *slot += 1;
        }
        for c in (1..=cells).rev() {
            self.cell_start[c] = self.cell_start[c - 1];
        }
        self.cell_start[0] = 0;
    }

    /// Call `f(index, distance)` for every point of the last rebuild within
    /// `radius_m` of `q` (`points` must be the slice given to `rebuild`).
    pub fn for_each_within(
        &self,
        points: &[Vector2<f64>],
        q: Vector2<f64>,
        radius_m: f64,
        mut f: impl FnMut(usize, f64),
    ) {
        if self.nx == 0 || !is_finite(&q) || !radius_m.is_finite() || radius_m < 0.0 {
            return;
        }
        let (x0, y0) = self.cell_xy(&(q - Vector2::repeat(radius_m)));
        let (x1, y1) = self.cell_xy(&(q + Vector2::repeat(radius_m)));
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                let c = iy * self.nx + ix;
                let (a, b) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
                for &i in &self.items[a..b] {
                    let Some(p) = points.get(i as usize) else {
                        continue;
                    };
                    let d = (p - q).norm();
                    if d <= radius_m {
                        f(i as usize, d);
                    }
                }
            }
        }
    }

    /// The cell holding `p`, clamped to the grid (monotone, so a clamped
    /// query range still covers every point within the radius).
    fn cell_xy(&self, p: &Vector2<f64>) -> (usize, usize) {
        let rel = (p - self.origin) / self.cell_m;
        let ix = rel.x.floor().clamp(0.0, (self.nx - 1) as f64) as usize;
        let iy = rel.y.floor().clamp(0.0, (self.ny - 1) as f64) as usize;
        (ix, iy)
    }
}

fn is_finite(p: &Vector2<f64>) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn grid_query_equals_brute_force(
            pts in prop::collection::vec((-5.0f64..5.0, -5.0f64..5.0), 0..200),
            q in (-6.0f64..6.0, -6.0f64..6.0),
            r in 0.0f64..2.0,
            cell in 0.01f64..3.0,
        ) {
            let pts: Vec<Vector2<f64>> = pts.into_iter().map(|(x, y)| Vector2::new(x, y)).collect();
            let q = Vector2::new(q.0, q.1);
            let mut g = Grid::new();
            g.rebuild(&pts, cell);
            let mut got = Vec::new();
            g.for_each_within(&pts, q, r, |i, _| got.push(i));
            got.sort_unstable();
            let want: Vec<usize> = (0..pts.len()).filter(|&i| (pts[i] - q).norm() <= r).collect();
            prop_assert_eq!(got, want);
        }
    }

    #[test]
    fn skips_non_finite_points_and_handles_empty() {
        let mut g = Grid::new();
        g.rebuild(&[], 0.5);
        g.for_each_within(&[], Vector2::zeros(), 1.0, |_, _| panic!("empty grid"));
        let pts = [Vector2::new(f64::NAN, 0.0), Vector2::new(0.1, 0.0)];
        g.rebuild(&pts, 0.5);
        let mut got = Vec::new();
        g.for_each_within(&pts, Vector2::zeros(), 1.0, |i, _| got.push(i));
        assert_eq!(got, vec![1]);
    }

    #[test]
    fn tiny_cells_are_capped() {
        let pts: Vec<Vector2<f64>> = (0..10).map(|i| Vector2::new(i as f64, 0.0)).collect();
        let mut g = Grid::new();
        g.rebuild(&pts, 1e-9);
        assert!(g.nx * g.ny <= MIN_CELLS.max(CELLS_PER_POINT * pts.len()));
        let mut n = 0;
        g.for_each_within(&pts, Vector2::new(4.5, 0.0), 1.0, |_, _| n += 1);
        assert_eq!(n, 2);
    }
}
