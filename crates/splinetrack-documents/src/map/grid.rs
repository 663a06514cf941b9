//! Occupancy grids on the wire (`{"occupancy_grid": {…}}`, ROS map_server's map.yaml fields with
//! the image inline as base64), their image decoding (PGM by hand, PNG by the `png` crate), and
//! their validation into the core's [`OccupancyGrid`] and free space.
//!
//! Also the grid forms of a map, `{"occupancy_grid": …}` and `{"mapf": …}` (a MAPF grid, read in
//! `mapf.rs`): one place for a map given as cells.

use base64::engine::{DecodePaddingMode, GeneralPurpose, GeneralPurposeConfig};
use base64::Engine;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::bounds::COORDINATE;
use splinetrack_core::cancel::{Cancel, Cancelled};
use splinetrack_core::error::{ptr, ErrorCode as C, Errors, Invalid};
use splinetrack_core::geometry::round_coordinate;
use splinetrack_core::geometry::{
    FreeSpace, GridError, GridMode, GridPose, GridReading, GridSettings, GridSpace, MergeInto,
    OccupancyGrid, Pick, Region, P2,
};
use splinetrack_core::Limits;

use super::frame_schema;
use crate::mapf::MapfGridDoc;

/// `{"mapf": {"text", "cell_size"}, "frame"?}`: a MAPF benchmark grid (MovingAI's `.map`, or the
/// 0/1 matrix form), its bottom-left corner at the origin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MapfMapDoc {
    pub mapf: MapfGridDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = frame_schema)]
    pub frame: Option<String>,
}

/// `{"occupancy_grid": {…}, "frame"?}`: a ROS map_server map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GridMapDoc {
    pub occupancy_grid: OccupancyGridDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = frame_schema)]
    pub frame: Option<String>,
}

/// A ROS map_server occupancy grid: the image and the fields of its map.yaml.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct OccupancyGridDoc {
    /// The image file, base64 (standard alphabet, padding optional): a PGM (P5 or P2) or a PNG
    /// (grey, grey and alpha, RGB or RGBA, any bit depth; colours are averaged, a transparent
    /// pixel is unknown). The top row of the image is the grid's far edge (largest y).
    pub image: String,
    /// The side of a cell (m), in (0, 1000] (0 is refused).
    #[schema(exclusive_minimum = 0, maximum = 1000)]
    pub resolution: f64,
    /// `[x, y, yaw]`: the pose of the grid's bottom-left corner in the map's frame (m, m, rad);
    /// the grid is turned by `yaw` about it, in [−2π, 2π].
    #[schema(value_type = Vec<f64>, min_items = 3, max_items = 3)]
    pub origin: Vec<f64>,
    /// Black is free and white occupied (map_server's `negate: 1`).
    #[serde(default)]
    pub negate: bool,
    /// A pixel is occupied when its occupancy probability exceeds this (default 0.65).
    #[serde(default = "default_occupied")]
    #[schema(minimum = 0, maximum = 1)]
    pub occupied_thresh: f64,
    /// A pixel is free when its occupancy probability is below this (default 0.196); between the
    /// two it is unknown, and unknown is not free. At most `occupied_thresh`.
    #[serde(default = "default_free")]
    #[schema(minimum = 0, maximum = 1)]
    pub free_thresh: f64,
    #[serde(default)]
    pub mode: GridModeDoc,
    /// How far (m) simplifying the traced outline may move a wall into free space (never out of
    /// it); default one cell, at most 100 cells. 0 keeps the traced outline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0)]
    pub tolerance: Option<f64>,
    /// Obstacles smaller than this (m²) are removed (taken as free) and listed; default none. A
    /// noisy grid's specks of a few cells each can exceed the map's hole and vertex limits: give
    /// the area of the largest speck to remove them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0)]
    pub min_area: Option<f64>,
}

fn default_occupied() -> f64 {
    GridReading::default().occupied_thresh
}

fn default_free() -> f64 {
    GridReading::default().free_thresh
}

/// map_server's `mode`: `trinary` (default) and `scale` read `p = (255 − v)/255` (`v/255` with
/// `negate`) against the thresholds; `raw` reads the value as occupancy in percent (above 100
/// unknown).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GridModeDoc {
    #[default]
    Trinary,
    Scale,
    Raw,
}

