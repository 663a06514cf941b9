//! The differential-drive robot steered through its look-ahead point (method §6): the two maps
//! between the point's command and the wheels'.

/// The look-ahead point `q = (x + ℓ cosθ, y + ℓ sinθ)` of the axle pose `(x, y, θ)`.
pub fn look_ahead(pose: &[f64], lookahead: f64) -> [f64; 2] {
    let (s, c) = pose[2].sin_cos();
    [pose[0] + lookahead * c, pose[1] + lookahead * s]
}

/// `(v, ω) = M(θ) u` with `M(θ) = [[cosθ, sinθ], [−sinθ/ℓ, cosθ/ℓ]]`: the forward speed and turn
/// rate that move the look-ahead point with velocity `u` (`q̇ = u` exactly).
pub fn wheel_command(theta: f64, u: [f64; 2], lookahead: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * u[0] + s * u[1], (c * u[1] - s * u[0]) / lookahead]
}
