//! The boundaries of the house, checked from the lock file's resolved graph: the runtime a robot
//! links pulls in no solver, BLAS/LAPACK, async runtime or HTTP stack, no serde but with its
//! feature `json` (and utoipa only with `openapi`), and builds alone; the functional core pulls
//! in no service, CLI or wire-format framework; the documents no service or CLI; and every
//! crate's `rust-version` is at least that of everything it builds.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

use serde_json::Value;

/// `cargo metadata` of the workspace, as resolved in the lock file.
fn metadata() -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--locked"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
}

struct Graph {
    names: BTreeMap<String, String>,
    rust_versions: BTreeMap<String, Option<String>>,
    /// Normal and build dependencies (what a user of the crate builds), by package id.
    deps: BTreeMap<String, Vec<String>>,
}

impl Graph {
    fn new(m: &Value) -> Graph {
        let mut names = BTreeMap::new();
        let mut rust_versions = BTreeMap::new();
        for p in m["packages"].as_array().expect("packages") {
            let id = p["id"].as_str().expect("id").to_string();
            names.insert(id.clone(), p["name"].as_str().expect("name").to_string());
            rust_versions.insert(id, p["rust_version"].as_str().map(str::to_string));
        }
        let mut deps = BTreeMap::new();
        for n in m["resolve"]["nodes"].as_array().expect("resolve") {
            let id = n["id"].as_str().expect("id").to_string();
            let out: Vec<String> = n["deps"]
                .as_array()
                .expect("deps")
                .iter()
                .filter(|d| {
                    d["dep_kinds"].as_array().is_some_and(|ks| {
                        ks.iter()
                            .any(|k| k["kind"].is_null() || k["kind"] == "build")
                    })
                })
                .map(|d| d["pkg"].as_str().expect("pkg").to_string())
                .collect();
            deps.insert(id, out);
        }
        Graph {
            names,
            rust_versions,
            deps,
        }
    }

    fn id(&self, name: &str) -> String {
        self.names
            .iter()
            .find(|(_, n)| n.as_str() == name)
            .map(|(id, _)| id.clone())
            .unwrap_or_else(|| panic!("no package {name}"))
    }

    /// Every package `name` builds, itself included.
    fn closure(&self, name: &str) -> BTreeSet<String> {
        let mut seen = BTreeSet::new();
        let mut stack = vec![self.id(name)];
        while let Some(id) = stack.pop() {
            if seen.insert(id.clone()) {
                stack.extend(self.deps.get(&id).into_iter().flatten().cloned());
            }
        }
        seen
    }

    fn names_in(&self, ids: &BTreeSet<String>) -> BTreeSet<&str> {
        ids.iter().map(|id| self.names[id].as_str()).collect()
    }
}

/// `1.89` and `1.89.0` as `[1, 89, 0]`.
fn version(v: &str) -> [u64; 3] {
    let mut out = [0; 3];
    for (slot, part) in out.iter_mut().zip(v.split('.')) {
        *slot = part.parse().expect("a number");
    }
    out
}

/// `cargo` in the workspace with `args`, which must succeed: its standard output.
fn cargo(args: &[&str]) -> String {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("cargo prints UTF-8")
}

/// What a robot that links splinetrack-runtime builds must not hold, with any of its features, by
/// package name: the solver and its BLAS/LAPACK (built in or the system's), an async runtime, an
/// HTTP stack, and the core and the documents (which hold them).
fn forbidden_in_the_runtime(name: &str) -> bool {
    ["clarabel", "blas", "lapack", "gfortran"]
        .iter()
        .any(|part| name.contains(part))
        || [
            "splinetrack-core",
            "splinetrack-documents",
            "tokio",
            "mio",
            "futures",
            "axum",
            "hyper",
            "hyper-util",
            "tower",
            "reqwest",
            "rayon",
        ]
        .contains(&name)
}

/// serde and what comes with it (serde_json, serde_derive, serde_path_to_error, …): only with the
/// runtime's feature `json` (a wire format is the robot's choice).
fn serde_family(name: &str) -> bool {
    name.starts_with("serde")
}

/// utoipa and its macros: only with the feature `openapi`, for the documents crate.
fn utoipa_family(name: &str) -> bool {
    name.starts_with("utoipa")
}

/// The packages `cargo tree -p splinetrack-runtime` lists (normal and build dependencies, the
/// crate's own features resolved as `cargo build -p splinetrack-runtime` resolves them, not
/// unified with the workspace's), with `extra` arguments.
fn runtime_tree(extra: &[&str]) -> BTreeSet<String> {
    tree("splinetrack-runtime", extra)
}

