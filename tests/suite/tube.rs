//! Tube certificates (docs/method.md §7): worked example 3 to 1e-6, the document rules of the new
//! parameters, ids of documents that do not use them, and a property test of what a certified tube
//! cell promises on sampled states of its tube.

use nalgebra::DVector;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use splinetrack_core::error::ErrorCode;
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::{
    disturbance_speed, solve_cell, CellProblem, CellStatus, SynthesisSettings,
};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_scenario, CellReport, ScenarioDoc, SolveReport};

use crate::helpers::example;

fn validate(v: &Value) -> Result<Scenario, splinetrack_core::error::Invalid> {
    let doc: ScenarioDoc = serde_json::from_value(v.clone()).expect("a scenario document");
    validate_scenario(&doc, &Limits::default(), "")
}

fn solve_one(v: &Value) -> CellReport {
    let s = validate(v).expect("a valid scenario");
    let solution = splinetrack_core::synthesis::solve_scenario(&s, &SynthesisSettings::default());
    SolveReport::from(&solution).cells.remove(0)
}

/// Worked example 3: the rectangle and example 1's segment with a tube of 0.2 m.
fn example_3(params: Value) -> Value {
    let mut v = example("worked-example-3.json");
    v["parameters"] = params;
    v
}

#[test]
fn example_3_with_max_input_1_certifies_gamma_1_25() {
    let c = solve_one(&example("worked-example-3.json"));
    assert_eq!(
        c.status,
        splinetrack_documents::CellStatus::Certified,
        "{c:?}"
    );
    let gamma = c.gamma.unwrap();
    assert!((gamma - 1.25).abs() < 1e-6, "γ = {gamma}");
    let g = &c.gain.as_ref().unwrap().g;
    assert!(
        (g[0][0] + 1.25).abs() < 1e-6 && (g[1][1] + 1.25).abs() < 1e-6,
        "{g:?}"
    );
    assert!(
        c.binding.iter().any(|b| b.starts_with("max_input")),
        "{:?}",
        c.binding
    );
}

#[test]
fn example_3_with_max_speed_certifies_the_closed_form_rate() {
    let c = solve_one(&example_3(
        json!({"certificate": "tube", "tube_radius": 0.2, "max_speed": 1.2}),
    ));
    let want = (1.2 - 0.75 * 2f64.sqrt()) / 0.2;
    let gamma = c.gamma.unwrap();
    assert!((gamma - want).abs() < 1e-6, "γ = {gamma}, want {want}");
    assert!((want - 0.696699).abs() < 1e-6);
    assert_eq!(c.binding, vec!["max_speed"]);
}

#[test]
fn example_3_with_a_disturbance_is_infeasible_for_every_admissible_radius() {
    let shortest = 3.0 * 2f64.sqrt() / (1.2 - 0.1 * 2f64.sqrt());
    for rho in [0.02, 0.2, 0.35, 0.5] {
        let c = solve_one(&example_3(json!({
            "certificate": "tube", "tube_radius": rho, "max_speed": 1.2, "disturbance_bound": 0.1
        })));
        assert_eq!(
            c.status,
            splinetrack_documents::CellStatus::Infeasible,
            "ρ = {rho}: {c:?}"
        );
        let d = c.diagnosis.as_ref().unwrap();
        assert!(
            d.blocking.contains(&"disturbance_bound".to_string()),
            "{d:?}"
        );
        assert!(d.blocking.contains(&"max_speed".to_string()), "{d:?}");
        assert_eq!(
            d.required_tube_radius, None,
            "a larger tube does not help: {d:?}"
        );
        let t = d.shortest_duration.unwrap();
        assert!(
            t >= shortest - 1e-6 && t - shortest < 1e-6,
            "ρ = {rho}: T* = {t} vs {shortest}"
        );
        assert!(d.message.contains("does not help"), "{}", d.message);
    }
    // a larger radius fails containment: refused, naming the control point and the wall
    let e = validate(&example_3(json!({
        "certificate": "tube", "tube_radius": 0.51, "max_speed": 1.2, "disturbance_bound": 0.1
    })))
    .unwrap_err();
    let first = &e.errors()[0];
    assert_eq!(first.code, ErrorCode::TubeOutsideCell);
    assert_eq!(first.pointer, "/segments/0/control_points/0");
    assert!(
        first.message.contains("wall 3") && first.message.contains("0.500 m"),
        "{first:?}"
    );
}

