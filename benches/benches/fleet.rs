//! Fleet planning speed: the eight robots of `examples/fleet-warehouse.json` (target ≤ 200 ms) and
//! fifty robots on the 100 m × 60 m hall of `benches/hall.rs` (target ≤ 2 s). Every cell is solved
//! anew (no cache), as for a fleet the service has not seen. The MAPF warehouse at 10 to 200
//! robots is the `mapf` bench binary's.

use criterion::{criterion_group, criterion_main, Criterion};
use splinetrack_core::cancel::Cancel;
use splinetrack_core::fleet::{plan_fleet, FleetProblem, FleetSettings};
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

fn bench(c: &mut Criterion) {
    let settings = FleetSettings::default();
    for (name, fleet, samples) in [
        ("warehouse_8", problem(example("fleet-warehouse.json")), 20),
        ("hall_50", problem(hall_fleet(50)), 10),
    ] {
        let planned = plan_fleet(&fleet, &settings, &SolveEach, &Cancel::never())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let s = planned.separation.expect("more than one robot");
        let alone: f64 = planned.members.iter().map(|m| m.alone).sum();
        let arrivals: f64 = planned.members.iter().map(|m| m.arrival).sum();
        eprintln!(
            "{name}: {} robots, min margin {:.4} m, lower bound {:.4} m, sum of costs {:.3}× alone, {} replans",
            planned.members.len(),
            s.min_margin,
            s.lower_bound,
            arrivals / alone,
            planned.replans
        );
        let mut group = c.benchmark_group(format!("fleet/{name}"));
        group.sample_size(samples);
        group.bench_function("plan_fleet", |b| {
            b.iter(|| plan_fleet(&fleet, &settings, &SolveEach, &Cancel::never()))
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
