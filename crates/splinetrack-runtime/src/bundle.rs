//! The controller bundle: everything a robot needs to run a certified route, and nothing it must
//! recompute.

use nalgebra::DMatrix;

use crate::cell::Halfspaces;
use crate::dynamics::{disturbance_speed, Dynamics};
use crate::error::{ptr, ErrorCode as C, Errors, Invalid};
use crate::law::Law;
use crate::spline::{binomial, Bezier, MAX_DEGREE};
use crate::tolerance::POINT_REL;

/// Which certificate a cell's controller is synthesized with, and a bundle's carry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Certificate {
    /// Method §3: every start in the shrunk cell, a barrier per wall.
    Cell,
    /// Method §7: starts within `radius` (ρ, m) of the reference; the error stays in that tube.
    Tube { radius: f64 },
}

impl Certificate {
    /// ρ for a tube certificate.
    pub fn tube_radius(&self) -> Option<f64> {
        match self {
            Certificate::Cell => None,
            Certificate::Tube { radius } => Some(*radius),
        }
    }
}

/// A solved scenario's controllers, ready to run: the dynamics, the certificate and its bounds,
/// and per segment the reference, the gains, the certified rate, the least clock rate the
/// certificate covers and the cell (shrunk by the clearance) to monitor.
///
/// Built from parts read back from a document ([`Bundle::from_parts`], checked), or by the core
/// from a scenario whose every cell is certified (`splinetrack_core::runtime::bundle`, through
/// `Bundle::from_parts_unchecked`, not for other callers); its invariants (consistent dimensions, finite numbers,
/// joined segments) hold either way, so a [`crate::Tracker`] never has to check them.
#[derive(Debug, Clone, PartialEq)]
pub struct Bundle {
    scenario_id: String,
    dynamics: Dynamics,
    certificate: Certificate,
    clearance: f64,
    disturbance_bound: f64,
    /// `β`: the largest `‖B w‖` over the disturbances the certificate covers.
    disturbance_speed: f64,
    max_input: Option<f64>,
    max_speed: Option<f64>,
    switch_tolerance: f64,
    legs: Vec<Leg>,
}

/// One segment of the route and the controller of its cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Leg {
    segment: Bezier,
    /// `D^(q)`, `q = 0..=n` (`D^(0) = P`): the control points of `p^(q)`.
    derivatives: Vec<DMatrix<f64>>,
    /// Per `q`, the points of `D^(q)` times their binomial weights `C(n − q, i)`, flat (point after
    /// point): what the evaluation of [`bernstein`] reads.
    weighted: Vec<Vec<f64>>,
    law: Law,
    gamma: f64,
    min_rate: f64,
    cell: Halfspaces,
    /// The cell's normals row after row, for the clearance of a measurement.
    normals: Vec<f64>,
    /// `1 / T`.
    inverse_duration: f64,
}

/// The parts of a bundle, as a document holds them (see [`Bundle::from_parts`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BundleParts {
    pub scenario_id: String,
    pub dynamics: Dynamics,
    pub certificate: Certificate,
    pub clearance: f64,
    pub disturbance_bound: f64,
    pub max_input: Option<f64>,
    pub max_speed: Option<f64>,
    pub switch_tolerance: f64,
    pub legs: Vec<LegParts>,
}

/// The parts of one leg.
#[derive(Debug, Clone, PartialEq)]
pub struct LegParts {
    pub segment: Bezier,
    pub law: Law,
    pub gamma: f64,
    pub min_rate: f64,
    pub cell: Halfspaces,
}

