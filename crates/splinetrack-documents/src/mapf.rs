//! MAPF benchmark grids and scenarios (the MovingAI benchmark of Stern et al., SoCS 2019): the map
//! variant `{"mapf": {"text", "cell_size"}}`, the reading of its text (the native `.map` form or
//! the 0/1 matrix form) into the core's [`OccupancyGrid`], the reading of `.scen` files (native,
//! or the `x y gx gy` form), and the fleet request of a map, a scenario and a number of agents.
//!
//! Convention: cell (column `x`, row `y`, row 0 the top row of the file) of a grid of `rows` rows
//! and cell size `s` has its centre at `((x + 0.5)·s, (rows − 1 − y + 0.5)·s)`; the grid's
//! bottom-left corner is the map's origin `(0, 0)`.

use std::collections::HashSet;
use std::fmt;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::fleet::{FleetPlanRequestDoc, FleetRobotDoc};
use crate::map::grid::{free_space_of, GridNotesDoc, GridRead};
use crate::map::{MapDoc, MapfMapDoc};
use crate::{CertificateDoc, ParametersDoc};
use splinetrack_core::cancel::{Cancel, Cancelled};
use splinetrack_core::error::{ptr, ErrorCode as C, Errors, Invalid};

use splinetrack_core::geometry::{FreeSpace, GridPose, GridReading, OccupancyGrid, Pick, P2};
use splinetrack_core::Limits;

/// A MAPF benchmark grid: its file's text and the side of a cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MapfGridDoc {
    /// The map file as text, in either form (told apart by its first line):
    /// MovingAI's native `.map` (`type octile`, `height H`, `width W`, `map`, then H rows of W
    /// characters: `.`, `G`, `S` free; `@`, `O`, `T`, `W` blocked), or the 0/1 matrix (the number
    /// of rows, the number of columns, then one line per row of space-separated `0` free and `1`
    /// blocked). The top row of the file is the grid's far edge (largest y). At most
    /// `limits.max_grid_image_bytes` bytes and `limits.max_grid_cells` cells.
    pub text: String,
    /// The side of a cell (m), in (0, 1000]. Cell (column x, row y from the top) has its centre at
    /// ((x + 0.5)·s, (rows − 1 − y + 0.5)·s).
    #[schema(exclusive_minimum = 0, maximum = 1000)]
    pub cell_size: f64,
    /// How far (m) simplifying the traced outline may move a wall into free space, as for
    /// occupancy grids; default 0: the walls are where the file puts them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0)]
    pub tolerance: Option<f64>,
    /// Obstacles smaller than this (m²) are removed (taken as free) and listed; default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0)]
    pub min_area: Option<f64>,
}

/// One thing wrong with a MAPF text, and its line (1-based).
#[derive(Debug, Clone, PartialEq)]
pub struct TextError {
    pub line: usize,
    pub code: C,
    pub message: String,
}

impl fmt::Display for TextError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

/// At most this many errors of one text are listed (a wrong file would give one per cell).
pub const MAX_TEXT_ERRORS: usize = 50;

/// The errors of one text, at most [`MAX_TEXT_ERRORS`] kept and the others counted.
#[derive(Debug, Default)]
struct Found {
    errors: Vec<TextError>,
    more: usize,
}

impl Found {
    fn push(&mut self, line: usize, code: C, message: impl Into<String>) {
        if self.errors.len() < MAX_TEXT_ERRORS {
            self.errors.push(TextError {
                line,
                code,
                message: message.into(),
            });
        } else {
            self.more += 1;
        }
    }

    fn finish<T>(mut self, value: T) -> Result<T, Vec<TextError>> {
        if self.errors.is_empty() {
            return Ok(value);
        }
        if self.more > 0 {
            let line = self.errors.last().map_or(1, |e| e.line);
            let code = self.errors.last().map_or(C::InvalidGridText, |e| e.code);
            self.errors.push(TextError {
                line,
                code,
                message: format!("and {} more error(s) not listed", self.more),
            });
        }
        Err(self.errors)
    }
}

/// The form of a MAPF map file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapfForm {
    /// MovingAI's `type octile` header and rows of characters.
    Native,
    /// Rows, columns, then rows of `0` and `1`.
    Matrix,
}

/// A MAPF grid as read: `blocked` row-major, row 0 the top row of the file.
#[derive(Debug, Clone, PartialEq)]
pub struct MapfGrid {
    pub form: MapfForm,
    pub width: usize,
    pub height: usize,
    pub blocked: Vec<bool>,
}

impl MapfGrid {
    /// Whether cell (column `x`, row `y` from the top) is on the grid and free.
    pub fn is_free(&self, x: usize, y: usize) -> bool {
        x < self.width && y < self.height && !self.blocked[y * self.width + x]
    }

