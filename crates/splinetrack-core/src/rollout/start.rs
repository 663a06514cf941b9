//! Where agents start: the start cell of method §6, and random starts uniform over the union of the
//! cells' shrunk interiors (§6) or in the tube around the route's first point (§7).

use nalgebra::DVector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::outcome::{AgentError, AgentErrorCode};
use super::spec::{AgentStart, RandomAgents, StartRegion};
use crate::scenario::{Cell, Scenario};

/// Rejections from one cell's bounding box before a random start is given up (only cells that
/// fill a tiny fraction of their box, which no sensible scenario has, come near this).
const MAX_BOX_ATTEMPTS: usize = 100_000;

/// Axis-aligned bounding box of a shrunk cell (from its vertices).
struct BoundingBox {
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl BoundingBox {
    fn of(cell: &Cell) -> BoundingBox {
        let d = cell.shrunk().dim();
        let mut lo = vec![f64::INFINITY; d];
        let mut hi = vec![f64::NEG_INFINITY; d];
        for v in cell.shrunk_vertices() {
            for k in 0..d {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        BoundingBox { lo, hi }
    }

    fn volume(&self) -> f64 {
        self.lo
            .iter()
            .zip(&self.hi)
            .map(|(l, h)| (h - l).max(0.0))
            .product()
    }

    fn contains(&self, x: &[f64]) -> bool {
        x.iter()
            .zip(self.lo.iter().zip(&self.hi))
            .all(|(v, (l, h))| l <= v && v <= h)
    }

    fn sample(&self, rng: &mut ChaCha8Rng, x: &mut [f64]) {
        for (k, v) in x.iter_mut().enumerate() {
            *v = self.lo[k] + (self.hi[k] - self.lo[k]) * rng.random::<f64>();
        }
    }
}

/// `count` starts i.i.d. uniform over the region, reproducible from `seed`, each with a heading
/// uniform in `[−π, π)` (drawn for every model, so the positions do not depend on the model).
pub(super) fn random_starts(
    scenario: &Scenario,
    random: RandomAgents,
) -> Vec<Result<AgentStart, AgentError>> {
    match random.region {
        StartRegion::Cells => union_starts(scenario, random),
        StartRegion::Tube => tube_starts(scenario, random),
    }
}

/// Uniform in the ball of radius ρ around `P_{0,0}` (tube certificates; validation refuses the
/// region otherwise, and here every agent then gets `sampling_failed`).
///
/// Sampling: a direction from `d` independent standard normals (normalized: uniform on the sphere)
/// and a radius `ρ U^{1/d}`, `U` uniform in `[0, 1)`; the density is then uniform in the ball.
fn tube_starts(scenario: &Scenario, random: RandomAgents) -> Vec<Result<AgentStart, AgentError>> {
    let (Some(rho), Some(first)) = (
        scenario.params().certificate.tube_radius(),
        scenario.segments().first(),
    ) else {
        let error = AgentError::new(
            AgentErrorCode::SamplingFailed,
            "random agents in the tube need a tube certificate",
        );
        return vec![Err(error); random.count];
    };
    let centre = first.first();
    let d = centre.len();
    let mut rng = ChaCha8Rng::seed_from_u64(random.seed);
    (0..random.count)
        .map(|_| {
            let start = sample_ball(&centre, rho, &mut rng).ok_or_else(|| {
                AgentError::new(
                    AgentErrorCode::SamplingFailed,
                    format!("no direction found in {MAX_BALL_ATTEMPTS} draws of {d} normals"),
                )
            })?;
            Ok(with_random_heading(start, &mut rng))
        })
        .collect()
}

/// Draws of a direction before giving up (a draw fails only when every normal is 0).
const MAX_BALL_ATTEMPTS: usize = 100;

/// A point uniform in the ball of radius `radius` around `centre`.
fn sample_ball(centre: &DVector<f64>, radius: f64, rng: &mut ChaCha8Rng) -> Option<DVector<f64>> {
    let d = centre.len();
    for _ in 0..MAX_BALL_ATTEMPTS {
        let dir = DVector::from_fn(d, |_, _| rng.sample::<f64, _>(StandardNormal));
        let norm = dir.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            continue;
        }
        let r = radius * rng.random::<f64>().powf(1.0 / d as f64);
        return Some(centre + dir * (r / norm));
    }
    None
}

/// Uniform over `∪_e X_{e,r}`.
///
/// Sampling: a cell `e` with probability ∝ the volume of its bounding box `R_e`, a point uniform in
/// `R_e`, kept if it lies in `X_{e,r}` and then with probability `1/k(x)`, `k(x)` the number of shrunk
/// cells containing it. The density of a kept point is `∝ Σ_e 1[x ∈ X_{e,r}] / k(x) = 1` on the union.
fn union_starts(scenario: &Scenario, random: RandomAgents) -> Vec<Result<AgentStart, AgentError>> {
    let cells = scenario.cells();
    let boxes: Vec<BoundingBox> = cells.iter().map(BoundingBox::of).collect();
    let cumulative: Vec<f64> = boxes
        .iter()
        .scan(0.0, |acc, b| {
            *acc += b.volume();
            Some(*acc)
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(random.seed);
    (0..random.count)
        .map(|_| {
            let start = sample_union(cells, &boxes, &cumulative, &mut rng)?;
            Ok(with_random_heading(start, &mut rng))
        })
        .collect()
}

fn sample_union(
    cells: &[Cell],
    boxes: &[BoundingBox],
    cumulative: &[f64],
    rng: &mut ChaCha8Rng,
) -> Result<DVector<f64>, AgentError> {
    let total = cumulative.last().copied().unwrap_or(0.0);
    let d = cells.first().map_or(0, |c| c.shrunk().dim());
    let mut x = vec![0.0; d];
    for _ in 0..MAX_BOX_ATTEMPTS {
        let pick = total * rng.random::<f64>();
        let e = cumulative
            .iter()
            .position(|&c| pick < c)
            .unwrap_or(cells.len().saturating_sub(1));
        let (Some(cell), Some(bbox)) = (cells.get(e), boxes.get(e)) else {
            break;
        };
        bbox.sample(rng, &mut x);
        if cell.shrunk().clearance(&x) < 0.0 {
            continue;
        }
        let k = cells
            .iter()
            .zip(boxes)
            .filter(|(c, b)| b.contains(&x) && c.shrunk().clearance(&x) >= 0.0)
            .count()
            .max(1);
        if k == 1 || rng.random::<f64>() * (k as f64) < 1.0 {
            return Ok(DVector::from_vec(x));
        }
    }
    Err(AgentError {
        code: AgentErrorCode::SamplingFailed,
        message: format!(
            "no random start found in {MAX_BOX_ATTEMPTS} draws: the cells fill too little of their bounding boxes"
        ),
    })
}

/// A random agent at `start` (no named cell), its heading drawn uniformly in `[−π, π)` from the
/// same stream as its start.
fn with_random_heading(start: DVector<f64>, rng: &mut ChaCha8Rng) -> AgentStart {
    let heading = std::f64::consts::PI * (2.0 * rng.random::<f64>() - 1.0);
    AgentStart {
        start,
        cell: None,
        heading,
        pushes: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::{bundle_of_controllers, StartError, Tracker};
    use crate::scenario::Parameters;
    use crate::synthesis::{Controller, Gain};
    use crate::testing::{polygon, scenario};
    use nalgebra::DMatrix;

    /// The start cell the runtime's tracker picks (method §6), or the per-agent error code.
    fn start_cell(s: &Scenario, a: &AgentStart) -> Result<usize, AgentErrorCode> {
        let controllers: Vec<Controller> = s
            .segments()
            .iter()
            .map(|seg| Controller {
                gain: Gain::from_g(-DMatrix::identity(2, 2), s.dynamics(), seg.degree()),
                gamma: 1.0,
            })
            .collect();
        let bundle = bundle_of_controllers(s, &controllers).unwrap();
        match Tracker::start(&bundle, a.start.as_slice(), a.cell) {
            Ok(t) => Ok(t.segment()),
            Err(StartError::OutsideCells(_)) => Err(AgentErrorCode::OutsideCells),
            Err(_) => Err(AgentErrorCode::StartOutsideCell),
        }
    }

    /// Two overlapping squares `[0,2]²` and `[1,3]×[0,2]`: the union is `[0,3]×[0,2]`.
    fn two_squares() -> Scenario {
        scenario(
            &[
                polygon(&[[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]),
                polygon(&[[1.0, 0.0], [3.0, 0.0], [3.0, 2.0], [1.0, 2.0]]),
            ],
            &[
                (&[&[0.5, 1.0], &[1.5, 1.0]], 1.0),
                (&[&[1.5, 1.0], &[2.5, 1.0]], 1.0),
            ],
            Parameters::default(),
        )
    }

    #[test]
    fn default_start_cell_is_the_lowest_index_containing_the_start() {
        let s = two_squares();
        let at = |x: f64, cell| AgentStart {
            start: DVector::from_vec(vec![x, 1.0]),
            cell,
            heading: 0.0,
            pushes: Vec::new(),
        };
        assert_eq!(start_cell(&s, &at(1.5, None)), Ok(0));
        assert_eq!(start_cell(&s, &at(2.5, None)), Ok(1));
        assert_eq!(start_cell(&s, &at(1.5, Some(1))), Ok(1));
        assert_eq!(
            start_cell(&s, &at(3.5, None)).unwrap_err(),
            AgentErrorCode::OutsideCells
        );
        assert_eq!(
            start_cell(&s, &at(0.5, Some(1))).unwrap_err(),
            AgentErrorCode::StartOutsideCell
        );
    }

    /// Tube starts: inside the ball of radius ρ around `P_{0,0}`, uniform in it (the share within
    /// `ρ/√2` is a half, the share of each quadrant a quarter), reproducible from the seed; without
    /// a tube certificate every agent gets `sampling_failed`.
    #[test]
    fn tube_starts_are_uniform_in_the_ball_around_the_first_control_point() {
        let rho = 0.4;
        let tube = scenario(
            &[polygon(&[[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])],
            &[(&[&[0.5, 1.0], &[1.5, 1.0]], 1.0)],
            Parameters {
                certificate: crate::scenario::Certificate::Tube { radius: rho },
                ..Parameters::default()
            },
        );
        let n = 20_000;
        let random = RandomAgents {
            count: n,
            seed: 5,
            region: StartRegion::Tube,
        };
        let starts: Vec<AgentStart> = random_starts(&tube, random)
            .into_iter()
            .map(|a| a.unwrap())
            .collect();
        let offsets: Vec<[f64; 2]> = starts
            .iter()
            .map(|a| [a.start[0] - 0.5, a.start[1] - 1.0])
            .collect();
        let radius = |o: &[f64; 2]| o[0].hypot(o[1]);
        assert!(offsets.iter().all(|o| radius(o) <= rho * (1.0 + 1e-12)));
        let share = |f: &dyn Fn(&[f64; 2]) -> bool| {
            offsets.iter().filter(|o| f(o)).count() as f64 / n as f64
        };
        let inner = share(&|o| radius(o) <= rho / 2f64.sqrt());
        assert!((inner - 0.5).abs() < 0.015, "{inner}");
        let quadrant = share(&|o| o[0] > 0.0 && o[1] > 0.0);
        assert!((quadrant - 0.25).abs() < 0.015, "{quadrant}");
        assert!(starts.iter().all(|a| start_cell(&tube, a) == Ok(0)));
        assert!(starts.iter().any(|a| a.heading < -3.0) && starts.iter().any(|a| a.heading > 3.0));
        assert_eq!(random_starts(&tube, random), random_starts(&tube, random));
        let cells = random_starts(&two_squares(), RandomAgents { count: 2, ..random });
        for a in cells {
            assert_eq!(a.unwrap_err().code, AgentErrorCode::SamplingFailed);
        }
    }

    /// Uniform over the union: the overlap `[1,2]×[0,2]` holds a third of the points, not a half
    /// (which sampling each cell equally without the `1/k` acceptance would give).
    #[test]
    fn random_starts_are_uniform_over_the_union() {
        let s = two_squares();
        let n = 30_000;
        let starts = random_starts(
            &s,
            RandomAgents {
                count: n,
                seed: 3,
                region: StartRegion::Cells,
            },
        );
        let xs: Vec<f64> = starts
            .iter()
            .map(|a| a.as_ref().unwrap().start[0])
            .collect();
        let frac =
            |lo: f64, hi: f64| xs.iter().filter(|&&x| lo <= x && x < hi).count() as f64 / n as f64;
        for (lo, hi) in [(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)] {
            let f = frac(lo, hi);
            assert!((f - 1.0 / 3.0).abs() < 0.015, "[{lo},{hi}): {f}");
        }
        let again = random_starts(
            &s,
            RandomAgents {
                count: n,
                seed: 3,
                region: StartRegion::Cells,
            },
        );
        assert_eq!(starts, again);
        let other = random_starts(
            &s,
            RandomAgents {
                count: n,
                seed: 4,
                region: StartRegion::Cells,
            },
        );
        assert_ne!(starts, other);
    }
}
