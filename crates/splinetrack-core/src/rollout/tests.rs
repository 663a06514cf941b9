//! The switching rule of a tube certificate (method §7) against the cell certificate's (§6), on
//! agents placed exactly where the rules differ.

use nalgebra::{DMatrix, DVector};

use super::*;
use crate::dynamics::Dynamics;
use crate::scenario::{Certificate, Parameters, Scenario};
use crate::synthesis::{Controller, Gain};
use crate::testing::{polygon, scenario};

const RHO: f64 = 0.3;

/// Two straight segments through (3.5, 1); cell 1's bottom wall `y = 0.7` lies exactly ρ below
/// the switching point, so an agent ρ below the route reaches that wall when its reference
/// reaches the switching point.
fn corridor(certificate: Certificate) -> Scenario {
    let params = Parameters {
        certificate,
        ..Parameters::default()
    };
    scenario(
        &[
            polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]),
            polygon(&[[3.0, 0.7], [7.0, 0.7], [7.0, 2.0], [3.0, 2.0]]),
        ],
        &[
            (&[&[0.5, 1.0], &[3.5, 1.0]], 3.0),
            (&[&[3.5, 1.0], &[6.5, 1.0]], 3.0),
        ],
        params,
    )
}

/// `G = 0`: `u = ṗ`, so the error keeps its initial value exactly (and at rest the agent stays).
fn feed_forward(s: &Scenario) -> Vec<Controller> {
    let gain = Gain::from_g(DMatrix::zeros(2, 2), &Dynamics::single_integrator(2), 1);
    vec![Controller { gain, gamma: 0.0 }; s.cells().len()]
}

/// One agent `(1 + excess) ρ` below the route's start, simulated for 5 s.
fn below_the_route(s: &Scenario, excess: f64) -> AgentOutcome {
    let spec = RolloutSpec {
        agents: vec![AgentStart {
            start: DVector::from_vec(vec![0.5, 1.0 - RHO * (1.0 + excess)]),
            cell: None,
            heading: 0.0,
            pushes: Vec::new(),
        }],
        random: None,
        dt: 0.01,
        horizon: 5.0,
        noise: None,
        model: Model::Integrator,
        sample_every: 100,
        monitor: false,
        control: Default::default(),
        clock: Default::default(),
    };
    simulate_on(s, &feed_forward(s), &spec, 1, &Cancel::never())
        .expect("never cancelled")
        .agents
        .remove(0)
}

/// `‖e‖ = ρ (1 + 10⁻¹⁰)`: 3·10⁻¹¹ m outside `X_{1,r}` at `τ = T_0`, within the tube certificate's
/// tolerance of `10⁻⁹ L`: it switches at once. The cell certificate keeps the exact test: that
/// agent is outside the next cell, rests at the switching point and never switches.
#[test]
fn on_the_tube_boundary_a_tube_certificate_switches_at_once_and_a_cell_certificate_waits() {
    let tube = corridor(Certificate::Tube { radius: RHO });
    let a = below_the_route(&tube, 1e-10);
    assert!(a.error.is_none(), "{:?}", a.error);
    assert_eq!(a.started_in_tube, Some(true));
    assert_eq!(a.tube_held, Some(true), "max error {}", a.max_error);
    assert_eq!(a.switches.len(), 1, "{:?}", a.switches);
    assert!((a.switches[0].t - 3.0).abs() < 1e-6, "{:?}", a.switches);

    let cell = corridor(Certificate::Cell);
    let a = below_the_route(&cell, 1e-10);
    assert!(a.switches.is_empty(), "{:?}", a.switches);
    assert_eq!((a.started_in_tube, a.tube_held), (None, None));
    assert!(!a.arrived);

    // farther out than the tolerance, the tube certificate waits too: that agent is outside
    // its tube, and says so
    let a = below_the_route(&tube, 1e-3);
    assert!(a.switches.is_empty(), "{:?}", a.switches);
    assert_eq!(a.started_in_tube, Some(false));
    assert_eq!(a.tube_held, Some(false));
    assert!((a.max_error - 1.001 * RHO).abs() < 1e-9, "{}", a.max_error);
}

/// The summary counts the tube flags of simulated agents, only for tube certificates.
#[test]
fn the_summary_counts_tubes_only_for_tube_certificates() {
    let tube = corridor(Certificate::Tube { radius: RHO });
    let spec = |starts: &[[f64; 2]]| RolloutSpec {
        agents: starts
            .iter()
            .map(|x| AgentStart {
                start: DVector::from_column_slice(x),
                cell: None,
                heading: 0.0,
                pushes: Vec::new(),
            })
            .collect(),
        random: None,
        dt: 0.05,
        horizon: 1.0,
        noise: None,
        model: Model::Integrator,
        sample_every: 10,
        monitor: false,
        control: Default::default(),
        clock: Default::default(),
    };
    // on the route, 0.4 m off it, and outside every cell (not simulated, not counted)
    let starts = [[1.0, 1.0], [1.0, 1.4], [-1.0, 1.0]];
    let out = simulate_on(
        &tube,
        &feed_forward(&tube),
        &spec(&starts),
        1,
        &Cancel::never(),
    )
    .unwrap();
    assert_eq!(out.summary.agents, 2);
    assert_eq!(out.summary.started_in_tube, Some(1));
    assert_eq!(out.summary.tube_held, Some(1));
    assert!((out.summary.max_error.unwrap() - 0.4).abs() < 1e-9);
    assert_eq!(out.agents[2].started_in_tube, None);
    let cell = corridor(Certificate::Cell);
    let out = simulate_on(
        &cell,
        &feed_forward(&cell),
        &spec(&starts),
        1,
        &Cancel::never(),
    )
    .unwrap();
    assert_eq!(out.summary.started_in_tube, None);
    assert_eq!(out.summary.tube_held, None);
}
