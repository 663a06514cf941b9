//! The one parser of request documents, shared by the HTTP service and the CLI: the same bytes get
//! the same classification, code and JSON pointer from both.

use serde::de::DeserializeOwned;

use splinetrack_core::error::ptr;

/// Why bytes are not a document.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParseFailureKind {
    /// Not JSON: syntax, encoding, premature end, or a number out of range such as `1e999`.
    MalformedJson,
    /// JSON, but not of the document's shape: a wrong type, a missing or unknown field.
    SchemaMismatch,
}

impl ParseFailureKind {
    /// The stable code (`malformed_json`, `schema_mismatch`).
    pub fn as_str(self) -> &'static str {
        match self {
            ParseFailureKind::MalformedJson => "malformed_json",
            ParseFailureKind::SchemaMismatch => "schema_mismatch",
        }
    }
}

/// A parse failure with the JSON pointer of the value it concerns.
#[derive(Debug, Clone, PartialEq)]
pub struct ParseFailure {
    pub kind: ParseFailureKind,
    pub pointer: String,
    pub message: String,
}

/// Parses a document. The common case takes serde_json's fast path; a failure is parsed again with
/// path tracking to name the failing value's JSON pointer.
pub fn parse_document<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ParseFailure> {
    let first = match serde_json::from_slice::<T>(bytes) {
        Ok(v) => return Ok(v),
        Err(e) => e,
    };
    let kind = match first.classify() {
        serde_json::error::Category::Data => ParseFailureKind::SchemaMismatch,
        _ => ParseFailureKind::MalformedJson,
    };
    let text = match std::str::from_utf8(bytes) {
        Ok(t) => t,
        Err(e) => {
            return Err(ParseFailure {
                kind: ParseFailureKind::MalformedJson,
                pointer: String::new(),
                message: format!("the body is not UTF-8: {e}"),
            })
        }
    };
    let de = &mut serde_json::Deserializer::from_str(text);
    match serde_path_to_error::deserialize::<_, T>(de) {
        Ok(v) => Ok(v),
        Err(e) => Err(ParseFailure {
            kind,
            pointer: path_to_pointer(e.path()),
            message: e.into_inner().to_string(),
        }),
    }
}

fn path_to_pointer(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in path.iter() {
        let s = match seg {
            Segment::Seq { index } => index.to_string(),
            Segment::Map { key } => key.clone(),
            Segment::Enum { variant } => variant.clone(),
            Segment::Unknown => continue,
        };
        out = ptr(&out, s);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ScenarioDoc;

    #[test]
    fn malformed_and_mismatched_documents_are_told_apart() {
        let f = parse_document::<ScenarioDoc>(b"{\"cells\": [").unwrap_err();
        assert_eq!(f.kind, ParseFailureKind::MalformedJson);
        let f = parse_document::<ScenarioDoc>(br#"{"cells": [], "segments": [{"duration": "x"}]}"#)
            .unwrap_err();
        assert_eq!(f.kind, ParseFailureKind::SchemaMismatch);
        assert_eq!(f.pointer, "/segments/0/duration");
        let f = parse_document::<ScenarioDoc>(
            br#"{"cells": [], "segments": [], "parameters": {"max_gain": 1e999}}"#,
        )
        .unwrap_err();
        assert_eq!(f.kind, ParseFailureKind::MalformedJson);
        assert_eq!(f.pointer, "/parameters/max_gain");
        let f = parse_document::<ScenarioDoc>(b"\xff").unwrap_err();
        assert_eq!(f.kind, ParseFailureKind::MalformedJson);
    }
}
