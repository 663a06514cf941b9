//! Occupancy grids (the ROS map_server format that robot fleets keep) as free spaces.
//!
//! 1. **Classify** each pixel as ROS map_server does ([`GridReading`]): in the trinary and scale
//!    modes `p = (255 − v) / 255` (`v / 255` with `negate`); occupied when `p > occupied_thresh`,
//!    free when `p < free_thresh`, unknown otherwise (and where the pixel is transparent). Unknown is
//!    not free.
//! 2. **Separate** free cells that touch only at a corner: of two such diagonal cells the later
//!    (in row-major order) is taken as not free, until no corner is shared that way. Free space only
//!    shrinks, and every free region is then bounded by simple rings that do not touch.
//! 3. **Components**: free cells connected through sides. The one holding the start (planning) or
//!    the largest (decomposition) is used; the others are listed.
//! 4. **Trace** the component's outline exactly: cells are squares of side `resolution`, rows
//!    counted from the image's bottom, rotated by `yaw` about `origin` (the pose of the bottom-left
//!    corner); a ring's vertices are the corners where its direction turns. On a grid that is not
//!    turned, with cells of at least [`MIN_ROUNDED_RESOLUTION`](crate::tolerance::MIN_ROUNDED_RESOLUTION),
//!    the corners are rounded to [`MAP_PRECISION`](crate::tolerance::MAP_PRECISION) (1 µm), so
//!    that `9 × 0.05` is `0.45`, before anything below is done with them.
//! 5. **Remove** obstacles (holes) smaller than `min_area`, only when one is given, and list them.
//! 6. **Simplify** each ring: a vertex run is replaced by its chord only when every vertex of the
//!    run lies on the obstacle side of the chord and within `tolerance` of it, so a wall moves into
//!    free space by at most the tolerance and never out of it — the simplified free space lies in
//!    the traced one. If the simplified rings do not form a valid map (a chord across a narrow
//!    gap), the traced rings are used. Obstacles that simplification makes touch are merged
//!    ([`FreeSpace::merging`]) and listed.
//! 7. **Limits**: the rings used may have at most [`GridSettings::max_vertices`] vertices and
//!    [`GridSettings::max_holes`] holes (checked before they are validated, and of the free space
//!    made), or the grid is refused ([`GridError::TooLarge`]). A start (and goal) that the
//!    simplification left outside the free space (within the tolerance of a wall) is refused.
//!
//! Every step polls the [`Cancel`] it is given: per 256 rows, per 1024 vertices simplified, and
//! before each validation and union of the rings.

use super::convex::{signed_area, P2};
use super::map::{FreeSpace, Location, MapDefect};
use super::merge::MergeInto;
use crate::cancel::{Cancel, Cancelled};
use std::sync::Arc;

/// How pixel values are read (ROS map_server's `mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GridMode {
    /// Free, occupied or unknown by the thresholds.
    #[default]
    Trinary,
    /// As trinary for what is free (the scaled occupancies in between are not free either).
    Scale,
    /// The value is the occupancy in percent (0 free … 100 occupied); above 100 unknown; free when
    /// `v / 100 < free_thresh`, occupied when `v / 100 > occupied_thresh`.
    Raw,
}

/// How a grid's pixels are read. Invariants (checked by the caller): `0 ≤ free_thresh ≤
/// occupied_thresh ≤ 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridReading {
    pub negate: bool,
    pub occupied_thresh: f64,
    pub free_thresh: f64,
    pub mode: GridMode,
}

