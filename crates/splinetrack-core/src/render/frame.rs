//! World extents and the world-to-picture transform: equal aspect ratio (one metre is as many pixels
//! horizontally as vertically), the y axis pointing up, and tick positions at round numbers.

use crate::tolerance::TICK_REL;

/// An axis-aligned box in metres; empty until a finite point is included.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    min: [f64; 2],
    max: [f64; 2],
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds::empty()
    }
}

impl Bounds {
    pub fn empty() -> Self {
        Bounds {
            min: [f64::INFINITY; 2],
            max: [f64::NEG_INFINITY; 2],
        }
    }

    /// The smallest box holding every finite point of `pts`.
    pub fn of(pts: impl IntoIterator<Item = [f64; 2]>) -> Self {
        let mut b = Bounds::empty();
        for p in pts {
            b.include(p);
        }
        b
    }

    /// Grows the box to hold `p`; non-finite points are ignored.
    pub fn include(&mut self, p: [f64; 2]) {
        if p.iter().all(|v| v.is_finite()) {
            for (k, v) in p.into_iter().enumerate() {
                self.min[k] = self.min[k].min(v);
                self.max[k] = self.max[k].max(v);
            }
        }
    }

    pub fn union(mut self, other: Bounds) -> Self {
        if !other.is_empty() {
            self.include(other.min);
            self.include(other.max);
        }
        self
    }

    pub fn is_empty(&self) -> bool {
        self.min[0] > self.max[0] || self.min[1] > self.max[1]
    }

    pub fn min(&self) -> [f64; 2] {
        self.min
    }

    pub fn max(&self) -> [f64; 2] {
        self.max
    }

    /// The box grown on every side by `fraction` of its larger extent; an empty or point-like box
    /// becomes one of at least 1 m around its centre (the unit square when empty).
    pub fn padded(&self, fraction: f64) -> Bounds {
        if self.is_empty() {
            return Bounds {
                min: [0.0; 2],
                max: [1.0; 2],
            };
        }
        let extent = (self.max[0] - self.min[0]).max(self.max[1] - self.min[1]);
        let mut out = *self;
        for k in 0..2 {
            let centre = 0.5 * (self.min[k] + self.max[k]);
            let half = (0.5 * (self.max[k] - self.min[k])).max(0.5 * (1.0 - extent).max(0.0));
            let pad = fraction * extent.max(1.0);
            out.min[k] = centre - half - pad;
            out.max[k] = centre + half + pad;
        }
        out
    }
}

/// Maps world points (m) into the plot area of the picture (px), y up, equal aspect ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    world: Bounds,
    /// Pixels per metre, on both axes.
    scale: f64,
    /// Top-left corner of the plot area (px).
    left: f64,
    top: f64,
}

impl Frame {
    /// The largest equal-aspect frame showing `world` (non-empty) within `max_width × max_height`
    /// pixels, with its top-left corner at `(left, top)`.
    pub fn fit(world: Bounds, max_width: f64, max_height: f64, left: f64, top: f64) -> Frame {
        let w = (world.max[0] - world.min[0]).max(f64::MIN_POSITIVE);
        let h = (world.max[1] - world.min[1]).max(f64::MIN_POSITIVE);
        Frame {
            world,
            scale: (max_width / w).min(max_height / h),
            left,
            top,
        }
    }

    pub fn world(&self) -> Bounds {
        self.world
    }

    /// Pixels per metre.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    pub fn x(&self, x: f64) -> f64 {
        self.left + (x - self.world.min[0]) * self.scale
    }

    pub fn y(&self, y: f64) -> f64 {
        self.top + (self.world.max[1] - y) * self.scale
    }

    pub fn point(&self, p: [f64; 2]) -> (f64, f64) {
        (self.x(p[0]), self.y(p[1]))
    }

    /// The points in picture coordinates, non-finite points dropped, and consecutive points closer
    /// than `min_px` merged (the last point is always kept): long sampled paths stay small without
    /// a visible change.
    pub fn polyline(&self, pts: &[[f64; 2]], min_px: f64) -> Vec<(f64, f64)> {
        let mut out: Vec<(f64, f64)> = Vec::with_capacity(pts.len());
        let finite: Vec<(f64, f64)> = pts
            .iter()
            .filter(|p| p.iter().all(|v| v.is_finite()))
            .map(|&p| self.point(p))
            .collect();
        for (i, &q) in finite.iter().enumerate() {
            let last = i + 1 == finite.len();
            match out.last() {
                Some(&(x, y)) if !last && (q.0 - x).hypot(q.1 - y) < min_px => {}
                _ => out.push(q),
            }
        }
        out
    }

    pub fn left(&self) -> f64 {
        self.left
    }

    pub fn top(&self) -> f64 {
        self.top
    }

    pub fn width(&self) -> f64 {
        (self.world.max[0] - self.world.min[0]) * self.scale
    }

    pub fn height(&self) -> f64 {
        (self.world.max[1] - self.world.min[1]) * self.scale
    }
}