/// How an occupancy grid (or a MAPF grid) was read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GridNotesDoc {
    /// Cells across and up.
    pub width: usize,
    pub height: usize,
    /// The side of a cell (m): the occupancy grid's `resolution`, a MAPF grid's `cell_size`.
    #[serde(default)]
    pub resolution: f64,
    /// Vertices of the exactly traced outline of the free component used, and of the outline used.
    pub traced_vertices: usize,
    pub vertices: usize,
    /// Whether the simplified outline was used (else the traced one: its simplification was not
    /// a valid map).
    pub simplified: bool,
    /// How far (m) simplification could move a wall into free space.
    pub tolerance: f64,
    /// Free cells taken as not free because they touched the free space only at a corner.
    pub separated_cells: usize,
    /// Free components not used (the one holding the start, or the largest, is), largest first;
    /// at most 100 listed, `ignored_count` in all.
    pub ignored: Vec<RegionDoc>,
    pub ignored_count: usize,
    /// Obstacles removed as smaller than `min_area`, largest first; at most 100 listed.
    pub removed: Vec<RegionDoc>,
    pub removed_count: usize,
    /// Obstacles that the simplification made touch each other or the outline, merged by an exact
    /// union (the free space is the outline's area less the obstacles'); at most 100 listed,
    /// `merged_count` in all.
    #[serde(default)]
    pub merged: Vec<GridMergedDoc>,
    #[serde(default)]
    pub merged_count: usize,
    /// Vertices of the traced rings that were simplified (the outline and the obstacles kept)
    /// and of the rings used: what the `simplified` warning reports (not on the wire).
    #[serde(skip)]
    pub simplification: (usize, usize),
}

/// Obstacles of a grid, as traced, that became one obstacle or part of the outline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GridMergedDoc {
    pub into: crate::map::MergedInto,
    /// How many obstacles were merged.
    pub obstacles: usize,
    /// Per obstacle (at most 100), the mean of its traced corners in the map's frame.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub at: Vec<[f64; 2]>,
}

/// A region of a grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RegionDoc {
    pub cells: usize,
    /// m², rounded to 10⁻⁶ m².
    pub area: f64,
    /// A point of it (a cell's centre for a free component, the mean of the corners for an
    /// obstacle), in the map's frame.
    #[schema(value_type = Vec<f64>, min_items = 2, max_items = 2)]
    pub at: [f64; 2],
}

/// At most this many regions are listed.
const MAX_LISTED: usize = 100;

/// An image decoded: grey values and alphas, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct GridImage {
    pub width: usize,
    pub height: usize,
    pub grey: Vec<u8>,
    pub alpha: Option<Vec<u8>>,
}

/// Decodes a PGM or PNG image of at most `max_cells` pixels; the error says why not.
pub fn decode_image(bytes: &[u8], max_cells: usize) -> Result<GridImage, (C, String)> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        decode_png(bytes, max_cells)
    } else if bytes.starts_with(b"P5") || bytes.starts_with(b"P2") {
        decode_pgm(bytes, max_cells)
    } else {
        let head: String = bytes
            .iter()
            .take(8)
            .map(|b| format!("{b:02x}"))
            .collect::<Vec<_>>()
            .join(" ");
        Err((
            C::InvalidImage,
            format!("the image is neither a PGM (P5, P2) nor a PNG: it starts with {head}"),
        ))
    }
}

fn too_many(w: usize, h: usize, max: usize) -> Option<(C, String)> {
    match w.checked_mul(h) {
        Some(0) => Some((
            C::InvalidImage,
            format!("the image is {w} × {h} pixels: empty"),
        )),
        Some(n) if n <= max => None,
        _ => Some((
            C::TooLarge,
            format!("the image is {w} × {h} pixels, more than the limit of {max} cells"),
        )),
    }
}

/// The PGM number at `*at` (header tokens: width, height, maxval; an ASCII PGM's pixels),
/// after whitespace and `#` comments; `at` moves past it.
fn pgm_token(bytes: &[u8], at: &mut usize) -> Option<u32> {
    loop {
        match bytes.get(*at)? {
            b'#' => {
                while *bytes.get(*at)? != b'\n' {
                    *at += 1;
                }
            }
            c if c.is_ascii_whitespace() => *at += 1,
            _ => break,
        }
    }
    let start = *at;
    while bytes.get(*at).is_some_and(u8::is_ascii_digit) {
        *at += 1;
    }
    std::str::from_utf8(&bytes[start..*at]).ok()?.parse().ok()
}

