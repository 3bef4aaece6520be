//! # helicoid-qp — friction-cone force allocation on Clarabel
//!
//! The second stage of helicoid. The equilibrating forces F_eq of the core crate are
//! the minimum-norm answer but may leave a friction cone. This crate adds the
//! interaction forces F_int (zero net wrench) of smallest norm that bring every
//! stance foot inside its exact friction cone and normal-force limits:
//!
//! minimise ½‖F − F_eq‖²  subject to  G F = w,
//! ‖F_i − (n_i·F_i) n_i‖ ≤ μ_i s (n_i·F_i),  f_min,i ≤ n_i·F_i ≤ f_max,i,
//! |(J_iᵀ F_i)_k| ≤ τ_max,i,k (k = 0..2, contacts with a leg),  F_swing = 0.
//!
//! When F_eq already satisfies every constraint it is the optimum and the solver is
//! skipped ([`Status::FastPath`]). Otherwise the exact path ([`exact`], [`Stage::Exact`])
//! or Clarabel, the solver of record ([`Stage::Primary`]), answers; an infeasible demand
//! or a degenerate stance gets an always-feasible program that keeps every cone, limit
//! and joint-torque limit and minimises the weighted wrench error ([`Status::Degraded`]);
//! a late or failed solve gets a fallback clipped into the cones ([`cone::clip`]). The
//! stages' order and rules: [`Allocator::allocate`].
//!
//! Joint-torque limits (`Contact::leg`, [`helicoid::Leg`]) are six linear
//! inequalities per contact with a leg, rows of both programs whatever the legs
//! (inactive, zero coefficients, for a contact without one): see [`cone::torque_rows`].
//! [`Report::max_torque_violation`] says what was not met, in N·m.
//!
//! With `objective: max_margin` ([`Objective::MaxMargin`]) the interaction stage instead
//! maximises the smallest friction margin of the stance feet, regularised by the
//! interaction norm: a third persistent Clarabel program ([`margin`], [`Stage::Margin`]).
//!
//! The programs are built once in [`Allocator::new`] over a fixed pattern for all
//! `N` contacts (swing contacts get zero rows), and only their data are overwritten
//! each tick.
//!
//! ```
//! use helicoid::{Contact, ContactSet, Wrench};
//! use helicoid_qp::{Allocation, Allocator, AllocatorConfig, Status};
//! use nalgebra::Vector3;
//!
//! let mut set: ContactSet = ContactSet::new();
//! for (x, y) in [(0.25, 0.15), (0.0, 0.2), (-0.25, 0.15), (0.25, -0.15), (0.0, -0.2), (-0.25, -0.15)] {
//!     let mut c = Contact::at("foot", Vector3::new(x, y, -0.12))?;
//!     c.mu = 0.5;
//!     c.normal_max = 150.0;
//!     set.push(c)?;
//! }
//! let mut alloc: Allocator = Allocator::new(&AllocatorConfig::default()).expect("valid settings");
//! let mut out = Allocation::default();
//! // Standing: the field is inside every cone.
//! let w = Wrench::new(Vector3::new(0.0, 0.0, 196.2), Vector3::zeros());
//! assert_eq!(alloc.allocate(&set, &w, &mut out)?.status, Status::FastPath);
//! // A strong lateral push: interaction forces are needed.
//! let w = Wrench::new(Vector3::new(60.0, 0.0, 196.2), Vector3::new(0.0, 10.0, 0.0));
//! let report = alloc.allocate(&set, &w, &mut out)?;
//! assert!(matches!(report.status, Status::Solved | Status::FastPath));
//! assert!(report.residual.max_abs() < 1e-4);
//! assert!(out.utilization.iter().all(|u| *u <= 1.0 + 1e-6));
//! # Ok::<(), helicoid::InputError>(())
//! ```

#![warn(missing_docs)]

mod allocator;
pub mod cone;
mod config;
pub mod exact;
pub mod fallback;
pub mod margin;
mod rows;

pub use allocator::{
    clarabel_settings, torque_limit_active, Allocation, Allocator, PreparedSettings, Report, SetupError, Stage,
    CLIP_TOL, SOLVED_RESIDUAL_TOL, TORQUE_ACTIVE_TOL,
};
pub use clarabel::solver::SolverStatus;
pub use config::{ranges, AllocatorConfig, ConfigError, ExactConfig, Objective, SolverConfig, WrenchPriorities};
pub use fallback::Fallback;
/// How an allocation ended: the allocator produces the allocation outcomes of
/// [`helicoid::Status`] ([`Status::ALLOCATION`]).
pub use helicoid::Status;
