//! Random cells and segments for property tests, from a seed (reproducible on every machine).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

/// A random convex polygon (points on an ellipse at sorted random angles), a Bézier segment of
/// degree 1..=4 whose control points lie well inside it, and random parameters.
pub fn random_cell_scenario(seed: u64, with_dynamics: bool) -> Value {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let k = rng.random_range(3..=8);
    let (cx, cy) = (rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
    let (ax, ay) = (rng.random_range(1.0..4.0), rng.random_range(1.0..4.0));
    let rot: f64 = rng.random_range(0.0..std::f64::consts::PI);
    let mut angles: Vec<f64> = (0..k)
        .map(|i| (i as f64 + rng.random_range(0.1..0.9)) * std::f64::consts::TAU / k as f64)
        .collect();
    angles.sort_by(f64::total_cmp);
    let verts: Vec<[f64; 2]> = angles
        .iter()
        .map(|a| {
            let (x, y) = (ax * a.cos(), ay * a.sin());
            [
                cx + x * rot.cos() - y * rot.sin(),
                cy + x * rot.sin() + y * rot.cos(),
            ]
        })
        .collect();
    let n = rng.random_range(1..=4);
    // control points: random convex combinations of the vertices, pulled towards the centroid
    let centroid = verts.iter().fold([0.0, 0.0], |c, v| {
        [c[0] + v[0] / k as f64, c[1] + v[1] / k as f64]
    });
    let pts: Vec<[f64; 2]> = (0..=n)
        .map(|_| {
            let w: Vec<f64> = (0..k)
                .map(|_| rng.random_range(0.0..1.0f64).powi(3))
                .collect();
            let s: f64 = w.iter().sum();
            let p = verts.iter().zip(&w).fold([0.0, 0.0], |acc, (v, wi)| {
                [acc[0] + v[0] * wi / s, acc[1] + v[1] * wi / s]
            });
            let t = rng.random_range(0.3..0.9);
            [
                centroid[0] + t * (p[0] - centroid[0]),
                centroid[1] + t * (p[1] - centroid[1]),
            ]
        })
        .collect();
    let mut params = json!({
        "max_gain": rng.random_range(2.0..20.0),
        "barrier_rate": rng.random_range(1.0..30.0),
    });
    if rng.random_bool(0.5) {
        params["max_input"] = json!(rng.random_range(2.0..20.0));
    }
    if rng.random_bool(0.3) {
        params["disturbance_bound"] = json!(rng.random_range(0.0..0.5));
    }
    let mut doc = json!({
        "cells": [{"vertices": verts}],
        "segments": [{"control_points": pts, "duration": rng.random_range(0.5..6.0)}],
        "parameters": params,
    });
    if with_dynamics {
        let a: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..2).map(|_| rng.random_range(-1.0..1.0)).collect())
            .collect();
        let m = rng.random_range(2..=3);
        let b: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..m).map(|_| rng.random_range(-1.5..1.5)).collect())
            .collect();
        doc["dynamics"] = json!({"a": a, "b": b});
    }
    doc
}