    /// The centre of cell (column `x`, row `y` from the top) for cells of side `cell_size`.
    pub fn centre(&self, x: usize, y: usize, cell_size: f64) -> [f64; 2] {
        [
            (x as f64 + 0.5) * cell_size,
            ((self.height - 1 - y.min(self.height - 1)) as f64 + 0.5) * cell_size,
        ]
    }

    /// The core's occupancy grid of these cells (side `cell_size`, bottom-left corner at the
    /// origin); `None` when `cell_size` is not positive and finite.
    pub fn occupancy_grid(&self, cell_size: f64) -> Option<OccupancyGrid> {
        // white is free and black occupied, read with map_server's defaults
        let grey: Vec<u8> = self
            .blocked
            .iter()
            .map(|&b| if b { 0 } else { 255 })
            .collect();
        OccupancyGrid::new(
            self.width,
            self.height,
            &grey,
            None,
            &GridReading::default(),
            GridPose {
                resolution: cell_size,
                origin: P2::new(0.0, 0.0),
                yaw: 0.0,
            },
        )
    }
}

/// The text's lines, numbered from 1, `\r` stripped.
fn numbered(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
}

/// A size of a header: a positive integer.
fn size(word: Option<&str>, what: &str, line: usize, found: &mut Found) -> Option<usize> {
    match word.map(str::parse::<usize>) {
        Some(Ok(n)) if n > 0 => Some(n),
        Some(Ok(_)) => {
            found.push(
                line,
                C::TooSmall,
                format!("the {what} is 0: a grid has cells"),
            );
            None
        }
        _ => {
            found.push(
                line,
                C::InvalidGridText,
                format!(
                    "the {what} is {}, not a positive whole number",
                    word.map_or("missing".to_string(), |w| format!("`{w}`"))
                ),
            );
            None
        }
    }
}

/// `width × height` within `max_cells`, or the error.
fn within(width: usize, height: usize, max_cells: usize, line: usize, found: &mut Found) -> bool {
    match width.checked_mul(height) {
        Some(n) if n <= max_cells => true,
        _ => {
            found.push(
                line,
                C::TooLarge,
                format!(
                    "the grid is {width} × {height} cells, more than the limit of {max_cells} cells"
                ),
            );
            false
        }
    }
}

/// Reads a MAPF map in either form (the native form when its first line starts with `type`, the
/// matrix form when it is a number), of at most `max_cells` cells; every error with its line.
pub fn parse_mapf_map(text: &str, max_cells: usize) -> Result<MapfGrid, Vec<TextError>> {
    let first = text.lines().next().map(str::trim).unwrap_or("");
    if first.split_whitespace().next() == Some("type") {
        parse_native(text, max_cells)
    } else if first.parse::<usize>().is_ok() {
        parse_matrix(text, max_cells)
    } else {
        Err(vec![TextError {
            line: 1,
            code: C::InvalidGridText,
            message: format!(
                "a MAPF map starts with `type octile` (MovingAI's .map) or with the number of \
                 rows (the 0/1 matrix), this one with `{}`",
                first.chars().take(40).collect::<String>()
            ),
        }])
    }
}

fn parse_native(text: &str, max_cells: usize) -> Result<MapfGrid, Vec<TextError>> {
    let mut found = Found::default();
    let mut lines = numbered(text);
    let NativeHeader {
        height,
        width,
        end: header_end,
        seen_map,
    } = native_header(&mut lines, &mut found);
    if !seen_map {
        found.push(
            header_end.max(1),
            C::InvalidGridText,
            "the header has no `map` line: the rows follow it",
        );
    }
    let (Some(height), Some(width)) = (height, width) else {
        if seen_map {
            found.push(
                header_end,
                C::InvalidGridText,
                "the header gives no height or no width",
            );
        }
        return found.finish(MapfGrid::empty());
    };
    if !seen_map || !within(width, height, max_cells, header_end, &mut found) {
        return found.finish(MapfGrid::empty());
    }
    let mut blocked = Vec::with_capacity(width * height);
    let mut rows = 0;
    let mut last = header_end;
    for (n, line) in lines {
        last = n;
        if rows == height {
            if !line.trim().is_empty() {
                found.push(
                    n,
                    C::CountMismatch,
                    format!("the header gives {height} rows, and a further row follows"),
                );
                break;
            }
            continue;
        }
        rows += 1;
        let row = line.trim_end();
        let chars = row.chars().count();
        if chars != width {
            found.push(
                n,
                C::DimensionMismatch,
                format!(
                    "row {} has {chars} cells, the header's width is {width}",
                    rows - 1
                ),
            );
        }
        native_cells(row, width, n, &mut blocked, &mut found);
        blocked.resize(rows * width, true);
    }
    if rows < height {
        found.push(
            last,
            C::CountMismatch,
            format!("the header gives {height} rows, the file has {rows}"),
        );
    }
    found.finish(MapfGrid {
        form: MapfForm::Native,
        width,
        height,
        blocked,
    })
}