impl Bundle {
    /// A bundle of parts read back from a document. Checked: at least one leg; every segment,
    /// gain and cell of the dynamics' dimensions, degrees within [`MAX_DEGREE`]; rates `γ` finite
    /// and positive; least rates in `[0, 1]`; bounds finite and non-negative (positive when
    /// given); consecutive segments joined (to 10⁻⁹ of the route's size); each cell with at least
    /// `d + 1` walls whose normals span ℝ^d positively, so that it is bounded
    /// ([`Halfspaces::is_bounded`]), and holding its segment's control points and the switching
    /// point into it; and the gains of
    /// the form of method §3 (`B K_1 = I`, `B K_0 = −(A + B K_y) = −G`) with `γ ≤ −λ_max(sym G)`,
    /// each to `10⁻⁹` relative. Pointers: `/segments/e/…`, `/tube_radius`, ….
    pub fn from_parts(parts: BundleParts) -> Result<Bundle, Invalid> {
        let mut errs = Errors::default();
        let (d, m) = (parts.dynamics.dim(), parts.dynamics.inputs());
        if parts.legs.is_empty() {
            errs.push(
                C::TooSmall,
                "/segments",
                "a bundle has at least one segment",
            );
        }
        let non_negative = |errs: &mut Errors, v: f64, at: &str| {
            if errs.finite(v, at).is_some() && v < 0.0 {
                errs.push(C::Negative, at, "must not be negative");
            }
        };
        non_negative(&mut errs, parts.clearance, "/clearance");
        non_negative(&mut errs, parts.disturbance_bound, "/disturbance_bound");
        non_negative(&mut errs, parts.switch_tolerance, "/switch_tolerance");
        for (v, at) in [
            (parts.max_input, "/max_input"),
            (parts.max_speed, "/max_speed"),
            (parts.certificate.tube_radius(), "/tube_radius"),
        ] {
            if let Some(v) = v {
                if errs.finite(v, at).is_some() && v <= 0.0 {
                    errs.push(C::NonPositive, at, "must be positive");
                }
            }
        }
        let size = parts
            .legs
            .iter()
            .flat_map(|l| l.segment.points().iter())
            .fold(1.0f64, |s, v| s.max(v.abs()));
        for (e, leg) in parts.legs.iter().enumerate() {
            let at = |field: &str| ptr(&format!("/segments/{e}"), field);
            if leg.segment.degree() > MAX_DEGREE {
                errs.push(
                    C::TooLarge,
                    at("control_points"),
                    format!(
                        "degree {} exceeds the limit of {}",
                        leg.segment.degree(),
                        MAX_DEGREE
                    ),
                );
                continue;
            }
            if !(1.0 / leg.segment.duration()).is_finite() {
                errs.push(C::OutOfRange, at("duration"), "the duration is too short");
                continue;
            }
            // the tracker evaluates every derivative (n!/(n−q)!/T^q ΔᵠP): a duration that is
            // positive but tiny makes them overflow, and the command infinite
            let overflows = (1..=leg.segment.degree())
                .any(|q| (leg.segment.derivative_points(q).iter()).any(|v| !v.is_finite()));
            if overflows {
                errs.push(
                    C::OutOfRange,
                    at("duration"),
                    "the duration is too short for these control points: the reference's \
                     derivatives overflow",
                );
                continue;
            }
            if leg.segment.dim() == d && leg.cell.dim() == d {
                check_cell(leg, parts.legs.get(e + 1), &at, size, &mut errs);
            }
            if leg.law.dim() == d && leg.law.inputs() == m {
                check_law(&parts.dynamics, leg, &at, &mut errs);
            }
            if leg.segment.dim() != d {
                errs.push(
                    C::DimensionMismatch,
                    at("control_points"),
                    format!(
                        "points of dimension {}, the dynamics' is {d}",
                        leg.segment.dim()
                    ),
                );
            }
            if leg.law.dim() != d || leg.law.inputs() != m {
                errs.push(
                    C::DimensionMismatch,
                    at("k_y"),
                    format!(
                        "gains for {} inputs and dimension {}, the dynamics have {m} and {d}",
                        leg.law.inputs(),
                        leg.law.dim()
                    ),
                );
            }
            if leg.law.matrix().iter().any(|v| !v.is_finite()) {
                errs.push(C::NonFinite, at("k_y"), "the gains must be finite");
            }
            if leg.cell.dim() != d {
                errs.push(
                    C::DimensionMismatch,
                    at("cell"),
                    format!(
                        "a cell of dimension {}, the dynamics' is {d}",
                        leg.cell.dim()
                    ),
                );
            }
            if errs.finite(leg.gamma, &at("gamma")).is_some() && leg.gamma <= 0.0 {
                errs.push(C::NonPositive, at("gamma"), "a certified rate is positive");
            }
            if errs.finite(leg.min_rate, &at("min_rate")).is_some()
                && !(0.0..=1.0).contains(&leg.min_rate)
            {
                errs.push(
                    C::OutOfRange,
                    at("min_rate"),
                    "a least clock rate lies in [0, 1]",
                );
            }
            if let Some(next) = parts.legs.get(e + 1) {
                let gap = (leg.segment.last() - next.segment.first()).norm();
                if leg.segment.dim() == next.segment.dim() && gap > POINT_REL * size {
                    errs.push(
                        C::Discontinuous,
                        format!("/segments/{}/control_points/0", e + 1),
                        format!("{gap:.3e} m from the end of segment {e}: segments are joined"),
                    );
                }
            }
        }
        errs.check()?;
        Ok(Bundle::from_parts_unchecked(parts))
    }

