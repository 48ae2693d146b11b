//! Where the object lies relative to the hand: the cells of the
//! position-aware grasp POMDP (see `docs/grasp-domain.md`, "The position
//! model").
//!
//! The hand frame has its origin on the hand's centreline, on the line
//! through the resting fingertips; `x` points right and `y` up, as in the
//! palm frame. The object is fixed and the hand moves, so a free motion of
//! the base by `d` moves the object by `-d` in this frame. The cells are
//! squares whose side is the motion step: a free motion shifts the object
//! by exactly one cell wherever it lies in its cell, which keeps the
//! estimated transitions of free motion deterministic (Markov by
//! construction). Positions outside the grid fall into its edge cells.
//!
//! Cells can be split further by the object's size (`size_bounds`): a
//! larger object touches the fingers sooner and fits between them less
//! easily, so its size is part of what the robot learns by touch.

use nalgebra::{Point2, Vector2};

use crate::config::GripperConfig;
use crate::error::Result;
use crate::scene::HandPose;

pub use crate::config::sections::PositionGridParams;

/// The checked grid: `nx * ny` square cells per size class, the side being
/// the motion step, over the ranges of [`PositionGridParams`]. Cell indices
/// run `x` fastest, then `y`, then the size class
/// (`index = (size * ny + iy) * nx + ix`).
///
/// # Examples
///
/// ```
/// use pomdp_gripper::position_grid::{PositionGrid, PositionGridParams};
///
/// // The default grid: x in [-60, 60] mm, y in [-50, 55] mm, 5-mm cells.
/// let grid = PositionGrid::new(&PositionGridParams::default(), 0.005)?;
/// assert_eq!((grid.shape(), grid.len()), ((24, 21), 504));
/// // 1 mm right of the centreline and 1 mm above the tip line: column 12,
/// // row 10, the cell whose centre is (2.5, 2.5) mm.
/// let cell = grid.locate((0.001, 0.001), 0.02);
/// assert_eq!(cell, 10 * 24 + 12);
/// assert_eq!(grid.name(cell), "x+2_5y+2_5");
/// // Moving the hand down 5 mm raises the object one row in the hand frame.
/// assert_eq!(grid.shifted(cell, (0.0, -0.005)), cell + 24);
/// // Far outside, a position clamps onto the corner cell.
/// assert_eq!(grid.locate((-1.0, -1.0), 0.02), 0);
/// # Ok::<(), pomdp_gripper::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PositionGrid {
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    size_bounds: Vec<f64>,
}

pub use crate::config::sections::MAX_CELLS;

/// The hand frame of a configuration: where its origin (on the centreline,
/// on the line through the resting fingertips) lies relative to the right
/// J1. Its axes are the palm frame's, so converting is a translation.
///
/// # Examples
///
/// ```
/// use nalgebra::Point2;
/// use pomdp_gripper::{GripperConfig, position_grid::HandFrame};
///
/// let config = GripperConfig::default_config()?;
/// let frame = HandFrame::of(&config);
/// // The centreline lies half the palm width (95 mm) left of the right J1.
/// let (x, _) = frame.relative(Point2::origin(), (-0.095, -0.2));
/// assert!(x.abs() < 1e-12);
/// // Moving the base 5 mm right moves the object 5 mm left in the frame.
/// let (x, _) = frame.relative(Point2::new(0.005, 0.0), (-0.095, -0.2));
/// assert!((x + 0.005).abs() < 1e-12);
/// # Ok::<(), pomdp_gripper::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandFrame {
    offset: Vector2<f64>,
}

impl HandFrame {
    /// The frame of a configuration: its origin lies `palm_width / 2` left
    /// of the right J1, at the height of the fingertips at rest
    /// (`(phi1, phi2)`).
    pub fn of(config: &GripperConfig) -> Self {
        let rest = HandPose::new(
            config,
            Point2::origin(),
            (config.phi1, config.phi2),
            (config.phi1, config.phi2),
        );
        Self {
            offset: Vector2::new(-config.params.palm_width / 2.0, rest.right.tip.y),
        }
    }

