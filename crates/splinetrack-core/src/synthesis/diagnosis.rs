//! Why an infeasible cell is infeasible, and what would fix it: the constraints that block it, the
//! gain it would need, and the shortest certified duration of its segment (by bisection).

use super::check::check_gain;
use super::constraints::Constraint;
use super::gain::Gain;
use super::program::{run, CellProblem, HullSystem, Objective};
use super::solve::{attempt, Attempt};
use super::tube;
use crate::conic::{ConicStatus, SolverLimits};
use crate::scenario::Certificate;
use crate::tolerance::{
    BINDING, BLOCKING_SPREAD, CONVERGENCE_REL, DURATION_PRECISION, GAIN_EXCESS_REL, ROUND_UP_GUARD,
    TUBE_DURATION_PRECISION,
};

#[derive(Debug, Clone, PartialEq)]
pub struct Diagnosis {
    pub message: String,
    pub blocking: Vec<Constraint>,
    pub required_max_gain: Option<f64>,
    pub shortest_duration: Option<f64>,
    /// Tube certificates: the smallest tube radius that certifies the cell, when a larger radius
    /// helps and the containment rule admits it.
    pub required_tube_radius: Option<f64>,
}

impl Diagnosis {
    /// The diagnosis of a numerical failure: only its reason.
    pub fn numerical(why: String) -> Diagnosis {
        Diagnosis {
            message: why,
            blocking: Vec::new(),
            required_max_gain: None,
            shortest_duration: None,
            required_tube_radius: None,
        }
    }
}

pub(super) fn diagnose(p: &CellProblem, limits: SolverLimits) -> Diagnosis {
    if let Certificate::Tube { .. } = p.params.certificate {
        return diagnose_tube(p, limits);
    }
    let sys = HullSystem::new(p);
    let scale = sys.scale();
    // The gain the cell needs: min ‖G‖₂ subject to sym(G) ⪯ 0 and (3)–(5).
    let (sol, g, _) = run(&sys, Objective::MinGain, p.params.max_gain, limits);
    let mut blocking = Vec::new();
    let mut required_max_gain = None;
    if let ConicStatus::Solved { .. } = sol.status {
        let gain = Gain::from_g(g, &p.dynamics, p.segment.degree());
        let norm = gain.g.clone().svd(false, false).singular_values.max();
        let mut relaxed = p.clone();
        relaxed.params.max_gain = norm.max(f64::MIN_POSITIVE);
        let check = check_gain(&relaxed, &gain);
        blocking = check
            .binding(BINDING)
            .into_iter()
            .filter(|c| *c != Constraint::MaxGain)
            .collect();
        if norm > p.params.max_gain * (1.0 + GAIN_EXCESS_REL) {
            // round up in the third significant digit, so that the suggestion certifies
            required_max_gain = Some(round_up(norm));
            blocking.push(Constraint::MaxGain);
        }
    }
    if required_max_gain.is_none() {
        // No gain helps (or the gain is not the problem): the least uniform relaxation of (3)–(5),
        // and the constraints still tight at it, name the blockers.
        let (sol, g, vars) = run(&sys, Objective::MinRelaxation, p.params.max_gain, limits);
        if let (ConicStatus::Solved { .. }, Some(nu)) = (&sol.status, vars.extra) {
            let nu = sol.x[nu];
            let gain = Gain::from_g(g, &p.dynamics, p.segment.degree());
            let check = check_gain(p, &gain);
            let mut tight: Vec<(Constraint, f64)> = check
                .slacks
                .iter()
                .filter(|(c, s)| *c != Constraint::MaxGain && *s < 0.0)
                .cloned()
                .collect();
            tight.sort_by(|a, b| a.1.total_cmp(&b.1));
            let worst = tight.first().map_or(0.0, |t| t.1);
            blocking = tight
                .into_iter()
                .filter(|(_, s)| {
                    *s <= worst * (1.0 - BLOCKING_SPREAD) + BINDING.min(-worst * BLOCKING_SPREAD)
                })
                .map(|(c, _)| c)
                .collect();
            if blocking.is_empty() && nu <= CONVERGENCE_REL * scale {
                blocking.push(Constraint::Convergence);
            }
        }
    }
    let shortest_duration = shortest_duration(p, limits, DURATION_PRECISION);
    let message = message(p, &blocking, required_max_gain, shortest_duration);
    Diagnosis {
        message,
        blocking,
        required_max_gain,
        shortest_duration,
        required_tube_radius: None,
    }
}