/// The width and height an image's header declares, from its first bytes (a PNG's `IHDR`, a
/// PGM's first two numbers); `None` when they do not say.
fn declared_size(head: &[u8]) -> Option<(u64, u64)> {
    if head.starts_with(b"\x89PNG\r\n\x1a\n") && head.get(12..16) == Some(b"IHDR") {
        let word = |at: usize| {
            let b: [u8; 4] = head.get(at..at + 4)?.try_into().ok()?;
            Some(u64::from(u32::from_be_bytes(b)))
        };
        return Some((word(16)?, word(20)?));
    }
    if head.starts_with(b"P5") || head.starts_with(b"P2") {
        let mut at = 2;
        let w = pgm_token(head, &mut at)?;
        let h = pgm_token(head, &mut at)?;
        return Some((u64::from(w), u64::from(h)));
    }
    None
}

/// Bytes of working memory that reading a grid takes a cell (the decoded pixels, the free-space
/// mask, the traced outlines): 11–12 measured on a grey PGM, and a PNG with colour and alpha
/// decodes 4 more.
pub const GRID_BYTES_PER_CELL: u64 = 16;

/// The image's base64: the standard alphabet, padding optional.
const BASE64: GeneralPurpose = GeneralPurpose::new(
    &base64::alphabet::STANDARD,
    GeneralPurposeConfig::new().with_decode_padding_mode(DecodePaddingMode::Indifferent),
);

/// How much of a grid's header is decoded to read its size: comments may come before it.
const HEADER_CHARS: usize = 4096;

impl OccupancyGridDoc {
    /// The memory that reading this grid takes beyond its document, known before it is decoded:
    /// the image's bytes (3 for every 4 base64 characters) and [`GRID_BYTES_PER_CELL`] for every
    /// cell its header declares (for `max_cells`, the limit, when the header does not say or says
    /// more: such an image is refused before it is decoded).
    pub fn reading_memory(&self, max_cells: usize) -> u64 {
        let cells = self
            .declared_cells()
            .map_or(max_cells as u64, |n| n.min(max_cells as u64));
        (self.image.len() as u64 / 4 * 3).saturating_add(cells.saturating_mul(GRID_BYTES_PER_CELL))
    }

    /// The cells (pixels) the image's header declares, read from its first characters without
    /// decoding the rest; `None` when the header does not say.
    pub fn declared_cells(&self) -> Option<u64> {
        let text = self.image.as_bytes();
        let head = &text[..text.len().min(HEADER_CHARS)];
        let head = &head[..head.len() / 4 * 4];
        let (w, h) = declared_size(&BASE64.decode(head).ok()?)?;
        Some(w.saturating_mul(h))
    }
}

fn decode_pgm(bytes: &[u8], max_cells: usize) -> Result<GridImage, (C, String)> {
    let bad = |m: String| (C::InvalidImage, m);
    let ascii = bytes[1] == b'2';
    let mut at = 2;
    let token = |at: &mut usize| pgm_token(bytes, at);
    let header = "a PGM header is `P5` or `P2`, width, height and maximum value";
    let (Some(w), Some(h), Some(max)) = (token(&mut at), token(&mut at), token(&mut at)) else {
        return Err(bad(format!("truncated or malformed PGM header: {header}")));
    };
    if !(1..=65535).contains(&max) {
        return Err(bad(format!(
            "the PGM's maximum value is {max}, not in 1–65535"
        )));
    }
    let (w, h) = (w as usize, h as usize);
    if let Some(e) = too_many(w, h, max_cells) {
        return Err(e);
    }
    let n = w * h;
    let scale = |v: u32| ((v.min(max) * 255 + max / 2) / max) as u8;
    // a pixel above the maximum value is a broken file, not white (free space)
    let over = |k: usize, v: u32, count: usize| {
        bad(format!(
            "the PGM's pixel at column {}, row {} (from the top) is {v}, above its maximum value \
             {max}; {count} pixel(s) are",
            k % w,
            k / w
        ))
    };
    let grey = if ascii {
        let mut out = Vec::with_capacity(n);
        let mut first_over = None;
        let mut count = 0;
        for k in 0..n {
            match token(&mut at) {
                Some(v) => {
                    if v > max {
                        first_over.get_or_insert((k, v));
                        count += 1;
                    }
                    out.push(scale(v))
                }
                None => {
                    return Err(bad(format!(
                        "truncated PGM: {k} of {n} pixel values, or a malformed one"
                    )))
                }
            }
        }
        if let Some((k, v)) = first_over {
            return Err(over(k, v, count));
        }
        out
    } else {
        // exactly one whitespace byte after the maximum value
        at += 1;
        let wide = max > 255;
        let need = n * if wide { 2 } else { 1 };
        let raster = bytes.get(at..).unwrap_or(&[]);
        if raster.len() < need {
            return Err(bad(format!(
                "truncated PGM: {} bytes of pixels, {need} needed for {w} × {h}",
                raster.len()
            )));
        }
        let values: Vec<u32> = if wide {
            raster[..need]
                .chunks_exact(2)
                .map(|c| u32::from(u16::from_be_bytes([c[0], c[1]])))
                .collect()
        } else {
            raster[..need].iter().map(|&v| u32::from(v)).collect()
        };
        if let Some(k) = values.iter().position(|&v| v > max) {
            let count = values.iter().filter(|&&v| v > max).count();
            return Err(over(k, values[k], count));
        }
        values.into_iter().map(scale).collect()
    };
    Ok(GridImage {
        width: w,
        height: h,
        grey,
        alpha: None,
    })
}