    /// A bundle of parts the caller vouches for, unchecked: the core builds the bundles of
    /// certified scenarios with it, whose parts hold [`Bundle::from_parts`]'s rules by
    /// construction. The least rates and the switching tolerance are taken as given; `β` is
    /// computed. Parts read from anywhere else go through [`Bundle::from_parts`]: a tracker of
    /// a bundle that breaks the rules may panic (no legs, slices of the wrong length) or command
    /// what no certificate covers.
    #[doc(hidden)]
    pub fn from_parts_unchecked(parts: BundleParts) -> Bundle {
        let beta = disturbance_speed(&parts.dynamics, parts.disturbance_bound);
        Bundle {
            scenario_id: parts.scenario_id,
            dynamics: parts.dynamics,
            certificate: parts.certificate,
            clearance: parts.clearance,
            disturbance_bound: parts.disturbance_bound,
            disturbance_speed: beta,
            max_input: parts.max_input,
            max_speed: parts.max_speed,
            switch_tolerance: parts.switch_tolerance,
            legs: parts
                .legs
                .into_iter()
                .map(|l| Leg::assemble(l.segment, l.law, l.gamma, l.min_rate, l.cell))
                .collect(),
        }
    }

    /// The id of the scenario the bundle was built from.
    pub fn scenario_id(&self) -> &str {
        &self.scenario_id
    }

    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }

    /// Position dimension `d`.
    #[inline]
    pub fn dim(&self) -> usize {
        self.dynamics.dim()
    }

    /// Inputs `m`.
    #[inline]
    pub fn inputs(&self) -> usize {
        self.dynamics.inputs()
    }

    #[inline]
    pub fn certificate(&self) -> Certificate {
        self.certificate
    }

    /// ρ of a tube certificate.
    #[inline]
    pub fn tube_radius(&self) -> Option<f64> {
        self.certificate.tube_radius()
    }

    /// `r` (m): the cells in [`Leg::cell`] are already shrunk by it.
    pub fn clearance(&self) -> f64 {
        self.clearance
    }

    /// `w̄`: the ∞-norm bound on the input disturbance the certificate covers.
    pub fn disturbance_bound(&self) -> f64 {
        self.disturbance_bound
    }

    /// `β = w̄ · max_{s ∈ {−1,1}^m} ‖B s‖₂`: the largest `‖B w‖₂` over the disturbances the
    /// certificate covers. With a segment's rate γ, `β/γ` is the error the disturbance alone can
    /// hold.
    #[inline]
    pub fn disturbance_speed(&self) -> f64 {
        self.disturbance_speed
    }

    /// `ū`: the certified ∞-norm bound on `u`, if any.
    pub fn max_input(&self) -> Option<f64> {
        self.max_input
    }

    /// `v̄`: the certified 2-norm bound on `u`, if any.
    pub fn max_speed(&self) -> Option<f64> {
        self.max_speed
    }

    /// The switching rule's tolerance (m): at the end of segment `e` the robot switches when its
    /// clearance in cell `e + 1` is at least `−switch_tolerance` (0 for cell certificates; `10⁻⁹ L`
    /// for tubes, `L` the route's scale, since `‖e‖ = ρ` puts the robot on that cell's wall).
    #[inline]
    pub fn switch_tolerance(&self) -> f64 {
        self.switch_tolerance
    }

    #[inline]
    pub fn legs(&self) -> &[Leg] {
        &self.legs
    }
}

