//! splinetrack's integration tests, in one binary (one link for the whole suite): the method
//! through the documents (worked examples, certificate properties, validation, rollouts,
//! decomposition, planning) and the HTTP service over a real server on port 0.
//!
//! `TEST_LOG=1 cargo test` shows the service's logs (`RUST_LOG` sets the level, default `info`);
//! the test harness prints them only for failing tests.

mod helpers;

mod certificate;
mod clock;
mod controller;
mod controller_c;
mod decompose;
mod docs_links;
mod fleet;
mod fleet_maps;
mod fleet_validation;
mod mapf;
mod maps;
mod pictures;
mod plan;
mod replicas;
mod rollouts;
mod shapes;
mod trajectory;
mod tube;
mod tube_rollouts;
mod validation;
mod worked_examples;

mod http_api;
mod http_hostile;
mod http_plan;
mod http_pool;
mod http_rollouts;
mod http_signal;
mod http_tube;
mod http_viewer;
mod http_work;
mod layers;
mod openapi_examples;