/// The packages `cargo tree -p package` lists, as [`runtime_tree`] does.
fn tree(package: &str, extra: &[&str]) -> BTreeSet<String> {
    let mut args = vec![
        "tree",
        "--locked",
        "-p",
        package,
        "-e",
        "normal,build",
        "--prefix",
        "none",
        "--format",
        "{p}",
    ];
    args.extend_from_slice(extra);
    cargo(&args)
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(str::to_string)
        .collect()
}

#[test]
fn the_runtime_a_robot_links_builds_no_solver_blas_async_http_or_serde() {
    // (features, the families it may build, one package it must build)
    type Allowed = fn(&str) -> bool;
    let none: Allowed = |_| false;
    let json: Allowed = serde_family;
    let openapi: Allowed = |n| serde_family(n) || utoipa_family(n);
    for (features, allowed, needed) in [
        (&[][..], none, "nalgebra"),
        (&["--no-default-features"][..], none, "nalgebra"),
        (&["--features", "json"][..], json, "serde_json"),
        (&["--features", "openapi"][..], openapi, "utoipa"),
        (&["--all-features"][..], openapi, "utoipa"),
    ] {
        let names = runtime_tree(features);
        assert!(
            names.contains("splinetrack-runtime")
                && names.contains("nalgebra")
                && names.contains(needed),
            "cargo tree {features:?} lists {names:?}"
        );
        let bad: Vec<&String> = names
            .iter()
            .filter(|n| {
                forbidden_in_the_runtime(n)
                    || ((serde_family(n) || utoipa_family(n)) && !allowed(n))
            })
            .collect();
        assert!(
            bad.is_empty(),
            "splinetrack-runtime ({features:?}) builds {bad:?}"
        );
    }
    // the lock file's graph says the same (features unified over the workspace, where the
    // documents turn on `openapi`), and the crate's own manifest names only these dependencies,
    // the wire format's optional
    let m = metadata();
    let g = Graph::new(&m);
    let names = g.names_in(&g.closure("splinetrack-runtime"));
    let bad: Vec<&&str> = names
        .iter()
        .filter(|n| forbidden_in_the_runtime(n))
        .collect();
    assert!(bad.is_empty(), "splinetrack-runtime depends on {bad:?}");
    let package = m["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .find(|p| p["name"] == "splinetrack-runtime")
        .expect("the runtime is a workspace member");
    let direct = |optional: bool| -> BTreeSet<&str> {
        package["dependencies"]
            .as_array()
            .expect("dependencies")
            .iter()
            .filter(|d| d["kind"].is_null() || d["kind"] == "build")
            .filter(|d| d["optional"].as_bool() == Some(optional))
            .map(|d| d["name"].as_str().expect("name"))
            .collect()
    };
    assert_eq!(direct(false), BTreeSet::from(["nalgebra", "thiserror"]));
    assert_eq!(
        direct(true),
        BTreeSet::from(["serde", "serde_json", "serde_path_to_error", "utoipa"])
    );
    // and the core takes the runtime from the crate rather than keeping a copy, as the documents
    // take its wire type
    for user in ["splinetrack-core", "splinetrack-documents"] {
        assert!(
            g.names_in(&g.closure(user)).contains("splinetrack-runtime"),
            "{user}"
        );
    }
}

/// The runtime compiles on its own, with only its own dependencies and features, and with its
/// feature `json` (in a target
/// directory of its own, so as not to wait for the build of this test; checked, not linked).
#[test]
fn the_runtime_builds_alone() {
    let target = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("runtime-alone");
    let target = target.to_str().expect("a UTF-8 path");
    for features in ["", "json"] {
        cargo(&[
            "check",
            "--locked",
            "--offline",
            "-p",
            "splinetrack-runtime",
            "--lib",
            "--features",
            features,
            "--target-dir",
            target,
        ]);
    }
}

#[test]
fn the_core_builds_no_service_cli_or_wire_framework() {
    let g = Graph::new(&metadata());
    let core = g.closure("splinetrack-core");
    let names = g.names_in(&core);
    // the core as it builds alone (`cargo build -p splinetrack-core`); in the lock file's graph
    // the runtime's features are unified over the workspace, where the documents turn on its
    // `openapi`, so utoipa is looked for here only
    let own = tree("splinetrack-core", &[]);
    for forbidden in [
        "axum",
        "tokio",
        "hyper",
        "tower",
        "utoipa",
        "utoipa-gen",
        "clap",
        "tracing-subscriber",
        "redis",
        "splinetrack-documents",
    ] {
        assert!(
            !own.contains(forbidden),
            "splinetrack-core builds {forbidden}"
        );
        assert!(
            forbidden.starts_with("utoipa") || !names.contains(forbidden),
            "splinetrack-core depends on {forbidden}"
        );
    }
    let documents = g.closure("splinetrack-documents");
    let names = g.names_in(&documents);
    for forbidden in [
        "axum",
        "tokio",
        "hyper",
        "tower",
        "clap",
        "tracing-subscriber",
        "redis",
    ] {
        assert!(
            !names.contains(forbidden),
            "splinetrack-documents depends on {forbidden}"
        );
    }
    assert!(names.contains("splinetrack-core") && names.contains("utoipa"));
}

#[test]
fn every_crate_declares_a_rust_version_its_dependencies_allow() {
    let g = Graph::new(&metadata());
    for member in [
        "splinetrack",
        "splinetrack-runtime",
        "splinetrack-core",
        "splinetrack-documents",
    ] {
        let own = g.rust_versions[&g.id(member)]
            .clone()
            .unwrap_or_else(|| panic!("{member} declares no rust-version"));
        let closure = g.closure(member);
        let needed = closure
            .iter()
            .filter_map(|id| g.rust_versions[id].as_deref().map(|v| (version(v), id)))
            .max()
            .expect("some dependency declares one");
        assert!(
            version(&own) >= needed.0,
            "{member} declares rust-version {own}, but {} needs {:?}",
            g.names[needed.1],
            needed.0
        );
    }
}

/// The default build links no BLAS, LAPACK or Fortran runtime (Clarabel's BLAS/LAPACK calls are
/// the built-in routines of splinetrack-lapack): none is mapped into this process, which links the
/// core and Clarabel, after a solve with PSD cones (a 3-D cell whose input bound caps its rate).
#[cfg(all(target_os = "linux", not(feature = "openblas")))]
#[test]
fn the_default_build_maps_no_blas_lapack_or_fortran_library() {
    use splinetrack_core::synthesis::{solve_cell, CellProblem, CellStatus, SynthesisSettings};
    let doc: splinetrack_documents::ScenarioDoc = serde_json::from_value(serde_json::json!({
        "cells": [{"halfspaces": {
            "normals": [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
            "offsets": [4, 0, 2, 0, 2, 0],
        }}],
        "segments": [{"control_points": [[0.5, 0.6, 1.0], [1.5, 1.5, 1.0], [2.5, 0.5, 1.0], [3.5, 1.4, 1.0]], "duration": 4.0}],
        "parameters": {"max_input": 6.0},
    }))
    .expect("a scenario document");
    let s =
        splinetrack_documents::validate_scenario(&doc, &splinetrack_core::Limits::default(), "")
            .expect("a valid scenario");
    let out = solve_cell(
        &CellProblem::from_scenario(&s, 0),
        &SynthesisSettings::default(),
    );
    assert_eq!(out.status, CellStatus::Certified);
    assert!(
        out.gamma.is_some_and(|g| g < 0.99 * s.params().max_gain),
        "a real conic solve"
    );
    let maps = std::fs::read_to_string("/proc/self/maps").expect("/proc/self/maps");
    let mapped: Vec<&str> = maps
        .lines()
        .filter_map(|l| l.split_whitespace().nth(5))
        .filter(|path| {
            let file = path.rsplit('/').next().unwrap_or(path);
            ["blas", "lapack", "gfortran", "quadmath"]
                .iter()
                .any(|lib| file.contains(lib))
        })
        .collect();
    assert!(mapped.is_empty(), "mapped: {mapped:?}");
}

/// The service layer (pool, caches, store) is in the same crate as the HTTP shell, so the
/// compiler does not keep it from HTTP: this does. No file under `src/service` names axum, hyper,
/// tower or the `http` module in code (comments aside).
#[test]
fn the_service_layer_knows_nothing_of_http() {
    fn files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                files(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut all = Vec::new();
    files(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/service"),
        &mut all,
    );
    assert!(all.len() >= 5, "{all:?}");
    for path in all {
        let text = std::fs::read_to_string(&path).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for word in ["axum", "hyper", "tower", "crate::http"] {
                assert!(
                    !code.contains(word),
                    "{}:{}: {word} in the service layer: {line}",
                    path.display(),
                    n + 1
                );
            }
        }
    }
}
