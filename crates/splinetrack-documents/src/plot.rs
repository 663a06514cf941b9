//! What a picture is drawn of: `splinetrack plot FILE` and `POST /v1/plot` take any of five
//! documents and tell them apart by their keys, in this order.

use serde::Serialize;
use utoipa::ToSchema;

use super::fleet::FleetPlanRequestDoc;
use super::plan::{DecomposeRequestDoc, PlanRequestDoc};
use super::rollout::RolloutRequestDoc;
use super::scenario::ScenarioDoc;

/// The kind of a document to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlotKind {
    /// `robots`: a fleet request; every robot's route, tube and schedule over the map.
    Fleet,
    /// `start` and `goal`: a plan request; the planned route over its map (or cells).
    Plan,
    /// `map` without `start`/`goal`: a decomposition request; the map and its cells.
    Decomposition,
    /// `scenario`: a rollout request; the scenario and its simulated agents.
    Rollout,
    /// Anything else is read as a scenario document.
    Scenario,
}

impl PlotKind {
    /// The kind of `doc`, by its top-level keys.
    pub fn of(doc: &serde_json::Value) -> PlotKind {
        let has = |k: &str| doc.get(k).is_some();
        if has("robots") {
            PlotKind::Fleet
        } else if has("start") && has("goal") {
            PlotKind::Plan
        } else if has("map") {
            PlotKind::Decomposition
        } else if has("scenario") {
            PlotKind::Rollout
        } else {
            PlotKind::Scenario
        }
    }
}

/// Any document `POST /v1/plot` draws (its schema: one of the five; the kind is told by the
/// keys, see [`PlotKind::of`]).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum PlotRequestDoc {
    Fleet(FleetPlanRequestDoc),
    Plan(PlanRequestDoc),
    Decomposition(DecomposeRequestDoc),
    Rollout(RolloutRequestDoc),
    Scenario(ScenarioDoc),
}
