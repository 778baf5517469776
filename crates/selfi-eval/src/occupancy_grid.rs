//! A boolean occupancy grid rasterised from a [`StaticMap`] for a disc robot.

use nalgebra::{Point2, Vector2};

use crate::StaticMap;

/// Index of a grid cell: `(column, row)`, column along x, row along y.
pub type Cell = (usize, usize);

/// Free/occupied cells over the map's bounds: a cell is free when a disc of
/// radius `clearance` centred at the cell centre is free
/// ([`StaticMap::is_free`]).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    origin: Point2<f32>,
    cell_size: f32,
    width: usize,
    height: usize,
    free: Vec<bool>,
}

impl OccupancyGrid {
    /// Rasterise `map` with square cells of side `cell_size` (m) for a robot
    /// of radius `clearance` (m). The grid covers `map.bounds()`, rounded up
    /// to whole cells. `cell_size` must be positive (checked by the caller's
    /// config validation).
    pub fn from_map(map: &(impl StaticMap + ?Sized), cell_size: f32, clearance: f32) -> Self {
        let (lo, hi) = map.bounds();
        let width = (((hi.x - lo.x) / cell_size).ceil() as usize).max(1);
        let height = (((hi.y - lo.y) / cell_size).ceil() as usize).max(1);
        let mut grid = Self {
            origin: lo,
            cell_size,
            width,
            height,
            free: vec![false; width * height],
        };
        for row in 0..height {
            for col in 0..width {
                let c = grid.centre((col, row));
                grid.free[row * width + col] = map.is_free(c, clearance);
            }
        }
        grid
    }

    /// Number of cells a map of these bounds would need (for size checks before allocating).
    pub fn cell_count(bounds: (Point2<f32>, Point2<f32>), cell_size: f32) -> f64 {
        let (lo, hi) = bounds;
        (f64::from(hi.x - lo.x) / f64::from(cell_size))
            .ceil()
            .max(1.0)
            * (f64::from(hi.y - lo.y) / f64::from(cell_size))
                .ceil()
                .max(1.0)
    }

    /// Grid size `(columns, rows)`.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Side of a cell (m).
    pub fn cell_size(&self) -> f32 {
        self.cell_size
    }

    /// Cell containing `p`, or `None` outside the grid.
    pub fn cell_of(&self, p: Point2<f32>) -> Option<Cell> {
        let q = (p - self.origin) / self.cell_size;
        if q.x < 0.0 || q.y < 0.0 {
            return None;
        }
        let (col, row) = (q.x.floor() as usize, q.y.floor() as usize);
        (col < self.width && row < self.height).then_some((col, row))
    }

    /// Centre of a cell (m).
    pub fn centre(&self, (col, row): Cell) -> Point2<f32> {
        self.origin + Vector2::new(col as f32 + 0.5, row as f32 + 0.5) * self.cell_size
    }

    /// Whether a cell is free; cells outside the grid are not.
    pub fn is_free_cell(&self, (col, row): Cell) -> bool {
        col < self.width && row < self.height && self.free[row * self.width + col]
    }

    /// Whether the cell containing `p` is free.
    pub fn is_free_point(&self, p: Point2<f32>) -> bool {
        self.cell_of(p).is_some_and(|c| self.is_free_cell(c))
    }

    /// Whether every point of the segment `a`–`b` lies in a free cell
    /// (sampled every quarter cell).
    pub fn segment_is_free(&self, a: Point2<f32>, b: Point2<f32>) -> bool {
        let len = (b - a).norm();
        let n = ((len / (0.25 * self.cell_size)).ceil() as usize).max(1);
        (0..=n).all(|i| self.is_free_point(a + (b - a) * (i as f32 / n as f32)))
    }

    /// The free 8-connected neighbours of a cell, without cutting corners
    /// (a diagonal move needs both side cells free), with their step length
    /// in cells (1 or sqrt 2).
    pub fn free_neighbours(&self, (col, row): Cell) -> impl Iterator<Item = (Cell, bool)> + '_ {
        const STEPS: [(i64, i64); 8] = [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ];
        STEPS.iter().filter_map(move |&(dx, dy)| {
            let to = self.offset((col, row), dx, dy)?;
            if !self.is_free_cell(to) {
                return None;
            }
            let diagonal = dx != 0 && dy != 0;
            if diagonal {
                let side_a = self.offset((col, row), dx, 0)?;
                let side_b = self.offset((col, row), 0, dy)?;
                if !(self.is_free_cell(side_a) && self.is_free_cell(side_b)) {
                    return None;
                }
            }
            Some((to, diagonal))
        })
    }

    fn offset(&self, (col, row): Cell, dx: i64, dy: i64) -> Option<Cell> {
        let c = usize::try_from(col as i64 + dx).ok()?;
        let r = usize::try_from(row as i64 + dy).ok()?;
        (c < self.width && r < self.height).then_some((c, r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ObjectKind, PrimitiveMap};

    #[test]
    fn cells_near_obstacles_are_blocked_by_clearance() {
        let map = PrimitiveMap::new(Point2::new(0.0, 0.0), Point2::new(2.0, 1.0)).with_circle(
            Point2::new(1.0, 0.5),
            0.1,
            ObjectKind::SmallObject,
        );
        let g = OccupancyGrid::from_map(&map, 0.1, 0.3);
        assert_eq!(g.size(), (20, 10));
        // Cell (9, 4) has centre (0.95, 0.45): inside the inflated disc.
        assert!(!g.is_free_cell((9, 4)));
        // Cell (2, 4) has centre (0.25, 0.45): 0.65 m from the surface.
        assert!(g.is_free_cell((2, 4)));
        assert_eq!(g.cell_of(Point2::new(0.25, 0.45)), Some((2, 4)));
        assert_eq!(g.cell_of(Point2::new(-0.01, 0.5)), None);
        assert!(!g.segment_is_free(Point2::new(0.2, 0.5), Point2::new(1.8, 0.5)));
        assert!(g.segment_is_free(Point2::new(0.2, 0.5), Point2::new(0.5, 0.5)));
    }

    #[test]
    fn diagonal_moves_do_not_cut_corners() {
        let map = PrimitiveMap::new(Point2::new(0.0, 0.0), Point2::new(0.3, 0.3)).with_box(
            Point2::new(0.25, 0.05),
            Vector2::new(0.04, 0.04),
            0.0,
            ObjectKind::Furniture,
        );
        let g = OccupancyGrid::from_map(&map, 0.1, 0.01);
        assert!(!g.is_free_cell((2, 0)));
        let n: Vec<_> = g.free_neighbours((1, 0)).map(|(c, _)| c).collect();
        // (2, 1) is diagonal past the blocked (2, 0): not allowed.
        assert!(n.contains(&(1, 1)) && n.contains(&(0, 0)) && !n.contains(&(2, 1)));
    }
}
