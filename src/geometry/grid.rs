//! The crate's one spatial index: a uniform grid over points in `D`
//! dimensions, rebuilt from scratch whenever the points move (a counting
//! sort into cells, O(N)), for "who is within r of p"
//! ([`Grid::for_each_within`]) and "which pairs are within r"
//! ([`Grid::for_each_pair_within`]), so a pass over N points costs O(N) at
//! bounded density instead of O(N²). Its users: the controller's neighbour
//! and obstacle queries and the setpoint guard (the plane, `Grid<2>`), the
//! simulator's drone–drone contacts at every physics step and the report's
//! closest pair per recorded tick (space, `Grid<3>`).
//!
//! Why this design (it was the best of the three indexes the crate had: the
//! controller's grid, the simulator's hashed grid and the report's strip
//! sort-and-sweep): cells are dense over the points' bounding box, so there
//! is no hashing and no false neighbours from hash collisions; the cells of
//! a row along axis 0 are contiguous, so a query reads each row of its box
//! as one slice; memory is capped at a few cells per point (the cells grow
//! when the points are spread far apart), so no cell size can blow it up;
//! non-finite points are left out. It works in 3-D as well as in the plane,
//! so drones stacked vertically do not share a cell.
//!
//! Owns only index bookkeeping: it never moves a point and knows nothing of
//! what the points are. Allocation-free once its buffers have grown.

use nalgebra::SVector;

/// Never more cells than this many per point (plus a floor), so a cell size
/// far below the points' spread cannot blow up memory.
const CELLS_PER_POINT: usize = 4;
const MIN_CELLS: usize = 64;

/// Points bucketed into cubic cells (squares for `D = 2`, the default);
/// query with [`Grid::for_each_within`] or [`Grid::for_each_pair_within`].
#[derive(Debug, Clone)]
pub struct Grid<const D: usize = 2> {
    origin: SVector<f64, D>,
    cell_m: f64,
    /// Cells along each axis; `cells` is their product (0: empty grid).
    dims: [usize; D],
    /// Cell (i₀, i₁, …) is number Σ iₐ·stride[a]; stride[0] = 1, so the
    /// cells of a row along axis 0 are consecutive.
    stride: [usize; D],
    cells: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `items` for cell c.
    cell_start: Vec<u32>,
    items: Vec<u32>,
    /// The cell of each point, `u32::MAX` for a non-finite one.
    cell_of: Vec<u32>,
}

impl<const D: usize> Default for Grid<D> {
    fn default() -> Self {
        Grid {
            origin: SVector::zeros(),
            cell_m: 1.0,
            dims: [0; D],
            stride: [0; D],
            cells: 0,
            cell_start: Vec::new(),
            items: Vec::new(),
            cell_of: Vec::new(),
        }
    }
}

impl<const D: usize> Grid<D> {
    pub fn new() -> Self {
        Self::default()
    }