/// What the header of a MovingAI `.map` gives, and the line it ends at.
struct NativeHeader {
    height: Option<usize>,
    width: Option<usize>,
    end: usize,
    seen_map: bool,
}

/// Reads the header: `type octile`, `height H`, `width W` (either order), up to its `map` line.
fn native_header<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    found: &mut Found,
) -> NativeHeader {
    let (mut height, mut width) = (None, None);
    let mut header_end = 0;
    let mut seen_map = false;
    // the header: `type octile`, `height H`, `width W` (either order), `map`
    for (n, line) in lines {
        header_end = n;
        let mut words = line.split_whitespace();
        match words.next() {
            Some("type") => {
                if words.next() != Some("octile") {
                    found.push(
                        n,
                        C::InvalidGridText,
                        format!("`{line}`: the MovingAI header's type is `octile`"),
                    );
                }
            }
            Some("height") => height = size(words.next(), "height", n, found),
            Some("width") => width = size(words.next(), "width", n, found),
            Some("map") => {
                seen_map = true;
                break;
            }
            _ => found.push(
                n,
                C::InvalidGridText,
                format!(
                    "`{}`: a MovingAI header has the lines `type octile`, `height H`, `width W` \
                     and `map`",
                    line.chars().take(40).collect::<String>()
                ),
            ),
        }
    }
    NativeHeader {
        height,
        width,
        end: header_end,
        seen_map,
    }
}

/// The cells of one row (line `n`), at most `width`, pushed onto `blocked`.
fn native_cells(row: &str, width: usize, n: usize, blocked: &mut Vec<bool>, found: &mut Found) {
    for (i, c) in row.chars().enumerate().take(width) {
        match c {
            '.' | 'G' | 'S' => blocked.push(false),
            '@' | 'O' | 'T' | 'W' => blocked.push(true),
            other => {
                blocked.push(true);
                found.push(
                    n,
                    C::InvalidGridText,
                    format!(
                        "column {i}: `{}` is not a cell (`.`, `G`, `S` free; `@`, `O`, `T`, \
                         `W` blocked)",
                        other.escape_debug()
                    ),
                );
            }
        }
    }
}

fn parse_matrix(text: &str, max_cells: usize) -> Result<MapfGrid, Vec<TextError>> {
    let mut found = Found::default();
    let mut lines = numbered(text);
    let mut header = |what: &str, found: &mut Found| match lines.next() {
        Some((n, line)) => {
            let mut words = line.split_whitespace();
            let v = size(words.next(), what, n, found);
            if words.next().is_some() {
                found.push(
                    n,
                    C::InvalidGridText,
                    format!("the line of the {what} holds one number"),
                );
            }
            v.map(|v| (n, v))
        }
        None => {
            found.push(
                1,
                C::InvalidGridText,
                format!("the 0/1 matrix form gives the number of rows, then the {what}"),
            );
            None
        }
    };
    let rows_at = header("number of rows", &mut found);
    let cols_at = header("number of columns", &mut found);
    let (Some((_, height)), Some((at, width))) = (rows_at, cols_at) else {
        return found.finish(MapfGrid::empty());
    };
    if !within(width, height, max_cells, at, &mut found) {
        return found.finish(MapfGrid::empty());
    }
    let mut blocked = Vec::with_capacity(width * height);
    let mut rows = 0;
    let mut last = at;
    for (n, line) in lines {
        last = n;
        if rows == height {
            if !line.trim().is_empty() {
                found.push(
                    n,
                    C::CountMismatch,
                    format!("the first line gives {height} rows, and a further row follows"),
                );
                break;
            }
            continue;
        }
        rows += 1;
        let mut count = 0;
        for (i, w) in line.split_whitespace().enumerate() {
            count += 1;
            if i >= width {
                continue;
            }
            match w {
                "0" => blocked.push(false),
                "1" => blocked.push(true),
                other => {
                    blocked.push(true);
                    found.push(
                        n,
                        C::InvalidGridText,
                        format!(
                            "column {i}: `{}` is not a cell (`0` free, `1` blocked)",
                            other.chars().take(20).collect::<String>().escape_debug()
                        ),
                    );
                }
            }
        }
        if count != width {
            found.push(
                n,
                C::DimensionMismatch,
                format!(
                    "row {} has {count} cells, the second line's number of columns is {width}",
                    rows - 1
                ),
            );
        }
        blocked.resize(rows * width, true);
    }
    if rows < height {
        found.push(
            last,
            C::CountMismatch,
            format!("the first line gives {height} rows, the file has {rows}"),
        );
    }
    found.finish(MapfGrid {
        form: MapfForm::Matrix,
        width,
        height,
        blocked,
    })
}

impl MapfGrid {
    fn empty() -> MapfGrid {
        MapfGrid {
            form: MapfForm::Native,
            width: 0,
            height: 0,
            blocked: Vec::new(),
        }
    }
}