impl Default for GridReading {
    /// ROS map_server's defaults (those of Nav2's map.yaml files).
    fn default() -> Self {
        GridReading {
            negate: false,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
            mode: GridMode::Trinary,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Occupancy {
    Free,
    Occupied,
    Unknown,
}

impl GridReading {
    /// The occupancy of a pixel of grey value `v` (0–255), opaque unless `alpha == 0`.
    pub fn classify(&self, v: u8, alpha: u8) -> Occupancy {
        if alpha == 0 && self.mode != GridMode::Raw {
            return Occupancy::Unknown;
        }
        let p = match self.mode {
            GridMode::Raw => {
                if v > 100 {
                    return Occupancy::Unknown;
                }
                f64::from(v) / 100.0
            }
            _ if self.negate => f64::from(v) / 255.0,
            _ => f64::from(255 - v) / 255.0,
        };
        if p > self.occupied_thresh {
            Occupancy::Occupied
        } else if p < self.free_thresh {
            Occupancy::Free
        } else {
            Occupancy::Unknown
        }
    }
}

/// Where a grid lies: cells are squares of side `resolution` (m), the grid's bottom-left corner
/// at `origin`, its rows turned by `yaw` (rad) about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPose {
    pub resolution: f64,
    pub origin: P2,
    pub yaw: f64,
}

/// A classified grid. Invariants: `cells.len() == width · height ≥ 1`, row 0 the bottom row;
/// `resolution > 0`, `origin` and `yaw` finite.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    width: usize,
    height: usize,
    cells: Vec<Occupancy>,
    resolution: f64,
    origin: P2,
    yaw: f64,
}

/// Why a grid has no free space to plan in.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    #[error("the grid has no free cell")]
    NoFreeCell,
    /// The traced rings are not a valid map (not expected: the separated cells' outlines are simple
    /// and apart; a bug).
    #[error("the traced grid is not a valid map: {0:?}")]
    Invalid(Vec<MapDefect>),
    /// The start lies outside the grid, or in a cell that is not free.
    #[error("the start lies {0}")]
    NotFree(&'static str),
    /// The goal lies outside the grid, or in a cell that is not free.
    #[error("the goal lies {0}")]
    GoalNotFree(&'static str),
    /// The goal lies in a free region not connected to the start's.
    #[error("the goal lies in a free region of the grid that the start's does not reach")]
    Disconnected,
    /// The start lies in a free cell but outside the simplified free space (within the
    /// tolerance of a wall).
    #[error("the start lies within the simplification's tolerance of a wall")]
    StartSimplifiedAway,
    /// The goal lies in a free cell but outside the simplified free space.
    #[error("the goal lies within the simplification's tolerance of a wall")]
    GoalSimplifiedAway,
    /// The free space has more vertices or holes than allowed.
    #[error("the grid's free space has {count} {what}, more than the limit of {limit}")]
    TooLarge {
        /// `"vertices"` or `"holes"`.
        what: &'static str,
        count: usize,
        limit: usize,
    },
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
}

/// Which free component a grid is read as.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pick {
    /// The largest (decomposition).
    Largest,
    /// The one holding this world point (planning's start); the second point (the goal), when
    /// given, must lie in it too.
    Holding(P2, Option<P2>),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSettings {
    /// How far (m) simplification may move a wall into free space.
    pub tolerance: f64,
    /// Obstacles (holes) of less area (m²) are removed; 0 removes none.
    pub min_area: f64,
    pub pick: Pick,
    /// The most vertices (all rings) and holes the free space used may have.
    pub max_vertices: usize,
    pub max_holes: usize,
}

/// Obstacles (as traced) that simplification made touch each other or the outline, merged.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleMerge {
    pub into: MergeInto,
    /// Per obstacle merged, the mean of its corners (world).
    pub obstacles: Vec<P2>,
}

/// A free region of a grid that was not used, or an obstacle that was removed.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Cells.
    pub cells: usize,
    /// Area (m²).
    pub area: f64,
    /// The centre of one of its cells (world).
    pub at: P2,
}

/// A grid read as a free space, and what was done on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct GridSpace {
    pub space: FreeSpace,
    /// Vertices of the traced rings (exact) and of the rings used.
    pub traced_vertices: usize,
    pub vertices: usize,
    /// Whether the simplified rings were used (else the traced ones).
    pub simplified: bool,
    /// Vertices of the traced rings kept (the outline and the obstacles not removed), and of
    /// those rings as used: fewer when the simplification took vertices off, the same when it
    /// took none or the traced rings were used.
    pub kept_vertices: usize,
    pub used_vertices: usize,
    /// The free components not used, largest first.
    pub ignored: Vec<Region>,
    /// The obstacles removed as smaller than `min_area`.
    pub removed: Vec<Region>,
    /// Free cells taken as not free to separate regions touching only at a corner.
    pub separated: usize,
    /// Obstacles that simplification made touch, merged.
    pub merged: Vec<ObstacleMerge>,
}

const NONE: u32 = u32::MAX;

/// What a cell of a grid was read as, for saying where a point outside the free space lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    /// A free cell of the free region used.
    Used,
    /// A free cell of another free region (not connected to the one used).
    OtherRegion,
    /// A free cell taken as not free: it touched the free space only at a corner.
    Corner,
    Occupied,
    Unknown,
}

/// The cells of a grid as its free space was read: what each cell is, and where the grid lies.
/// Kept with the free space ([`FreeSpace::grid`]) so that a start or goal outside it can be told
/// where it is instead (an obstacle, an unknown cell, another free region, off the grid).
#[derive(Debug, Clone, PartialEq)]
pub struct GridCells {
    width: usize,
    height: usize,
    pose: GridPose,
    /// Row-major, row 0 the bottom row.
    kinds: Vec<CellKind>,
    /// How the region used was picked: the largest (`true`) or the one holding the start.
    largest: bool,
    /// The area (m²) of the region used.
    used_area: f64,
}