/// A leg's cell: bounded, at least `d + 1` walls, holding the control points (to `10⁻⁹` of the
/// route's size `size`) and, when there is a next leg, the switching point into that one's cell.
fn check_cell(
    leg: &LegParts,
    next: Option<&LegParts>,
    at: &dyn Fn(&str) -> String,
    size: f64,
    errs: &mut Errors,
) {
    let d = leg.cell.dim();
    if !leg.cell.may_be_bounded() {
        errs.push(
            C::UnboundedCell,
            at("cell"),
            format!(
                "a cell of {} walls that is not bounded: a cell in {d} dimensions is bounded by at \
                 least {} walls",
                leg.cell.walls(),
                d + 1
            ),
        );
        return;
    }
    if leg.cell.boundedness_sets() > MAX_BOUNDEDNESS_SETS {
        errs.push(
            C::TooLarge,
            at("cell"),
            format!(
                "a cell of {} walls in {d} dimensions: too many to check that it is bounded \
                 ({} sets of {} walls, more than {MAX_BOUNDEDNESS_SETS})",
                leg.cell.walls(),
                leg.cell.boundedness_sets(),
                d - 1
            ),
        );
        return;
    }
    if !leg.cell.is_bounded() {
        errs.push(
            C::UnboundedCell,
            at("cell"),
            format!(
                "a cell of {} walls that is not bounded: their normals do not span ℝ^{d} \
                 positively, so the cell reaches to infinity in some direction",
                leg.cell.walls()
            ),
        );
        return;
    }
    let tol = -POINT_REL * size;
    for (i, p) in leg.segment.points().column_iter().enumerate() {
        let p: Vec<f64> = p.iter().copied().collect();
        if leg.cell.clearance(&p) < tol {
            errs.push(
                C::OutsideCell,
                format!("{}/{i}", at("control_points")),
                "the control point lies outside its cell (shrunk by the clearance)",
            );
        }
    }
    if let Some(next) = next.filter(|n| n.cell.dim() == d) {
        let end: Vec<f64> = leg.segment.last().iter().copied().collect();
        if next.cell.clearance(&end) < tol {
            errs.push(
                C::SwitchingPointOutside,
                format!("{}/{}", at("control_points"), leg.segment.degree()),
                "the switching point lies outside the next cell (shrunk by the clearance)",
            );
        }
    }
}

/// The gains of method §3: `B K_1 = I`, `B K_0 = −G` with `G = A + B K_y`, and `γ ≤ −λ_max(sym G)`
/// (each to `10⁻⁹` relative).
fn check_law(dynamics: &Dynamics, leg: &LegParts, at: &dyn Fn(&str) -> String, errs: &mut Errors) {
    let law = &leg.law;
    let (a, b) = (dynamics.a(), dynamics.b());
    let g = a + b * law.k_y();
    let scale = g.amax().max(1.0);
    let d = dynamics.dim();
    if (b * law.k_1() - DMatrix::identity(d, d)).amax() > 1e-9 {
        errs.push(
            C::OutOfRange,
            at("k_1"),
            "B K_1 is not the identity: not the gains of a certified controller",
        );
    }
    if (b * law.k_0() + &g).amax() > 1e-9 * scale {
        errs.push(
            C::OutOfRange,
            at("k_0"),
            "B K_0 is not −(A + B K_y): not the gains of a certified controller",
        );
    }
    let sym = (&g + g.transpose()) * 0.5;
    let rate = -sym.symmetric_eigenvalues().max();
    if leg.gamma.is_finite() && leg.gamma > rate + 1e-9 * scale {
        errs.push(
            C::OutOfRange,
            at("gamma"),
            format!(
                "γ = {} exceeds the rate the gains certify, {rate}",
                leg.gamma
            ),
        );
    }
}

/// The most sets of `d − 1` walls a bundle's cell is checked through for boundedness
/// ([`Halfspaces::is_bounded`]): a cell of 24 walls in 3-D takes 276.
pub const MAX_BOUNDEDNESS_SETS: u64 = 100_000;

