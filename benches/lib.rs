//! What the benchmarks share: the repository's examples.

#![forbid(unsafe_code)]

/// `examples/NAME` of the repository, as JSON.
pub fn example(name: &str) -> serde_json::Value {
    let path = format!("{}/../examples/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}