impl GridCells {
    /// The cell `(column, row from the bottom)` holding a world point and what it is; `None`
    /// off the grid.
    pub fn at(&self, p: &P2) -> Option<((usize, usize), CellKind)> {
        let GridPose {
            resolution,
            origin,
            yaw,
        } = self.pose;
        let (s, c) = yaw.sin_cos();
        let d = p - origin;
        let (x, y) = (
            (c * d.x + s * d.y) / resolution,
            (-s * d.x + c * d.y) / resolution,
        );
        let ok = |v: f64, n: usize| v >= 0.0 && v < n as f64;
        if !(ok(x, self.width) && ok(y, self.height)) {
            return None;
        }
        let (i, j) = (x as usize, y as usize);
        self.kinds.get(j * self.width + i).map(|k| ((i, j), *k))
    }

    /// The world bounding box of the whole grid (every cell, free or not).
    pub fn bounds(&self) -> (P2, P2) {
        let GridPose {
            resolution,
            origin,
            yaw,
        } = self.pose;
        let (s, c) = yaw.sin_cos();
        let (w, h) = (
            self.width as f64 * resolution,
            self.height as f64 * resolution,
        );
        let corners = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
            .map(|(u, v)| origin + P2::new(c * u - s * v, s * u + c * v));
        super::convex::bbox(&corners)
    }

    /// Whether the region used is the grid's largest (else the one holding a plan's start).
    pub fn largest(&self) -> bool {
        self.largest
    }

    /// The area (m²) of the free region used.
    pub fn used_area(&self) -> f64 {
        self.used_area
    }
}

impl OccupancyGrid {
    /// A grid of `width × height` pixels given top row first (image order), each a grey value and
    /// an alpha; `None` when the sizes disagree or a number is out of range.
    pub fn new(
        width: usize,
        height: usize,
        grey: &[u8],
        alpha: Option<&[u8]>,
        reading: &GridReading,
        pose: GridPose,
    ) -> Option<OccupancyGrid> {
        let GridPose {
            resolution,
            origin,
            yaw,
        } = pose;
        let n = width.checked_mul(height)?;
        if n == 0
            || grey.len() != n
            || alpha.is_some_and(|a| a.len() != n)
            || !(resolution.is_finite() && resolution > 0.0)
            || !(origin.x.is_finite() && origin.y.is_finite() && yaw.is_finite())
            || u32::try_from((width + 1) * (height + 1)).is_err()
        {
            return None;
        }
        let mut cells = Vec::with_capacity(n);
        for j in 0..height {
            let row = (height - 1 - j) * width;
            for i in 0..width {
                let a = alpha.map_or(255, |a| a[row + i]);
                cells.push(reading.classify(grey[row + i], a));
            }
        }
        Some(OccupancyGrid {
            width,
            height,
            cells,
            resolution,
            origin,
            yaw,
        })
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The occupancy of cell `(i, j)` (column, row from the bottom).
    pub fn cell(&self, i: usize, j: usize) -> Occupancy {
        self.cells[j * self.width + i]
    }

    /// The world position of grid corner `(x, y)` (in cells).
    pub fn world(&self, x: f64, y: f64) -> P2 {
        let (s, c) = self.yaw.sin_cos();
        let (u, v) = (x * self.resolution, y * self.resolution);
        self.origin + P2::new(c * u - s * v, s * u + c * v)
    }

    /// The cell holding a world point, if it lies on the grid.
    pub fn cell_at(&self, p: &P2) -> Option<(usize, usize)> {
        let (s, c) = self.yaw.sin_cos();
        let d = p - self.origin;
        let (x, y) = (
            (c * d.x + s * d.y) / self.resolution,
            (-s * d.x + c * d.y) / self.resolution,
        );
        let ok = |v: f64, n: usize| v >= 0.0 && v < n as f64;
        (ok(x, self.width) && ok(y, self.height)).then_some((x as usize, y as usize))
    }

    /// The free component holding a world point, or where the point is instead.
    fn component_at(&self, p: &P2, label: &[u32]) -> Result<usize, &'static str> {
        let Some((i, j)) = self.cell_at(p) else {
            return Err("outside the grid");
        };
        match (self.cell(i, j), label[j * self.width + i]) {
            (_, l) if l != NONE => Ok(l as usize),
            (Occupancy::Free, _) => {
                Err("in a free cell that touches the rest of the free space only at a corner")
            }
            (Occupancy::Occupied, _) => Err("in an occupied cell"),
            (Occupancy::Unknown, _) => Err("in an unknown cell"),
        }
    }

