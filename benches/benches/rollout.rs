//! Rollout speed: 100 agents over 60 s at dt = 0.01 (600 000 exact steps), without and
//! with input noise, and the unicycle; one agent over the same horizon is the same-run baseline
//! (the ratio shows how the cost scales with agents on this machine's cores).

use criterion::{criterion_group, criterion_main, Criterion};
use splinetrack_core::rollout::simulate;
use splinetrack_core::synthesis::{solve_scenario, SynthesisSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_rollout, validate_scenario, RolloutRequestDoc};

fn bench(c: &mut Criterion) {
    // the figure-eight when it is there, else the two-cell example
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let text = std::fs::read_to_string(format!("{dir}/examples/figure-eight-rollout.json"))
        .or_else(|_| std::fs::read_to_string(format!("{dir}/examples/two-cells-rollout.json")))
        .expect("a rollout example");
    let mut doc: RolloutRequestDoc = serde_json::from_str(&text).expect("rollout example parses");
    let limits = Limits::default();
    let scenario = validate_scenario(&doc.scenario, &limits, "/scenario").expect("valid scenario");
    let controllers = solve_scenario(&scenario, &SynthesisSettings::default())
        .controllers()
        .expect("certified");
    let mut group = c.benchmark_group("rollout_60s");
    group.sample_size(20);
    let variants: [(&str, usize, serde_json::Value); 4] = [
        (
            "1_agent_baseline",
            1,
            serde_json::json!({"kind": "integrator"}),
        ),
        ("100_agents", 100, serde_json::json!({"kind": "integrator"})),
        (
            "100_agents_noise",
            100,
            serde_json::json!({"kind": "integrator"}),
        ),
        (
            "100_unicycles",
            100,
            serde_json::json!({"kind": "unicycle", "lookahead": 0.2}),
        ),
    ];
    for (name, count, model) in variants {
        doc.rollout = serde_json::from_value(serde_json::json!({
            "random_agents": {"count": count, "seed": 3},
            "dt": 0.01,
            "horizon": 60.0,
            "model": model,
            "sample_every": 10,
        }))
        .expect("rollout document");
        if name.ends_with("noise") {
            doc.rollout.noise = Some(splinetrack_documents::NoiseDoc::gaussian(0.5, 7));
        }
        let spec =
            validate_rollout(&doc.rollout, &scenario, &limits, "/rollout").expect("valid rollout");
        group.bench_function(name, |b| {
            b.iter(|| simulate(&scenario, &controllers, &spec))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