fn decode_png(bytes: &[u8], max_cells: usize) -> Result<GridImage, (C, String)> {
    let bad = |e: png::DecodingError| match e {
        png::DecodingError::LimitsExceeded => (
            C::TooLarge,
            format!("the PNG needs more memory than the limit of {max_cells} cells allows"),
        ),
        e => (C::InvalidImage, format!("the PNG cannot be read: {e}")),
    };
    let limits = png::Limits {
        bytes: max_cells.saturating_mul(8),
    };
    let mut decoder = png::Decoder::new_with_limits(std::io::Cursor::new(bytes), limits);
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(bad)?;
    let (w, h) = (reader.info().width as usize, reader.info().height as usize);
    if let Some(e) = too_many(w, h, max_cells) {
        return Err(e);
    }
    let size = reader.output_buffer_size().ok_or_else(|| {
        (
            C::TooLarge,
            "the PNG's pixels do not fit in memory".to_string(),
        )
    })?;
    let mut buf = vec![0u8; size];
    let info = reader.next_frame(&mut buf).map_err(bad)?;
    let channels = info.color_type.samples();
    let n = w * h;
    let line = info.line_size;
    let px = |k: usize| {
        let (i, j) = (k % w, k / w);
        &buf[j * line + i * channels..j * line + (i + 1) * channels]
    };
    let grey: Vec<u8> = (0..n)
        .map(|k| {
            let p = px(k);
            match info.color_type {
                png::ColorType::Rgb | png::ColorType::Rgba => {
                    ((u16::from(p[0]) + u16::from(p[1]) + u16::from(p[2]) + 1) / 3) as u8
                }
                _ => p[0],
            }
        })
        .collect();
    let alpha = match info.color_type {
        png::ColorType::GrayscaleAlpha => Some((0..n).map(|k| px(k)[1]).collect()),
        png::ColorType::Rgba => Some((0..n).map(|k| px(k)[3]).collect()),
        _ => None,
    };
    Ok(GridImage {
        width: w,
        height: h,
        grey,
        alpha,
    })
}

/// Validates a grid and reads its free space, polling `cancel` (the reading is linear in the
/// cells: about 0.1 s for 2000 × 1000); `base` is the grid's pointer (`/map/occupancy_grid`),
/// `request` that of the request holding a plan's `start` and `goal` (`""`).
/// The simplification's settings of a grid of cells of side `cell` (m): a `tolerance` in
/// `[0, 100 cells]` and a finite non-negative `min_area` (default 0), errors at `base/tolerance`
/// and `base/min_area`.
pub(crate) fn check_simplification(
    tolerance: f64,
    cell: f64,
    min_area: Option<f64>,
    base: &str,
    errs: &mut Errors,
) {
    if !tolerance.is_finite() || tolerance < 0.0 || (cell.is_finite() && tolerance > 100.0 * cell) {
        errs.push(
            C::OutOfRange,
            ptr(base, "tolerance"),
            format!("the tolerance is {tolerance} m, not in [0, 100 cells]"),
        );
    }
    let min_area = min_area.unwrap_or(0.0);
    if !min_area.is_finite() || min_area < 0.0 {
        errs.push(
            C::OutOfRange,
            ptr(base, "min_area"),
            format!("min_area is {min_area} m², not a finite non-negative area"),
        );
    }
}

