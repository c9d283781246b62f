//! Time integration: adaptive, error-controlled one-step methods with dense
//! output behind one API: the explicit Dormand-Prince 5(4) ([`Dopri5`],
//! `dopri5.rs`), the Rosenbrock-W method ROS34PW2 for the stiff drop
//! ([`RosenbrockW`], `ros34pw2.rs`, with the low-rank Jacobian [`LowRank`]
//! of `low_rank.rs`), and the [`Stepper`] that runs the first while the
//! system is not stiff and the second once it is (`auto.rs`). The step
//! control is shared (`step_control.rs`): the starting step, the landing
//! of a step on a requested time, the attempt limit, the retry after a
//! non-finite state, no growth after a rejection, and the step kept after a
//! landing; only the error controller's formula is each method's own.
//!
//! # The API
//!
//! - [`OdeSystem`]: a first-order system `y' = f(t, y)` of fixed dimension,
//!   evaluated into a caller-owned buffer (no allocation per evaluation).
//!   `&mut self` so that a system may keep scratch buffers.
//! - [`DenseStepper`]: a method that takes one accepted step at a time
//!   ([`DenseStepper::step`], never beyond a given `t_max`, so that
//!   discontinuities such as the AMB switch-off are step boundaries), and
//!   interpolates the solution anywhere inside the last accepted step
//!   ([`DenseStepper::interpolate`]). [`DenseStepper::restart`] starts again
//!   from a new state (after a discontinuity in `f` or a jump in `y`).
//! - [`Sampler`]: turns accepted steps into samples at exactly
//!   `t_k = t0 + k / fs` however the internal steps fall (the sample times
//!   are computed from `k`, not accumulated, so they do not drift).
//!
//! # Determinism
//!
//! The integrators use no threads, no randomness and no data-dependent
//! iteration order: the same system, initial state and tolerances give
//! bitwise identical results on the same build and machine.

mod api;
mod auto;
mod dopri5;
mod low_rank;
mod ros34pw2;
mod sampler;
mod step_control;

pub(crate) use api::{check_step_limit, check_tolerances};
pub use api::{DenseStepper, IntegratorError, OdeSystem, StepStats, Tolerances};
pub use auto::{Method, Stepper};
pub use dopri5::Dopri5;
pub use low_rank::LowRank;
pub use ros34pw2::{JacobianKind, RosenbrockW, DEFAULT_JACOBIAN_REUSE_STEPS};
pub use sampler::Sampler;
use step_control::{step_after_accept, Attempts, InitialStep, Landing};
