//! A minimal SVG writer: every element is closed by construction, every attribute value and text is
//! escaped, and every number is written with at most three decimals (1/1000 px), so that the same
//! picture always gives the same bytes and files stay small.

use std::fmt;

/// Decimal places of the coordinates written.
const DECIMALS: usize = 3;

/// A number as SVG shows it: at most three decimals, trailing zeros trimmed, never `-0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&format_number(self.0, DECIMALS))
    }
}

/// `v` with at most `decimals` decimals, trailing zeros (and a bare point) trimmed and `-0` written
/// as `0`. Non-finite numbers (which the renderer filters out before) are written as `0`.
pub fn format_number(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return "0".to_string();
    }
    let mut s = format!("{v:.decimals$}");
    if s.contains('.') {
        let trimmed = s.trim_end_matches('0').trim_end_matches('.').len();
        s.truncate(trimmed);
    }
    if s == "-0" {
        s = "0".to_string();
    }
    s
}

/// `text` with the five XML special characters replaced by entities (valid in text and in
/// double- or single-quoted attribute values).
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            // characters XML 1.0 forbids are dropped rather than written
            c if (c as u32) < 0x20 && !matches!(c, '\t' | '\n' | '\r') => {}
            c => out.push(c),
        }
    }
    out
}

/// The `points` attribute of a polyline or polygon: `x,y x,y …`.
pub fn points(pts: &[(f64, f64)]) -> String {
    pts.iter()
        .map(|&(x, y)| format!("{},{}", Num(x), Num(y)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// One element's name and attributes, built before it is written.
#[derive(Debug, Clone)]
pub struct Element {
    name: &'static str,
    attrs: String,
}

impl Element {
    pub fn new(name: &'static str) -> Self {
        Element {
            name,
            attrs: String::new(),
        }
    }

    /// Adds `key="value"`, the value escaped. Use [`Num`] for numbers.
    pub fn attr(mut self, key: &'static str, value: impl fmt::Display) -> Self {
        self.attrs.push(' ');
        self.attrs.push_str(key);
        self.attrs.push_str("=\"");
        self.attrs.push_str(&escape(&value.to_string()));
        self.attrs.push('"');
        self
    }

    /// Adds a numeric attribute written with limited precision.
    pub fn num(self, key: &'static str, value: f64) -> Self {
        self.attr(key, Num(value))
    }
}

/// An SVG document being written; [`Svg::finish`] closes whatever is still open.
#[derive(Debug, Default)]
pub struct Svg {
    out: String,
    open: Vec<&'static str>,
}

impl Svg {
    /// Starts a document with the XML declaration.
    pub fn new() -> Self {
        Svg {
            out: String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"),
            open: Vec::new(),
        }
    }

    /// `<name …/>`.
    pub fn empty(&mut self, el: Element) {
        self.start(&el);
        self.out.push_str("/>\n");
    }

    /// `<name …>`; closed by [`Svg::close`].
    pub fn open(&mut self, el: Element) {
        self.start(&el);
        self.out.push_str(">\n");
        self.open.push(el.name);
    }

    /// Closes the innermost open element (no-op when none is open).
    pub fn close(&mut self) {
        if let Some(name) = self.open.pop() {
            self.out.push_str("</");
            self.out.push_str(name);
            self.out.push_str(">\n");
        }
    }

    /// `<name …>text</name>`, the text escaped.
    pub fn text(&mut self, el: Element, text: &str) {
        self.start(&el);
        self.out.push('>');
        self.out.push_str(&escape(text));
        self.out.push_str("</");
        self.out.push_str(el.name);
        self.out.push_str(">\n");
    }

    /// Character data (escaped) in the innermost open element, before or between its children.
    pub fn chars(&mut self, text: &str) {
        self.out.push_str(&escape(text));
    }

    /// The document, every open element closed.
    pub fn finish(mut self) -> String {
        while !self.open.is_empty() {
            self.close();
        }
        self.out
    }

    fn start(&mut self, el: &Element) {
        self.out.push('<');
        self.out.push_str(el.name);
        self.out.push_str(&el.attrs);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_never_negative_zero() {
        assert_eq!(format_number(1.0, 3), "1");
        assert_eq!(format_number(1.23456, 3), "1.235");
        assert_eq!(format_number(-0.0001, 3), "0");
        assert_eq!(format_number(-2.5, 3), "-2.5");
        assert_eq!(format_number(120.0, 3), "120");
        assert_eq!(format_number(f64::NAN, 3), "0");
        assert_eq!(Num(3.1000).to_string(), "3.1");
    }

    #[test]
    fn text_and_attributes_are_escaped() {
        assert_eq!(
            escape("a<b & \"c\" 'd'>\u{1}"),
            "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&gt;"
        );
        let mut svg = Svg::new();
        svg.open(Element::new("g").attr("id", "x\"y"));
        svg.text(Element::new("text"), "1 < 2");
        let out = svg.finish();
        assert!(out.contains("<g id=\"x&quot;y\">"));
        assert!(out.contains("<text>1 &lt; 2</text>"));
        assert!(out.trim_end().ends_with("</g>"));
    }
}