    /// The free space of the grid, as the module's documentation says. Polls `cancel` per row.
    pub fn free_space(
        &self,
        settings: &GridSettings,
        cancel: &Cancel,
    ) -> Result<GridSpace, GridError> {
        let (w, h) = (self.width, self.height);
        let mut free: Vec<bool> = self.cells.iter().map(|c| *c == Occupancy::Free).collect();
        let separated = separate_corners(&mut free, w, h, cancel)?;
        let (label, sizes) = components(&free, w, h, cancel)?;
        if sizes.is_empty() {
            return Err(GridError::NoFreeCell);
        }
        let chosen = match settings.pick {
            Pick::Largest => (0..sizes.len())
                .max_by_key(|&k| (sizes[k].0, std::cmp::Reverse(k)))
                .unwrap_or(0),
            Pick::Holding(p, goal) => {
                let l = self.component_at(&p, &label).map_err(GridError::NotFree)?;
                if let Some(g) = goal {
                    if self
                        .component_at(&g, &label)
                        .map_err(GridError::GoalNotFree)?
                        != l
                    {
                        return Err(GridError::Disconnected);
                    }
                }
                l
            }
        };
        let cell_area = self.resolution * self.resolution;
        let region = |(cells, first): (usize, usize)| Region {
            cells,
            area: cells as f64 * cell_area,
            at: self.world((first % w) as f64 + 0.5, (first / w) as f64 + 0.5),
        };
        let mut ignored: Vec<Region> = sizes
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != chosen)
            .map(|(_, s)| region(*s))
            .collect();
        ignored.sort_by_key(|r| std::cmp::Reverse(r.cells));
        let rings = trace(&label, chosen as u32, sizes[chosen].1, w, h, cancel)?;
        let traced_vertices: usize = rings.iter().map(Vec::len).sum();
        // the outline first, then the holes (free on the left: the outline counter-clockwise)
        let mut outline = Vec::new();
        let mut holes = Vec::new();
        let mut removed = Vec::new();
        for r in rings {
            let a = signed_area(&r);
            if a > 0.0 {
                outline.push(r);
            } else if -a * cell_area < settings.min_area {
                let c = r.iter().sum::<P2>() / r.len() as f64;
                removed.push(Region {
                    cells: (-a).round() as usize,
                    area: -a * cell_area,
                    at: self.world(c.x, c.y),
                });
            } else {
                holes.push(r);
            }
        }
        // one component has one outline (not expected otherwise: a bug, reported as such)
        let [outline] = <[Vec<P2>; 1]>::try_from(outline)
            .map_err(|_| GridError::Invalid(vec![MapDefect::Empty { polygon: Some(0) }]))?;
        removed.sort_by(|a, b| b.area.total_cmp(&a.area));
        let tol = settings.tolerance / self.resolution;
        let mut simple: Vec<Vec<P2>> = Vec::with_capacity(holes.len() + 1);
        for r in std::iter::once(&outline).chain(&holes) {
            simple.push(simplify(r, tol, cancel)?);
        }
        // world coordinates, rounded to MAP_PRECISION before the rings are validated and
        // anything is cut from them: on a grid that is not turned (its corners are then the
        // decimals of its origin and resolution, and rounding takes off the products' round-off:
        // 9 × 0.05 is 0.45) and whose cells are at least MIN_ROUNDED_RESOLUTION (a thousand times
        // what rounding moves a vertex, so that rings cannot come to touch)
        let round = self.yaw == 0.0 && self.resolution >= crate::tolerance::MIN_ROUNDED_RESOLUTION;
        let corner = |p: &P2| {
            let w = self.world(p.x, p.y);
            if round {
                super::map::round_point(&w)
            } else {
                w
            }
        };
        let to_world = |rs: &[Vec<P2>]| -> Vec<Vec<Vec<P2>>> {
            vec![rs.iter().map(|r| r.iter().map(corner).collect()).collect()]
        };
        let simple_ok = simple.iter().all(|r| r.len() >= 3);
        let attempt = if simple_ok {
            settings.within_limits(&simple)?;
            FreeSpace::merging_polled(to_world(&simple), cancel)?.ok()
        } else {
            None
        };
        let kept_vertices = std::iter::once(&outline).chain(&holes).map(Vec::len).sum();
        let (space, merges, used, simplified) = match attempt {
            Some((space, merges)) => (space, merges, simple, true),
            None => {
                let exact: Vec<Vec<P2>> = std::iter::once(outline).chain(holes).collect();
                settings.within_limits(&exact)?;
                let (space, merges) = FreeSpace::merging_polled(to_world(&exact), cancel)?
                    .map_err(GridError::Invalid)?;
                (space, merges, exact, false)
            }
        };
        let used_vertices = used.iter().map(Vec::len).sum();
        // merging may add vertices where obstacles overlap: the free space made is checked too
        let made_holes: usize = space
            .polygons()
            .iter()
            .map(|p| p.len().saturating_sub(1))
            .sum();
        settings.check("vertices", space.vertex_count(), settings.max_vertices)?;
        settings.check("holes", made_holes, settings.max_holes)?;
        let kinds = self
            .cells
            .iter()
            .zip(&label)
            .map(|(cell, &l)| match (cell, l) {
                (_, l) if l == chosen as u32 => CellKind::Used,
                (_, l) if l != NONE => CellKind::OtherRegion,
                (Occupancy::Free, _) => CellKind::Corner,
                (Occupancy::Occupied, _) => CellKind::Occupied,
                (Occupancy::Unknown, _) => CellKind::Unknown,
            })
            .collect();
        let space = space.with_grid(Arc::new(GridCells {
            width: w,
            height: h,
            pose: GridPose {
                resolution: self.resolution,
                origin: self.origin,
                yaw: self.yaw,
            },
            kinds,
            largest: settings.pick == Pick::Largest,
            used_area: sizes[chosen].0 as f64 * cell_area,
        }));
        if let Pick::Holding(start, goal) = settings.pick {
            if !matches!(space.locate(&start), Location::Free { .. }) {
                return Err(GridError::StartSimplifiedAway);
            }
            if let Some(g) = goal {
                if !matches!(space.locate(&g), Location::Free { .. }) {
                    return Err(GridError::GoalSimplifiedAway);
                }
            }
        }
        // ring k ≥ 1 of the rings used is obstacle k − 1 (the outline is ring 0)
        let merged = merges
            .into_iter()
            .map(|m| ObstacleMerge {
                into: m.into,
                obstacles: m
                    .rings
                    .iter()
                    .filter(|&&k| k >= 1)
                    .filter_map(|&k| used.get(k))
                    .map(|r| {
                        let c = r.iter().sum::<P2>() / r.len().max(1) as f64;
                        self.world(c.x, c.y)
                    })
                    .collect(),
            })
            .collect();
        Ok(GridSpace {
            vertices: space.vertex_count(),
            space,
            traced_vertices,
            simplified,
            kept_vertices,
            used_vertices,
            ignored,
            removed,
            separated,
            merged,
        })
    }
}

