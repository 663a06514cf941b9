/// Bounds on every size an input may ask for. Checked before any allocation that depends on them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub max_cells: usize,
    pub max_walls_per_cell: usize,
    pub max_degree: usize,
    pub max_dimension: usize,
    pub max_inputs: usize,
    /// Vertex enumeration of a cell tries `C(walls, d)` wall subsets; above this budget the cell is refused.
    pub max_vertex_subsets: u64,
    pub max_agents: usize,
    /// Integration steps per agent (`horizon / dt`).
    pub max_steps_per_agent: u64,
    /// Samples kept per agent path (`steps / sample_every`), summed over agents.
    pub max_path_samples: u64,
    /// Vertices of a map, over all rings.
    pub max_map_vertices: usize,
    /// Holes of a map, over all polygons.
    pub max_map_holes: usize,
    /// Polygons of a map (GeoJSON MultiPolygon).
    pub max_map_polygons: usize,
    /// Integration steps of a rollout, summed over its agents (listed and random): its work.
    pub max_agent_steps: u64,
    /// Samples of a sampled trajectory (its end included).
    pub max_trajectory_samples: u64,
    /// Robots of a fleet plan (default 100): each is planned, and scheduled against every robot
    /// before it.
    pub max_fleet_robots: usize,
    /// Cells (pixels) of an occupancy grid.
    pub max_grid_cells: usize,
    /// Bytes of an occupancy grid's image file (PGM or PNG, before base64).
    pub max_grid_image_bytes: usize,
}

fn default_max_map_vertices() -> usize {
    100_000
}

fn default_max_map_holes() -> usize {
    10_000
}

fn default_max_map_polygons() -> usize {
    1_000
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_cells: 10_000,
            max_walls_per_cell: 256,
            max_degree: crate::spline::MAX_DEGREE,
            max_dimension: 6,
            max_inputs: 12,
            max_vertex_subsets: 2_000_000,
            max_agents: 1_000,
            max_steps_per_agent: 1_000_000,
            max_path_samples: 2_000_000,
            max_map_vertices: default_max_map_vertices(),
            max_map_holes: default_max_map_holes(),
            max_map_polygons: default_max_map_polygons(),
            max_agent_steps: 20_000_000,
            max_trajectory_samples: crate::trajectory::DEFAULT_MAX_SAMPLES,
            max_fleet_robots: 500,
            // 2048 × 2048: a 100 m × 100 m floor at 5 cm
            max_grid_cells: 4_194_304,
            max_grid_image_bytes: 6 * 1024 * 1024,
        }
    }
}
