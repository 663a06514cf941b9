//! The work of cold POSTs of a scenario, phase by phase, for a profiler: `benches/phases.sh` runs
//! it under callgrind and prints the instructions each phase costs per POST and per cell.
//!
//!     phases SCENARIO.json POSTS [rebuild]
//!
//! Each POST parses the document, validates it (cells, vertices, segments), synthesizes every
//! cell on this thread and writes the report, as the service does for a scenario none of whose
//! cells it has seen. `rebuild` takes the solver path of a new Clarabel solver per program.

use splinetrack_core::conic::{SolverLimits, SolverPath};
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::{
    solve_cell, CellProblem, CellStatus, ScenarioSolution, SynthesisSettings,
};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_scenario, ScenarioDoc, SolveReport};

#[inline(never)]
fn phase_parse(text: &str) -> ScenarioDoc {
    serde_json::from_str(text).expect("a scenario document")
}

#[inline(never)]
fn phase_validate(doc: &ScenarioDoc) -> Scenario {
    validate_scenario(doc, &Limits::default(), "").expect("a valid scenario")
}

/// Every cell on this thread, as a service worker solves them (`solve_scenario` would run them on
/// a thread of its own, which a profile would count apart from the POST).
#[inline(never)]
fn phase_synthesize(s: &Scenario, settings: &SynthesisSettings) -> ScenarioSolution {
    ScenarioSolution {
        id: s.id().to_string(),
        cells: (0..s.cells().len())
            .map(|e| solve_cell(&CellProblem::from_scenario(s, e), settings))
            .collect(),
    }
}

#[inline(never)]
fn phase_report(solution: &ScenarioSolution) -> Vec<u8> {
    serde_json::to_vec(&SolveReport::from(solution)).expect("a report")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .map_or("examples/figure-eight.json", String::as_str);
    let posts: usize = args.get(2).and_then(|n| n.parse().ok()).unwrap_or(100);
    let solver = match args.get(3).map(String::as_str) {
        Some("rebuild") => SolverPath::Rebuild,
        _ => SolverPath::Reuse,
    };
    let text = std::fs::read_to_string(path).expect("a readable scenario");
    let settings = SynthesisSettings {
        diagnose: false,
        threads: 1,
        solver: SolverLimits {
            path: solver,
            ..SolverLimits::default()
        },
    };
    let mut bytes = 0;
    let (mut cells, mut certified, mut worst) = (0, 0, f64::NEG_INFINITY);
    for _ in 0..posts {
        let doc = phase_parse(&text);
        let s = phase_validate(&doc);
        let solution = phase_synthesize(&s, &settings);
        cells = solution.cells.len();
        certified = solution
            .cells
            .iter()
            .filter(|c| c.status == CellStatus::Certified)
            .count();
        worst = solution
            .cells
            .iter()
            .filter_map(|c| c.max_violation)
            .fold(worst, f64::max);
        bytes += phase_report(&solution).len();
    }
    println!(
        "{posts} posts of {cells} cells, {certified} certified, worst check {worst:.2e}, {bytes} bytes of reports"
    );
}
