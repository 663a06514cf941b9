use std::fmt;

/// A constraint of the cell problem, named the way a person reads it in `binding` and `blocking`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Constraint {
    /// (3): barrier of wall `i` while the reference runs.
    Wall(usize),
    /// (4): barrier of wall `i` with the reference at rest at the switching point.
    WallAtRest(usize),
    /// (5): `σ u_j ≤ ū`.
    MaxInput { input: usize, positive: bool },
    /// (6) for cells, (T3) for tubes: `‖u‖₂ ≤ v̄`.
    MaxSpeed,
    /// (T1): `γ ρ ≥ β`, the tube holds against the disturbance bound.
    TubeDisturbance,
    /// (2): `‖G‖₂ ≤ k̄`.
    MaxGain,
    /// (1): `sym(G) + γ I ⪯ 0`.
    Convergence,
}

impl fmt::Display for Constraint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Constraint::Wall(i) => write!(f, "wall {i}"),
            Constraint::WallAtRest(i) => write!(f, "wall {i} at rest"),
            Constraint::MaxInput { input, positive } => {
                write!(f, "max_input u{input}{}", if *positive { '+' } else { '-' })
            }
            Constraint::MaxSpeed => f.write_str("max_speed"),
            Constraint::TubeDisturbance => f.write_str("disturbance_bound"),
            Constraint::MaxGain => f.write_str("max_gain"),
            Constraint::Convergence => f.write_str("convergence"),
        }
    }
}
