//! The certificate of method §3, checked from outside the synthesis:
//! - the theorem: the reduced SDP and the unreduced LMI in `z = (x, x_p)` give the same rate;
//! - every certified cell keeps `ḣ_i + α h_i ≥ 0`, `V̇ + 2γV ≤ 0` and `|u| ≤ ū` on sampled states.

use nalgebra::DVector;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::crosscheck::unreduced_rate;
use splinetrack_core::synthesis::{solve_cell, CellProblem, CellStatus, SynthesisSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_scenario, ScenarioDoc};

fn scenario(seed: u64, with_dynamics: bool) -> Option<Scenario> {
    let doc: ScenarioDoc = serde_json::from_value(crate::helpers::random::random_cell_scenario(
        seed,
        with_dynamics,
    ))
    .unwrap();
    validate_scenario(&doc, &Limits::default(), "").ok()
}

#[test]
fn reduced_and_unreduced_problems_give_the_same_rate() {
    let settings = SynthesisSettings {
        diagnose: false,
        ..SynthesisSettings::default()
    };
    let (mut compared, mut inaccurate) = (0, 0);
    for seed in 0..40u64 {
        let Some(mut s) = scenario(seed, false) else {
            continue;
        };
        // the unreduced problem here has no input bound or disturbance: drop them from both
        let doc: ScenarioDoc = {
            let mut v = crate::helpers::random::random_cell_scenario(seed, false);
            v["parameters"]
                .as_object_mut()
                .unwrap()
                .retain(|k, _| k == "max_gain" || k == "barrier_rate");
            serde_json::from_value(v).unwrap()
        };
        s = validate_scenario(&doc, &Limits::default(), "").unwrap_or(s);
        let reduced = solve_cell(&CellProblem::from_scenario(&s, 0), &settings);
        let unreduced = unreduced_rate(&CellProblem::from_scenario(&s, 0));
        match (reduced.status, unreduced) {
            // the reduced optimum is feasible for the unreduced problem: never worse
            (CellStatus::Certified, None) => {
                panic!("seed {seed}: reduced certified, unreduced infeasible")
            }
            (CellStatus::Certified, Some((g, _))) if g < reduced.gamma.unwrap() - 1e-4 => {
                panic!(
                    "seed {seed}: unreduced {g} below reduced {:?}",
                    reduced.gamma
                )
            }
            // where the unreduced answer is honest, the rates agree (or both are infeasible)
            (status, Some((g, residual))) if residual <= 1e-7 * g.abs().max(1.0) => {
                let gr = if status == CellStatus::Certified {
                    reduced.gamma.unwrap()
                } else {
                    0.0
                };
                assert!(status != CellStatus::NumericalFailure, "seed {seed}");
                assert!(
                    (gr - g.max(0.0)).abs() <= 1e-4 * gr.max(1.0),
                    "seed {seed}: reduced {gr} vs unreduced {g}"
                );
                compared += 1;
            }
            (CellStatus::Infeasible, None) => compared += 1,
            (_, Some(_)) => inaccurate += 1,
            (status, None) => panic!("seed {seed}: reduced {status:?}, unreduced infeasible"),
        }
    }
    eprintln!("compared {compared}, unreduced inaccurate {inaccurate}");
    assert!(
        compared >= 20,
        "only {compared} cells compared ({inaccurate} unreduced answers violate their LMI)"
    );
}