#[test]
fn a_larger_radius_helps_only_against_the_gain_bound() {
    // no input or speed bound: only k̄ caps the rate, and (T1) needs ρ ≥ β/k̄
    let beta = 2.0 * 2f64.sqrt();
    let c = solve_one(&example_3(json!({
        "certificate": "tube", "tube_radius": 0.2, "disturbance_bound": 2.0
    })));
    assert_eq!(
        c.status,
        splinetrack_documents::CellStatus::Infeasible,
        "{c:?}"
    );
    let d = c.diagnosis.unwrap();
    let r = d.required_tube_radius.expect("a larger tube helps");
    assert!(r >= beta / 10.0 && r < beta / 10.0 * 1.01, "ρ = {r}");
    let k = d.required_max_gain.expect("a larger gain helps");
    assert!(k >= beta / 0.2 && k < beta / 0.2 * 1.01, "k̄ = {k}");
    let fixed = solve_one(&example_3(json!({
        "certificate": "tube", "tube_radius": r, "disturbance_bound": 2.0
    })));
    assert_eq!(fixed.status, splinetrack_documents::CellStatus::Certified);
}

#[test]
fn the_new_parameters_are_checked() {
    let errors = |params: Value| -> Vec<(ErrorCode, String)> {
        validate(&example_3(params))
            .unwrap_err()
            .into_errors()
            .into_iter()
            .map(|e| (e.code, e.pointer))
            .collect()
    };
    assert_eq!(
        errors(json!({"certificate": "tube"})),
        vec![(ErrorCode::TooSmall, "/parameters/tube_radius".into())]
    );
    assert_eq!(
        errors(json!({"tube_radius": 0.2})),
        vec![(ErrorCode::OutOfRange, "/parameters/tube_radius".into())]
    );
    assert_eq!(
        errors(json!({"certificate": "cell", "tube_radius": 0.2})),
        vec![(ErrorCode::OutOfRange, "/parameters/tube_radius".into())]
    );
    assert_eq!(
        errors(json!({"certificate": "tube", "tube_radius": 0.2, "barrier_rate": 20})),
        vec![(ErrorCode::OutOfRange, "/parameters/barrier_rate".into())]
    );
    assert_eq!(
        errors(json!({"certificate": "tube", "tube_radius": 0})),
        vec![(ErrorCode::NonPositive, "/parameters/tube_radius".into())]
    );
    assert_eq!(
        errors(json!({"max_speed": -1})),
        vec![(ErrorCode::NonPositive, "/parameters/max_speed".into())]
    );
    let doc = example_3(json!({"certificate": "spiral", "tube_radius": 0.2}));
    assert!(serde_json::from_value::<ScenarioDoc>(doc).is_err());
}

#[test]
fn documents_without_the_new_fields_keep_their_ids() {
    // the id the solve result of worked example 1 has carried since before tube certificates
    let s = validate(&example("worked-example-1.json")).unwrap();
    assert_eq!(
        s.id(),
        "6fa3d98172509bc4cf720940252e8175f992abcc3c43b8d3316323f0d6424f4d"
    );
    let mut v = example("worked-example-1.json");
    v["parameters"]["certificate"] = json!("cell");
    assert_eq!(validate(&v).unwrap().id(), s.id());
    v["parameters"]["max_speed"] = json!(100);
    assert_ne!(validate(&v).unwrap().id(), s.id());
    let tube = validate(&example("worked-example-3.json")).unwrap();
    let mut wider = example("worked-example-3.json");
    wider["parameters"]["tube_radius"] = json!(0.25);
    assert_ne!(validate(&wider).unwrap().id(), tube.id());
    assert_ne!(tube.cell_key(0), validate(&wider).unwrap().cell_key(0));
}

