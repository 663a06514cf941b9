//! Bézier reference segments (method §2): evaluation, derivative control points (hulls of the
//! derivatives), monomial coefficients and the reference state `x_p = (p, ṗ, …, p⁽ⁿ⁾)`.

use nalgebra::{DMatrix, DVector};

use crate::error::{ptr, ErrorCode, Errors, Invalid};

/// The highest degree of a segment the runtime reads back ([`crate::Bundle::from_parts`]), and
/// the default limit of the core's checked constructors.
pub const MAX_DEGREE: usize = 15;

/// A Bézier curve of degree `n ≥ 1` in ℝ^d traversed in `duration` seconds:
/// `p(τ) = Σ_i P_i b_{i,n}(τ/T)`. Invariants: at least two control points, `duration > 0`, finite data.
#[derive(Debug, Clone, PartialEq)]
pub struct Bezier {
    /// `d × (n+1)`, one control point per column.
    points: DMatrix<f64>,
    duration: f64,
}

impl Bezier {
    /// The curve with control points `points` (one per column) traversed in `duration` seconds.
    /// Errors point at `/control_points` (fewer than two points, a non-finite coordinate) and
    /// `/duration` (not finite and positive).
    pub fn new(points: DMatrix<f64>, duration: f64) -> Result<Self, Invalid> {
        let mut errs = Errors::default();
        if points.ncols() < 2 {
            errs.push(
                ErrorCode::TooSmall,
                "/control_points",
                format!(
                    "a segment needs at least 2 control points (degree ≥ 1), got {}",
                    points.ncols()
                ),
            );
        }
        for (i, col) in points.column_iter().enumerate() {
            for (k, v) in col.iter().enumerate() {
                if !v.is_finite() {
                    errs.finite(*v, &ptr(&ptr("/control_points", i), k));
                }
            }
        }
        if let Some(t) = errs.finite(duration, "/duration") {
            if t <= 0.0 {
                errs.push(
                    ErrorCode::NonPositive,
                    "/duration",
                    format!("duration must be positive, got {t} s"),
                );
            }
        }
        errs.finish(|| Bezier { points, duration })
    }

    pub fn dim(&self) -> usize {
        self.points.nrows()
    }

    pub fn degree(&self) -> usize {
        self.points.ncols() - 1
    }

    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The control points, one per column.
    pub fn points(&self) -> &DMatrix<f64> {
        &self.points
    }

    /// The same curve in coordinates whose origin is the point `c`.
    pub fn translated(&self, c: &DVector<f64>) -> Bezier {
        let mut points = self.points.clone();
        for mut col in points.column_iter_mut() {
            col -= c;
        }
        Bezier {
            points,
            duration: self.duration,
        }
    }

    pub fn first(&self) -> DVector<f64> {
        self.points.column(0).into_owned()
    }

    pub fn last(&self) -> DVector<f64> {
        self.points.column(self.degree()).into_owned()
    }

    /// The same curve traversed in another time.
    pub fn with_duration(&self, duration: f64) -> Bezier {
        debug_assert!(duration > 0.0 && duration.is_finite());
        Bezier {
            points: self.points.clone(),
            duration,
        }
    }

    /// `D^{(q)} = n!/(n−q)! · T^{−q} · Δ^q P`, `d × (n−q+1)`: the control points of `p^{(q)}`, whose
    /// convex hull contains `p^{(q)}(τ)` for every τ. `q = 0` gives `P`.
    pub fn derivative_points(&self, q: usize) -> DMatrix<f64> {
        let n = self.degree();
        assert!(q <= n, "derivative order {q} above degree {n}");
        let mut diff = self.points.clone();
        let mut factor = 1.0;
        for k in 0..q {
            let cols = diff.ncols();
            diff = diff.columns(1, cols - 1) - diff.columns(0, cols - 1);
            factor *= (n - k) as f64 / self.duration;
        }
        diff * factor
    }

    /// `p^{(q)}(τ)`, τ clamped to `[0, T]`.
    pub fn derivative(&self, q: usize, tau: f64) -> DVector<f64> {
        if q > self.degree() {
            return DVector::zeros(self.dim());
        }
        de_casteljau(
            &self.derivative_points(q),
            (tau / self.duration).clamp(0.0, 1.0),
        )
    }

    pub fn eval(&self, tau: f64) -> DVector<f64> {
        de_casteljau(&self.points, (tau / self.duration).clamp(0.0, 1.0))
    }

    /// `x_p(τ) = (p, ṗ, …, p⁽ⁿ⁾)(τ)` stacked, length `d(n+1)`.
    pub fn reference_state(&self, tau: f64) -> DVector<f64> {
        let (d, n) = (self.dim(), self.degree());
        let mut x = DVector::zeros(d * (n + 1));
        for q in 0..=n {
            x.rows_mut(q * d, d).copy_from(&self.derivative(q, tau));
        }
        x
    }