/// A tube cell: what caps its rate (the constraints tight at the largest rate), whether that rate
/// falls short of (T1)'s `β/ρ`, whether a larger `max_gain` or tube radius would help (only when
/// the gain bound alone caps the rate: (T2) and (T3) cap `γρ` whatever ρ), and the shortest
/// certified duration.
fn diagnose_tube(p: &CellProblem, limits: SolverLimits) -> Diagnosis {
    let rho = p.params.certificate.tube_radius().unwrap_or(0.0);
    let beta = tube::disturbance_speed(&p.dynamics, p.params.disturbance_bound);
    let (sol, g) = tube::run(p, limits);
    let mut blocking = Vec::new();
    let mut required_max_gain = None;
    let mut required_tube_radius = None;
    match sol.status {
        ConicStatus::Solved { .. } => {
            let gain = Gain::from_g(g, &p.dynamics, p.segment.degree());
            let check = check_gain(p, &gain);
            blocking = check
                .binding(BINDING)
                .into_iter()
                .filter(|c| *c != Constraint::TubeDisturbance)
                .collect();
            if check.gamma * rho < beta {
                blocking.push(Constraint::TubeDisturbance);
            }
            if blocking == [Constraint::MaxGain, Constraint::TubeDisturbance] {
                let k = round_up(beta / rho);
                let mut q = p.clone();
                q.params.max_gain = k;
                if matches!(attempt(&q, limits), Attempt::Certified { .. }) {
                    required_max_gain = Some(k);
                }
                let r = round_up(beta / p.params.max_gain);
                let mut q = p.clone();
                q.params.certificate = Certificate::Tube { radius: r };
                if r <= tube::largest_radius(p)
                    && matches!(attempt(&q, limits), Attempt::Certified { .. })
                {
                    required_tube_radius = Some(r);
                }
            }
        }
        ConicStatus::Infeasible => {
            // (T2) or (T3) fail with G = anything: the reference's own feed-forward breaks them
            let q = p.clone();
            let zero = Gain::from_g(
                nalgebra::DMatrix::zeros(p.dynamics.dim(), p.dynamics.dim()),
                &q.dynamics,
                q.segment.degree(),
            );
            let check = check_gain(&q, &zero);
            blocking = check
                .slacks
                .iter()
                .filter(|(c, s)| {
                    matches!(c, Constraint::MaxInput { .. } | Constraint::MaxSpeed) && *s < 0.0
                })
                .map(|(c, _)| *c)
                .collect();
        }
        _ => {}
    }
    if blocking.is_empty() {
        blocking.push(Constraint::Convergence);
    }
    let shortest_duration = shortest_duration(p, limits, TUBE_DURATION_PRECISION);
    let message = tube_message(
        p,
        &blocking,
        beta,
        required_max_gain,
        required_tube_radius,
        shortest_duration,
    );
    Diagnosis {
        message,
        blocking,
        required_max_gain,
        shortest_duration,
        required_tube_radius,
    }
}