impl GridSettings {
    /// `Err(TooLarge)` when `count` exceeds `limit`.
    fn check(&self, what: &'static str, count: usize, limit: usize) -> Result<(), GridError> {
        if count > limit {
            Err(GridError::TooLarge { what, count, limit })
        } else {
            Ok(())
        }
    }

    /// The rings (outline first, then the holes) within the vertex and hole limits.
    fn within_limits(&self, rings: &[Vec<P2>]) -> Result<(), GridError> {
        let vertices: usize = rings.iter().map(Vec::len).sum();
        self.check("vertices", vertices, self.max_vertices)?;
        self.check("holes", rings.len().saturating_sub(1), self.max_holes)
    }
}

/// Takes as not free the later of two free cells that share only a corner, until none do; the
/// number of cells so taken.
fn separate_corners(
    free: &mut [bool],
    w: usize,
    h: usize,
    cancel: &Cancel,
) -> Result<usize, Cancelled> {
    // corner (i, j), 1 ≤ i < w, 1 ≤ j < h, joins cells (i-1, j-1), (i, j-1), (i-1, j), (i, j)
    let pinched = |free: &[bool], i: usize, j: usize| -> Option<usize> {
        let (a, b, c, d) = (
            free[(j - 1) * w + i - 1],
            free[(j - 1) * w + i],
            free[j * w + i - 1],
            free[j * w + i],
        );
        if a && d && !b && !c {
            Some(j * w + i)
        } else if b && c && !a && !d {
            Some(j * w + i - 1)
        } else {
            None
        }
    };
    let mut stack: Vec<(usize, usize)> = Vec::new();
    let mut count = 0;
    for j in 1..h {
        if j % 256 == 0 {
            cancel.check()?;
        }
        for i in 1..w {
            if let Some(k) = pinched(free, i, j) {
                free[k] = false;
                count += 1;
                stack.push((k % w, k / w));
            }
            while let Some((ci, cj)) = stack.pop() {
                // the four corners of a cell taken out may now pinch
                for (vi, vj) in [(ci, cj), (ci + 1, cj), (ci, cj + 1), (ci + 1, cj + 1)] {
                    if (1..w).contains(&vi) && (1..h).contains(&vj) {
                        if let Some(k) = pinched(free, vi, vj) {
                            free[k] = false;
                            count += 1;
                            stack.push((k % w, k / w));
                        }
                    }
                }
            }
        }
    }
    Ok(count)
}

/// Per cell its component (`NONE` if not free), and per component its size and first cell.
type Labels = (Vec<u32>, Vec<(usize, usize)>);

