//! Colours: a qualitative palette for cells (and everything coloured by cell), cycling when there
//! are more cells than colours, and the fixed colours of the figure's furniture.

/// Tableau 10, reordered so that neighbouring cells differ strongly.
const QUALITATIVE: [&str; 10] = [
    "#4e79a7", "#f28e2b", "#59a14f", "#e15759", "#b07aa1", "#edc948", "#76b7b2", "#9c755f",
    "#ff9da7", "#7f7f7f",
];

/// The colour of cell `index`.
pub fn cell_colour(index: usize) -> &'static str {
    QUALITATIVE[index % QUALITATIVE.len()]
}

/// How many cells get distinct colours before the palette repeats.
pub const DISTINCT_COLOURS: usize = QUALITATIVE.len();

/// The colour of robot `index` of a fleet: the qualitative palette for the first
/// [`DISTINCT_COLOURS`] robots, then hues a golden angle apart (at two lightnesses, alternating),
/// so that every robot of a fleet of up to a few hundred has a colour of its own.
pub fn robot_colour(index: usize) -> String {
    if let Some(c) = QUALITATIVE.get(index) {
        return (*c).to_string();
    }
    let k = index - QUALITATIVE.len();
    // the golden angle (degrees): hues never repeat, and consecutive ones are far apart
    let hue = (k as f64 * 137.507_764_050_037_85 + 17.0).rem_euclid(360.0);
    let lightness = if k.is_multiple_of(2) { 0.42 } else { 0.56 };
    let saturation = if (k / 2).is_multiple_of(2) {
        0.62
    } else {
        0.48
    };
    let [r, g, b] = hsl(hue, saturation, lightness);
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// HSL (hue in degrees, saturation and lightness in `[0, 1]`) to 8-bit RGB.
fn hsl(hue: f64, saturation: f64, lightness: f64) -> [u8; 3] {
    let c = (1.0 - (2.0 * lightness - 1.0).abs()) * saturation;
    let h = hue / 60.0;
    let x = c * (1.0 - (h.rem_euclid(2.0) - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = lightness - 0.5 * c;
    let byte = |v: f64| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    [byte(r), byte(g), byte(b)]
}

/// The reference curve and markers.
pub const INK: &str = "#1a1a1a";
/// Axes, ticks and labels.
pub const AXIS: &str = "#333333";
/// Grid lines.
pub const GRID: &str = "#e6e6e6";
/// Agents whose start cell is unknown.
pub const NEUTRAL: &str = "#8c8c8c";
/// The band of a tube certificate: a cool grey, distinct from every cell colour and quiet under
/// the agents' paths.
pub const TUBE: &str = "#5f7386";
/// Collisions.
pub const ALERT: &str = "#d62728";
/// Obstacles (a map's holes).
pub const OBSTACLE: &str = "#bdbdbd";
/// The start of a planned route.
pub const START: &str = "#2ca02c";
/// The goal of a planned route.
pub const GOAL: &str = "#7b3294";