    /// `𝒜 = [a_0 … a_n]` (`d × (n+1)`) with `p(τ) = Σ_k a_k τ^k`.
    pub fn monomial_coefficients(&self) -> DMatrix<f64> {
        let n = self.degree();
        let mut a = DMatrix::zeros(self.dim(), n + 1);
        for k in 0..=n {
            // coefficient of s^k: Σ_{i≤k} P_i C(n,i) C(n−i,k−i) (−1)^{k−i}
            for i in 0..=k {
                let sign = if (k - i) % 2 == 0 { 1.0 } else { -1.0 };
                let c = sign * binom(n, i) * binom(n - i, k - i);
                let col = self.points.column(i) * c;
                a.column_mut(k).axpy(1.0, &col, 1.0);
            }
            let col = a.column(k) / self.duration.powi(k as i32);
            a.column_mut(k).copy_from(&col);
        }
        a
    }

    /// The global minimizer of `‖p(τ) − x‖` over `[0, T]` (to about 1e-12 of T): a dense scan brackets
    /// every local minimum, golden-section search and then Newton steps on the stationarity condition
    /// refine each, the best wins (ties: the earliest).
    pub fn closest_time(&self, x: &DVector<f64>) -> f64 {
        let samples = 32 * self.degree() + 1;
        let dist = |s: f64| (de_casteljau(&self.points, s) - x).norm_squared();
        // derivatives in s (not τ): n ΔP and n(n−1) Δ²P
        let d1 = self.derivative_points(1) * self.duration;
        let d2 = (self.degree() >= 2).then(|| self.derivative_points(2) * self.duration.powi(2));
        let newton = |mut s: f64, lo: f64, hi: f64| {
            for _ in 0..8 {
                let e = de_casteljau(&self.points, s) - x;
                let v = de_casteljau(&d1, s);
                let a = d2
                    .as_ref()
                    .map_or_else(|| DVector::zeros(x.len()), |d2| de_casteljau(d2, s));
                let (g, h) = (e.dot(&v), v.norm_squared() + e.dot(&a));
                if h <= 0.0 || g == 0.0 {
                    break;
                }
                let next = (s - g / h).clamp(lo, hi);
                if dist(next) > dist(s) {
                    break;
                }
                s = next;
            }
            s
        };
        let values: Vec<f64> = (0..samples)
            .map(|k| dist(k as f64 / (samples - 1) as f64))
            .collect();
        let mut best = (f64::INFINITY, 0.0);
        for k in 0..samples {
            let left = if k == 0 { f64::INFINITY } else { values[k - 1] };
            let right = if k + 1 == samples {
                f64::INFINITY
            } else {
                values[k + 1]
            };
            if values[k] <= left && values[k] <= right {
                let lo = k.saturating_sub(1) as f64 / (samples - 1) as f64;
                let hi = (k + 1).min(samples - 1) as f64 / (samples - 1) as f64;
                let s = newton(golden_min(&dist, lo, hi), lo, hi);
                let v = dist(s);
                if v < best.0 {
                    best = (v, s);
                }
            }
        }
        best.1 * self.duration
    }
}

/// The block shift matrix `A_p` (`d(n+1)` square) with `ẋ_p = A_p x_p` (the paper's Lemma 3).
pub fn shift_matrix(d: usize, n: usize) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(d * (n + 1), d * (n + 1));
    for q in 0..n {
        for k in 0..d {
            a[(q * d + k, (q + 1) * d + k)] = 1.0;
        }
    }
    a
}

/// The reference at rest at `c`: `(c, 0, …, 0)`, an equilibrium of `ẋ_p = A_p x_p`.
pub fn rest_state(c: &DVector<f64>, n: usize) -> DVector<f64> {
    let d = c.len();
    let mut x = DVector::zeros(d * (n + 1));
    x.rows_mut(0, d).copy_from(c);
    x
}

/// The point at `s ∈ [0, 1]` of the Bernstein polynomial with coefficients `points` (one per
/// column; a single row for a scalar polynomial).
pub fn de_casteljau(points: &DMatrix<f64>, s: f64) -> DVector<f64> {
    let mut work = points.clone();
    let n = work.ncols();
    for level in 1..n {
        for i in 0..n - level {
            let next = work.column(i + 1).into_owned();
            let mut col = work.column_mut(i);
            col *= 1.0 - s;
            col.axpy(s, &next, 1.0);
        }
    }
    work.column(0).into_owned()
}