pub fn validate_grid(
    doc: &OccupancyGridDoc,
    limits: &Limits,
    base: &str,
    pick: Pick,
    request: &str,
    cancel: &Cancel,
) -> Result<Result<(FreeSpace, GridNotesDoc), Invalid>, Cancelled> {
    let mut errs = Errors::default();
    let at = |m: &str| ptr(base, m);
    let res = doc.resolution;
    if !res.is_finite() {
        errs.push(
            C::NonFinite,
            at("resolution"),
            "the resolution is not finite",
        );
    } else if res <= 0.0 {
        errs.push(
            C::NonPositive,
            at("resolution"),
            format!("the resolution is {res} m: a cell's side must be positive"),
        );
    } else if res > 1000.0 {
        errs.push(
            C::OutOfRange,
            at("resolution"),
            format!("the resolution is {res} m, more than 1000 m"),
        );
    }
    if doc.origin.len() != 3 {
        errs.push(
            C::DimensionMismatch,
            at("origin"),
            format!(
                "the origin is [x, y, yaw], got {} numbers",
                doc.origin.len()
            ),
        );
    } else {
        let o = at("origin");
        COORDINATE.check(doc.origin[0], "origin x (m)", &ptr(&o, 0), &mut errs);
        COORDINATE.check(doc.origin[1], "origin y (m)", &ptr(&o, 1), &mut errs);
        let yaw = doc.origin[2];
        if !yaw.is_finite() {
            errs.push(C::NonFinite, ptr(&o, 2), "the yaw is not finite");
        } else if yaw.abs() > std::f64::consts::TAU {
            errs.push(
                C::OutOfRange,
                ptr(&o, 2),
                format!("the yaw is {yaw} rad, outside [−2π, 2π]"),
            );
        }
    }
    for (name, v) in [
        ("occupied_thresh", doc.occupied_thresh),
        ("free_thresh", doc.free_thresh),
    ] {
        if !v.is_finite() {
            errs.push(C::NonFinite, at(name), format!("{name} is not finite"));
        } else if !(0.0..=1.0).contains(&v) {
            errs.push(
                C::OutOfRange,
                at(name),
                format!("{name} is {v}, a probability in [0, 1]"),
            );
        }
    }
    if doc.free_thresh > doc.occupied_thresh {
        errs.push(
            C::OutOfRange,
            at("free_thresh"),
            format!(
                "free_thresh ({}) is above occupied_thresh ({}): the thresholds are out of order",
                doc.free_thresh, doc.occupied_thresh
            ),
        );
    }
    check_simplification(
        doc.tolerance.unwrap_or(res),
        res,
        doc.min_area,
        base,
        &mut errs,
    );
    // the image: its size before decoding (base64 is 4 characters per 3 bytes)
    let max_text = limits.max_grid_image_bytes.div_ceil(3) * 4;
    if doc.image.len() > max_text {
        errs.push(
            C::TooLarge,
            at("image"),
            format!(
                "the image is {} base64 characters, more than the {max_text} of the limit of {} bytes",
                doc.image.len(),
                limits.max_grid_image_bytes
            ),
        );
    }
    if let Err(e) = errs.check() {
        return Ok(Err(e));
    }
    read_grid(doc, limits, base, pick, request, cancel)
}

/// The grid's image decoded and its free space read, once its numbers are checked.
fn read_grid(
    doc: &OccupancyGridDoc,
    limits: &Limits,
    base: &str,
    pick: Pick,
    request: &str,
    cancel: &Cancel,
) -> Result<Result<(FreeSpace, GridNotesDoc), Invalid>, Cancelled> {
    let at = |m: &str| ptr(base, m);
    let res = doc.resolution;
    let tolerance = doc.tolerance.unwrap_or(res);
    let min_area = doc.min_area.unwrap_or(0.0);
    let invalid = |code, m: String| Ok(Err(Invalid::one(code, at("image"), m)));
    let bytes = match BASE64.decode(doc.image.as_bytes()) {
        Ok(b) => b,
        Err(e) => {
            return invalid(
                C::InvalidImage,
                format!("the image is not base64 (standard alphabet, no line breaks): {e}"),
            )
        }
    };
    cancel.check()?;
    let image = match decode_image(&bytes, limits.max_grid_cells) {
        Ok(i) => i,
        Err((code, m)) => return invalid(code, m),
    };
    cancel.check()?;
    let reading = GridReading {
        negate: doc.negate,
        occupied_thresh: doc.occupied_thresh,
        free_thresh: doc.free_thresh,
        mode: match doc.mode {
            GridModeDoc::Trinary => GridMode::Trinary,
            GridModeDoc::Scale => GridMode::Scale,
            GridModeDoc::Raw => GridMode::Raw,
        },
    };
    let pose = GridPose {
        resolution: res,
        origin: P2::new(doc.origin[0], doc.origin[1]),
        yaw: doc.origin[2],
    };
    let Some(grid) = OccupancyGrid::new(
        image.width,
        image.height,
        &image.grey,
        image.alpha.as_deref(),
        &reading,
        pose,
    ) else {
        return invalid(C::TooLarge, "the grid is too large".into());
    };
    let read = GridRead {
        tolerance,
        min_area,
        pick,
        base,
        data: &at("image"),
        no_free_cell: "the grid has no free cell (check negate, the thresholds and mode)",
        request,
    };
    free_space_of(&grid, &read, limits, cancel)
}