impl Leg {
    fn assemble(segment: Bezier, law: Law, gamma: f64, min_rate: f64, cell: Halfspaces) -> Leg {
        let derivatives: Vec<DMatrix<f64>> = (0..=segment.degree())
            .map(|q| segment.derivative_points(q))
            .collect();
        let weighted = derivatives
            .iter()
            .map(|points| {
                let n = points.ncols() - 1;
                let mut w = points.as_slice().to_vec();
                for (i, point) in w.chunks_mut(points.nrows()).enumerate() {
                    let c = binomial(n as u64, i as u64) as f64;
                    point.iter_mut().for_each(|v| *v *= c);
                }
                w
            })
            .collect();
        let normals = cell
            .normals()
            .row_iter()
            .flat_map(|r| r.iter().copied().collect::<Vec<f64>>())
            .collect();
        Leg {
            inverse_duration: 1.0 / segment.duration(),
            segment,
            derivatives,
            weighted,
            law,
            gamma,
            min_rate,
            cell,
            normals,
        }
    }

    /// A leg of `segment` and `cell` with a zero gain, to test the evaluation alone.
    #[cfg(test)]
    pub(crate) fn assemble_for_tests(segment: Bezier, cell: Halfspaces, d: usize) -> Leg {
        let zero = DMatrix::zeros(d, d);
        let law = Law::new(zero.clone(), zero.clone(), zero).expect("square gains");
        Leg::assemble(segment, law, 1.0, 0.0, cell)
    }

    pub fn segment(&self) -> &Bezier {
        &self.segment
    }

    #[inline]
    pub fn duration(&self) -> f64 {
        self.segment.duration()
    }

    /// `D^(q)`, `d × (n − q + 1)`: `q = 1` are the velocity control points.
    pub fn derivative_points(&self, q: usize) -> Option<&DMatrix<f64>> {
        self.derivatives.get(q)
    }

    /// The points of `D^(q)` times their binomial weights `C(n − q, i)`, point after point: with
    /// `s = τ · inverse_duration()` clamped to `[0, 1]`, `p^(q)(τ)` is `acc ← w_0`, then for each
    /// further point `acc ← acc (1 − s) + w_i sⁱ` (the runtime's evaluation; exports repeat it).
    pub fn weighted_points(&self, q: usize) -> Option<&[f64]> {
        self.weighted.get(q).map(Vec::as_slice)
    }

    /// `1 / T`.
    #[inline]
    pub fn inverse_duration(&self) -> f64 {
        self.inverse_duration
    }

    #[inline]
    pub fn law(&self) -> &Law {
        &self.law
    }

    /// γ (s⁻¹): the certified decay rate of `‖e‖`.
    #[inline]
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The least clock rate `s` the certificate covers while tracking: every `s ∈ [min_rate, 1]`
    /// keeps it. 0 for tube certificates (method §7: any rate in `[0, 1]`). A cell certificate
    /// covers a slower reference only for walls that the reference velocity approaches (or
    /// with slack to spare); see `docs/method.md` §8.
    #[inline]
    pub fn min_rate(&self) -> f64 {
        self.min_rate
    }

    /// The cell shrunk by the clearance: `clearance(x) = min_i (g_i − f_iᵀx) ≥ 0` inside.
    pub fn cell(&self) -> &Halfspaces {
        &self.cell
    }

    /// `P_{e,n}`, the switching point (or the goal on the last leg), component `k`.
    #[inline]
    pub(crate) fn end(&self, k: usize) -> f64 {
        let p = self.segment.points();
        p[(k, p.ncols() - 1)]
    }

    /// `s^q p^(q)(τ)` into `out` (length `d`), τ clamped to `[0, T]` (zero beyond the degree).
    /// No allocation.
    pub(crate) fn derivative_into(&self, q: usize, tau: f64, rate: f64, out: &mut [f64]) {
        let Some(weighted) = self.weighted.get(q) else {
            out.fill(0.0);
            return;
        };
        bernstein(weighted, self.fraction(tau), out);
        if q > 0 {
            let factor = rate.powi(q as i32);
            out.iter_mut().for_each(|v| *v *= factor);
        }
    }