/// The coefficients of the same polynomial on `[0, s]` and on `[s, 1]` (de Casteljau's
/// subdivision; one coefficient per column, any number of rows).
pub fn subdivide(points: &DMatrix<f64>, s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = points.ncols();
    let mut work = points.clone();
    let mut left = DMatrix::zeros(points.nrows(), n);
    let mut right = DMatrix::zeros(points.nrows(), n);
    for level in 0..n {
        left.set_column(level, &work.column(0));
        right.set_column(n - 1 - level, &work.column(n - 1 - level));
        for i in 0..n - 1 - level {
            let next = work.column(i + 1).into_owned();
            let mut col = work.column_mut(i);
            col *= 1.0 - s;
            col.axpy(s, &next, 1.0);
        }
    }
    (left, right)
}

/// The coefficients of the same polynomial restricted to `[s0, s1] ⊆ [0, 1]` and reparametrized
/// to `[0, 1]`.
pub fn restrict(points: &DMatrix<f64>, s0: f64, s1: f64) -> DMatrix<f64> {
    let head = if s1 < 1.0 {
        subdivide(points, s1).0
    } else {
        points.clone()
    };
    if s0 > 0.0 && s1 > 0.0 {
        subdivide(&head, (s0 / s1).clamp(0.0, 1.0)).1
    } else {
        head
    }
}

/// The coefficients of the same polynomial written in degree `degree` (at least its own).
pub fn elevate(points: &DMatrix<f64>, degree: usize) -> DMatrix<f64> {
    let mut p = points.clone();
    while p.ncols() < degree + 1 {
        // degree n → n + 1: Q_i = i/(n+1) P_{i−1} + (1 − i/(n+1)) P_i
        let n = p.ncols() - 1;
        let mut q = DMatrix::zeros(p.nrows(), n + 2);
        for i in 0..=n + 1 {
            let a = i as f64 / (n + 1) as f64;
            if i > 0 {
                q.column_mut(i).axpy(a, &p.column(i - 1), 1.0);
            }
            if i <= n {
                q.column_mut(i).axpy(1.0 - a, &p.column(i), 1.0);
            }
        }
        p = q;
    }
    p
}

/// The Bernstein coefficients (degree `2n`) of `‖Δ(s)‖²`, where `Δ` has the Bernstein coefficients
/// `delta` (degree `n`, one column each): `c_k = Σ_{i+j=k} C(n,i) C(n,j) / C(2n,k) ⟨Δ_i, Δ_j⟩`.
pub fn squared_norm(delta: &DMatrix<f64>) -> DVector<f64> {
    let n = delta.ncols() - 1;
    let mut c = DVector::zeros(2 * n + 1);
    for i in 0..=n {
        for j in 0..=n {
            let w = binom(n, i) * binom(n, j) / binom(2 * n, i + j);
            c[i + j] += w * delta.column(i).dot(&delta.column(j));
        }
    }
    c
}