/// How a classified grid is read into a free space, and where its errors point.
pub(crate) struct GridRead<'a> {
    pub tolerance: f64,
    pub min_area: f64,
    pub pick: Pick,
    /// The grid's pointer (`/map/occupancy_grid`).
    pub base: &'a str,
    /// The pointer of its cells (`/map/occupancy_grid/image`).
    pub data: &'a str,
    /// The message of a grid without a free cell.
    pub no_free_cell: &'a str,
    /// The pointer of the request holding a plan's `start` and `goal` (`""`).
    pub request: &'a str,
}

/// The free space of a classified grid and the notes of its reading (shared by occupancy grids
/// and MAPF grids), polling `cancel`.
pub(crate) fn free_space_of(
    grid: &OccupancyGrid,
    how: &GridRead<'_>,
    limits: &Limits,
    cancel: &Cancel,
) -> Result<Result<(FreeSpace, GridNotesDoc), Invalid>, Cancelled> {
    let GridRead {
        tolerance,
        min_area,
        pick,
        ..
    } = *how;
    let settings = GridSettings {
        tolerance,
        min_area,
        pick,
        max_vertices: limits.max_map_vertices,
        max_holes: limits.max_map_holes,
    };
    let read = match grid.free_space(&settings, cancel) {
        Ok(read) => read,
        Err(GridError::Cancelled(c)) => return Err(c),
        Err(e) => return Ok(Err(grid_error(e, how))),
    };
    let notes = grid_notes(grid, &read, tolerance);
    Ok(Ok((read.space, notes)))
}

/// A grid that yields no usable free space, refused with the pointer the error concerns.
fn grid_error(e: GridError, how: &GridRead<'_>) -> Invalid {
    let GridRead {
        tolerance,
        base,
        data,
        no_free_cell,
        request,
        ..
    } = *how;
    // a start or goal in a free cell that the simplification covered
    let simplified_away = |code: C, what: &str| {
        Invalid::one(
            code,
            ptr(request, what),
            format!(
                "the {what} lies in a free cell within the simplification's tolerance \
                 ({tolerance} m) of a wall, outside the free space used: move it away from the \
                 wall or give a smaller `tolerance` (0 keeps the traced outline)"
            ),
        )
    };
    match e {
        GridError::NoFreeCell => Invalid::one(C::NoFreeSpace, data, no_free_cell),
        GridError::NotFree(why) => Invalid::one(
            C::StartOutside,
            ptr(request, "start"),
            format!("the start lies {why} of the occupancy grid: it must be in a free cell"),
        ),
        GridError::GoalNotFree(why) => Invalid::one(
            C::GoalOutside,
            ptr(request, "goal"),
            format!("the goal lies {why} of the occupancy grid: it must be in a free cell"),
        ),
        GridError::Disconnected => Invalid::one(
            C::NoRoute,
            ptr(request, "goal"),
            "the goal lies in a free region of the occupancy grid that the start's does not \
             reach (the answer's map.grid.ignored lists the regions not used)",
        ),
        GridError::StartSimplifiedAway => simplified_away(C::StartOutside, "start"),
        GridError::GoalSimplifiedAway => simplified_away(C::GoalOutside, "goal"),
        GridError::TooLarge { what, count, limit } => Invalid::one(
            C::TooLarge,
            base,
            format!(
                "the grid's free space, as read, has {count} {what}, more than the limit of \
                 {limit} {what} of a map: give `min_area` to remove small obstacles (specks \
                 of noise){}",
                if what == "vertices" {
                    ", or a larger `tolerance` to simplify the outlines further"
                } else {
                    ""
                }
            ),
        ),
        other => Invalid::one(C::OutOfRange, data, other.to_string()),
    }
}

