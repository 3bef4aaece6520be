//! Allocator settings: one serde struct per section, unknown fields refused,
//! validated once by [`AllocatorConfig::validate`].
//!
//! ```
//! use helicoid_qp::AllocatorConfig;
//! let mut cfg = AllocatorConfig::default();
//! assert!(cfg.validate().is_ok());
//! cfg.solver.tol_feas = -1.0;
//! assert_eq!(cfg.validate().unwrap_err().to_string(),
//!            "allocator.solver.tol_feas = -1.0 is outside [1e-12, 0.01]");
//! // A budget in interior-point iterations (0: the time budget) for repeatable runs.
//! let cfg = AllocatorConfig { iteration_budget: 40, ..AllocatorConfig::default() };
//! assert!(cfg.validate().is_ok());
//! let cfg = AllocatorConfig { iteration_budget: 501, ..AllocatorConfig::default() };
//! assert!(cfg.validate().is_err());
//! // The friction-margin objective, from YAML names.
//! use helicoid_qp::Objective;
//! let cfg = AllocatorConfig { objective: Objective::MaxMargin, margin_weight: 0.1, ..AllocatorConfig::default() };
//! assert!(cfg.validate().is_ok());
//! assert_eq!(Objective::MaxMargin.as_str(), "max_margin");
//! ```

use serde::{Deserialize, Serialize};

/// An allocator setting outside its range. `Display` names the YAML key.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("allocator.{key} = {value:?} is outside [{min:?}, {max:?}]")]
pub struct ConfigError {
    /// Dotted key below `allocator`.
    pub key: &'static str,
    /// The offending value.
    pub value: f64,
    /// Lowest accepted value.
    pub min: f64,
    /// Highest accepted value.
    pub max: f64,
}

/// Everything the allocator needs besides the contacts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AllocatorConfig {
    /// Enforce friction cones, normal-force limits and joint-torque limits (the
    /// interaction stage). `false` returns the equilibrating forces alone (status
    /// `fast_path`, violations reported in utilisation, torque utilisation,
    /// `max_violation` and `max_torque_violation`): the comparison baseline, never for
    /// hardware.
    pub friction_cones: bool,
    /// Time budget of one allocation (both stages together), µs, in [10, 1e6].
    /// Enforced with Clarabel's termination callback. Not used when
    /// `iteration_budget` is set.
    pub time_budget_us: f64,
    /// Budget of one allocation in interior-point iterations (both Clarabel stages
    /// together) instead of time, in [1, 500]; 0 (the default) uses
    /// `time_budget_us`. With a budget in iterations no clock decides the answer: the
    /// same inputs in the same order give bit-identical forces on any machine and
    /// under any load (for simulation and replay). A solve stops once it has taken
    /// that many iterations without converging (Clarabel checks convergence after
    /// the budget's check, so a solve converging at exactly the last iteration stops
    /// too; its iterate is then used when it meets the constraints, like a late one),
    /// with status `timeout`; so does a solve stopped by `solver.max_iter` when that
    /// is lower. A demand the primary stage finds infeasible leaves the degraded stage
    /// what is left of the budget. One iteration costs ~10-14 µs for a hexapod on the
    /// development machine: the wall time is no longer bounded by a setting, so keep
    /// the time budget on a robot.
    pub iteration_budget: u32,
    /// Weight ε of the regulariser ε/2 ‖F − F_eq‖² in the degraded stage, in
    /// [1e-9, 1]. Keeps the degraded answer unique and close to the field.
    pub regularization: f64,
    /// Wrench-error weights of the degraded stage.
    pub priorities: WrenchPriorities,
    /// The fast exact path tried before Clarabel.
    pub exact: ExactConfig,
    /// Interior-point solver settings.
    pub solver: SolverConfig,
    /// What the interaction stage optimises when the cones are enforced:
    /// `min_interaction` (the default: the smallest interaction norm, the field itself when
    /// it is feasible) or `max_margin` (the largest smallest friction margin, see
    /// [`crate::margin`]). Live: a change applies from the next allocation.
    pub objective: Objective,
    /// `max_margin` only: weight α of the margin against the interaction norm, in
    /// [1e-3, 1e3] (dimensionless). The margin program minimises
    /// −α m + ½ ‖F − F_eq‖² / S² (S: the norm of the reference normal loads, N). Large
    /// values (≥ 1, the default 1) give the largest margin, the interaction norm only
    /// choosing among the forces that reach it; small ones blend towards the
    /// minimum-interaction answer (α → 0), trading margin for smaller interaction forces.
    pub margin_weight: f64,
}