/// The errors of a text as errors of a document, all at `at` (the text's pointer), each message
/// naming its line.
pub fn text_errors(errors: &[TextError], at: &str) -> Invalid {
    let mut errs = Errors::default();
    for e in errors {
        errs.push(e.code, at, e.to_string());
    }
    errs.into_invalid()
        .unwrap_or_else(|| Invalid::one(C::InvalidGridText, at, "the text cannot be read"))
}

/// Validates a MAPF grid and reads its free space, polling `cancel`; `base` is its pointer
/// (`/map/mapf`), `request` that of the request holding a plan's `start` and `goal` (`""`).
pub fn validate_mapf(
    doc: &MapfGridDoc,
    limits: &Limits,
    base: &str,
    pick: Pick,
    request: &str,
    cancel: &Cancel,
) -> Result<Result<(FreeSpace, GridNotesDoc), Invalid>, Cancelled> {
    let mut errs = Errors::default();
    let at = |m: &str| ptr(base, m);
    let s = doc.cell_size;
    if !s.is_finite() {
        errs.push(C::NonFinite, at("cell_size"), "the cell size is not finite");
    } else if s <= 0.0 {
        errs.push(
            C::NonPositive,
            at("cell_size"),
            format!("the cell size is {s} m: a cell's side must be positive"),
        );
    } else if s > 1000.0 {
        errs.push(
            C::OutOfRange,
            at("cell_size"),
            format!("the cell size is {s} m, more than 1000 m"),
        );
    }
    let tolerance = doc.tolerance.unwrap_or(0.0);
    let min_area = doc.min_area.unwrap_or(0.0);
    crate::map::grid::check_simplification(tolerance, s, doc.min_area, base, &mut errs);
    // the text's size before reading it
    if doc.text.len() > limits.max_grid_image_bytes {
        errs.push(
            C::TooLarge,
            at("text"),
            format!(
                "the text is {} bytes, more than the limit of {} bytes",
                doc.text.len(),
                limits.max_grid_image_bytes
            ),
        );
    }
    if let Err(e) = errs.check() {
        return Ok(Err(e));
    }
    let text_at = at("text");
    let grid = match parse_mapf_map(&doc.text, limits.max_grid_cells) {
        Ok(g) => g,
        Err(errors) => return Ok(Err(text_errors(&errors, &text_at))),
    };
    cancel.check()?;
    let Some(occupancy) = grid.occupancy_grid(s) else {
        return Ok(Err(Invalid::one(
            C::TooLarge,
            text_at,
            "the grid is too large",
        )));
    };
    let how = GridRead {
        tolerance,
        min_area,
        pick,
        base,
        data: &text_at,
        no_free_cell: "the grid has no free cell",
        request,
    };
    free_space_of(&occupancy, &how, limits, cancel)
}

// ---- scenarios

/// One agent of a MAPF scenario: its start and goal cells (column, row from the top) and its
/// line (1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MapfAgent {
    pub line: usize,
    pub start: (usize, usize),
    pub goal: (usize, usize),
}

/// A MAPF scenario as read: its agents, and the map size a native `.scen` names.
#[derive(Debug, Clone, PartialEq)]
pub struct MapfScenario {
    pub agents: Vec<MapfAgent>,
    /// `(width, height)` of the map each native line names (the first line's).
    pub map_size: Option<(usize, usize)>,
}

/// The most agents a scenario may list.
pub const MAX_SCENARIO_AGENTS: usize = 100_000;

/// A cell coordinate of a scenario line.
fn coordinate(word: &str, what: &str, line: usize, found: &mut Found) -> Option<usize> {
    match word.parse::<usize>() {
        Ok(v) => Some(v),
        Err(_) => {
            found.push(
                line,
                C::InvalidGridText,
                format!("the {what} is `{word}`, not a whole number ≥ 0"),
            );
            None
        }
    }
}