#[test]
fn max_speed_with_the_cell_certificate_bounds_the_speed_over_the_cell() {
    // example 1 with max_speed instead of max_input: the fastest velocity control point is 0.75√2,
    // and the error reaches the cell's far corner; a certified gain keeps ‖u‖ ≤ v̄ at every vertex triple
    let mut v = example("worked-example-1.json");
    v["parameters"] = json!({"max_speed": 8.0});
    let s = validate(&v).unwrap();
    let sol = solve_cell(
        &CellProblem::from_scenario(&s, 0),
        &SynthesisSettings::default(),
    );
    assert_eq!(sol.status, CellStatus::Certified, "{sol:?}");
    assert!(
        sol.binding.iter().any(|b| b.to_string() == "max_speed"),
        "{:?}",
        sol.binding
    );
    let gain = sol.gain.unwrap();
    let cell = &s.cells()[0];
    let seg = &s.segments()[0];
    let mut worst: f64 = 0.0;
    let mut vs: Vec<DVector<f64>> = seg
        .derivative_points(1)
        .column_iter()
        .map(|c| c.into_owned())
        .collect();
    vs.push(DVector::zeros(2));
    for x in cell.shrunk_vertices() {
        for p in seg.points().column_iter() {
            for vel in &vs {
                let mut xp = DVector::zeros(2 * (seg.degree() + 1));
                xp.rows_mut(0, 2).copy_from(&p);
                xp.rows_mut(2, 2).copy_from(vel);
                worst = worst.max(gain.input(x, &xp).norm());
            }
        }
    }
    assert!(worst <= 8.0 * (1.0 + 1e-7), "‖u‖ = {worst}");
    assert!(
        worst >= 8.0 * (1.0 - 1e-5),
        "the bound binds: ‖u‖ = {worst}"
    );
}

/// A random tube scenario of one cell: a 2-D polygon or a 3-D box cut by random planes, drift `A`,
/// a `B` with one input more than the dimension half of the time, and every bound.
fn random_tube_scenario(seed: u64) -> Value {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = if rng.random_bool(0.5) { 2 } else { 3 };
    let m = if rng.random_bool(0.5) { d } else { d + 1 };
    // the cell: [0, 4] × [0, 2] (× [0, 2]) with two random cuts of the corners
    let mut normals: Vec<Vec<f64>> = Vec::new();
    let mut offsets: Vec<f64> = Vec::new();
    let size = [4.0, 2.0, 2.0];
    for k in 0..d {
        let mut n = vec![0.0; d];
        n[k] = 1.0;
        normals.push(n.clone());
        offsets.push(size[k]);
        n[k] = -1.0;
        normals.push(n);
        offsets.push(0.0);
    }
    for _ in 0..2 {
        let n: Vec<f64> = (0..d).map(|_| rng.random_range(-1.0..1.0)).collect();
        let norm = n.iter().map(|c| c * c).sum::<f64>().sqrt();
        let n: Vec<f64> = n.iter().map(|c| c / norm).collect();
        let centre: f64 = n.iter().zip(&size).map(|(a, s)| a * s / 2.0).sum();
        offsets.push(centre + rng.random_range(0.7..1.2));
        normals.push(n);
    }
    // a segment through the middle, its control points near the centre line
    let degree = rng.random_range(1..=3);
    let points: Vec<Vec<f64>> = (0..=degree)
        .map(|i| {
            let t = i as f64 / degree as f64;
            (0..d)
                .map(|k| {
                    if k == 0 {
                        1.3 + 1.4 * t
                    } else {
                        size[k] / 2.0 + rng.random_range(-0.15..0.15)
                    }
                })
                .collect()
        })
        .collect();
    let a: Vec<Vec<f64>> = (0..d)
        .map(|_| (0..d).map(|_| rng.random_range(-0.3..0.3)).collect())
        .collect();
    let b: Vec<Vec<f64>> = (0..d)
        .map(|r| {
            (0..m)
                .map(|c| {
                    if r == c {
                        1.0
                    } else {
                        rng.random_range(-0.3..0.3)
                    }
                })
                .collect()
        })
        .collect();
    json!({
        "dynamics": {"a": a, "b": b},
        "cells": [{"halfspaces": {"normals": normals, "offsets": offsets}}],
        "segments": [{"control_points": points, "duration": rng.random_range(3.0..8.0)}],
        "parameters": {
            "certificate": "tube",
            "tube_radius": rng.random_range(0.1..0.4),
            "max_gain": rng.random_range(4.0..15.0),
            "max_input": rng.random_range(1.5..4.0),
            "max_speed": rng.random_range(2.0..5.0),
            "disturbance_bound": rng.random_range(0.0..0.15),
        }
    })
}