fn tube_message(
    p: &CellProblem,
    blocking: &[Constraint],
    beta: f64,
    gain: Option<f64>,
    radius: Option<f64>,
    duration: Option<f64>,
) -> String {
    let rho = p.params.certificate.tube_radius().unwrap_or(0.0);
    let caps: Vec<String> = blocking
        .iter()
        .filter(|c| **c != Constraint::TubeDisturbance)
        .map(ToString::to_string)
        .collect();
    let mut parts = Vec::new();
    if blocking.contains(&Constraint::TubeDisturbance) {
        parts.push(format!(
            "the tube of radius {rho} m does not hold against the disturbance bound: it needs a rate of at \
             least β/ρ = {:.4} s⁻¹ (β = {beta:.4} m/s), and {} {} the rate below that",
            beta / rho,
            if caps.is_empty() { "the program".to_string() } else { caps.join(", ") },
            if caps.len() > 1 { "cap" } else { "caps" }
        ));
    } else {
        parts.push(format!(
            "{} cannot be satisfied with any gain: the reference's own velocity (its feed-forward) \
             already exceeds the bound",
            caps.join(", ")
        ));
    }
    if let Some(k) = gain {
        parts.push(format!("a max_gain of {k} s⁻¹ would certify it"));
    }
    match radius {
        Some(r) => parts.push(format!("a tube radius of {r} m would certify it")),
        None if blocking.contains(&Constraint::TubeDisturbance) => parts.push(
            "a larger tube radius does not help here (the input and speed bounds cap the rate times the radius)"
                .to_string(),
        ),
        None => {}
    }
    match duration {
        Some(t) => parts.push(format!(
            "the shortest duration of this segment that is certified is {t:.5} s (it is {} s)",
            p.segment.duration()
        )),
        None => parts.push("no duration certifies this segment".to_string()),
    }
    parts.join("; ")
}

fn round_up(x: f64) -> f64 {
    let mag = 10f64.powf(x.abs().log10().floor() - 2.0);
    (x / mag - ROUND_UP_GUARD).ceil() * mag
}

fn certifies(p: &CellProblem, duration: f64, limits: SolverLimits) -> bool {
    let mut q = p.clone();
    q.segment = p.segment.with_duration(duration);
    matches!(attempt(&q, limits), Attempt::Certified { .. })
}

/// The shortest duration of the segment that is certified, or `None` when even a reference that
/// barely moves is not (the position hull or the rest condition blocks, not the speed).
fn shortest_duration(p: &CellProblem, limits: SolverLimits, precision: f64) -> Option<f64> {
    let t0 = p.segment.duration();
    if !certifies(p, t0 * 1e9, limits) {
        return None;
    }
    let (mut lo, mut hi) = (t0, 2.0 * t0);
    let mut doublings = 0;
    while !certifies(p, hi, limits) {
        lo = hi;
        hi *= 2.0;
        doublings += 1;
        if doublings > 40 {
            return None;
        }
    }
    while (hi - lo) > precision * hi {
        let mid = 0.5 * (lo + hi);
        if certifies(p, mid, limits) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

fn message(
    p: &CellProblem,
    blocking: &[Constraint],
    gain: Option<f64>,
    duration: Option<f64>,
) -> String {
    let names: Vec<String> = blocking
        .iter()
        .filter(|c| **c != Constraint::MaxGain)
        .map(ToString::to_string)
        .collect();
    let what = if names.is_empty() {
        "the constraints".to_string()
    } else {
        names.join(", ")
    };
    let mut parts = Vec::new();
    match gain {
        Some(k) => parts.push(format!(
            "{what} {} a gain of at least {k} s⁻¹ (max_gain is {}): the reference comes too close to {} too fast",
            if names.len() == 1 { "needs" } else { "need" },
            p.params.max_gain,
            if names.len() == 1 { "it" } else { "them" }
        )),
        None => parts.push(format!("{what} cannot be satisfied with any gain")),
    }
    match duration {
        Some(t) => parts.push(format!(
            "the shortest duration of this segment that is certified is {t:.4} s (it is {} s)",
            p.segment.duration()
        )),
        None => parts.push(
            "no duration certifies this segment: move its control points away from the blocking walls, lower the clearance or the disturbance bound, or raise max_input".to_string(),
        ),
    }
    parts.join("; ")
}