/// Finite and strictly positive.
fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// Tick values on one axis: the multiples of `step` in `[lo, hi]`.
pub fn ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if !positive(step) || !lo.is_finite() || !hi.is_finite() {
        return Vec::new();
    }
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// The round step (1, 2 or 5 times a power of ten) closest above `raw`.
pub fn nice_step(raw: f64) -> f64 {
    if !positive(raw) {
        return 1.0;
    }
    let power = 10f64.powf(raw.log10().floor());
    let mantissa = raw / power;
    let nice = if mantissa <= 1.0 + TICK_REL {
        1.0
    } else if mantissa <= 2.0 + TICK_REL {
        2.0
    } else if mantissa <= 5.0 + TICK_REL {
        5.0
    } else {
        10.0
    };
    nice * power
}

/// Decimals a label needs to show multiples of `step` exactly.
pub fn step_decimals(step: f64) -> usize {
    if step >= 1.0 || !positive(step) {
        0
    } else {
        (-(step.log10() + TICK_REL).floor()).max(0.0) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_keeps_equal_aspect_and_flips_y() {
        let world = Bounds::of([[0.0, 0.0], [4.0, 2.0]]);
        let f = Frame::fit(world, 400.0, 400.0, 10.0, 20.0);
        assert_eq!(f.scale(), 100.0);
        assert_eq!(f.point([0.0, 2.0]), (10.0, 20.0));
        assert_eq!(f.point([4.0, 0.0]), (410.0, 220.0));
        assert_eq!((f.width(), f.height()), (400.0, 200.0));
    }

    #[test]
    fn padding_handles_empty_and_flat_boxes() {
        assert_eq!(
            Bounds::empty().padded(0.1),
            Bounds::of([[0.0, 0.0], [1.0, 1.0]])
        );
        let flat = Bounds::of([[2.0, 3.0]]).padded(0.0);
        assert_eq!(flat, Bounds::of([[1.5, 2.5], [2.5, 3.5]]));
        let b = Bounds::of([[0.0, 0.0], [10.0, 2.0]]).padded(0.05);
        assert_eq!(b, Bounds::of([[-0.5, -0.5], [10.5, 2.5]]));
    }

    #[test]
    fn ticks_are_round_numbers() {
        assert_eq!(nice_step(0.7), 1.0);
        assert_eq!(nice_step(1.3), 2.0);
        assert_eq!(nice_step(3.0), 5.0);
        assert_eq!(nice_step(0.03), 0.05);
        assert_eq!(nice_step(2.0), 2.0);
        assert_eq!(ticks(-0.3, 4.1, 1.0), vec![0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(step_decimals(5.0), 0);
        assert_eq!(step_decimals(0.5), 1);
        assert_eq!(step_decimals(0.1), 1);
        assert_eq!(step_decimals(0.02), 2);
    }

    #[test]
    fn polylines_drop_close_and_non_finite_points() {
        let f = Frame::fit(Bounds::of([[0.0, 0.0], [1.0, 1.0]]), 100.0, 100.0, 0.0, 0.0);
        let pts = [
            [0.0, 0.0],
            [0.001, 0.0],
            [f64::NAN, 0.5],
            [0.5, 0.0],
            [0.501, 0.0],
        ];
        assert_eq!(
            f.polyline(&pts, 0.5),
            vec![(0.0, 100.0), (50.0, 100.0), (50.1, 100.0)]
        );
    }
}
