//! Fleet planning speed: the eight robots of `examples/fleet-warehouse.json` (target ≤ 200 ms) and
//! fifty robots on the 100 m × 60 m hall of `benches/hall.rs` (target ≤ 2 s), each beside the same
//! robots' routes planned alone and nothing else, so that the share spent on schedules and
//! separation checks is the difference of the two medians of one run. Every cell is solved anew
//! (no cache), as for a fleet the service has not seen.

use criterion::{criterion_group, criterion_main, Criterion};
use splinetrack_core::cancel::Cancel;
use splinetrack_core::fleet::{plan_fleet, FleetProblem, FleetSettings};
use splinetrack_core::planning::plan_with;
use splinetrack_core::synthesis::SolveEach;
use splinetrack_core::Limits;
use splinetrack_documents::{validate_fleet_request, FleetPlanRequestDoc};

use splinetrack_benches::example;
use splinetrack_benches::hall::hall_fleet;

fn problem(v: serde_json::Value) -> FleetProblem {
    let doc: FleetPlanRequestDoc = serde_json::from_value(v).expect("a fleet request");
    validate_fleet_request(&doc, &Limits::default())
        .expect("a valid fleet")
        .problem
}

/// Every robot's route planned alone, as the fleet planner plans it first.
fn plans_only(p: &FleetProblem, settings: &FleetSettings) -> usize {
    (0..p.robots().len())
        .filter_map(|i| p.plan_problem(i))
        .map(|single| plan_with(&single, &settings.plan, &SolveEach, &Cancel::never()))
        .filter(Result::is_ok)
        .count()
}

fn bench(c: &mut Criterion) {
    let settings = FleetSettings::default();
    for (name, fleet, samples) in [
        ("warehouse_8", problem(example("fleet-warehouse.json")), 20),
        ("hall_50", problem(hall_fleet(50)), 10),
    ] {
        let planned = plan_fleet(&fleet, &settings, &SolveEach, &Cancel::never())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let s = planned.separation.expect("more than one robot");
        eprintln!(
            "{name}: {} robots, min margin {:.4} m, lower bound {:.4} m, {} rerouted",
            planned.members.len(),
            s.min_margin,
            s.lower_bound,
            planned
                .members
                .iter()
                .filter(|m| !m.avoids.is_empty())
                .count()
        );
        let mut group = c.benchmark_group(format!("fleet/{name}"));
        group.sample_size(samples);
        group.bench_function("plan_fleet", |b| {
            b.iter(|| plan_fleet(&fleet, &settings, &SolveEach, &Cancel::never()))
        });
        group.bench_function("routes_alone", |b| b.iter(|| plans_only(&fleet, &settings)));
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
