//! The documentation holds together: every relative link of README.md and docs/*.md names a file
//! that exists, every `#anchor` (in the same file or in `file.md#anchor`) names a heading of its
//! file by GitHub's anchor rules, and the README fits on a page (at most 300 lines). Pure file
//! reading: no server, no network; links to http(s) and mailto, and anything inside fenced code
//! blocks or code spans, are not checked.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Component, Path, PathBuf};

/// The README's budget of lines: it fits on a page, the rest is in `docs/`.
const README_MAX_LINES: usize = 300;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// README.md and every docs/*.md, as paths relative to the repository's root.
fn documentation() -> Vec<PathBuf> {
    let mut files = vec![PathBuf::from("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .expect("docs/ is readable")
        .map(|e| e.expect("a docs/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .map(|p| Path::new("docs").join(p.file_name().expect("a file name")))
        .collect();
    docs.sort();
    files.extend(docs);
    files
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(root().join(path))
        .unwrap_or_else(|e| panic!("{} is not readable: {e}", path.display()))
}

/// Whether a line opens or closes a fenced code block (up to three spaces, then ``` or ~~~).
fn is_fence(line: &str) -> bool {
    let indent = line.len() - line.trim_start_matches(' ').len();
    let rest = line.trim_start_matches(' ');
    indent <= 3 && (rest.starts_with("```") || rest.starts_with("~~~"))
}

/// The lines outside fenced code blocks, with their 1-based numbers.
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut fenced = false;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if is_fence(line) {
            fenced = !fenced;
        } else if !fenced {
            out.push((i + 1, line));
        }
    }
    out
}

/// GitHub's anchor of a heading's text: lowercased, every character but letters, digits, `-`,
/// `_` and spaces removed, spaces turned into `-`. Inline markup (backticks, emphasis) is
/// punctuation and goes; a link in a heading keeps its text only.
fn slug(heading: &str) -> String {
    let text = strip_link_targets(heading);
    text.trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | ' '))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// `[text](target)` → `text`, so that a heading's anchor does not spell its links' targets.
fn strip_link_targets(s: &str) -> String {
    let mut out = String::new();
    let mut rest = s;
    while let Some(i) = rest.find("](") {
        let Some(j) = rest[i + 2..].find(')') else {
            break;
        };
        out.push_str(&rest[..i + 1]);
        rest = &rest[i + 2 + j + 1..];
    }
    out.push_str(rest);
    out
}

/// The anchors of a markdown file's headings, in order, with GitHub's suffixes `-1`, `-2`, … for
/// repeated ones.
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut out = BTreeSet::new();
    for (_, line) in prose_lines(text) {
        let hashes = line.len() - line.trim_start_matches('#').len();
        if !(1..=6).contains(&hashes) || !line[hashes..].starts_with([' ', '\t']) {
            continue;
        }
        let heading = line[hashes..].trim().trim_end_matches('#').trim_end();
        let base = slug(heading);
        let n = seen.entry(base.clone()).or_insert(0);
        out.insert(if *n == 0 {
            base.clone()
        } else {
            format!("{base}-{n}")
        });
        *n += 1;
    }
    out
}

/// A line with its code spans blanked out (a link spelled inside backticks is not a link).
fn without_code_spans(line: &str) -> String {
    let mut out = String::new();
    let mut in_code = false;
    for c in line.chars() {
        if c == '`' {
            in_code = !in_code;
            out.push('`');
        } else {
            out.push(if in_code { ' ' } else { c });
        }
    }
    out
}

/// The targets of the markdown links and images `[text](target)` of a file, with their line
/// numbers; a target's optional title (`(target "title")`) is left out.
fn links(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in prose_lines(text) {
        let line = without_code_spans(line);
        let mut rest = line.as_str();
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(j) = after.find(')') else {
                break;
            };
            let target = after[..j].split_whitespace().next().unwrap_or("");
            out.push((n, target.trim_matches(['<', '>']).to_string()));
            rest = &after[j + 1..];
        }
    }
    out
}

/// `base/../x/./y` → `x/y`, without touching the file system.
fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

/// Every broken link of the documentation, as `file:line: target: why`.
fn broken_links() -> Vec<String> {
    let files = documentation();
    let mut anchors_of: BTreeMap<PathBuf, BTreeSet<String>> = BTreeMap::new();
    let mut broken = Vec::new();
    for file in &files {
        let text = read(file);
        for (line, target) in links(&text) {
            let lower = target.to_lowercase();
            if target.is_empty()
                || lower.starts_with("http://")
                || lower.starts_with("https://")
                || lower.starts_with("mailto:")
            {
                continue;
            }
            let (path, anchor) = match target.split_once('#') {
                Some((p, a)) => (p, Some(a)),
                None => (target.as_str(), None),
            };
            let resolved = if path.is_empty() {
                file.clone()
            } else {
                normalize(&file.parent().unwrap_or(Path::new("")).join(path))
            };
            let at = format!("{}:{line}: {target}", file.display());
            if !root().join(&resolved).exists() {
                broken.push(format!("{at}: {} does not exist", resolved.display()));
                continue;
            }
            let Some(anchor) = anchor else { continue };
            if resolved.extension().is_none_or(|e| e != "md") {
                continue; // an anchor into source (e.g. `#L10`) is GitHub's, not a heading
            }
            let known = anchors_of
                .entry(resolved.clone())
                .or_insert_with(|| anchors(&read(&resolved)));
            if !known.contains(anchor) {
                broken.push(format!(
                    "{at}: no heading of {} has the anchor #{anchor}",
                    resolved.display()
                ));
            }
        }
    }
    broken
}

#[test]
fn docs_links_resolve_to_files_and_headings() {
    let broken = broken_links();
    assert!(
        broken.is_empty(),
        "{} broken link(s) in README.md and docs/*.md:\n{}",
        broken.len(),
        broken.join("\n")
    );
}

#[test]
fn docs_readme_fits_on_a_page() {
    let lines = read(Path::new("README.md")).lines().count();
    assert!(
        lines <= README_MAX_LINES,
        "README.md has {lines} lines, more than {README_MAX_LINES}: move a section into docs/"
    );
}

#[test]
fn docs_anchors_follow_github_rules() {
    let text =
        "# Fleets\n## Which certificate?\n### 4. What differs from the paper's text, and why\n\
                ## Documents\n```sh\n# a comment, not a heading\n```\n### Documents\n## Documents\n\
                ## The `serve` command ##\n## Running [the controller](x.md) on a robot\n";
    let got = anchors(text);
    let want: BTreeSet<String> = [
        "fleets",
        "which-certificate",
        "4-what-differs-from-the-papers-text-and-why",
        "documents",
        "documents-1",
        "documents-2",
        "the-serve-command",
        "running-the-controller-on-a-robot",
    ]
    .into_iter()
    .map(String::from)
    .collect();
    assert_eq!(got, want);
    assert!(!got.contains("a-comment-not-a-heading"));
}

#[test]
fn docs_links_skip_code_and_keep_images() {
    let text = "See [a](a.md#x) and ![pic](../examples/p.svg \"title\").\n\
                `[not](a link)` and\n```\n[nor](this.md)\n```\n[b](#y)\n";
    let got: Vec<(usize, String)> = links(text);
    assert_eq!(
        got,
        vec![
            (1, "a.md#x".to_string()),
            (1, "../examples/p.svg".to_string()),
            (6, "#y".to_string()),
        ]
    );
}