    /// Bucket `points` (indices into that slice) into cells of at least
    /// `cell_m` metres; non-finite points are left out. `cell_m` should be
    /// the largest query radius that will be used (smaller radii work too).
    pub fn rebuild(&mut self, points: &[SVector<f64, D>], cell_m: f64) {
        self.items.clear();
        self.cell_of.clear();
        let mut lo = SVector::<f64, D>::repeat(f64::INFINITY);
        let mut hi = SVector::<f64, D>::repeat(f64::NEG_INFINITY);
        for p in points.iter().filter(|p| is_finite(p)) {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if D == 0 || !lo[0].is_finite() {
            self.cells = 0;
            self.cell_start.clear();
            self.cell_start.push(0);
            return;
        }
        let span = hi - lo;
        let max_cells = MIN_CELLS.max(CELLS_PER_POINT.saturating_mul(points.len()));
        let mut cell = if cell_m.is_finite() && cell_m > 0.0 {
            cell_m
        } else {
            span.max().max(1.0)
        };
        // Grow the cells until the grid is small enough. This ends: once
        // `cell` overflows to infinity every axis has one cell (NaN as usize
        // is 0).
        loop {
            let mut cells = 1_usize;
            for a in 0..D {
                // span ≥ 0, so `as` (truncating, saturating) is the floor.
                self.dims[a] = ((span[a] / cell) as usize).saturating_add(1);
                cells = cells.saturating_mul(self.dims[a]);
            }
            if cells <= max_cells {
                self.cells = cells;
                break;
            }
            cell *= 2.0;
        }
        let mut stride = 1;
        for a in 0..D {
            self.stride[a] = stride;
            stride *= self.dims[a];
        }
        self.origin = lo;
        self.cell_m = cell;
        let cells = self.cells;
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        for p in points {
            let c = if is_finite(p) {
                self.cell_index(&self.cell_coords(p)) as u32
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
        points: &[SVector<f64, D>],
        q: SVector<f64, D>,
        radius_m: f64,
        mut f: impl FnMut(usize, f64),
    ) {
        if self.cells == 0 || !is_finite(&q) || !radius_m.is_finite() || radius_m < 0.0 {
            return;
        }
        let r2 = prefilter_m2(radius_m);
        self.for_each_row_near(&q, radius_m, |row| {
            for &i in row {
                if let Some(d) = points
                    .get(i as usize)
                    .and_then(|p| within(p, &q, r2, radius_m))
                {
                    f(i as usize, d);
                }
            }
        });
    }

    /// Call `f(a, b, distance)` once for every pair a < b of points of the
    /// last rebuild at most `radius_m` apart (`points` must be the slice
    /// given to `rebuild`), in increasing order of `a`.
    pub fn for_each_pair_within(
        &self,
        points: &[SVector<f64, D>],
        radius_m: f64,
        mut f: impl FnMut(usize, usize, f64),
    ) {
        if self.cells == 0 || !radius_m.is_finite() || radius_m < 0.0 {
            return;
        }
        let r2 = prefilter_m2(radius_m);
        for (a, (pa, &cell)) in points.iter().zip(&self.cell_of).enumerate() {
            if cell == u32::MAX {
                continue;
            }
            self.for_each_row_near(pa, radius_m, |row| {
                for &j in row {
                    let j = j as usize;
                    if j <= a {
                        continue;
                    }
                    if let Some(d) = points.get(j).and_then(|pb| within(pb, pa, r2, radius_m)) {
                        f(a, j, d);
                    }
                }
            });
        }
    }

    /// Call `f` with the items of each row (along axis 0) of the box of
    /// cells that covers the cube of half-side `radius_m` around `q`.
    fn for_each_row_near(&self, q: &SVector<f64, D>, radius_m: f64, mut f: impl FnMut(&[u32])) {
        let lo = self.cell_coords(&q.add_scalar(-radius_m));
        let hi = self.cell_coords(&q.add_scalar(radius_m));
        let mut at = lo;
        loop {
            let base: usize = (1..D).map(|a| at[a] * self.stride[a]).sum();
            let (first, last) = (base + lo[0], base + hi[0]);
            let (s, e) = (
                self.cell_start[first] as usize,
                self.cell_start[last + 1] as usize,
            );
            f(&self.items[s..e]);
            // Next row: count through axes 1.. like an odometer.
            let mut a = 1;
            loop {
                if a >= D {
                    return;
                }
                if at[a] < hi[a] {
                    at[a] += 1;
                    break;
                }
                at[a] = lo[a];
                a += 1;
            }
        }
    }

    /// The cell holding `p`, clamped to the grid (monotone, so a clamped
    /// query range still covers every point within the radius).
    fn cell_coords(&self, p: &SVector<f64, D>) -> [usize; D] {
        let mut c = [0; D];
        for a in 0..D {
            let rel = (p[a] - self.origin[a]) / self.cell_m;
            // `as` truncates (the floor, for rel ≥ 0) and saturates: below
            // the grid or NaN → 0, beyond it → clamped to the last cell.
            c[a] = (rel as usize).min(self.dims[a] - 1);
        }
        c
    }

    fn cell_index(&self, c: &[usize; D]) -> usize {
        (0..D).map(|a| c[a] * self.stride[a]).sum()
    }
}

/// A squared radius a hair above `radius_m`²: points beyond it are skipped
/// without a square root, and the exact test `distance <= radius_m` decides
/// the rest, so rounding in the square cannot drop a point at the radius.
/// (`distance` is `norm_squared().sqrt()`, bit for bit `norm()`.)
/// The distance from `p` to `q` when at most `radius_m` (`r2`: its
/// [`prefilter_m2`], so the square root is taken only for candidates).
#[inline]
fn within<const D: usize>(
    p: &SVector<f64, D>,
    q: &SVector<f64, D>,
    r2: f64,
    radius_m: f64,
) -> Option<f64> {
    let d2 = (p - q).norm_squared();
    if d2 > r2 {
        return None;
    }
    let d = d2.sqrt();
    (d <= radius_m).then_some(d)
}

fn prefilter_m2(radius_m: f64) -> f64 {
    radius_m * radius_m * (1.0 + 1e-12)
}

fn is_finite<const D: usize>(p: &SVector<f64, D>) -> bool {
    p.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3};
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

        #[test]
        fn pairs_in_space_equal_brute_force(
            pts in prop::collection::vec((-3.0f64..3.0, -3.0f64..3.0, 0.0f64..2.0), 0..150),
            r in 0.0f64..1.0,
            cell in 0.01f64..2.0,
        ) {
            let pts: Vec<Vector3<f64>> = pts.into_iter().map(|(x, y, z)| Vector3::new(x, y, z)).collect();
            let mut g = Grid::<3>::new();
            g.rebuild(&pts, cell.max(r));
            let mut got = Vec::new();
            g.for_each_pair_within(&pts, r, |a, b, d| {
                assert_eq!(d.to_bits(), (pts[a] - pts[b]).norm().to_bits());
                got.push((a, b));
            });
            let mut want = Vec::new();
            for a in 0..pts.len() {
                for b in a + 1..pts.len() {
                    if (pts[a] - pts[b]).norm() <= r {
                        want.push((a, b));
                    }
                }
            }
            // Reported in increasing order of a, each pair once.
            prop_assert!(got.windows(2).all(|w| w[0].0 <= w[1].0));
            got.sort_unstable();
            prop_assert_eq!(got, want);
        }
    }

    #[test]
    fn skips_non_finite_points_and_handles_empty() {
        let mut g = Grid::new();
        g.rebuild(&[], 0.5);
        g.for_each_within(&[], Vector2::zeros(), 1.0, |_, _| panic!("empty grid"));
        g.for_each_pair_within(&[], 1.0, |_, _, _| panic!("empty grid"));
        let pts = [
            Vector2::new(f64::NAN, 0.0),
            Vector2::new(0.1, 0.0),
            Vector2::new(0.2, f64::INFINITY),
            Vector2::new(0.0, 0.0),
        ];
        g.rebuild(&pts, 0.5);
        let mut got = Vec::new();
        g.for_each_within(&pts, Vector2::zeros(), 1.0, |i, _| got.push(i));
        got.sort_unstable();
        assert_eq!(got, vec![1, 3]);
        let mut pairs = Vec::new();
        g.for_each_pair_within(&pts, 1.0, |a, b, _| pairs.push((a, b)));
        assert_eq!(pairs, vec![(1, 3)]);
    }

    #[test]
    fn tiny_cells_are_capped() {
        let pts: Vec<Vector2<f64>> = (0..10).map(|i| Vector2::new(i as f64, 0.0)).collect();
        let mut g = Grid::new();
        g.rebuild(&pts, 1e-9);
        assert!(g.cells <= MIN_CELLS.max(CELLS_PER_POINT * pts.len()));
        let mut n = 0;
        g.for_each_within(&pts, Vector2::new(4.5, 0.0), 1.0, |_, _| n += 1);
        assert_eq!(n, 2);
    }

    #[test]
    fn points_spread_beyond_f64_range_do_not_hang_or_panic() {
        // The span overflows to infinity: the cells grow until one holds all.
        let pts = [
            Vector3::new(-1e308, 0.0, 1.0),
            Vector3::new(1e308, 0.0, 1.0),
            Vector3::new(1e308, 0.05, 1.0),
        ];
        let mut g = Grid::<3>::new();
        g.rebuild(&pts, 0.1);
        let mut pairs = Vec::new();
        g.for_each_pair_within(&pts, 0.1, |a, b, _| pairs.push((a, b)));
        assert_eq!(pairs, vec![(1, 2)]);
    }
}