    /// The object's centre in the hand frame, in metres, for the right J1
    /// at `base`; `centre` is in the palm frame at the start (the scene's
    /// frame).
    pub fn relative(&self, base: Point2<f64>, centre: (f64, f64)) -> (f64, f64) {
        let r = Point2::new(centre.0, centre.1) - base - self.offset;
        (r.x, r.y)
    }

    /// The point of the palm frame at `relative` (hand frame, metres) for
    /// the right J1 at `base`: the inverse of [`HandFrame::relative`].
    pub fn absolute(&self, base: Point2<f64>, relative: (f64, f64)) -> (f64, f64) {
        let p = base + self.offset + Vector2::new(relative.0, relative.1);
        (p.x, p.y)
    }
}

/// One cell: column, row and size class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Cell {
    /// Column, from the lowest `x` (left), in `0..nx`.
    pub ix: usize,
    /// Row, from the lowest `y` (below), in `0..ny`.
    pub iy: usize,
    /// Size class, from the smallest objects, in `0..size_classes()`.
    pub size: usize,
}

impl PositionGrid {
    /// The grid of `params`, with cells of side `cell` (the motion step, in
    /// metres). Errors name the field at fault: a range that is empty or
    /// not a whole number of cells, size bounds that are not positive and
    /// ascending, or more than [`MAX_CELLS`] cells.
    pub fn new(params: &PositionGridParams, cell: f64) -> Result<Self> {
        let (nx, ny) = params.cells(cell)?;
        Ok(Self {
            x0: params.x.0,
            y0: params.y.0,
            cell,
            nx,
            ny,
            size_bounds: params.size_bounds.clone(),
        })
    }

    /// Cells in all, over every size class.
    pub fn len(&self) -> usize {
        self.nx * self.ny * self.size_classes()
    }

