//! A strict little XML reader for the tests: enough of XML 1.0 to check that the renderer writes
//! well-formed documents (one root, matching tags, quoted unique attributes, valid entities, no
//! stray `<` or `&`) and to look at what it wrote.

#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    pub name: String,
    pub attrs: Vec<(String, String)>,
    pub children: Vec<Node>,
    /// The element's own character data (unescaped), children's excluded.
    pub text: String,
}

impl Node {
    pub fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    pub fn has_class(&self, class: &str) -> bool {
        self.attr("class")
            .is_some_and(|c| c.split_whitespace().any(|w| w == class))
    }

    /// Every element below (and including) this one, depth first in document order.
    pub fn descendants(&self) -> Vec<&Node> {
        let mut out = vec![self];
        for c in &self.children {
            out.extend(c.descendants());
        }
        out
    }

    pub fn find_class(&self, class: &str) -> Vec<&Node> {
        self.descendants()
            .into_iter()
            .filter(|n| n.has_class(class))
            .collect()
    }

    pub fn find_id(&self, id: &str) -> Option<&Node> {
        self.descendants()
            .into_iter()
            .find(|n| n.attr("id") == Some(id))
    }

    /// A numeric attribute.
    pub fn num(&self, key: &str) -> f64 {
        self.attr(key)
            .and_then(|v| v.parse().ok())
            .unwrap_or(f64::NAN)
    }

    /// The `points` attribute of a polyline or polygon.
    pub fn points(&self) -> Vec<(f64, f64)> {
        self.attr("points")
            .unwrap_or("")
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap_or(("nan", "nan"));
                (x.parse().unwrap_or(f64::NAN), y.parse().unwrap_or(f64::NAN))
            })
            .collect()
    }

    /// The subpaths of a `d` attribute written as `M x,y L x,y x,y … Z`, one list of points per
    /// `M`; any other command or a malformed pair gives a NaN point (so that geometry checks fail).
    pub fn subpaths(&self) -> Vec<Vec<(f64, f64)>> {
        let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
        for token in self.attr("d").unwrap_or("").split_whitespace() {
            match token {
                "M" => out.push(Vec::new()),
                "L" | "Z" => {}
                pair => {
                    let point = pair
                        .split_once(',')
                        .and_then(|(x, y)| Some((x.parse().ok()?, y.parse().ok()?)))
                        .unwrap_or((f64::NAN, f64::NAN));
                    match out.last_mut() {
                        Some(subpath) => subpath.push(point),
                        None => out.push(vec![(f64::NAN, f64::NAN)]),
                    }
                }
            }
        }
        out
    }
}

/// Parses a whole document: optional declaration, comments, exactly one root element.
pub fn parse(doc: &str) -> Result<Node, String> {
    let mut p = Parser { s: doc, i: 0 };
    if p.rest().starts_with("<?xml") {
        p.skip_past("?>")?;
    }
    p.misc()?;
    let root = p.element()?;
    p.misc()?;
    if p.i != doc.len() {
        return Err(format!("content after the root element at byte {}", p.i));
    }
    Ok(root)
}

struct Parser<'a> {
    s: &'a str,
    i: usize,
}