/// Reads a MAPF scenario: the native `.scen` (first line `version 1`, then lines `bucket map
/// width height sx sy gx gy optimal`, tab- or space-separated) or the `x y gx gy` form (first
/// line the number of agents); every error with its line.
pub fn parse_mapf_scenario(text: &str) -> Result<MapfScenario, Vec<TextError>> {
    let mut found = Found::default();
    let mut lines = numbered(text);
    let Some((_, first)) = lines.next() else {
        return Err(vec![TextError {
            line: 1,
            code: C::InvalidGridText,
            message: "the scenario is empty".into(),
        }]);
    };
    let native = scenario_form(first, &mut found)?;
    let mut agents = Vec::new();
    let mut map_size = None;
    for (n, line) in lines {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.is_empty() {
            continue;
        }
        if agents.len() >= MAX_SCENARIO_AGENTS {
            found.push(
                n,
                C::TooLarge,
                format!("more than the limit of {MAX_SCENARIO_AGENTS} agents of a scenario"),
            );
            break;
        }
        let cells: &[&str] = match (native, words.len()) {
            (None, 9) => {
                let w = coordinate(words[2], "map width", n, &mut found);
                let h = coordinate(words[3], "map height", n, &mut found);
                if let (Some(w), Some(h), None) = (w, h, map_size) {
                    map_size = Some((w, h));
                }
                &words[4..8]
            }
            (Some(_), 4) => &words[..],
            (None, k) => {
                found.push(
                    n,
                    C::InvalidGridText,
                    format!(
                        "{k} fields: a line of a .scen is `bucket map width height sx sy gx gy \
                         optimal` (9)"
                    ),
                );
                continue;
            }
            (Some(_), k) => {
                found.push(
                    n,
                    C::InvalidGridText,
                    format!("{k} fields: a line of this form is `x y gx gy` (4)"),
                );
                continue;
            }
        };
        let c: Vec<Option<usize>> = ["start x", "start y", "goal x", "goal y"]
            .iter()
            .zip(cells)
            .map(|(what, w)| coordinate(w, what, n, &mut found))
            .collect();
        if let [Some(sx), Some(sy), Some(gx), Some(gy)] = c[..] {
            agents.push(MapfAgent {
                line: n,
                start: (sx, sy),
                goal: (gx, gy),
            });
        }
    }
    if let Some(count) = native {
        let listed = agents.len() + found.errors.len() + found.more;
        if found.errors.is_empty() && listed != count {
            found.push(
                1,
                C::CountMismatch,
                format!("the first line gives {count} agents, the file lists {listed}"),
            );
        }
    }
    found.finish(MapfScenario { agents, map_size })
}

/// A scenario's form, from its first line: `None` for the native `.scen` (`version 1`), or the
/// number of agents of the `x y gx gy` form; a first line that is neither refuses the scenario.
fn scenario_form(first: &str, found: &mut Found) -> Result<Option<usize>, Vec<TextError>> {
    let mut words = first.split_whitespace();
    match words.next() {
        Some("version") => {
            if !matches!(words.next(), Some("1" | "1.0")) {
                found.push(1, C::InvalidGridText, "the scenario's version is 1");
            }
            Ok(None)
        }
        Some(w) => match w.parse::<usize>() {
            Ok(n) if n <= MAX_SCENARIO_AGENTS => Ok(Some(n)),
            Ok(n) => Err(vec![TextError {
                line: 1,
                code: C::TooLarge,
                message: format!(
                    "{n} agents, more than the limit of {MAX_SCENARIO_AGENTS} of a scenario"
                ),
            }]),
            Err(_) => Err(vec![TextError {
                line: 1,
                code: C::InvalidGridText,
                message: format!(
                    "a scenario starts with `version 1` (MovingAI's .scen) or with the \
                         number of agents (the `x y gx gy` form), this one with `{}`",
                    first.chars().take(40).collect::<String>()
                ),
            }]),
        },
        None => Err(vec![TextError {
            line: 1,
            code: C::InvalidGridText,
            message: "the first line is empty: a scenario starts with `version 1` or with \
                          the number of agents"
                .into(),
        }]),
    }
}

/// The first `n` agents whose starts are distinct and whose goals are distinct (as MAPF
/// benchmarks take them), each on a free cell of `grid`; errors name the scenario's lines.
pub fn pick_agents(
    scenario: &MapfScenario,
    grid: &MapfGrid,
    n: usize,
) -> Result<Vec<MapfAgent>, Vec<TextError>> {
    let mut found = Found::default();
    if let Some((w, h)) = scenario.map_size {
        if (w, h) != (grid.width, grid.height) {
            found.push(
                scenario.agents.first().map_or(2, |a| a.line),
                C::DimensionMismatch,
                format!(
                    "the scenario is for a map of {w} × {h} cells, this map is {} × {}",
                    grid.width, grid.height
                ),
            );
            return found.finish(Vec::new());
        }
    }
    let (mut starts, mut goals) = (HashSet::new(), HashSet::new());
    let mut out = Vec::with_capacity(n.min(scenario.agents.len()));
    for a in &scenario.agents {
        if out.len() == n {
            break;
        }
        for (what, (x, y)) in [("start", a.start), ("goal", a.goal)] {
            if !grid.is_free(x, y) {
                found.push(
                    a.line,
                    if what == "start" {
                        C::StartOutside
                    } else {
                        C::GoalOutside
                    },
                    format!(
                        "the {what} (column {x}, row {y}) is {} of the {} × {} map",
                        if x < grid.width && y < grid.height {
                            "a blocked cell"
                        } else {
                            "outside"
                        },
                        grid.width,
                        grid.height
                    ),
                );
            }
        }
        if starts.contains(&a.start) || goals.contains(&a.goal) {
            continue;
        }
        starts.insert(a.start);
        goals.insert(a.goal);
        out.push(*a);
    }
    if found.errors.is_empty() && out.len() < n {
        found.push(
            scenario.agents.last().map_or(1, |a| a.line),
            C::TooSmall,
            format!(
                "{n} agents asked, the scenario has {} with distinct starts and distinct goals",
                out.len()
            ),
        );
    }
    found.finish(out)
}