fn golden_min(f: &impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > crate::tolerance::CLOSEST_TIME {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    let mid = 0.5 * (a + b);
    // the endpoints of the bracket can be the minimum (a curve's ends)
    [a, mid, b]
        .into_iter()
        .fold(mid, |best, s| if f(s) < f(best) { s } else { best })
}

pub fn binom(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// `C(n, k)`, saturating at `u64::MAX` (the cost of vertex enumeration, checked against budgets).
pub fn binomial(n: u64, k: u64) -> u64 {
    if k > n {
        return 0;
    }
    let k = k.min(n - k);
    let mut r: u64 = 1;
    for i in 0..k {
        r = match r.checked_mul(n - i) {
            Some(v) => v / (i + 1),
            None => return u64::MAX,
        };
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cubic() -> Bezier {
        Bezier::new(
            DMatrix::from_column_slice(2, 4, &[0.5, 0.6, 1.5, 1.5, 2.5, 0.5, 3.5, 1.4]),
            4.0,
        )
        .unwrap()
    }

    #[test]
    fn endpoints_and_derivative_hull() {
        let b = cubic();
        assert!((b.eval(0.0) - b.first()).norm() < 1e-15);
        assert!((b.eval(4.0) - b.last()).norm() < 1e-15);
        // D¹ = 3/T ΔP
        let d1 = b.derivative_points(1);
        assert!((d1[(0, 0)] - 0.75).abs() < 1e-15 && (d1[(1, 1)] - (-0.75)).abs() < 1e-15);
        // every sampled derivative lies in the box hull of its control points (a necessary condition)
        for q in 0..=3 {
            let dq = b.derivative_points(q);
            for k in 0..=100 {
                let v = b.derivative(q, 4.0 * k as f64 / 100.0);
                for r in 0..2 {
                    let row = dq.row(r);
                    assert!(v[r] >= row.min() - 1e-12 && v[r] <= row.max() + 1e-12);
                }
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let b = cubic();
        let h = 1e-5;
        for &t in &[0.3, 1.7, 3.2] {
            let fd = (b.eval(t + h) - b.eval(t - h)) / (2.0 * h);
            assert!((fd - b.derivative(1, t)).norm() < 1e-8);
            let fd2 = (b.derivative(1, t + h) - b.derivative(1, t - h)) / (2.0 * h);
            assert!((fd2 - b.derivative(2, t)).norm() < 1e-7);
        }
    }

    #[test]
    fn bernstein_and_monomial_forms_agree() {
        let b = Bezier::new(
            DMatrix::from_fn(3, 6, |r, c| ((r * 7 + c * 3) % 5) as f64 - 1.3 * c as f64),
            2.5,
        )
        .unwrap();
        let a = b.monomial_coefficients();
        for k in 0..=10 {
            let t = 2.5 * k as f64 / 10.0;
            let mono = (0..a.ncols()).fold(DVector::zeros(3), |acc, i| {
                acc + a.column(i) * t.powi(i as i32)
            });
            assert!((mono - b.eval(t)).norm() < 1e-10);
        }
    }

    /// Lemma 3: `x_p(τ) = exp(A_p τ) x_p(0)` with `[x_p(0)]_i = i! a_i`.
    #[test]
    fn reference_system_generates_the_curve() {
        let b = cubic();
        let (d, n) = (2, 3);
        let a = b.monomial_coefficients();
        let mut x0 = DVector::zeros(d * (n + 1));
        let mut fact = 1.0;
        for i in 0..=n {
            if i > 0 {
                fact *= i as f64;
            }
            x0.rows_mut(i * d, d).copy_from(&(a.column(i) * fact));
        }
        assert!((&x0 - b.reference_state(0.0)).norm() < 1e-12);
        let ap = shift_matrix(d, n);
        for &t in &[0.5, 2.0, 4.0] {
            let xt = (&ap * t).exp() * &x0;
            assert!((xt - b.reference_state(t)).norm() < 1e-9);
        }
        let rest = rest_state(&b.last(), n);
        assert!((&ap * rest).norm() == 0.0);
    }

    #[test]
    fn subdivision_restriction_elevation_and_squares_keep_the_polynomial() {
        let b = cubic();
        let p = b.points();
        let (l, r) = subdivide(p, 0.3);
        let part = restrict(p, 0.2, 0.7);
        let up = elevate(p, 5);
        let sq = squared_norm(p);
        let scalar = DMatrix::from_row_slice(1, sq.len(), sq.as_slice());
        for k in 0..=20 {
            let s = k as f64 / 20.0;
            let at = |q: f64| de_casteljau(p, q);
            assert!((de_casteljau(&l, s) - at(0.3 * s)).norm() < 1e-13);
            assert!((de_casteljau(&r, s) - at(0.3 + 0.7 * s)).norm() < 1e-13);
            assert!((de_casteljau(&part, s) - at(0.2 + 0.5 * s)).norm() < 1e-13);
            assert!((de_casteljau(&up, s) - at(s)).norm() < 1e-13);
            assert!((de_casteljau(&scalar, s)[0] - at(s).norm_squared()).abs() < 1e-12);
        }
        // a constant elevates to repeated points
        let c = elevate(&DMatrix::from_column_slice(2, 1, &[1.0, 2.0]), 3);
        assert_eq!(c.ncols(), 4);
        assert!(c.column_iter().all(|col| col[0] == 1.0 && col[1] == 2.0));
    }

    #[test]
    fn closest_time_is_global() {
        // a U-shaped quadratic: the point below the middle is nearest the middle, not the ends
        let b = Bezier::new(
            DMatrix::from_column_slice(2, 3, &[0.0, 1.0, 1.0, -1.0, 2.0, 1.0]),
            2.0,
        )
        .unwrap();
        let t = b.closest_time(&DVector::from_vec(vec![1.0, -2.0]));
        assert!((t - 1.0).abs() < 1e-9, "{t}");
        assert_eq!(b.closest_time(&DVector::from_vec(vec![-5.0, 1.0])), 0.0);
        let brute = (0..=200_000).map(|k| 2.0 * k as f64 / 200_000.0).fold(
            (f64::INFINITY, 0.0),
            |best, t| {
                let v = (b.eval(t) - DVector::from_vec(vec![1.9, 0.2])).norm();
                if v < best.0 {
                    (v, t)
                } else {
                    best
                }
            },
        );
        assert!((b.closest_time(&DVector::from_vec(vec![1.9, 0.2])) - brute.1).abs() < 2e-5);
    }
}