/// Labels of free cells connected through sides (`NONE` for cells not free), and per component its
/// size and first cell (row-major).
fn components(free: &[bool], w: usize, h: usize, cancel: &Cancel) -> Result<Labels, Cancelled> {
    let mut label = vec![NONE; free.len()];
    let mut sizes = Vec::new();
    let mut queue = Vec::new();
    for start in 0..free.len() {
        if start % (w * 256) == 0 {
            cancel.check()?;
        }
        if !free[start] || label[start] != NONE {
            continue;
        }
        let l = sizes.len() as u32;
        label[start] = l;
        queue.push(start);
        let mut size = 0;
        while let Some(k) = queue.pop() {
            size += 1;
            let (i, j) = (k % w, k / w);
            let mut visit = |n: usize| {
                if free[n] && label[n] == NONE {
                    label[n] = l;
                    queue.push(n);
                }
            };
            if i > 0 {
                visit(k - 1);
            }
            if i + 1 < w {
                visit(k + 1);
            }
            if j > 0 {
                visit(k - w);
            }
            if j + 1 < h {
                visit(k + w);
            }
        }
        sizes.push((size, start));
    }
    Ok((label, sizes))
}

/// The rings bounding component `l` (whose first cell is `first`), free on the left, as corner
/// lists in grid coordinates (cells).
fn trace(
    label: &[u32],
    l: u32,
    first: usize,
    w: usize,
    h: usize,
    cancel: &Cancel,
) -> Result<Vec<Vec<P2>>, Cancelled> {
    let vw = w + 1;
    let vid = |i: usize, j: usize| (j * vw + i) as u32;
    let inside = |i: isize, j: isize| {
        i >= 0
            && j >= 0
            && (i as usize) < w
            && (j as usize) < h
            && label[j as usize * w + i as usize] == l
    };
    // next[v]: the end of the boundary edge leaving corner v (at most one, the corners separated)
    let mut next = vec![NONE; vw * (h + 1)];
    let mut starts = Vec::new();
    for (k, &lk) in label.iter().enumerate().skip(first) {
        if k % (w * 256) == 0 {
            cancel.check()?;
        }
        if lk != l {
            continue;
        }
        let (i, j) = (k % w, k / w);
        let (ii, jj) = (i as isize, j as isize);
        if !inside(ii, jj - 1) {
            next[vid(i, j) as usize] = vid(i + 1, j);
            starts.push(vid(i, j));
        }
        if !inside(ii + 1, jj) {
            next[vid(i + 1, j) as usize] = vid(i + 1, j + 1);
        }
        if !inside(ii, jj + 1) {
            next[vid(i + 1, j + 1) as usize] = vid(i, j + 1);
        }
        if !inside(ii - 1, jj) {
            next[vid(i, j + 1) as usize] = vid(i, j);
        }
    }
    let at = |v: u32| P2::new((v as usize % vw) as f64, (v as usize / vw) as f64);
    let mut rings = Vec::new();
    // every ring has a horizontal edge going +x (its lowest edge): the starts cover all rings
    for s in starts {
        if next[s as usize] == NONE {
            continue;
        }
        let mut ring = Vec::new();
        let mut v = s;
        loop {
            let n = next[v as usize];
            next[v as usize] = NONE;
            ring.push(at(v));
            if n == s || n == NONE {
                break;
            }
            v = n;
        }
        rings.push(corners(ring));
    }
    Ok(rings)
}

/// The vertices of a closed lattice path where its direction turns.
fn corners(path: Vec<P2>) -> Vec<P2> {
    let n = path.len();
    (0..n)
        .filter(|&k| {
            let (a, b, c) = (path[(k + n - 1) % n], path[k], path[(k + 1) % n]);
            super::convex::cross(&a, &b, &c) != 0.0
        })
        .map(|k| path[k])
        .collect()
}

/// The longest run a chord may replace (vertices): bounds the work per chord.
const MAX_RUN: usize = 256;