/// What a fleet request of MAPF agents is planned with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapfFleetOptions {
    /// The side of a cell (m).
    pub cell_size: f64,
    /// Every robot's nominal speed (m/s).
    pub speed: f64,
    pub clearance: f64,
    pub tube_radius: f64,
    pub max_speed: f64,
    pub disturbance_bound: f64,
}

impl Default for MapfFleetOptions {
    fn default() -> Self {
        MapfFleetOptions {
            cell_size: 1.0,
            speed: 1.0,
            clearance: 0.25,
            tube_radius: 0.1,
            max_speed: 1.5,
            disturbance_bound: 0.02,
        }
    }
}

/// The fleet request of `agents` on the map of `text` (read as `grid`): one robot per agent, id
/// `a{k}` (`k` its index among the scenario's agents), from its start cell's centre to its goal
/// cell's, every robot with a tube certificate of the options' parameters.
pub fn mapf_fleet_request(
    text: &str,
    grid: &MapfGrid,
    scenario: &MapfScenario,
    agents: &[MapfAgent],
    options: &MapfFleetOptions,
) -> FleetPlanRequestDoc {
    let s = options.cell_size;
    let index = |a: &MapfAgent| {
        scenario
            .agents
            .iter()
            .position(|b| b.line == a.line)
            .unwrap_or(0)
    };
    FleetPlanRequestDoc {
        map: Some(MapDoc::Mapf(MapfMapDoc {
            mapf: MapfGridDoc {
                text: text.to_string(),
                cell_size: s,
                tolerance: None,
                min_area: None,
            },
            frame: None,
        })),
        cells: None,
        speed: options.speed,
        dynamics: None,
        parameters: Some(ParametersDoc {
            clearance: Some(options.clearance),
            certificate: Some(CertificateDoc::Tube),
            tube_radius: Some(options.tube_radius),
            max_speed: Some(options.max_speed),
            disturbance_bound: Some(options.disturbance_bound),
            ..ParametersDoc::default()
        }),
        robots: agents
            .iter()
            .map(|a| FleetRobotDoc {
                id: format!("a{}", index(a)),
                start: grid.centre(a.start.0, a.start.1, s).to_vec(),
                goal: grid.centre(a.goal.0, a.goal.1, s).to_vec(),
                speed: None,
                parameters: None,
                priority: None,
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NATIVE: &str = "type octile\nheight 3\nwidth 4\nmap\n..@.\n.TT.\nGS.W\n";
    const MATRIX: &str = "3\n4\n0 0 1 0 \n0 1 1 0\n0 0 0 1\n";

    fn codes(errors: &[TextError]) -> Vec<(usize, C)> {
        errors.iter().map(|e| (e.line, e.code)).collect()
    }

    #[test]
    fn both_forms_read_the_same_cells_top_row_first() {
        let native = parse_mapf_map(NATIVE, 100).unwrap();
        let matrix = parse_mapf_map(MATRIX, 100).unwrap();
        assert_eq!(native.form, MapfForm::Native);
        assert_eq!(matrix.form, MapfForm::Matrix);
        assert_eq!((native.width, native.height), (4, 3));
        assert_eq!(native.blocked, matrix.blocked);
        assert!(native.is_free(0, 0) && !native.is_free(2, 0) && !native.is_free(3, 2));
        assert!(!native.is_free(4, 0) && !native.is_free(0, 3));
        // row 0 is the top: its centre has the largest y
        assert_eq!(native.centre(0, 0, 1.0), [0.5, 2.5]);
        assert_eq!(native.centre(3, 2, 0.5), [1.75, 0.25]);
    }

    #[test]
    fn the_occupancy_grid_puts_row_zero_at_the_top() {
        let g = parse_mapf_map(NATIVE, 100)
            .unwrap()
            .occupancy_grid(2.0)
            .unwrap();
        use splinetrack_core::geometry::Occupancy;
        // the core counts rows from the bottom: file row 0 is its row 2
        assert_eq!(g.cell(2, 2), Occupancy::Occupied);
        assert_eq!(g.cell(0, 2), Occupancy::Free);
        assert_eq!(g.cell(3, 0), Occupancy::Occupied);
        assert_eq!(g.cell_at(&P2::new(5.0, 5.0)), Some((2, 2)));
    }

    #[test]
    fn windows_line_ends_and_trailing_blank_lines_are_read() {
        let crlf = NATIVE.replace('\n', "\r\n") + "\r\n\r\n";
        assert_eq!(
            parse_mapf_map(&crlf, 100).unwrap().blocked,
            parse_mapf_map(NATIVE, 100).unwrap().blocked
        );
    }

    #[test]
    fn every_error_of_a_native_map_is_listed_with_its_line() {
        let bad = "type octile\nheight 3\nwidth 4\nmap\n..@\n.TX.\n";
        let e = parse_mapf_map(bad, 100).unwrap_err();
        assert_eq!(
            codes(&e),
            vec![
                (5, C::DimensionMismatch),
                (6, C::InvalidGridText),
                (6, C::CountMismatch)
            ],
            "{e:?}"
        );
        assert!(e[1].message.contains("column 2") && e[1].message.contains('X'));
        // the header
        let e = parse_mapf_map("type hex\nheight x\nwidth 4\nmap\n", 100).unwrap_err();
        assert_eq!(
            codes(&e)[..2],
            [(1, C::InvalidGridText), (2, C::InvalidGridText)]
        );
        let e = parse_mapf_map("type octile\nheight 2\nwidth 2\n..\n", 100).unwrap_err();
        assert!(
            e.iter().any(|e| e.message.contains("no `map` line")),
            "{e:?}"
        );
        // a row too many
        let e = parse_mapf_map("type octile\nheight 1\nwidth 2\nmap\n..\n..\n", 100).unwrap_err();
        assert_eq!(codes(&e), vec![(6, C::CountMismatch)]);
        // neither form
        let e = parse_mapf_map("P2 3 3", 100).unwrap_err();
        assert_eq!(codes(&e), vec![(1, C::InvalidGridText)]);
    }

    #[test]
    fn every_error_of_a_matrix_is_listed_with_its_line() {
        let e = parse_mapf_map("2\n3\n0 0 2\n0 0\n", 100).unwrap_err();
        assert_eq!(
            codes(&e),
            vec![(3, C::InvalidGridText), (4, C::DimensionMismatch)],
            "{e:?}"
        );
        let e = parse_mapf_map("2\nthree\n", 100).unwrap_err();
        assert_eq!(codes(&e), vec![(2, C::InvalidGridText)]);
        let e = parse_mapf_map("3\n2\n0 0\n", 100).unwrap_err();
        assert_eq!(codes(&e), vec![(3, C::CountMismatch)]);
        let e = parse_mapf_map("0\n2\n", 100).unwrap_err();
        assert_eq!(codes(&e), vec![(1, C::TooSmall)]);
    }

    #[test]
    fn sizes_are_bounded_before_the_cells_are_read() {
        let e =
            parse_mapf_map("type octile\nheight 100000\nwidth 100000\nmap\n", 1000).unwrap_err();
        assert_eq!(codes(&e), vec![(4, C::TooLarge)]);
        let e = parse_mapf_map(&format!("{}\n{}\n", usize::MAX, usize::MAX), 1000).unwrap_err();
        assert_eq!(codes(&e), vec![(2, C::TooLarge)]);
    }

    #[test]
    fn a_wrong_file_lists_a_bounded_number_of_errors() {
        let rows = "xxxxxxxxxx\n".repeat(100);
        let text = format!("type octile\nheight 100\nwidth 10\nmap\n{rows}");
        let e = parse_mapf_map(&text, 10_000).unwrap_err();
        assert_eq!(e.len(), MAX_TEXT_ERRORS + 1);
        assert!(e[MAX_TEXT_ERRORS].message.contains("950 more"), "{e:?}");
    }

    const SCEN: &str = "version 1\n\
        0\tm.map\t4\t3\t0\t0\t3\t0\t3.0\n\
        0\tm.map\t4\t3\t0\t0\t1\t2\t2.0\n\
        0 m.map 4 3 1 0 3 0 3.0\n\
        0 m.map 4 3 3 0 0 1 4.0\n";

    #[test]
    fn scenarios_in_both_forms() {
        let s = parse_mapf_scenario(SCEN).unwrap();
        assert_eq!(s.map_size, Some((4, 3)));
        assert_eq!(s.agents.len(), 4);
        assert_eq!(
            s.agents[0],
            MapfAgent {
                line: 2,
                start: (0, 0),
                goal: (3, 0)
            }
        );
        let xy = parse_mapf_scenario("2\n0 0 3 0\n3\t0\t0\t1\n").unwrap();
        assert_eq!(xy.map_size, None);
        assert_eq!(xy.agents[1].start, (3, 0));
        assert_eq!(xy.agents[1].line, 3);
    }

    #[test]
    fn scenario_errors_name_their_lines() {
        let e = parse_mapf_scenario("version 2\n0 m 4 3 0 0 3\n0 m 4 3 a 0 3 0 1\n").unwrap_err();
        assert_eq!(
            codes(&e),
            vec![
                (1, C::InvalidGridText),
                (2, C::InvalidGridText),
                (3, C::InvalidGridText)
            ],
            "{e:?}"
        );
        let e = parse_mapf_scenario("3\n0 0 3 0\n").unwrap_err();
        assert_eq!(codes(&e), vec![(1, C::CountMismatch)]);
        let e = parse_mapf_scenario("agents\n").unwrap_err();
        assert_eq!(codes(&e), vec![(1, C::InvalidGridText)]);
        let e = parse_mapf_scenario("2\n0 0 3 0 1\n").unwrap_err();
        assert_eq!(codes(&e), vec![(2, C::InvalidGridText)]);
    }

    #[test]
    fn agents_are_taken_with_distinct_starts_and_distinct_goals() {
        let grid = parse_mapf_map(NATIVE, 100).unwrap();
        let s = parse_mapf_scenario(SCEN).unwrap();
        // line 3 repeats line 2's start, line 4 its goal
        let picked = pick_agents(&s, &grid, 2).unwrap();
        assert_eq!(
            picked.iter().map(|a| a.line).collect::<Vec<_>>(),
            vec![2, 5]
        );
        let e = pick_agents(&s, &grid, 3).unwrap_err();
        assert_eq!(codes(&e), vec![(5, C::TooSmall)]);
        // an agent on a blocked cell, and a scenario for another map
        let blocked = parse_mapf_scenario("1\n2 0 0 0\n").unwrap();
        let e = pick_agents(&blocked, &grid, 1).unwrap_err();
        assert_eq!(codes(&e), vec![(2, C::StartOutside)]);
        let other = parse_mapf_scenario("version 1\n0 m 5 5 0 0 1 1 1\n").unwrap();
        let e = pick_agents(&other, &grid, 1).unwrap_err();
        assert_eq!(codes(&e), vec![(2, C::DimensionMismatch)]);
    }

    #[test]
    fn the_fleet_request_puts_robots_at_cell_centres() {
        let grid = parse_mapf_map(NATIVE, 100).unwrap();
        let s = parse_mapf_scenario(SCEN).unwrap();
        let picked = pick_agents(&s, &grid, 2).unwrap();
        let options = MapfFleetOptions {
            cell_size: 2.0,
            ..MapfFleetOptions::default()
        };
        let doc = mapf_fleet_request(NATIVE, &grid, &s, &picked, &options);
        assert_eq!(doc.robots[0].id, "a0");
        assert_eq!(doc.robots[1].id, "a3");
        assert_eq!(doc.robots[0].start, vec![1.0, 5.0]);
        assert_eq!(doc.robots[0].goal, vec![7.0, 5.0]);
        let p = doc.parameters.unwrap();
        assert_eq!(p.certificate, Some(CertificateDoc::Tube));
        assert_eq!(p.tube_radius, Some(0.1));
    }

    #[test]
    fn the_map_variant_is_validated_with_pointers() {
        let limits = Limits::default();
        let doc = |text: &str, cell_size: f64| MapfGridDoc {
            text: text.into(),
            cell_size,
            tolerance: None,
            min_area: None,
        };
        let run = |d: &MapfGridDoc, limits: &Limits| {
            validate_mapf(d, limits, "/map/mapf", Pick::Largest, "", &Cancel::never()).unwrap()
        };
        let (space, notes) = run(&doc(NATIVE, 1.0), &limits).unwrap();
        assert_eq!((notes.width, notes.height), (4, 3));
        // 12 cells, 5 blocked; of the 7 free, (3,0) is cut off: the largest component has 6
        assert!((space.area() - 6.0).abs() < 1e-9, "{}", space.area());
        let e = run(&doc(NATIVE, 0.0), &limits).unwrap_err();
        assert_eq!(e.errors()[0].code, C::NonPositive);
        assert_eq!(e.errors()[0].pointer, "/map/mapf/cell_size");
        let e = run(&doc("2\n2\n0 x\n0\n", 1.0), &limits).unwrap_err();
        let got: Vec<(C, &str)> = e
            .errors()
            .iter()
            .map(|e| (e.code, e.pointer.as_str()))
            .collect();
        assert_eq!(
            got,
            vec![
                (C::InvalidGridText, "/map/mapf/text"),
                (C::DimensionMismatch, "/map/mapf/text")
            ]
        );
        assert!(e.errors()[0].message.starts_with("line 3:"));
        let e = run(&doc("1\n1\n1\n", 1.0), &limits).unwrap_err();
        assert_eq!(e.errors()[0].code, C::NoFreeSpace);
        let small = Limits {
            max_grid_image_bytes: 10,
            ..limits
        };
        let e = run(&doc(NATIVE, 1.0), &small).unwrap_err();
        assert_eq!(e.errors()[0].code, C::TooLarge);
        assert_eq!(e.errors()[0].pointer, "/map/mapf/text");
        let few = Limits {
            max_grid_cells: 11,
            ..limits
        };
        let e = run(&doc(NATIVE, 1.0), &few).unwrap_err();
        assert_eq!(e.errors()[0].code, C::TooLarge);
    }
}