/// The worst margins, over sampled states of the tube, of `|u_j| ≤ ū`, `‖u‖₂ ≤ v̄` (anywhere in the
/// tube, with any reference point and velocity of the hulls) and `d/dt ‖e‖² ≤ 0` on `‖e‖ = ρ`
/// under every vertex of the disturbance box. `None` when the cell does not certify.
fn tube_margins(v: &Value, seed: u64) -> Option<(f64, f64, f64)> {
    let s = validate(v).ok()?;
    let sol = solve_cell(
        &CellProblem::from_scenario(&s, 0),
        &SynthesisSettings::default(),
    );
    if sol.status != CellStatus::Certified {
        return None;
    }
    let gain = sol.gain.unwrap();
    let (seg, par, dy) = (&s.segments()[0], s.params(), s.dynamics());
    let (d, m) = (dy.dim(), dy.inputs());
    let rho = par.certificate.tube_radius().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7b5e);
    let cps: Vec<DVector<f64>> = seg.points().column_iter().map(|c| c.into_owned()).collect();
    let mut vels: Vec<DVector<f64>> = seg
        .derivative_points(1)
        .column_iter()
        .map(|c| c.into_owned())
        .collect();
    vels.push(DVector::zeros(d));
    let convex = |rng: &mut ChaCha8Rng, pts: &[DVector<f64>]| -> DVector<f64> {
        if rng.random_bool(0.5) {
            return pts[rng.random_range(0..pts.len())].clone();
        }
        let w: Vec<f64> = pts.iter().map(|_| rng.random_range(0.0..1.0)).collect();
        let total: f64 = w.iter().sum();
        pts.iter()
            .zip(&w)
            .fold(DVector::zeros(d), |acc, (p, wi)| acc + p * (*wi / total))
    };
    let vertices: Vec<DVector<f64>> = (0..1u32 << m)
        .map(|bits| {
            DVector::from_fn(m, |j, _| {
                if (bits >> j) & 1 == 1 {
                    par.disturbance_bound
                } else {
                    -par.disturbance_bound
                }
            })
        })
        .collect();
    let (mut input, mut speed, mut tube) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    for _ in 0..300 {
        let dir = DVector::from_fn(d, |_, _| rng.random_range(-1.0..1.0));
        let dir = dir.normalize();
        let on_sphere = &dir * rho;
        let inside = &dir * (rho * rng.random_range(0.0..1.0f64).powf(1.0 / d as f64));
        let (p, vel) = (convex(&mut rng, &cps), convex(&mut rng, &vels));
        for e in [&on_sphere, &inside] {
            let x = e + &p;
            let mut xp = DVector::zeros(d * (seg.degree() + 1));
            xp.rows_mut(0, d).copy_from(&p);
            xp.rows_mut(d, d).copy_from(&vel);
            let u = gain.input(&x, &xp);
            if let Some(umax) = par.max_input {
                input = input.min((umax - u.amax()) / umax);
            }
            if let Some(vmax) = par.max_speed {
                speed = speed.min((vmax - u.norm()) / vmax);
            }
        }
        // ė = G e + B w on the sphere, for every vertex w of the box
        for w in &vertices {
            let edot: DVector<f64> = &gain.g * &on_sphere + dy.b() * w;
            tube = tube.min(-2.0 * on_sphere.dot(&edot) / (rho * rho).max(1e-12));
        }
    }
    // the certificate's own numbers agree: γρ ≥ β
    let beta = disturbance_speed(dy, par.disturbance_bound);
    assert!(sol.gamma.unwrap() * rho >= beta * (1.0 - 1e-7));
    Some((input, speed, tube))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn certified_tubes_keep_their_promises(seed in any::<u64>()) {
        if let Some((input, speed, tube)) = tube_margins(&random_tube_scenario(seed), seed) {
            prop_assert!(input >= -1e-6, "|u_j| > ū by {input}");
            prop_assert!(speed >= -1e-6, "‖u‖ > v̄ by {speed}");
            prop_assert!(tube >= -1e-6, "d/dt ‖e‖² > 0 on the tube's boundary by {tube}");
        }
    }
}

#[test]
fn most_random_tubes_certify_so_the_property_test_tests_something() {
    let (mut certified, mut three_d) = (0, 0);
    for seed in 0..40u64 {
        let v = random_tube_scenario(seed);
        if tube_margins(&v, seed).is_some() {
            certified += 1;
            three_d += usize::from(
                v["cells"][0]["halfspaces"]["normals"][0]
                    .as_array()
                    .unwrap()
                    .len()
                    == 3,
            );
        }
    }
    assert!(
        certified >= 15,
        "only {certified} of 40 random tubes certified"
    );
    assert!(three_d >= 5, "only {three_d} certified 3-D tubes");
}