    /// Whether the grid has no cell (never, for a checked grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Columns and rows `(nx, ny)` of one size class.
    pub fn shape(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// Side of a cell, in metres (the motion step).
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    /// Number of size classes: one more than the size bounds.
    pub fn size_classes(&self) -> usize {
        self.size_bounds.len() + 1
    }

    /// The size class of an object of diameter `d` (metres): the number of
    /// size bounds at or below `d`.
    pub fn size_class(&self, d: f64) -> usize {
        self.size_bounds.iter().take_while(|&&b| d >= b).count()
    }

    /// The diameter range of a size class within `sizes` (the scene
    /// distribution's range), in metres: the class's bounds clipped to it.
    pub fn size_range(&self, class: usize, sizes: (f64, f64)) -> (f64, f64) {
        let lo = if class == 0 {
            sizes.0
        } else {
            self.size_bounds[class - 1].max(sizes.0)
        };
        let hi = self.size_bounds.get(class).map_or(sizes.1, |&b| b.min(sizes.1));
        (lo, hi)
    }

    /// The cell index of an object centred at `relative` (hand frame,
    /// metres; clamped onto the grid's edge) with diameter `d`.
    pub fn locate(&self, relative: (f64, f64), d: f64) -> usize {
        let bin = |v: f64, lo: f64, n: usize| ((((v - lo) / self.cell).floor()).max(0.0) as usize).min(n - 1);
        self.index(Cell {
            ix: bin(relative.0, self.x0, self.nx),
            iy: bin(relative.1, self.y0, self.ny),
            size: self.size_class(d),
        })
    }

    /// The index of a cell, `(size * ny + iy) * nx + ix`.
    pub fn index(&self, c: Cell) -> usize {
        (c.size * self.ny + c.iy) * self.nx + c.ix
    }

    /// The cell of an index: the inverse of [`PositionGrid::index`].
    pub fn cell(&self, index: usize) -> Cell {
        Cell {
            ix: index % self.nx,
            iy: (index / self.nx) % self.ny,
            size: index / (self.nx * self.ny),
        }
    }

    /// The lower-left corner of a cell, relative to the hand, in metres.
    pub fn corner(&self, index: usize) -> (f64, f64) {
        let c = self.cell(index);
        (self.x0 + c.ix as f64 * self.cell, self.y0 + c.iy as f64 * self.cell)
    }

    /// The centre of a cell, relative to the hand, in metres.
    pub fn centre(&self, index: usize) -> (f64, f64) {
        let (x, y) = self.corner(index);
        (x + 0.5 * self.cell, y + 0.5 * self.cell)
    }

    /// The cell a free motion of the base by `motion = (dx, dy)` (metres)
    /// leads to: the object moves by the opposite in the hand frame, and
    /// keeps its size class. Clamped onto the grid's edge.
    pub fn shifted(&self, index: usize, motion: (f64, f64)) -> usize {
        let (x, y) = self.centre(index);
        let c = self.cell(index);
        let size_mid = if c.size == 0 { 0.0 } else { self.size_bounds[c.size - 1] };
        self.locate((x - motion.0, y - motion.1), size_mid)
    }

    /// A name without spaces: `x+10y-35` in millimetres (the centre of the
    /// cell), with `s1`, `s2`, ... for the size classes above the first.
    pub fn name(&self, index: usize) -> String {
        let (x, y) = self.centre(index);
        let c = self.cell(index);
        let size = if self.size_bounds.is_empty() {
            String::new()
        } else {
            format!("s{}", c.size)
        };
        format!("x{:+.1}y{:+.1}{size}", x * 1e3, y * 1e3)
            .replace(".0", "")
            .replace('.', "_")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> PositionGrid {
        let p = PositionGridParams {
            x: (-0.010, 0.010),
            y: (-0.005, 0.010),
            size_bounds: vec![0.02],
        };
        PositionGrid::new(&p, 0.005).unwrap()
    }

    #[test]
    fn cells_round_trip_and_clamp_at_the_edges() {
        let g = grid();
        assert_eq!(g.shape(), (4, 3));
        assert_eq!(g.len(), 24);
        for i in 0..g.len() {
            assert_eq!(g.index(g.cell(i)), i);
            let (x, y) = g.centre(i);
            let d = if g.cell(i).size == 0 { 0.015 } else { 0.025 };
            assert_eq!(g.locate((x, y), d), i);
        }
        // Far outside: the corner cells.
        assert_eq!(g.locate((-1.0, -1.0), 0.01), 0);
        assert_eq!(g.locate((1.0, 1.0), 0.03), g.len() - 1);
        assert_eq!(g.name(0), "x-7_5y-2_5s0");
    }

    #[test]
    fn a_free_motion_shifts_the_object_by_one_cell_against_it() {
        let g = grid();
        let i = g.locate((0.001, 0.001), 0.01);
        // The hand moves right: the object moves left in the hand frame.
        let j = g.shifted(i, (0.005, 0.0));
        assert_eq!(g.cell(j).ix + 1, g.cell(i).ix);
        // The hand moves down: the object rises.
        let k = g.shifted(i, (0.0, -0.005));
        assert_eq!(g.cell(k).iy, g.cell(i).iy + 1);
        assert_eq!(g.cell(k).size, g.cell(i).size);
    }

    #[test]
    fn bad_grids_are_errors() {
        let bad = |p: PositionGridParams| PositionGrid::new(&p, 0.005).is_err();
        assert!(bad(PositionGridParams {
            x: (0.0, 0.012),
            ..PositionGridParams::default()
        }));
        assert!(bad(PositionGridParams {
            y: (0.01, -0.01),
            ..PositionGridParams::default()
        }));
        assert!(bad(PositionGridParams {
            size_bounds: vec![0.02, 0.01],
            ..PositionGridParams::default()
        }));
        assert!(PositionGrid::new(&PositionGridParams::default(), 0.0).is_err());
        assert!(PositionGrid::new(&PositionGridParams::default(), 0.005).is_ok());
    }
}