impl Parser<'_> {
    fn rest(&self) -> &str {
        &self.s[self.i..]
    }

    fn skip_past(&mut self, end: &str) -> Result<(), String> {
        match self.rest().find(end) {
            Some(k) => {
                self.i += k + end.len();
                Ok(())
            }
            None => Err(format!("unterminated construct at byte {}", self.i)),
        }
    }

    fn skip_ws(&mut self) {
        let trimmed = self.rest().trim_start().len();
        self.i = self.s.len() - trimmed;
    }

    /// Whitespace and comments.
    fn misc(&mut self) -> Result<(), String> {
        loop {
            self.skip_ws();
            if self.rest().starts_with("<!--") {
                self.skip_past("-->")?;
            } else {
                return Ok(());
            }
        }
    }

    fn name(&mut self) -> Result<String, String> {
        let len = self
            .rest()
            .find(|c: char| !(c.is_ascii_alphanumeric() || "_:.-".contains(c)))
            .unwrap_or(self.rest().len());
        let name = self.rest()[..len].to_string();
        if name.is_empty() || name.starts_with(|c: char| c.is_ascii_digit() || c == '-') {
            return Err(format!("bad name at byte {}", self.i));
        }
        self.i += len;
        Ok(name)
    }

    fn expect(&mut self, c: char) -> Result<(), String> {
        if self.rest().starts_with(c) {
            self.i += c.len_utf8();
            Ok(())
        } else {
            Err(format!("expected {c:?} at byte {}", self.i))
        }
    }

    fn element(&mut self) -> Result<Node, String> {
        self.expect('<')?;
        let name = self.name()?;
        let mut node = Node {
            name,
            attrs: Vec::new(),
            children: Vec::new(),
            text: String::new(),
        };
        loop {
            let before = self.i;
            self.skip_ws();
            if self.rest().starts_with("/>") {
                self.i += 2;
                return Ok(node);
            }
            if self.rest().starts_with('>') {
                self.i += 1;
                break;
            }
            if self.i == before {
                return Err(format!(
                    "attributes must be separated by space at byte {}",
                    self.i
                ));
            }
            let key = self.name()?;
            self.expect('=')?;
            let quote = self.rest().chars().next().ok_or("unexpected end")?;
            if quote != '"' && quote != '\'' {
                return Err(format!("unquoted attribute {key} at byte {}", self.i));
            }
            self.i += 1;
            let end = self
                .rest()
                .find(quote)
                .ok_or(format!("unterminated attribute {key}"))?;
            let raw = &self.rest()[..end];
            if raw.contains('<') {
                return Err(format!("'<' in attribute {key}"));
            }
            let value = unescape(raw)?;
            self.i += end + 1;
            if node.attrs.iter().any(|(k, _)| *k == key) {
                return Err(format!("duplicate attribute {key} on <{}>", node.name));
            }
            node.attrs.push((key, value));
        }
        loop {
            let lt = self
                .rest()
                .find('<')
                .ok_or(format!("<{}> is never closed", node.name))?;
            node.text.push_str(&unescape(&self.rest()[..lt])?);
            self.i += lt;
            if self.rest().starts_with("</") {
                self.i += 2;
                let end = self.name()?;
                if end != node.name {
                    return Err(format!("</{end}> closes <{}>", node.name));
                }
                self.skip_ws();
                self.expect('>')?;
                return Ok(node);
            } else if self.rest().starts_with("<!--") {
                self.skip_past("-->")?;
            } else {
                node.children.push(self.element()?);
            }
        }
    }
}

/// Character data with its entities replaced; a `&` that starts no valid entity is an error.
fn unescape(raw: &str) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = raw;
    while let Some(k) = rest.find('&') {
        out.push_str(&rest[..k]);
        let end = rest[k..]
            .find(';')
            .ok_or(format!("unterminated entity in {raw:?}"))?;
        let entity = &rest[k + 1..k + end];
        let c = match entity {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            e if e.starts_with("#x") => u32::from_str_radix(&e[2..], 16)
                .ok()
                .and_then(char::from_u32)
                .ok_or(format!("bad character reference &{e};"))?,
            e if e.starts_with('#') => e[1..]
                .parse::<u32>()
                .ok()
                .and_then(char::from_u32)
                .ok_or(format!("bad character reference &{e};"))?,
            e => return Err(format!("unknown entity &{e};")),
        };
        out.push(c);
        rest = &rest[k + end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

#[test]
fn the_checker_rejects_what_is_not_well_formed() {
    assert!(parse("<a><b/></a>").is_ok());
    assert!(parse("<?xml version=\"1.0\"?>\n<a x='1' y=\"&lt;\">t &amp; u</a>\n").is_ok());
    for bad in [
        "<a><b></a>",
        "<a>",
        "<a x=1/>",
        "<a x=\"1\" x=\"2\"/>",
        "<a>&nope;</a>",
        "<a>x & y</a>",
        "<a/><b/>",
        "<a x=\"<\"/>",
        "<a x=\"1\"y=\"2\"/>",
    ] {
        assert!(parse(bad).is_err(), "accepted {bad:?}");
    }
    let n = parse("<a><b class=\"p q\" id=\"z\">1 &lt; 2</b></a>").unwrap();
    assert_eq!(n.find_class("q").len(), 1);
    assert_eq!(n.find_id("z").map(|b| b.text.as_str()), Some("1 < 2"));
}