/// The interaction stage's objective (`allocator.objective`, snake_case in YAML).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Minimise the interaction norm ½‖F − F_eq‖² (the field when it is feasible; the
    /// fast path, the exact path and Clarabel's primary program).
    #[default]
    MinInteraction,
    /// Maximise the smallest friction margin m of the stance feet, regularised by the
    /// interaction norm (Clarabel's margin program; no fast or exact path).
    MaxMargin,
}

impl Objective {
    /// The YAML name: "min_interaction" or "max_margin".
    pub const fn as_str(self) -> &'static str {
        match self {
            Objective::MinInteraction => "min_interaction",
            Objective::MaxMargin => "max_margin",
        }
    }
}

impl Default for AllocatorConfig {
    fn default() -> Self {
        AllocatorConfig {
            friction_cones: true,
            time_budget_us: 500.0,
            iteration_budget: 0,
            regularization: 1e-4,
            priorities: WrenchPriorities::default(),
            exact: ExactConfig::default(),
            solver: SolverConfig::default(),
            objective: Objective::MinInteraction,
            margin_weight: 1.0,
        }
    }
}

/// Weights on the squared wrench errors when the demand cannot be met: the degraded
/// stage minimises ½ Σ_k W_k (G F − w)_k² + ε/2 ‖F − F_eq‖². Default order: vertical
/// force, then roll and pitch moments, then horizontal force, then yaw moment, a
/// factor of ten apart. Units: 1/N² for forces and 1/(N·m)² for moments, each in
/// [1e-6, 1e6].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WrenchPriorities {
    /// Weight of the vertical (body z) force error.
    pub force_z: f64,
    /// Weight of the roll and pitch (body x and y) moment errors.
    pub torque_xy: f64,
    /// Weight of the horizontal (body x and y) force errors.
    pub force_xy: f64,
    /// Weight of the yaw (body z) moment error.
    pub torque_z: f64,
}

impl Default for WrenchPriorities {
    fn default() -> Self {
        WrenchPriorities {
            force_z: 1000.0,
            torque_xy: 100.0,
            force_xy: 10.0,
            torque_z: 1.0,
        }
    }
}

impl WrenchPriorities {
    /// The weights in wrench order (Fx, Fy, Fz, Tx, Ty, Tz).
    pub fn weights(&self) -> [f64; 6] {
        [
            self.force_xy,
            self.force_xy,
            self.force_z,
            self.torque_xy,
            self.torque_xy,
            self.torque_z,
        ]
    }
}

/// The fast exact path: the six-variable dual solved by semismooth Newton steps,
/// warm-started from the previous answer, returned only when its KKT certificate
/// holds (see [`crate::exact`]); anything it cannot certify goes to Clarabel.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExactConfig {
    /// Try the exact path before Clarabel. `false` sends every tick the field cannot
    /// answer to Clarabel (the reference behaviour).
    pub enabled: bool,
    /// Newton step cap, in [1, 100]. Each step costs one 6×6 factorisation and at
    /// most 14 projections of every contact (about 1 µs for a hexapod here), so the
    /// cap bounds the time the path can add before Clarabel.
    pub max_steps: u32,
}

impl Default for ExactConfig {
    fn default() -> Self {
        ExactConfig {
            enabled: true,
            max_steps: 12,
        }
    }
}

