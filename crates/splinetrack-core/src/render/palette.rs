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