/// A ring simplified as the module's documentation says (grid coordinates, `tol` in cells),
/// polling `cancel` every 1024 vertices (each tries up to [`MAX_RUN`] chords).
fn simplify(ring: &[P2], tol: f64, cancel: &Cancel) -> Result<Vec<P2>, Cancelled> {
    cancel.check()?;
    let n = ring.len();
    if n <= 4 || tol <= 0.0 {
        return Ok(ring.to_vec());
    }
    // start at a vertex kept by any chord: the lowest-leftmost, a corner of the outline's hull
    let s = (0..n)
        .min_by(|&a, &b| {
            (ring[a].y, ring[a].x)
                .partial_cmp(&(ring[b].y, ring[b].x))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .unwrap_or(0);
    let pt = |k: usize| ring[(s + k) % n];
    let mut out = vec![pt(0)];
    let mut i = 0;
    let mut polled = 0;
    while i < n {
        if i >= polled + 1024 {
            cancel.check()?;
            polled = i;
        }
        let a = pt(i);
        let mut best = i + 1;
        let mut j = i + 2;
        while j <= n && j - i <= MAX_RUN {
            let b = pt(j);
            let d = b - a;
            let len = d.norm();
            let ok = len > 0.0
                && (i + 1..j).all(|k| {
                    let v = pt(k) - a;
                    let c = d.x * v.y - d.y * v.x;
                    // on the obstacle side (right of the chord, free on the left) and near it
                    c <= 0.0 && -c <= tol * len
                });
            if ok {
                best = j;
            }
            j += 1;
        }
        if best < n {
            out.push(pt(best));
        }
        i = best;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: &[&str]) -> OccupancyGrid {
        let h = rows.len();
        let w = rows[0].len();
        let grey: Vec<u8> = rows
            .iter()
            .flat_map(|r| {
                r.bytes().map(|b| match b {
                    b'.' => 254,
                    b'#' => 0,
                    _ => 205,
                })
            })
            .collect();
        OccupancyGrid::new(
            w,
            h,
            &grey,
            None,
            &GridReading::default(),
            GridPose {
                resolution: 1.0,
                origin: P2::zeros(),
                yaw: 0.0,
            },
        )
        .unwrap()
    }

    fn settings() -> GridSettings {
        GridSettings {
            tolerance: 0.0,
            min_area: 0.0,
            pick: Pick::Largest,
            max_vertices: 1_000_000,
            max_holes: 100_000,
        }
    }

    #[test]
    fn ros_thresholds() {
        let r = GridReading::default();
        assert_eq!(r.classify(254, 255), Occupancy::Free);
        assert_eq!(r.classify(0, 255), Occupancy::Occupied);
        assert_eq!(r.classify(205, 255), Occupancy::Unknown);
        assert_eq!(r.classify(254, 0), Occupancy::Unknown);
        let neg = GridReading { negate: true, ..r };
        assert_eq!(neg.classify(0, 255), Occupancy::Free);
        assert_eq!(neg.classify(255, 255), Occupancy::Occupied);
    }

    #[test]
    fn a_room_with_a_pillar_is_traced_exactly() {
        let g = grid(&["??????", "?....?", "?.##.?", "?....?", "??????"]);
        let s = g.free_space(&settings(), &Cancel::never()).unwrap();
        assert_eq!(s.space.polygons()[0].len(), 2);
        assert!((s.space.area() - (12.0 - 2.0)).abs() < 1e-12);
        assert_eq!(s.traced_vertices, 8);
    }

    #[test]
    fn corners_are_separated_and_the_largest_component_used() {
        let g = grid(&["..#", "..#", "##.", "..."]);
        // (2,1) touches the 2×2 room only at a corner: separated, then joined below
        let s = g.free_space(&settings(), &Cancel::never()).unwrap();
        assert!(s.separated >= 1);
        assert!(s.space.area() >= 3.0);
        let holding = GridSettings {
            pick: Pick::Holding(P2::new(0.5, 3.5), None),
            ..settings()
        };
        let t = g.free_space(&holding, &Cancel::never()).unwrap();
        assert!(t.space.locate(&P2::new(0.5, 3.5)) != super::super::Location::Outside);
        let unknown = GridSettings {
            pick: Pick::Holding(P2::new(9.0, 9.0), None),
            ..settings()
        };
        assert!(matches!(
            g.free_space(&unknown, &Cancel::never()),
            Err(GridError::NotFree(_))
        ));
    }

    #[test]
    fn simplification_only_removes_free_space() {
        // a staircase wall: simplified, it cuts the free corners and stays within one cell
        let mut rows = vec![];
        for k in 0..12 {
            rows.push(format!("{}{}", ".".repeat(k + 2), "#".repeat(13 - k)));
        }
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        let g = grid(&refs);
        let exact = g.free_space(&settings(), &Cancel::never()).unwrap();
        let one = GridSettings {
            tolerance: 1.0,
            ..settings()
        };
        let s = g.free_space(&one, &Cancel::never()).unwrap();
        assert!(s.simplified);
        assert!(
            s.vertices < exact.vertices,
            "{} {}",
            s.vertices,
            exact.vertices
        );
        assert!(s.space.area() <= exact.space.area() + 1e-9);
        // no simplified vertex lies outside the traced free space
        let o = s.space.origin();
        for r in &s.space.polygons()[0] {
            for v in r {
                let w = v + o;
                let inside = exact.space.locate(&w) != super::super::Location::Outside
                    || exact.space.walls().iter().any(|e| {
                        super::super::convex::segment_distance(
                            &w,
                            &w,
                            &(e.a + exact.space.origin()),
                            &(e.b + exact.space.origin()),
                        ) < 1e-9
                    });
                assert!(inside, "{w}");
            }
        }
    }

    #[test]
    fn obstacles_that_simplification_makes_touch_are_merged_and_listed() {
        // a U-shaped obstacle (its cavity 6 × 3 cells, open at the top) and a one-cell obstacle
        // apart from it in the cavity
        let g = grid(&[
            "..............",
            "..............",
            "..#......#....",
            "..#...#..#....",
            "..#......#....",
            "..########....",
            "..............",
            "..............",
        ]);
        let exact = g.free_space(&settings(), &Cancel::never()).unwrap();
        assert!(exact.merged.is_empty());
        assert_eq!(exact.space.polygons()[0].len(), 3);
        let three = GridSettings {
            tolerance: 3.0,
            ..settings()
        };
        let s = g.free_space(&three, &Cancel::never()).unwrap();
        assert!(s.simplified);
        // the U's mouth is closed by a chord over the speck: one obstacle, the merge listed
        assert_eq!(s.space.polygons()[0].len(), 2, "{:?}", s.space.polygons());
        assert_eq!(s.merged.len(), 1, "{:?}", s.merged);
        assert_eq!(s.merged[0].into, MergeInto::Hole);
        assert_eq!(s.merged[0].obstacles.len(), 2);
        // the speck's centre (6.5, 4.5) is one of the obstacles named
        assert!(s.merged[0]
            .obstacles
            .iter()
            .any(|p| (p - P2::new(6.5, 4.5)).norm() < 1e-9));
        // a start in the cavity is in a free cell, but not in the simplified free space
        let start = GridSettings {
            pick: Pick::Holding(P2::new(4.5, 3.5), None),
            ..three
        };
        assert_eq!(
            g.free_space(&start, &Cancel::never()),
            Err(GridError::StartSimplifiedAway)
        );
        let goal = GridSettings {
            pick: Pick::Holding(P2::new(0.5, 0.5), Some(P2::new(4.5, 3.5))),
            ..three
        };
        assert_eq!(
            g.free_space(&goal, &Cancel::never()),
            Err(GridError::GoalSimplifiedAway)
        );
    }

    #[test]
    fn the_rings_used_are_held_to_the_vertex_and_hole_limits() {
        // 30 one-cell specks two cells apart
        let mut rows = vec![".".repeat(25); 17];
        for j in 0..5 {
            for i in 0..6 {
                rows[2 + 3 * j].replace_range(2 + 4 * i..3 + 4 * i, "#");
            }
        }
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        let g = grid(&refs);
        let few = GridSettings {
            max_holes: 29,
            ..settings()
        };
        assert_eq!(
            g.free_space(&few, &Cancel::never()),
            Err(GridError::TooLarge {
                what: "holes",
                count: 30,
                limit: 29
            })
        );
        let short = GridSettings {
            max_vertices: 4 + 30 * 4 - 1,
            ..settings()
        };
        assert!(matches!(
            g.free_space(&short, &Cancel::never()),
            Err(GridError::TooLarge {
                what: "vertices",
                ..
            })
        ));
        // removed as specks, they no longer count
        let removed = GridSettings {
            min_area: 1.5,
            ..few
        };
        let s = g.free_space(&removed, &Cancel::never()).unwrap();
        assert_eq!((s.removed.len(), s.space.polygons()[0].len()), (30, 1));
    }

    #[test]
    fn simplification_and_merging_stop_when_cancelled() {
        // a long staircase: simplified in full without a cancel, stopped with one
        let ring: Vec<P2> = (0..5000)
            .flat_map(|k| {
                let k = k as f64;
                [P2::new(k, -k), P2::new(k + 1.0, -k)]
            })
            .chain([
                P2::new(5000.0, -5000.0),
                P2::new(5000.0, 1.0),
                P2::new(0.0, 1.0),
            ])
            .collect();
        let cancel = Cancel::new(None);
        assert!(simplify(&ring, 1.0, &cancel).unwrap().len() < ring.len());
        cancel.cancel();
        assert_eq!(simplify(&ring, 1.0, &cancel), Err(Cancelled));
        let square = vec![vec![vec![
            P2::new(0.0, 0.0),
            P2::new(1.0, 0.0),
            P2::new(1.0, 1.0),
            P2::new(0.0, 1.0),
        ]]];
        assert_eq!(
            FreeSpace::merging_polled(square.clone(), &cancel).map(|r| r.is_ok()),
            Err(Cancelled)
        );
        assert_eq!(
            FreeSpace::merging_polled(square, &Cancel::never()).map(|r| r.is_ok()),
            Ok(true)
        );
    }
}
