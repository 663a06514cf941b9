//! The one parser of request documents, shared by the HTTP service and the CLI: the same bytes get
//! the same classification, code and JSON pointer from both. Documents are read strictly
//! ([`crate::strict`]): objects only as objects, enums only as strings, integral floats as integers.

use serde::de::DeserializeOwned;

use crate::strict::Strict;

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

/// Parses a document. The common case is read once, without path tracking; a failure is parsed
/// again with path tracking to name the failing value's JSON pointer.
pub fn parse_document<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ParseFailure> {
    let first = match read::<T>(bytes) {
        Ok(v) => return Ok(v),
        Err(e) => e,
    };
    // bytes that are not JSON are malformed even where a value before the fault has the wrong type
    let (kind, first) = match first.classify() {
        serde_json::error::Category::Data => {
            match serde_json::from_slice::<serde::de::IgnoredAny>(bytes) {
                Ok(_) => (ParseFailureKind::SchemaMismatch, first),
                Err(e) => (ParseFailureKind::MalformedJson, e),
            }
        }
        _ => (ParseFailureKind::MalformedJson, first),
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
    let mut de = serde_json::Deserializer::from_str(text);
    let tracked = match kind {
        ParseFailureKind::SchemaMismatch => {
            serde_path_to_error::deserialize::<_, T>(Strict(&mut de)).map(drop)
        }
        ParseFailureKind::MalformedJson => {
            serde_path_to_error::deserialize::<_, serde_json::Value>(&mut de).map(drop)
        }
    };
    match tracked {
        // only what follows the document failed: trailing characters
        Ok(()) => Err(ParseFailure {
            kind,
            pointer: String::new(),
            message: first.to_string(),
        }),
        Err(e) => Err(ParseFailure {
            kind,
            pointer: path_to_pointer(e.path()),
            message: e.into_inner().to_string(),
        }),
    }
}

/// `T` from `bytes` read strictly, the whole input (trailing characters are an error).
fn read<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, serde_json::Error> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let v = T::deserialize(Strict(&mut de))?;
    de.end()?;
    Ok(v)
}

/// A query string (`a=1&b=x`, percent-encoded) that is not a `T`, with the pointer of the parameter
/// it concerns, as if the query were the object of its parameters: `/dt` for `dt=abc`, `/format`
/// for `format=xml`, the parameter's own name for one `T` does not take or one given twice, and
/// the empty pointer only when no single parameter is at fault.
#[derive(Debug, Clone, PartialEq)]
pub struct QueryFailure {
    pub pointer: String,
    pub message: String,
}

/// Parses a query string as `T` (a struct of the parameters, which should deny unknown fields),
/// the one conversion of every query-taking route.
pub fn parse_query<T: DeserializeOwned>(query: &str) -> Result<T, QueryFailure> {
    let pairs = || serde_urlencoded::Deserializer::new(form_urlencoded::parse(query.as_bytes()));
    let e = match serde_path_to_error::deserialize::<_, T>(pairs()) {
        Ok(v) => return Ok(v),
        Err(e) => e,
    };
    let mut pointer = path_to_pointer(e.path());
    if pointer.is_empty() {
        // an unknown or repeated parameter fails at the query itself: name it
        let known = fields_of::<T>();
        let mut seen: Vec<std::borrow::Cow<'_, str>> = Vec::new();
        for (name, _) in form_urlencoded::parse(query.as_bytes()) {
            if !known.iter().any(|k| *k == name) || seen.contains(&name) {
                pointer = ptr("", &name);
                break;
            }
            seen.push(name);
        }
    }
    Err(QueryFailure {
        pointer,
        message: e.into_inner().to_string(),
    })
}

/// The field names of a struct `T` as its `Deserialize` gives them to `deserialize_struct` (empty
/// for anything else).
fn fields_of<T: DeserializeOwned>() -> &'static [&'static str] {
    use serde::de::{Deserializer, Error as _, Visitor};
    struct Fields(&'static [&'static str]);
    struct Probe<'a>(&'a mut Fields);
    impl<'de> Deserializer<'de> for Probe<'_> {
        type Error = serde::de::value::Error;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
            Err(Self::Error::custom("a probe"))
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Self::Error> {
            self.0 .0 = fields;
            Err(Self::Error::custom("a probe"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
            option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
            ignored_any
        }
    }
    let mut fields = Fields(&[]);
    let _ = T::deserialize(Probe(&mut fields));
    fields.0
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
        // a wrong type before the end of malformed JSON: malformed
        let f = parse_document::<ScenarioDoc>(br#"{"segments": 5, "cells": ["#).unwrap_err();
        assert_eq!(f.kind, ParseFailureKind::MalformedJson);
        // trailing characters after a document
        let f = parse_document::<ScenarioDoc>(br#"{"cells": [], "segments": []} x"#).unwrap_err();
        assert_eq!(
            (f.kind, f.pointer.as_str()),
            (ParseFailureKind::MalformedJson, "")
        );
    }

    #[test]
    fn query_failures_point_at_their_parameter() {
        use crate::TrajectoryQuery;
        let at = |q: &str| parse_query::<TrajectoryQuery>(q).unwrap_err().pointer;
        assert_eq!(at("dt=abc"), "/dt");
        assert_eq!(at("format=csv"), "/format");
        assert_eq!(at("dt=0.5&speed=2"), "/speed");
        assert_eq!(at("dt=0.5&dt=0.25"), "/dt");
        assert_eq!(at("dt=0.5&a%2Fb=1"), "/a~1b");
        let q = parse_query::<TrajectoryQuery>("dt=0.5&lookahead=0.2").unwrap();
        assert_eq!(q.dt, Some(0.5));
        assert_eq!(parse_query::<TrajectoryQuery>("").unwrap().dt, None);
    }
}
