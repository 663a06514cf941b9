//! The controller runtime (method §8): the certified controllers of a solved scenario as a robot
//! runs them.
//!
//! A [`Bundle`] holds everything a robot needs and nothing it must recompute: the dynamics, the
//! certificate and its bounds, and per segment the Bézier reference, the gains `K_y, K_0, K_1`,
//! the certified rate γ, the least clock rate the certificate covers, and the cell (shrunk by the
//! clearance) to monitor. A [`Tracker`] runs it: built at the robot's measured start (the closest
//! point of the start cell's segment, method §6), it is called at the robot's own rate,
//!
//! ```text
//! loop {
//!     x = measure();
//!     status = tracker.step(dt, &x, &mut u)?;   // u = K_y x + K_0 p(τ) + K_1 s p′(τ); τ += s·dt
//!     apply(u);
//! }
//! ```
//!
//! and applies the switching and rest rules of method §6 to each measurement: when τ has reached
//! the end of segment `e`, the robot switches to segment `e + 1` at τ = 0 if it is in cell `e + 1`
//! (shrunk), else it rests at the switching point under cell `e`'s controller until it is; at
//! the end of the last segment it rests for good. [`Tracker::set_rate`] slows or pauses the
//! reference (`s ∈ [0, 1]`: blocked, waiting for another robot) within what the certificate
//! covers, and a [`Governor`] slows the clock of a tube certificate as the error nears the tube's
//! edge and pauses it outside.
//!
//! The simulator ([`crate::rollout`]) runs its agents on this tracker, so what is simulated is what
//! a robot runs: the same start, clock, switching, rest and control law ([`Law`]).

mod bundle;
mod law;
#[cfg(test)]
mod tests;
mod tracker;
pub mod unicycle;

pub use bundle::{Bundle, BundleError, BundleParts, Leg, LegParts};
pub use law::{Law, LawError};
pub use tracker::{Governor, Mode, StartError, Status, StepError, Tracker};