/// Clarabel settings that matter here; the rest stay at Clarabel's defaults
/// (presolve and zero-dropping are always off so data can be updated in place).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverConfig {
    /// Iteration cap of one solve, in [1, 500].
    pub max_iter: u32,
    /// Primal and dual feasibility tolerance (relative), in [1e-12, 1e-2].
    pub tol_feas: f64,
    /// Absolute duality-gap tolerance, in [1e-12, 1e-2].
    pub tol_gap_abs: f64,
    /// Relative duality-gap tolerance, in [1e-12, 1e-2].
    pub tol_gap_rel: f64,
    /// Iterative refinement of the KKT solves (slower, more accurate).
    pub iterative_refinement: bool,
}

impl Default for SolverConfig {
    fn default() -> Self {
        // Tuned on the hexapod benchmark (see docs/benchmarks.md): refinement off and 1e-7
        // tolerances are ~1.6x faster than Clarabel's defaults and still meet the
        // 1e-6 relative equilibrium and cone accuracy.
        SolverConfig {
            max_iter: 50,
            tol_feas: 1e-7,
            tol_gap_abs: 1e-7,
            tol_gap_rel: 1e-7,
            iterative_refinement: false,
        }
    }
}

/// The range of each numeric setting, `[min, max]`: the one statement of them.
/// [`AllocatorConfig::validate`] checks them, and the node's configuration table
/// (`helicoid-config`) quotes them for its parameters and documentation.
pub mod ranges {
    /// `time_budget_us`, in µs.
    pub const TIME_BUDGET_US: (f64, f64) = (10.0, 1e6);
    /// `iteration_budget` when set (0: the time budget decides).
    pub const ITERATION_BUDGET: (u32, u32) = (1, 500);
    /// `regularization`.
    pub const REGULARIZATION: (f64, f64) = (1e-9, 1.0);
    /// `margin_weight`.
    pub const MARGIN_WEIGHT: (f64, f64) = (1e-3, 1e3);
    /// Each of the `priorities` weights.
    pub const PRIORITY: (f64, f64) = (1e-6, 1e6);
    /// `exact.max_steps`.
    pub const EXACT_MAX_STEPS: (u32, u32) = (1, 100);
    /// `solver.max_iter`.
    pub const SOLVER_MAX_ITER: (u32, u32) = (1, 500);
    /// `solver.tol_feas`, `solver.tol_gap_abs` and `solver.tol_gap_rel`.
    pub const SOLVER_TOLERANCE: (f64, f64) = (1e-12, 1e-2);
}

fn check(key: &'static str, value: f64, (min, max): (f64, f64)) -> Result<(), ConfigError> {
    if value.is_finite() && value >= min && value <= max {
        Ok(())
    } else {
        Err(ConfigError { key, value, min, max })
    }
}

fn check_count(key: &'static str, value: u32, (min, max): (u32, u32)) -> Result<(), ConfigError> {
    check(key, value as f64, (min as f64, max as f64))
}

impl AllocatorConfig {
    /// Checks every field against its documented range ([`ranges`]).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check("time_budget_us", self.time_budget_us, ranges::TIME_BUDGET_US)?;
        if self.iteration_budget != 0 {
            check_count("iteration_budget", self.iteration_budget, ranges::ITERATION_BUDGET)?;
        }
        check("regularization", self.regularization, ranges::REGULARIZATION)?;
        check("margin_weight", self.margin_weight, ranges::MARGIN_WEIGHT)?;
        let p = &self.priorities;
        check("priorities.force_z", p.force_z, ranges::PRIORITY)?;
        check("priorities.torque_xy", p.torque_xy, ranges::PRIORITY)?;
        check("priorities.force_xy", p.force_xy, ranges::PRIORITY)?;
        check("priorities.torque_z", p.torque_z, ranges::PRIORITY)?;
        check_count("exact.max_steps", self.exact.max_steps, ranges::EXACT_MAX_STEPS)?;
        let s = &self.solver;
        check_count("solver.max_iter", s.max_iter, ranges::SOLVER_MAX_ITER)?;
        check("solver.tol_feas", s.tol_feas, ranges::SOLVER_TOLERANCE)?;
        check("solver.tol_gap_abs", s.tol_gap_abs, ranges::SOLVER_TOLERANCE)?;
        check("solver.tol_gap_rel", s.tol_gap_rel, ranges::SOLVER_TOLERANCE)?;
        Ok(())
    }
}