/// How the grid was read, for the answer.
fn grid_notes(grid: &OccupancyGrid, read: &GridSpace, tolerance: f64) -> GridNotesDoc {
    let regions = |rs: &[Region]| -> Vec<RegionDoc> {
        rs.iter()
            .take(MAX_LISTED)
            .map(|r| RegionDoc {
                cells: r.cells,
                area: super::notes::round_area(r.area),
                at: [round_coordinate(r.at.x), round_coordinate(r.at.y)],
            })
            .collect()
    };
    GridNotesDoc {
        width: grid.width(),
        height: grid.height(),
        resolution: grid.resolution(),
        traced_vertices: read.traced_vertices,
        vertices: read.vertices,
        simplified: read.simplified,
        tolerance,
        separated_cells: read.separated,
        ignored: regions(&read.ignored),
        ignored_count: read.ignored.len(),
        removed: regions(&read.removed),
        removed_count: read.removed.len(),
        merged: read
            .merged
            .iter()
            .take(MAX_LISTED)
            .map(|m| GridMergedDoc {
                into: match m.into {
                    MergeInto::Boundary => crate::map::MergedInto::Boundary,
                    MergeInto::Hole => crate::map::MergedInto::Hole,
                },
                obstacles: m.obstacles.len(),
                at: m
                    .obstacles
                    .iter()
                    .take(MAX_LISTED)
                    .map(|p| [round_coordinate(p.x), round_coordinate(p.y)])
                    .collect(),
            })
            .collect(),
        merged_count: read.merged.len(),
        simplification: (read.kept_vertices, read.used_vertices),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(image: &[u8]) -> OccupancyGridDoc {
        serde_json::from_value(serde_json::json!({
            "image": BASE64.encode(image),
            "resolution": 0.05,
            "origin": [0.0, 0.0, 0.0],
        }))
        .unwrap()
    }

    fn png(w: u32, h: u32) -> Vec<u8> {
        let mut out = Vec::new();
        let mut e = png::Encoder::new(&mut out, w, h);
        e.set_color(png::ColorType::Grayscale);
        let mut writer = e.write_header().unwrap();
        writer
            .write_image_data(&vec![254; (w * h) as usize])
            .unwrap();
        drop(writer);
        out
    }

    #[test]
    fn the_memory_to_read_a_grid_comes_from_its_header_before_it_is_decoded() {
        let text = |g: &OccupancyGridDoc| g.image.len() as u64 / 4 * 3;
        // a PNG's IHDR: 300 × 200 cells, whatever its compressed size
        let g = grid(&png(300, 200));
        assert_eq!(
            g.reading_memory(4_000_000),
            text(&g) + 60_000 * GRID_BYTES_PER_CELL
        );
        // a PGM's header, comments before the numbers included
        let mut pgm = b"P5\n# made by hand\n# another comment\n40 30\n255\n".to_vec();
        pgm.extend(std::iter::repeat_n(254u8, 1200));
        let g = grid(&pgm);
        assert_eq!(
            g.reading_memory(4_000_000),
            text(&g) + 1200 * GRID_BYTES_PER_CELL
        );
        // a header that declares more than the limit counts for the limit (it is refused before
        // it is decoded), and one that cannot be read for the limit too
        assert_eq!(
            grid(&png(3000, 3000)).reading_memory(1000) - text(&grid(&png(3000, 3000))),
            1000 * GRID_BYTES_PER_CELL
        );
        assert_eq!(grid(&png(300, 200)).declared_cells(), Some(60_000));
        assert_eq!(grid(&pgm).declared_cells(), Some(1200));
        let junk = grid(b"not an image at all");
        assert_eq!(junk.declared_cells(), None);
        assert_eq!(
            junk.reading_memory(1000),
            text(&junk) + 1000 * GRID_BYTES_PER_CELL
        );
        let mut bad = grid(&png(10, 10));
        bad.image.insert(0, '!');
        assert_eq!(
            bad.reading_memory(1000),
            text(&bad) + 1000 * GRID_BYTES_PER_CELL
        );
    }
}
