//! cspr-core: the mathematics of dynamic trajectory planning for
//! cable-suspended parallel robots (CSPRs), after the thesis in
//! `shared/reference/thesis.txt`. Pure maths: no files, no threads, no clock.
//!
//! | concept | module | thesis |
//! |---|---|---|
//! | robot geometry, presets | [`robot`] | Tables 2.1, 4.1, Fig. 3.4 |
//! | pose and rates | [`motion`] | Sec. 1.5 |
//! | cable vectors, lengths, rates | [`kinematics`] | Eqs. 2.5, 4.1 |
//! | swivelling base pulleys: exit point, direction, wound length and rates | [`pulley`] | beyond the thesis (CASPR, WireX model) |
//! | pose from cable lengths | [`forward_kinematics`] | Eqs. 2.5, 4.1 (inverted) |
//! | inverse dynamics `M k = γ` | [`dynamics`] | Eqs. 2.5, 3.4–3.7, 4.2–4.8 |
//! | tension distribution of redundant robots (n > m: existence by the max-margin LP, the continuous distribution closest to mid-range by a QP) | [`tension_distribution`] | beyond the thesis |
//! | equivalent springs, ω_n | [`equivalent_spring`] | Eqs. 2.7–2.17, 4.22–4.31 |
//! | unit quaternions, modified SLERP, ω = 2Eᵀq̇ | [`quat`] | Eqs. 6.9–6.22, 6.37–6.40, 6.45 |
//! | basis motions s₁, s₂, recursion | [`basis`] | Eqs. 5.9–5.22, Table 5.1 |
//! | trajectories | [`trajectory`] | Eqs. 2.11–2.12, 4.28–4.30, 4.45; point-to-point 5.23–5.30, 6.23–6.40 |
//! | blend functions `U(τ)`, motion blend | [`blend`] | Eqs. 7.8–7.17 |
//! | rest, transitions, piecewise sequences | [`trajectory`] | Eqs. 7.7–7.8 |
//! | δ/T search of a transition | [`transition_search`] | Sec. 7.4.2, Fig. 7.4 |
//! | elliptic K, Jacobi sn/cn/dn | [`elliptic`] | Eqs. 3.25–3.27 |
//! | attainable and intermediate-point regions (exact polygons) | [`region`] | Eqs. 5.6–5.7, 5.28, 5.35–5.37 |
//! | geometric paths through waypoints (C² spline / blended segments, q₀ exp(r/2)) | [`geometric_path`] | beyond the thesis (uses Eqs. 6.11–6.17, 7.15) |
//! | time-optimal path parameterisation (TOPP-RA) | [`topp`], [`lp2`], [`trajectory::TimedPath`] | beyond the thesis (Sec. 8 open problem) |
//! | kinematics and tensions of the square robots, a block of samples across SIMD lanes (bit for bit the scalar path) | [`square_block`] | Eqs. 2.5, 4.1, 4.4–4.8 |
//! | verification | [`feasibility`] | Sec. 2.3.2 (guarantee) |
//! | static workspace slices | [`static_workspace`] | Sec. 2.3.2 |
//! | forward simulation | [`sim`] | Eqs. 4.2–4.3 (fixed-frame form) |
//! | winch length ↔ counts | [`winch`] | (hardware, not in the thesis) |

pub mod basis;
pub mod blend;
pub mod dynamics;
pub mod elliptic;
pub mod equivalent_spring;
pub mod feasibility;
pub mod forward_kinematics;
pub mod geometric_path;
pub mod kinematics;
pub mod lp2;
pub mod motion;
pub mod pulley;
pub mod quat;
pub mod region;
pub mod robot;
pub mod sim;
pub mod square_block;
pub mod static_workspace;
pub mod tension_distribution;
pub mod topp;
pub mod trajectory;
pub mod transition_search;
pub mod winch;

pub use motion::{Motion, Pose, Seconds};
pub use robot::{Cable, PlatformKind, Robot};
pub use trajectory::Trajectory;