    /// `τ / T`, clamped to `[0, 1]`.
    #[inline]
    fn fraction(&self, tau: f64) -> f64 {
        (tau * self.inverse_duration).clamp(0.0, 1.0)
    }

    /// `p(τ)` and `p′(τ)` into `p` and `v` (length `d`), τ clamped to `[0, T]`: the tracker's
    /// evaluation, both at one `τ / T`. No allocation.
    #[inline]
    pub(crate) fn position_velocity(&self, tau: f64, p: &mut [f64], v: &mut [f64]) {
        let s = self.fraction(tau);
        bernstein(&self.weighted[0], s, p);
        match self.weighted.get(1) {
            Some(w) => bernstein(w, s, v),
            None => v.fill(0.0),
        }
    }

    /// `min_i (g_i − f_iᵀx)` in this leg's cell: `cell().clearance(x)`, from a row-major copy of
    /// the normals (the tracker asks at every step). No allocation.
    #[inline]
    pub fn clearance_at(&self, x: &[f64]) -> f64 {
        match x.len() {
            2 => self.clearance_fixed::<2>(x),
            3 => self.clearance_fixed::<3>(x),
            _ => self.clearance_any(x),
        }
    }

    #[inline]
    fn clearance_fixed<const D: usize>(&self, x: &[f64]) -> f64 {
        self.normals
            .chunks_exact(D)
            .zip(self.cell.offsets().iter())
            .map(|(f, g)| g - f.iter().zip(x).map(|(a, b)| a * b).sum::<f64>())
            .fold(f64::INFINITY, f64::min)
    }

    fn clearance_any(&self, x: &[f64]) -> f64 {
        self.normals
            .chunks_exact(x.len())
            .zip(self.cell.offsets().iter())
            .map(|(f, g)| g - f.iter().zip(x).map(|(a, b)| a * b).sum::<f64>())
            .fold(f64::INFINITY, f64::min)
    }

    /// The reference in use at τ with the clock at rate `s`, `(p, s p′, s² p″, …)` (its derivatives
    /// in real time), into `out` of length `d (n + 1)`.
    pub(crate) fn reference_into(&self, tau: f64, rate: f64, out: &mut [f64]) {
        let d = self.segment.dim();
        for (q, chunk) in out.chunks_mut(d).enumerate() {
            self.derivative_into(q, tau, rate, chunk);
        }
    }
}

/// `Σ_i w_i sⁱ (1 − s)^{n−i}` for the binomially weighted points `w_i = C(n, i) P_i` (flat,
/// `d = out.len()` numbers each): `acc ← acc (1 − s) + w_i sⁱ`, point after point, so every term
/// is formed with powers at most 1 and no division; `O(n d)` without a work space. The
/// dimensions of robots (1 to 3) have loops of a size known to the compiler.
#[inline]
fn bernstein(w: &[f64], s: f64, out: &mut [f64]) {
    match out.len() {
        1 => bernstein_fixed::<1>(w, s, out),
        2 => bernstein_fixed::<2>(w, s, out),
        3 => bernstein_fixed::<3>(w, s, out),
        _ => bernstein_any(w, s, out),
    }
}

#[inline]
fn bernstein_fixed<const D: usize>(w: &[f64], s: f64, out: &mut [f64]) {
    let r = 1.0 - s;
    let mut points = w.chunks_exact(D);
    let mut acc = [0.0; D];
    if let Some(first) = points.next() {
        acc.iter_mut().zip(first).for_each(|(a, w)| *a = *w);
    }
    let mut power = 1.0;
    for point in points {
        power *= s;
        for (a, wi) in acc.iter_mut().zip(point) {
            *a = *a * r + wi * power;
        }
    }
    out.iter_mut().zip(acc).for_each(|(o, a)| *o = a);
}

fn bernstein_any(w: &[f64], s: f64, out: &mut [f64]) {
    let d = out.len();
    let r = 1.0 - s;
    let mut points = w.chunks_exact(d);
    match points.next() {
        Some(first) => out.copy_from_slice(first),
        None => out.fill(0.0),
    }
    let mut power = 1.0;
    for point in points {
        power *= s;
        for (o, wi) in out.iter_mut().zip(point) {
            *o = *o * r + wi * power;
        }
    }
}
