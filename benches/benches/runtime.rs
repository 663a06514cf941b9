//! The runtime's step against an online CBF-QP safety filter over the same walls, in the same run.
//!
//! The figure-eight (10 cells) is solved once; a robot is then run by the tracker along the whole
//! route at 100 Hz (u held over each period, `splinetrack_benches::ClosedLoop`), and its
//! measurements, commands and active cells are recorded. Timed, per step:
//!
//! - `runtime/step`: `Tracker::step` on the recorded measurements in order, cyclically. The
//!   tracker is restarted (cloned from the start) at the end of the route, outside the timing.
//! - `runtime/cbf_qp_step`: for the same measurement and the runtime's command as the nominal one,
//!   `min ‖u − u_nom‖² s.t. ḣ_i + α h_i ≥ 0` over the walls of the active cell, a new Clarabel
//!   solver set up and solved each step (`splinetrack_benches::CbfFilter::solve`). What does not
//!   depend on the measurement is built once, outside the timing.
//! - `runtime/cbf_qp_step_warm`: the same filter with one solver per cell kept between steps,
//!   updating only `q` and `b` (the cheapest way to run it with Clarabel).
//!
//! The filter alone is timed (not the nominal command it filters). Every step's QP is solved once
//! outside the timing and must come back `Solved`; how often the filter changed the certified
//! command is printed. At the end the ratios of the medians are printed from criterion's
//! estimates of this run (`target/criterion/runtime/*/new/estimates.json`).
//!
//! `cargo bench -p splinetrack-benches --bench runtime` (1 s warm-up, 3 s measurement by default
//! here; criterion's command-line options override them).

use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime};

use criterion::{criterion_group, criterion_main, Criterion};
use splinetrack_benches::{example_scenario, CbfFilter, ClosedLoop};
use splinetrack_core::runtime::Tracker;
use splinetrack_core::synthesis::{solve_scenario, SynthesisSettings};

const DT: f64 = 0.01;
const START: [f64; 2] = [-3.7, -2.9];

fn bench(c: &mut Criterion) {
    let began = SystemTime::now();
    let scenario = example_scenario("figure-eight.json");
    let solution = solve_scenario(&scenario, &SynthesisSettings::default());
    let bundle =
        splinetrack_core::runtime::bundle(&scenario, &solution).expect("every cell certified");
    let run = ClosedLoop::record(&bundle, &START, DT, 100_000);
    let fresh = Tracker::start(&bundle, &START, None).expect("the start is in cell 0");
    let (m, steps) = (bundle.inputs(), run.len());

    // the replay reproduces the recorded commands exactly (so the timed loop does the same work)
    let mut tracker = fresh.clone();
    let mut u = vec![0.0; m];
    for k in 0..steps {
        tracker
            .step(DT, run.state(k), &mut u)
            .expect("a valid step");
        assert_eq!(u, run.command(k), "step {k}");
    }

    // every step's QP, once: solved, and how often it changes the certified command
    let alpha = scenario.params().barrier_rate;
    let filter = CbfFilter::new(&bundle, alpha);
    let mut warm = filter.warm();
    let (mut changed, mut iterations, mut worst) = (0, 0u64, f64::NEG_INFINITY);
    for k in 0..steps {
        let (leg, x, u_nom) = (run.legs[k], run.state(k), run.command(k));
        worst = worst.max(filter.violation(leg, x, u_nom));
        let out = filter.solve(leg, x, u_nom, &mut u);
        assert_eq!(
            out.status,
            clarabel::solver::SolverStatus::Solved,
            "step {k}"
        );
        assert!(filter.violation(leg, x, &u) < 1e-7, "step {k}: infeasible");
        iterations += u64::from(out.iterations);
        let moved = u
            .iter()
            .zip(u_nom)
            .any(|(a, b)| (a - b).abs() > 1e-6 * (1.0 + b.abs()));
        changed += usize::from(moved);
        let again = warm.solve(leg, x, u_nom, &mut u);
        assert_eq!(again.status, clarabel::solver::SolverStatus::Solved);
    }
    println!(
        "runtime: {steps} steps over {} cells (dt {DT} s, α {alpha}); the QP solved every step in \
         {:.1} iterations on average and changed the certified command at {changed} steps; \
         the largest f_iᵀBu_nom − b_i was {worst:.3e}",
        bundle.legs().len(),
        iterations as f64 / steps as f64,
    );

    let mut group = c.benchmark_group("runtime");
    // the tracker continues where the last sample stopped; restarted (cloned) at the route's end
    // outside the timing
    let mut tracker = fresh.clone();
    let mut next = 0;
    group.bench_function("step", |b| {
        b.iter_custom(|iters| {
            let mut left = iters as usize;
            let mut elapsed = Duration::ZERO;
            let mut u = vec![0.0; m];
            while left > 0 {
                let n = left.min(steps - next);
                let t0 = Instant::now();
                for k in next..next + n {
                    let status = tracker.step(DT, black_box(run.state(k)), &mut u);
                    black_box((&status, &u));
                }
                elapsed += t0.elapsed();
                (left, next) = (left - n, next + n);
                if next == steps {
                    tracker = fresh.clone();
                    next = 0;
                }
            }
            elapsed
        })
    });
    let mut next = 0;
    group.bench_function("cbf_qp_step", |b| {
        b.iter(|| {
            let k = next;
            next = (next + 1) % steps;
            let out = filter.solve(run.legs[k], black_box(run.state(k)), run.command(k), &mut u);
            black_box((out, &u));
        })
    });
    let mut next = 0;
    group.bench_function("cbf_qp_step_warm", |b| {
        b.iter(|| {
            let k = next;
            next = (next + 1) % steps;
            let out = warm.solve(run.legs[k], black_box(run.state(k)), run.command(k), &mut u);
            black_box((out, &u));
        })
    });
    group.finish();

    let step = median_ns("runtime/step", began);
    for baseline in ["cbf_qp_step", "cbf_qp_step_warm"] {
        match (step, median_ns(&format!("runtime/{baseline}"), began)) {
            (Some(s), Some(q)) => println!(
                "runtime: median {baseline} / step = {q:.0} ns / {s:.1} ns = {:.0}×",
                q / s
            ),
            _ => println!("runtime: no estimates of this run for {baseline} / step"),
        }
    }
}

/// The median (ns) criterion saved for benchmark `id` in this run (`None` when there are no
/// estimates written since `since`, e.g. in `--test` mode or with a filter that skipped it). The
/// directory is criterion's: `$CRITERION_HOME`, else `$CARGO_TARGET_DIR/criterion`, else the
/// workspace's `target/criterion`.
fn median_ns(id: &str, since: SystemTime) -> Option<f64> {
    let home = std::env::var_os("CRITERION_HOME")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("CARGO_TARGET_DIR").map(|t| PathBuf::from(t).join("criterion"))
        })
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../target/criterion"))
        });
    let path = home.join(id).join("new/estimates.json");
    let fresh = std::fs::metadata(&path).ok()?.modified().ok()? >= since;
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).ok()?).ok()?;
    fresh.then(|| json["median"]["point_estimate"].as_f64())?
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