/// States the certificate speaks of: x ∈ X_r, p ∈ 𝒫₀, v ∈ 𝒫₁ (or co(𝒫₁ ∪ {0}) for inputs), and the
/// worst disturbance; returns the worst (most negative) margins of the three conditions.
fn sampled_margins(s: &Scenario, seed: u64) -> Option<(f64, f64, f64)> {
    let sol = solve_cell(
        &CellProblem::from_scenario(s, 0),
        &SynthesisSettings {
            diagnose: false,
            ..Default::default()
        },
    );
    if sol.status != CellStatus::Certified {
        return None;
    }
    let (gain, gamma) = (sol.gain.unwrap(), sol.gamma.unwrap());
    let (cell, seg, par, dy) = (&s.cells()[0], &s.segments()[0], s.params(), s.dynamics());
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let convex = |rng: &mut ChaCha8Rng, pts: &[DVector<f64>]| -> DVector<f64> {
        // vertices half of the time, random convex combinations otherwise
        if rng.random_bool(0.5) {
            return pts[rng.random_range(0..pts.len())].clone();
        }
        let w: Vec<f64> = pts.iter().map(|_| rng.random_range(0.0..1.0)).collect();
        let s: f64 = w.iter().sum();
        pts.iter()
            .zip(&w)
            .fold(DVector::zeros(pts[0].len()), |acc, (p, wi)| {
                acc + p * (*wi / s)
            })
    };
    let verts = cell.shrunk_vertices();
    let cps: Vec<DVector<f64>> = seg.points().column_iter().map(|c| c.into_owned()).collect();
    let d1: Vec<DVector<f64>> = seg
        .derivative_points(1)
        .column_iter()
        .map(|c| c.into_owned())
        .collect();
    let mut d1z = d1.clone();
    d1z.push(DVector::zeros(2));
    let (mut barrier, mut clf, mut input) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let f = cell.shrunk().normals();
    let g = cell.shrunk().offsets();
    let m = dy.inputs();
    for k in 0..400 {
        let x = convex(&mut rng, verts);
        let resting = k % 4 == 0;
        let (p, v) = if resting {
            (seg.last(), DVector::zeros(2))
        } else {
            (convex(&mut rng, &cps), convex(&mut rng, &d1))
        };
        let mut xp = DVector::zeros(2 * (seg.degree() + 1));
        xp.rows_mut(0, 2).copy_from(&p);
        xp.rows_mut(2, 2).copy_from(&v);
        let u = gain.input(&x, &xp);
        let e = &x - &p;
        // V̇ + 2γV with w = 0
        let xdot = dy.a() * &x + dy.b() * &u;
        clf = clf.min(
            -(2.0 * e.dot(&(&xdot - &v)) + 2.0 * gamma * e.norm_squared())
                / (1.0 + e.norm_squared()),
        );
        for i in 0..f.nrows() {
            let fi: DVector<f64> = f.row(i).transpose();
            // the worst disturbance in the ∞-ball: w = w̄ sign(Bᵀf)
            let btf = dy.b().transpose() * &fi;
            let w = btf.map(|c| par.disturbance_bound * c.signum());
            let xdot_w = &xdot + dy.b() * &w;
            let h = g[i] - fi.dot(&x);
            barrier = barrier.min(
                (-fi.dot(&xdot_w) + par.barrier_rate * h)
                    / (par.barrier_rate * g[i].abs()).max(1.0),
            );
        }
        if let Some(umax) = par.max_input {
            let v0 = convex(&mut rng, &d1z);
            xp.rows_mut(2, 2).copy_from(&v0);
            let u0 = gain.input(&x, &xp);
            for j in 0..m {
                input = input.min((umax - u0[j].abs()) / umax.max(1.0));
            }
        }
    }
    Some((barrier, clf, input))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn certified_cells_keep_their_promises(seed in any::<u64>(), with_dynamics in any::<bool>()) {
        if let Some(s) = scenario(seed, with_dynamics) {
            if let Some((barrier, clf, input)) = sampled_margins(&s, seed) {
                prop_assert!(barrier >= -1e-6, "ḣ + αh < 0 by {barrier}");
                prop_assert!(clf >= -1e-6, "V̇ + 2γV > 0 by {clf}");
                prop_assert!(input >= -1e-6, "|u| > ū by {input}");
            }
        }
    }
}

#[test]
fn most_random_cells_certify_so_the_property_test_tests_something() {
    let certified = (0..30u64)
        .filter_map(|seed| scenario(seed, false))
        .filter_map(|s| sampled_margins(&s, 1))
        .count();
    assert!(
        certified >= 10,
        "only {certified} of 30 random cells certified"
    );
}

/// A cell is solved in its own frame: the same cell far from the origin gets the same rate, to
/// the last digits, wherever it lies (in world coordinates the conditions' terms grow with the
/// distance and their differences lose digits: at 10⁴ m the rate differed in its fifth digit).
#[test]
fn a_cell_certifies_the_same_wherever_it_lies() {
    let solve = |shift: [f64; 2]| {
        let mut doc = crate::helpers::example("worked-example-1.json");
        for at in ["/cells/0/vertices", "/segments/0/control_points"] {
            for p in doc.pointer_mut(at).unwrap().as_array_mut().unwrap() {
                p[0] = (p[0].as_f64().unwrap() + shift[0]).into();
                p[1] = (p[1].as_f64().unwrap() + shift[1]).into();
            }
        }
        let s = crate::helpers::scenario_of(&doc);
        solve_cell(
            &CellProblem::from_scenario(&s, 0),
            &SynthesisSettings::default(),
        )
    };
    let home = solve([0.0, 0.0]);
    assert_eq!(home.status, CellStatus::Certified);
    let (g0, k0) = (home.gamma.unwrap(), home.gain.as_ref().unwrap().g.clone());
    for shift in [[228.0, 0.0], [1e4, -1e4], [-3e5, 7e4], [1e6, 1e6]] {
        let far = solve(shift);
        assert_eq!(far.status, CellStatus::Certified, "at {shift:?}");
        let g = far.gamma.unwrap();
        assert!(
            (g - g0).abs() <= 1e-9 * g0,
            "γ {g} at {shift:?}, {g0} at the origin"
        );
        // G's entries along directions no constraint binds are not unique (any value in a range
        // certifies): they may move with the last digits of the data, within the solver's tolerance
        let k = &far.gain.as_ref().unwrap().g;
        assert!((k - &k0).amax() <= 1e-5, "G at {shift:?}: {k} against {k0}");
    }
}
