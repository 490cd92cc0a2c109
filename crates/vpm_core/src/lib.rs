//! 2D vortex particle-mesh (VPM) solver with Brinkman penalization and projection
//! (Sec. VI, Algorithm 1 of the paper). One concept per module, named after the maths:
//!
//! | module | concept | paper |
//! |---|---|---|
//! | [`grid`] | cell-centred uniform grid, fields | |
//! | [`error`] | errors naming the parameter and its range, or the step and time | |
//! | [`par`] | the one loop abstraction (rayon behind feature `parallel`) | |
//! | [`simd`] | run-time choice of the AVX2 paths | |
//! | [`poisson`] | free-space (Hockney–Eastwood) and periodic FFT Poisson solvers | (51) |
//! | `real_fft` (private) | real-input FFT by a half-length complex FFT (AVX2 untangling) | |
//! | [`velocity`] | u = ∇×ψ + U∞, ‖∇u‖∞ (one fused pass) | (51) |
//! | [`remesh`] | M4′ kernel and stencil | |
//! | [`advect`] | remeshed particles, RK2 midpoint | (56a) |
//! | [`diffuse`] | explicit 5-point diffusion (+ taper, max\|ω\| in the same pass) | (56a) |
//! | [`taper`] | vorticity taper at open boundaries | |
//! | [`body`] | shapes → mollified χ, rigid u_s | (54a) |
//! | [`penalize`] | Brinkman penalization: the update and its force ([`penalize::Penalization`]) | (55a–b) |
//! | [`flow`] | the `Flow` trait: what a body-coupling layer needs of a fluid solver | Alg. 1 |
//! | [`patch`] | refinement patch: fine grid in whole coarse cells, restriction and prolongation | |
//! | [`patch_follow`] | a patch that follows its bodies: when and where it is re-placed | |
//! | [`patch_poisson`] | ψ on coarse grid + patch by Biot–Savart superposition | (51) |
//! | [`sine_transform`] | DST-I by a real FFT; fast 5-point Dirichlet Poisson solver | (51) |
//! | [`patch_dirichlet`] | ψ on the patch as a Dirichlet problem with coarse boundary data | (51) |
//! | [`patched`] | `PatchedSolver`: coarse + fine level advanced together (local refinement) | Alg. 1 |
//! | [`forces`] | penalization and projection forces, Cd/Cl | (55c–d), (52) |
//! | [`params`] | the numerics: every default and accepted range | |
//! | [`landing`] | the step budget of a call and landing on a target time without a sliver | |
//! | [`memory`] | memory a solver needs vs memory available (checked before allocating) | |
//! | [`phases`] | wall-clock time per phase of the step (profiling) | Alg. 1 |
//! | [`solver`] | `FluidSolver`: the step of Algorithm 1, workspace, its time step | Alg. 1 |
//! | [`fixtures`] | the synthetic developed wake of the benchmarks and profiling examples | |

pub mod advect;
pub mod body;
pub mod diffuse;
pub mod error;
pub mod fixtures;
pub mod flow;
pub mod forces;
pub mod grid;
pub mod landing;
pub mod memory;
pub mod par;
pub mod params;
pub mod patch;
pub mod patch_dirichlet;
pub mod patch_follow;
pub mod patch_poisson;
pub mod patched;
pub mod penalize;
pub mod phases;
pub mod poisson;
mod real_fft;
pub mod remesh;
pub mod simd;
pub mod sine_transform;
pub mod solver;
pub mod taper;
#[cfg(test)]
mod test_support;
pub mod velocity;

pub use body::{Pose, SdfFn, Shape};
pub use error::VpmError;
pub use flow::Flow;
pub use forces::drag_lift;
pub use forces::BodyForces;
pub use grid::{Field, Grid};
pub use landing::{next_dt_to, reached};
pub use params::Params;
pub use patched::PatchedSolver;
pub use poisson::{Boundary, PoissonSolver, Precision};
pub use solver::FluidSolver;

/// Crate version, exposed to Python as `usr_rs._core.__version__`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
