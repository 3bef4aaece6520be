//! The allocator: its chain of stages ([`Allocator::allocate`]) and the persistent
//! minimum-interaction programs (primary and degraded) it runs on Clarabel.

use crate::cone;
use crate::config::{AllocatorConfig, ConfigError};
use crate::exact::{DualNewton, Kkt};
use crate::fallback::{self, Fallback};
use crate::margin::MarginProgram;
use crate::rows::{Layout, PER_CONTACT};
use crate::Objective;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DataUpdateError, DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverError, SolverStatus,
};
use helicoid::{
    ContactSet, EquilibratingField, EquilibratingOperator, Forces, InputError, Screw, Solvability, Status, Wrench,
};
use nalgebra::Vector3;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Largest cone or limit violation of a solved force left as the solver gave it, N
/// per N of `normal_max` (at least 1 N), largest excess of its friction utilisation
/// over 1 (so that a lightly loaded foot's cone is kept to the same relative
/// accuracy as a loaded one's), and largest joint-torque violation, N·m per N·m of
/// the leg's largest `torque_max` (at least 1 N·m); beyond any of them the force is
/// clipped ([`cone::clip`]).
pub const CLIP_TOL: f64 = 1e-6;

/// Largest residual |w − G F| (per component, relative to the largest component of
/// w, at least 1 N or N·m) of a `Solved` answer after clipping into the cones.
pub const SOLVED_RESIDUAL_TOL: f64 = 1e-6;

/// Tolerance of the torque-limit flag, dimensionless: a contact's torque limit counts as
/// active ([`Allocation::torque_limited`], [`torque_limit_active`]) when its torque
/// utilisation max_k |τ_k|/τ_max,k is at least 1 − `TORQUE_ACTIVE_TOL`, i.e. some joint is
/// within one part in a million of its limit (or beyond it). The solvers keep limits to
/// about 1e-7 relative, so a force the allocation holds on a limit is flagged.
pub const TORQUE_ACTIVE_TOL: f64 = 1e-6;

/// Whether a torque utilisation (max_k |τ_k|/τ_max,k, see [`helicoid::Leg::torque_utilization`])
/// means an active torque limit: `utilization ≥ 1 − TORQUE_ACTIVE_TOL`. `false` for NaN.
/// Real-time safe.
///
/// ```
/// use helicoid_qp::{torque_limit_active, TORQUE_ACTIVE_TOL};
/// assert!(torque_limit_active(1.0));
/// assert!(torque_limit_active(1.0 - TORQUE_ACTIVE_TOL));
/// assert!(torque_limit_active(1.3));
/// assert!(!torque_limit_active(1.0 - 2.0 * TORQUE_ACTIVE_TOL));
/// assert!(!torque_limit_active(0.0));
/// assert!(!torque_limit_active(f64::NAN));
/// ```
#[inline]
pub fn torque_limit_active(utilization: f64) -> bool {
    utilization >= 1.0 - TORQUE_ACTIVE_TOL
}

/// Which stage produced the forces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    /// The closed form alone.
    Field,
    /// The fast exact path: the dual's Newton solution, certified by its KKT
    /// conditions (see [`crate::exact`]).
    Exact,
    /// Minimum interaction norm with the wrench as an equality, solved by Clarabel.
    Primary,
    /// Weighted wrench error, always feasible.
    Degraded,
    /// The friction-margin program (`objective: max_margin`), solved by Clarabel (see
    /// [`crate::margin`]).
    Margin,
    /// A fallback after a failed or late solve: the iterate, or clipped forces (see
    /// [`Fallback`]).
    Fallback,
}

impl Stage {
    /// Stable snake_case name: "field", "exact", "clarabel" (the primary program),
    /// "degraded", "margin" or "fallback".
    pub const fn as_str(self) -> &'static str {
        match self {
            Stage::Field => "field",
            Stage::Exact => "exact",
            Stage::Primary => "clarabel",
            Stage::Degraded => "degraded",
            Stage::Margin => "margin",
            Stage::Fallback => "fallback",
        }
    }
}

/// The summary of one allocation: small and `Copy`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Report {
    /// How it ended.
    pub status: Status,
    /// Which stage produced the forces.
    pub stage: Stage,
    /// The last Clarabel status, if the solver ran.
    pub solver_status: Option<SolverStatus>,
    /// Interior-point iterations, both stages together.
    pub iterations: u32,
    /// Which fallback answered, when `stage` is [`Stage::Fallback`].
    pub fallback: Option<Fallback>,
    /// Newton steps of the exact path (0 when it did not run).
    pub newton_steps: u32,
    /// The exact path's certificate, when it ran: its figures say how close it came
    /// when it was not certified and Clarabel answered instead.
    pub exact: Option<Kkt>,
    /// Wall time of the whole allocation, µs.
    pub solve_time_us: f64,
    /// w − G F: the part of the demanded wrench the forces do not produce.
    pub residual: Wrench,
    /// Largest cone or normal-force-limit violation over stance contacts, N (≤ 0 when
    /// all hold; Clarabel's tolerance can leave ~1e-7 N). Joint torques are in
    /// `max_torque_violation`.
    pub max_violation: f64,
    /// Largest joint-torque violation max_k |(Jᵀ F)_k| − τ_max,k over the stance
    /// contacts with a leg, N·m: positive when a joint would exceed its limit by that
    /// much, zero or negative when every joint holds (−value the smallest margin); 0
    /// when no stance contact has a leg.
    pub max_torque_violation: f64,
}

/// The forces of one allocation and their analysis, indexed like the contacts;
/// zero for swing contacts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocation<const N: usize = { helicoid::DEFAULT_CAPACITY }> {
    /// Final forces F = F_eq + F_int, N.
    pub forces: Forces<N>,
    /// Equilibrating part of F (the closed form applied to F's own resultant).
    pub equilibrating: Forces<N>,
    /// Interaction part of F: zero net force and moment.
    pub interaction: Forces<N>,
    /// Normal force n_i·F_i, N.
    pub normal_force: [f64; N],
    /// Friction utilisation ‖F_t‖/(μ s F_n) (see [`cone::utilization`]).
    pub utilization: [f64; N],
    /// Joint torques τ = −Jᵀ F of the contact's leg, N·m (zero without a leg).
    pub joint_torques: Forces<N>,
    /// Torque utilisation max_k |τ_k|/τ_max,k of the contact's leg (0 without a leg).
    pub torque_utilization: [f64; N],
    /// A torque limit of the contact's leg is active: `torque_utilization` ≥
    /// 1 − [`TORQUE_ACTIVE_TOL`] (at or beyond a limit). `false` without a leg and for swing
    /// contacts.
    pub torque_limited: [bool; N],
    /// The equilibrating field of the demanded wrench (screw axis, solvability).
    pub field: EquilibratingField,
}

impl<const N: usize> Default for Allocation<N> {
    fn default() -> Self {
        Allocation {
            forces: [Vector3::zeros(); N],
            equilibrating: [Vector3::zeros(); N],
            interaction: [Vector3::zeros(); N],
            normal_force: [0.0; N],
            utilization: [0.0; N],
            joint_torques: [Vector3::zeros(); N],
            torque_utilization: [0.0; N],
            torque_limited: [false; N],
            field: EquilibratingField {
                stance_count: 0,
                centroid: Vector3::zeros(),
                omega: Vector3::zeros(),
                screw: Screw::Zero,
                solvability: Solvability::Full,
                residual: Wrench::zero(),
            },
        }
    }
}

/// Setup failures.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// A setting is out of range.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The contact count is zero or above the capacity.
    #[error("allocator: {contacts} contacts requested, the capacity is 1 to {capacity}")]
    Contacts {
        /// Requested.
        contacts: usize,
        /// Capacity N.
        capacity: usize,
    },
    /// Clarabel refused the problem or the settings.
    #[error("clarabel refused the problem or the settings")]
    Solver(#[from] SolverError),
    /// Clarabel refused a data update of a built program.
    #[error("clarabel refused a data update")]
    DataUpdate(#[from] DataUpdateError),
}

/// One persistent Clarabel solver and the data it was built from.
struct Program {
    solver: DefaultSolver<f64>,
    q: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
}

/// The friction-cone allocator for up to `N` contacts. [`Allocator::new`] allocates
/// and factors everything once; [`Allocator::allocate`] only overwrites data.
pub struct Allocator<const N: usize = { helicoid::DEFAULT_CAPACITY }> {
    config: AllocatorConfig,
    /// Contacts the programs are built for (≤ N): the robot's leg count.
    n: usize,
    primary: Program,
    degraded: Program,
    /// The friction-margin program, built whatever the objective so that a live switch
    /// needs no rebuild.
    margin: MarginProgram,
    /// The exact path's workspace and warm start.
    exact: DualNewton<N>,
    /// Deadline of the running solve, ns since `epoch` (`u64::MAX`: none); read by
    /// the callbacks.
    deadline_ns: Arc<AtomicU64>,
    /// Iterations the running stage may take (`u64::MAX`: no limit); read by the
    /// callbacks.
    iteration_limit: Arc<AtomicU64>,
    epoch: Instant,
    /// The interaction part of the previous allocation's forces (the warm fallback's
    /// start), indexed like that allocation's contacts.
    previous_interaction: Forces<N>,
    /// With an iteration budget: the last allocation's input and answer, repeated for
    /// the same input (see [`Allocator::allocate`]).
    last: Repeat<N>,
}

/// Allocator settings made ready off the real-time thread for
/// [`Allocator::apply_settings`]: the validated configuration, Clarabel's settings of each
/// of the three programs, and the degraded program's cost diagonal. Cloning or dropping
/// one allocates or frees: keep that off the real-time thread.
#[derive(Clone, Debug)]
pub struct PreparedSettings {
    config: AllocatorConfig,
    contacts: usize,
    /// Primary, degraded, margin.
    solvers: [DefaultSettings<f64>; 3],
    degraded_p: Vec<f64>,
}

impl PreparedSettings {
    /// Validates `config` and builds the settings of the programs of an allocator for
    /// `contacts` contacts. Not real-time safe (allocates).
    pub fn new(config: &AllocatorConfig, contacts: usize) -> Result<Self, SetupError> {
        config.validate()?;
        let s = settings(config);
        Ok(PreparedSettings {
            config: *config,
            contacts,
            solvers: [s.clone(), s.clone(), s],
            degraded_p: degraded_p(config, contacts),
        })
    }

    /// The configuration these settings are for.
    pub fn config(&self) -> &AllocatorConfig {
        &self.config
    }
}

/// One allocation's input and answer.
struct Repeat<const N: usize> {
    /// Set by an allocation with an iteration budget, cleared by new settings.
    valid: bool,
    contacts: ContactSet<N>,
    wrench: Wrench,
    out: Allocation<N>,
    report: Report,
}

/// The degraded program's cost diagonal: the regulariser on the 3n forces, then the six
/// wrench-error weights.
fn degraded_p(config: &AllocatorConfig, n: usize) -> Vec<f64> {
    let mut p = vec![0.0; 3 * n + 6];
    fill_degraded_p(config, &mut p);
    p
}

/// [`degraded_p`] written over `p` (3n + 6 long) in place.
fn fill_degraded_p(config: &AllocatorConfig, p: &mut [f64]) {
    let (forces, wrench) = p.split_at_mut(p.len() - 6);
    forces.fill(config.regularization);
    wrench.copy_from_slice(&config.priorities.weights());
}

fn settings(config: &AllocatorConfig) -> DefaultSettings<f64> {
    clarabel_settings(&config.solver)
}

/// The Clarabel settings of `s`, with presolve and zero-dropping off so that data can
/// be updated in place and verbose output off. Public for benchmarks that build their
/// own Clarabel programs with the allocator's settings.
pub fn clarabel_settings(s: &crate::SolverConfig) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .max_iter(s.max_iter)
        .tol_feas(s.tol_feas)
        .tol_gap_abs(s.tol_gap_abs)
        .tol_gap_rel(s.tol_gap_rel)
        .iterative_refinement_enable(s.iterative_refinement)
        .build()
        .unwrap_or_default()
}

impl Program {
    fn build(n: usize, extra: bool, p_diag: &[f64], settings: DefaultSettings<f64>) -> Result<Program, SetupError> {
        let nx = p_diag.len();
        let p = CscMatrix::new(nx, nx, (0..=nx).collect(), (0..nx).collect(), p_diag.to_vec());
        let l = Layout::new(n, 0);
        // The contacts' columns; `extra` error columns (degraded stage) add −1 on the
        // equality rows.
        let (mut colptr, mut rowval) = l.pattern();
        if extra {
            for r in 0..6 {
                rowval.push(r);
                colptr.push(rowval.len());
            }
        }
        // A feasible, well-posed initial problem: every contact in swing, w = 0.
        let mut a = vec![0.0; rowval.len()];
        let mut b = vec![0.0; l.rows()];
        for i in 0..n {
            l.write_swing(i, Layout::contact_entries(&mut a, i), &mut b);
        }
        if extra {
            a[PER_CONTACT * n..].iter_mut().for_each(|v| *v = -1.0);
        }
        let q = vec![0.0; nx];
        let am = CscMatrix::new(l.rows(), nx, colptr, rowval, a.clone());
        let solver = DefaultSolver::new(&p, &q, &am, &b, &l.cones(), settings)?;
        Ok(Program { solver, q, a, b })
    }

    /// Writes the data into the solver and solves. Allocates nothing once warm (with the
    /// workspace's patched Clarabel: third_party/clarabel/PATCHES.md).
    fn solve(&mut self) -> Result<(), DataUpdateError> {
        self.solver.update_q(&self.q)?;
        self.solver.update_A(&self.a)?;
        self.solver.update_b(&self.b)?;
        self.solver.solve();
        Ok(())
    }
}

/// The lower normal-force limit the degraded stage keeps at contact `c`: `normal_min`,
/// unless the torque limits exclude even the force `normal_min` n along the normal
/// (f_min |(Jᵀ n)_k| > τ_max,k for some joint); then the largest normal force they
/// allow along n, min_k τ_max,k / |(Jᵀ n)_k| ([`cone::torque_normal_cap`]), so that the
/// degraded program stays feasible (the force f n is in every cone and limit): the
/// torque limits take precedence over `normal_min`, as in [`cone::clip`].
pub(crate) fn degraded_normal_min(c: &helicoid::Contact) -> f64 {
    c.normal_min.min(cone::torque_normal_cap(c))
}

/// Largest joint-torque violation of `f` at `c` as a multiple of its clip scale
/// (the largest `torque_max`, at least 1 N·m); `None` without a leg.
fn relative_torque_violation(c: &helicoid::Contact, f: &Vector3<f64>) -> Option<f64> {
    let leg = c.leg.as_ref()?;
    cone::torque_violation(c, f).map(|v| v / leg.torque_max.max().max(1.0))
}

impl<const N: usize> Allocator<N> {
    /// Builds both persistent solvers for up to `N` contacts. Not real-time safe:
    /// allocates and factors.
    pub fn new(config: &AllocatorConfig) -> Result<Self, SetupError> {
        Self::with_contacts(config, N)
    }

    /// Builds both persistent solvers for up to `contacts` ≤ `N` contacts (the
    /// robot's leg count): the programs' size follows it, and a smaller program
    /// solves faster (18 force variables for a hexapod rather than 24). Contact sets
    /// with more contacts are refused by [`Allocator::allocate`]. Not real-time safe.
    pub fn with_contacts(config: &AllocatorConfig, contacts: usize) -> Result<Self, SetupError> {
        config.validate()?;
        if contacts == 0 || contacts > N {
            return Err(SetupError::Contacts { contacts, capacity: N });
        }
        let s = settings(config);
        let primary = Program::build(contacts, false, &vec![1.0; 3 * contacts], s.clone())?;
        let degraded = Program::build(contacts, true, &degraded_p(config, contacts), s.clone())?;
        let margin = MarginProgram::build(contacts, s)?;
        let mut a = Allocator {
            config: *config,
            n: contacts,
            primary,
            degraded,
            margin,
            exact: DualNewton::new(),
            deadline_ns: Arc::new(AtomicU64::new(u64::MAX)),
            iteration_limit: Arc::new(AtomicU64::new(u64::MAX)),
            epoch: Instant::now(),
            previous_interaction: [Vector3::zeros(); N],
            last: Repeat {
                valid: false,
                contacts: ContactSet::new(),
                wrench: Wrench::zero(),
                out: Allocation::default(),
                report: Report {
                    status: Status::NoInput,
                    stage: Stage::Field,
                    solver_status: None,
                    iterations: 0,
                    fallback: None,
                    newton_steps: 0,
                    exact: None,
                    solve_time_us: 0.0,
                    residual: Wrench::zero(),
                    max_violation: 0.0,
                    max_torque_violation: 0.0,
                },
            },
        };
        for solver in [&mut a.primary.solver, &mut a.degraded.solver, &mut a.margin.solver] {
            let deadline = Arc::clone(&a.deadline_ns);
            let limit = Arc::clone(&a.iteration_limit);
            let epoch = a.epoch;
            // Called before each convergence check, `info.iterations` iterations done.
            // With an iteration budget the deadline is u64::MAX and no clock is read.
            solver.set_termination_callback(move |info| {
                if info.iterations as u64 >= limit.load(Ordering::Relaxed) {
                    return true;
                }
                let d = deadline.load(Ordering::Relaxed);
                d != u64::MAX && epoch.elapsed().as_nanos() as u64 >= d
            });
        }
        Ok(a)
    }

    /// Number of contacts the programs are built for.
    pub fn contacts(&self) -> usize {
        self.n
    }

    /// The active settings.
    pub fn config(&self) -> &AllocatorConfig {
        &self.config
    }

    /// Applies new settings (tolerances, budget, priorities, the objective and its margin
    /// weight) to the running solvers without rebuilding them: the next allocation uses
    /// them. [`prepare`](Self::prepare) then [`apply_settings`](Self::apply_settings) on
    /// one thread; not real-time safe (it builds and drops Clarabel's settings), but cheap:
    /// microseconds. On error the previous settings stay.
    pub fn update_config(&mut self, config: &AllocatorConfig) -> Result<(), SetupError> {
        let mut prepared = self.prepare(config)?;
        self.apply_settings(&mut prepared)
    }

    /// New settings made ready for this allocator's programs: [`PreparedSettings::new`]
    /// for its contact count. Not real-time safe (allocates).
    pub fn prepare(&self, config: &AllocatorConfig) -> Result<PreparedSettings, SetupError> {
        PreparedSettings::new(config, self.n)
    }

    /// Takes over settings made ready elsewhere ([`PreparedSettings::new`]): the next
    /// allocation uses them. Real-time safe: allocates and frees nothing. The settings are
    /// exchanged: afterwards `prepared` holds the previous ones (configuration, Clarabel's
    /// settings and cost), so drop it off the real-time thread (applying it again would
    /// go back). Taken whole or not at all: on error (settings for another contact count,
    /// or that Clarabel refuses as an update) nothing changed.
    pub fn apply_settings(&mut self, prepared: &mut PreparedSettings) -> Result<(), SetupError> {
        if prepared.contacts != self.n {
            return Err(SetupError::Contacts {
                contacts: prepared.contacts,
                capacity: self.n,
            });
        }
        let [primary, degraded, margin] = &mut prepared.solvers;
        self.primary
            .solver
            .check_settings_update(primary)
            .map_err(SolverError::from)?;
        self.degraded
            .solver
            .check_settings_update(degraded)
            .map_err(SolverError::from)?;
        self.margin
            .solver
            .check_settings_update(margin)
            .map_err(SolverError::from)?;
        // Checked: neither the swaps nor the in-place copy of the cost can fail now.
        self.degraded.solver.update_P(&prepared.degraded_p)?;
        self.primary.solver.swap_settings(primary).map_err(SolverError::from)?;
        self.degraded
            .solver
            .swap_settings(degraded)
            .map_err(SolverError::from)?;
        self.margin.solver.swap_settings(margin).map_err(SolverError::from)?;
        std::mem::swap(&mut self.config, &mut prepared.config);
        fill_degraded_p(&prepared.config, &mut prepared.degraded_p);
        // New settings: the next allocation is computed.
        self.last.valid = false;
        Ok(())
    }

    /// Allocates the forces for `wrench` on `contacts` into `out`.
    ///
    /// The stages, in order; each answers or passes the allocation on with its reason:
    /// 1. fast: the field F_eq, when it meets every cone, limit and joint-torque limit
    ///    (always with `friction_cones: false`; never with `objective: max_margin`, whose
    ///    optimum it is not). A degenerate stance goes to the degraded stage.
    /// 2. exact ([`crate::exact`], if enabled), then primary (Clarabel's
    ///    minimum-interaction program) when the exact path did not certify its answer;
    ///    or, with `objective: max_margin`, the margin program ([`crate::margin`]).
    /// 3. degraded: when the demand is infeasible or the stance degenerate, the
    ///    always-feasible program of the weighted wrench error (with an iteration budget,
    ///    it gets what the stage before left).
    /// 4. fallback: after a late or failed solve, its iterate if that meets every
    ///    constraint (and the wrench, unless it is the degraded program's), else the warm
    ///    or the cold fallback ([`Fallback`]).
    ///
    /// Then the final forces are analysed (and clipped, see below) into `out`.
    ///
    /// Joint-torque limits: every stage keeps |(Jᵢᵀ Fᵢ)_k| ≤ τ_max,k for the stance
    /// contacts with a leg. The field is returned (fast path) only when it meets them
    /// too (with `friction_cones: false` it is returned as it is and
    /// [`Report::max_torque_violation`] reports what it exceeds); the exact path's
    /// answer only when it meets them (it solves the program without them); Clarabel's
    /// programs have them as rows. The degraded stage keeps them as hard limits: where
    /// a leg's limits exclude even the force `normal_min` n along its normal
    /// (f_min |(Jᵀ n)_k| > τ_max,k), that stage lowers the contact's lower normal-force
    /// limit to min_k τ_max,k / |(Jᵀ n)_k| so that its program stays feasible (torque
    /// limits take precedence over `normal_min`; a force left below `normal_min`
    /// shows in `max_violation`). A solved force outside its torque limits by more
    /// than [`CLIP_TOL`] is clipped like one outside its cone ([`cone::clip`]).
    ///
    /// Real-time notes: after warm-up no path allocates (a Clarabel solve neither, with
    /// the workspace's patched Clarabel); a solve is bounded by the time budget
    /// or, when `iteration_budget` is set, by that many interior-point iterations (no
    /// clock then decides the answer: the same calls give bit-identical results).
    /// The fallbacks allocate nothing. An invalid wrench is the only error; a failed
    /// solve is a [`Status`].
    ///
    /// With an iteration budget, an allocation of the same contacts and wrench as the
    /// previous one returns the previous answer and report (only `solve_time_us` is
    /// new) without solving: the warm starts (the exact path's multipliers, the warm
    /// fallback's interaction forces) then depend only on the sequence of distinct
    /// consecutive inputs, so that a caller who asks twice (a repeated or re-sent
    /// sample) gets the same answers as one who asks once.
    pub fn allocate(
        &mut self,
        contacts: &ContactSet<N>,
        wrench: &Wrench,
        out: &mut Allocation<N>,
    ) -> Result<Report, InputError> {
        let start = Instant::now();
        if contacts.len() > self.n {
            return Err(InputError::TooManyContacts { capacity: self.n });
        }
        let last = &self.last;
        if last.valid && self.config.iteration_budget > 0 && last.contacts == *contacts && last.wrench == *wrench {
            *out = last.out;
            return Ok(Report {
                solve_time_us: start.elapsed().as_secs_f64() * 1e6,
                ..last.report
            });
        }
        let op = EquilibratingOperator::new(contacts);
        let mut f_eq = [Vector3::zeros(); N];
        out.field = op.field(wrench, &mut f_eq)?;
        let job = Job {
            contacts,
            wrench,
            op: &op,
            f_eq: &f_eq,
        };
        let mut tally = Tally::default();
        self.arm_budget();

        let step = match self.fast(&job, out) {
            Step::Next(Why::Outside) if self.config.objective == Objective::MaxMargin => {
                self.margin_stage(&job, &mut tally, out)
            }
            Step::Next(Why::Outside) => match self.exact_stage(&job, &mut tally, out) {
                Step::Next(Why::Uncertified) => self.primary_stage(&job, &mut tally, out),
                step => step,
            },
            step => step,
        };
        let end = match step {
            Step::Done(end) => end,
            Step::Next(Why::Failed(failure)) => self.fallback_stage(failure, &job, out),
            // Degenerate or infeasible (no other reason is left): the always-feasible program.
            Step::Next(_) => self
                .degraded_stage(&job, &mut tally, out)
                .unwrap_or_else(|failure| self.fallback_stage(failure, &job, out)),
        };

        self.disarm_budget();
        let report = Report {
            solve_time_us: start.elapsed().as_secs_f64() * 1e6,
            ..self.finish(&job, end, tally, out)?
        };
        if self.config.iteration_budget > 0 {
            self.last = Repeat {
                valid: true,
                contacts: *contacts,
                wrench: *wrench,
                out: *out,
                report,
            };
        }
        Ok(report)
    }

    /// Sets the budget the solver callbacks read: the iteration budget, or the deadline
    /// `time_budget_us` from now.
    fn arm_budget(&self) {
        let iteration_budget = self.config.iteration_budget;
        if iteration_budget > 0 {
            self.deadline_ns.store(u64::MAX, Ordering::Relaxed);
            self.iteration_limit.store(iteration_budget as u64, Ordering::Relaxed);
        } else {
            let budget_ns = (self.config.time_budget_us * 1e3) as u64;
            self.deadline_ns
                .store(self.epoch.elapsed().as_nanos() as u64 + budget_ns, Ordering::Relaxed);
            self.iteration_limit.store(u64::MAX, Ordering::Relaxed);
        }
    }

    /// Clears the budget: a solve outside an allocation is not limited.
    fn disarm_budget(&self) {
        self.deadline_ns.store(u64::MAX, Ordering::Relaxed);
        self.iteration_limit.store(u64::MAX, Ordering::Relaxed);
    }

    /// The fast path: the field, when it meets every cone, limit and joint-torque limit
    /// (or with the cones off).
    fn fast(&mut self, job: &Job<'_, N>, out: &mut Allocation<N>) -> Step {
        if self.config.friction_cones {
            if !out.field.solvability.is_full() {
                return Step::Next(Why::Degenerate);
            }
            // The field is the minimum-interaction optimum, not the margin one (see
            // crate::margin).
            let inside = self.config.objective != Objective::MaxMargin
                && job.contacts.iter().zip(job.f_eq).all(|(c, f)| {
                    !c.in_contact
                        || cone::violation(c, f) <= 0.0 && cone::torque_violation(c, f).is_none_or(|v| v <= 0.0)
                });
            if !inside {
                return Step::Next(Why::Outside);
            }
        }
        out.forces = *job.f_eq;
        // λ = 0 is the optimum's multiplier.
        self.exact.reset();
        Step::done(Status::FastPath, Stage::Field)
    }

    /// The exact path (see [`crate::exact`]), when enabled: answers when its KKT
    /// conditions certify its answer.
    fn exact_stage(&mut self, job: &Job<'_, N>, tally: &mut Tally, out: &mut Allocation<N>) -> Step {
        if !self.config.exact.enabled {
            return Step::Next(Why::Uncertified);
        }
        let o = self.exact.solve(
            job.contacts,
            &out.field.centroid,
            job.f_eq,
            job.wrench,
            self.config.exact.max_steps,
            &mut out.forces,
        );
        tally.newton_steps = o.steps;
        tally.exact = Some(o.kkt);
        if o.kkt.certified() {
            Step::done(Status::Solved, Stage::Exact)
        } else {
            Step::Next(Why::Uncertified)
        }
    }

    /// Clarabel's minimum-interaction program. Its multipliers warm-start the exact path.
    fn primary_stage(&mut self, job: &Job<'_, N>, tally: &mut Tally, out: &mut Allocation<N>) -> Step {
        self.load(job, false);
        match self.run(false, tally) {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                self.read(false, job.contacts, &mut out.forces);
                // Clarabel's multipliers of G F = w, negated, warm-start the exact path
                // next tick.
                let z = &self.primary.solver.solution.z;
                self.exact
                    .set_warm(-Vector3::new(z[0], z[1], z[2]), -Vector3::new(z[3], z[4], z[5]));
                Step::done(Status::Solved, Stage::Primary)
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Step::Next(Why::Infeasible),
            status => Step::Next(Why::Failed(Failure {
                stage: Stage::Primary,
                status,
            })),
        }
    }

    /// The friction-margin program (`objective: max_margin`, see [`crate::margin`]).
    fn margin_stage(&mut self, job: &Job<'_, N>, tally: &mut Tally, out: &mut Allocation<N>) -> Step {
        self.exact.reset();
        self.margin
            .load(job.contacts, job.wrench, job.f_eq, self.config.margin_weight);
        let st = match self.margin.solve() {
            Ok(()) => self.margin.solver.solution.status,
            Err(_) => SolverStatus::NumericalError,
        };
        tally.add(st, self.margin.solver.info.iterations);
        match st {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                self.margin.read(job.contacts, &mut out.forces);
                Step::done(Status::Solved, Stage::Margin)
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Step::Next(Why::Infeasible),
            status => Step::Next(Why::Failed(Failure {
                stage: Stage::Margin,
                status,
            })),
        }
    }

    /// The always-feasible program of the weighted wrench error; with an iteration
    /// budget it gets what the stages before left.
    fn degraded_stage(&mut self, job: &Job<'_, N>, tally: &mut Tally, out: &mut Allocation<N>) -> Result<End, Failure> {
        self.exact.reset();
        let iteration_budget = self.config.iteration_budget;
        if iteration_budget > 0 {
            let left = (iteration_budget as u64).saturating_sub(tally.iterations as u64);
            self.iteration_limit.store(left, Ordering::Relaxed);
        }
        self.load(job, true);
        match self.run(true, tally) {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                self.read(true, job.contacts, &mut out.forces);
                Ok(End::new(Status::Degraded, Stage::Degraded))
            }
            status => Err(Failure {
                stage: Stage::Degraded,
                status,
            }),
        }
    }

    /// The fallbacks after a late or failed solve: the iterate of that solve if it meets
    /// every constraint (and, for the primary and margin programs, the wrench) to 1e-6
    /// relative; else whichever of the warm and the cold fallback (see [`Fallback`])
    /// meets the wrench better, both inside every cone, limit and joint-torque box
    /// ([`cone::clip`]). The status says whether the budget ran out
    /// ([`Status::Timeout`]) or the solver failed. Allocates nothing.
    fn fallback_stage(&mut self, failure: Failure, job: &Job<'_, N>, out: &mut Allocation<N>) -> End {
        self.exact.reset();
        let Failure { stage, status: st } = failure;
        let out_of_budget = match st {
            SolverStatus::CallbackTerminated | SolverStatus::MaxTime => true,
            // With a budget in iterations, Clarabel's own iteration cap is one too.
            SolverStatus::MaxIterations => self.config.iteration_budget > 0,
            _ => false,
        };
        let status = if out_of_budget {
            Status::Timeout
        } else {
            Status::SolverFailed
        };
        let mut iterate = [Vector3::zeros(); N];
        if stage == Stage::Margin {
            self.margin.read(job.contacts, &mut iterate);
        } else {
            self.read(stage == Stage::Degraded, job.contacts, &mut iterate);
        }
        let contacts = job.contacts;
        let scale = contacts
            .iter()
            .map(|c| if c.in_contact { c.normal_max } else { 0.0 })
            .fold(1.0, f64::max);
        let finite = iterate.iter().all(|v| v.iter().all(|x| x.is_finite()));
        let feasible = finite
            && contacts.iter().zip(&iterate).all(|(c, f)| {
                !c.in_contact
                    || cone::violation(c, f) <= 1e-6 * scale
                        && relative_torque_violation(c, f).is_none_or(|v| v <= 1e-6)
            });
        let balanced = stage == Stage::Degraded || {
            let r = contacts.resultant(&iterate) - contacts.resultant(job.f_eq);
            r.max_abs() <= 1e-6 * scale
        };
        if feasible && balanced {
            out.forces = iterate;
            return End {
                status,
                stage: Stage::Fallback,
                fallback: Some(Fallback::Iterate),
            };
        }
        let (forces, kind) = fallback::choose(
            contacts,
            job.op,
            job.wrench,
            job.f_eq,
            &self.previous_interaction,
            &self.config.priorities.weights(),
        );
        out.forces = forces;
        End {
            status,
            stage: Stage::Fallback,
            fallback: Some(kind),
        }
    }

    /// The analysis of the final forces into `out` and the report (its `solve_time_us`
    /// zero). Clarabel's tolerances are relative to the problem's scale: with an extreme
    /// demand (say 1e4 N·m on a nearly frictionless foot, found by fuzzing) a solved
    /// stage can leave a force outside its cone by more than its usual ~1e-7 N. A force
    /// outside by more than CLIP_TOL is clipped into its cone and limits, so that the
    /// promise of `Solved` and `Degraded` holds; a primary answer whose equilibrium the
    /// clip spoiled is `Degraded`.
    fn finish(
        &mut self,
        job: &Job<'_, N>,
        end: End,
        tally: Tally,
        out: &mut Allocation<N>,
    ) -> Result<Report, InputError> {
        let (contacts, wrench, op) = (job.contacts, job.wrench, job.op);
        let solved_stage = matches!(
            end.stage,
            Stage::Exact | Stage::Primary | Stage::Degraded | Stage::Margin
        );
        let mut clipped = false;
        let mut max_violation = f64::NEG_INFINITY;
        let mut max_torque_violation = f64::NEG_INFINITY;
        for (i, c) in contacts.iter().enumerate() {
            if c.in_contact {
                let mut violation = cone::violation(c, &out.forces[i]);
                let outside = violation > CLIP_TOL * c.normal_max.max(1.0)
                    || cone::utilization(c, &out.forces[i]) > 1.0 + CLIP_TOL
                    || relative_torque_violation(c, &out.forces[i]).is_some_and(|v| v > CLIP_TOL);
                if solved_stage && outside {
                    out.forces[i] = cone::clip(c, &out.forces[i]);
                    violation = cone::violation(c, &out.forces[i]);
                    clipped = true;
                }
                if let Some(v) = cone::torque_violation(c, &out.forces[i]) {
                    max_torque_violation = max_torque_violation.max(v);
                }
                let (fn_, _) = cone::split(c, &out.forces[i]);
                out.normal_force[i] = fn_;
                out.utilization[i] = cone::utilization(c, &out.forces[i]);
                (out.joint_torques[i], out.torque_utilization[i]) = match &c.leg {
                    Some(leg) => (
                        leg.joint_torques(&out.forces[i]),
                        leg.torque_utilization(&out.forces[i]),
                    ),
                    None => (Vector3::zeros(), 0.0),
                };
                out.torque_limited[i] = torque_limit_active(out.torque_utilization[i]);
                max_violation = max_violation.max(violation);
            } else {
                out.forces[i] = Vector3::zeros();
                out.normal_force[i] = 0.0;
                out.utilization[i] = 0.0;
                out.joint_torques[i] = Vector3::zeros();
                out.torque_utilization[i] = 0.0;
                out.torque_limited[i] = false;
            }
        }
        for i in contacts.len()..N {
            out.forces[i] = Vector3::zeros();
            out.normal_force[i] = 0.0;
            out.utilization[i] = 0.0;
            out.joint_torques[i] = Vector3::zeros();
            out.torque_utilization[i] = 0.0;
            out.torque_limited[i] = false;
        }
        if max_violation == f64::NEG_INFINITY {
            max_violation = 0.0;
        }
        if max_torque_violation == f64::NEG_INFINITY {
            max_torque_violation = 0.0;
        }
        // Forces are finite and only on stance contacts, so decompose cannot fail.
        op.decompose(&out.forces, &mut out.equilibrating, &mut out.interaction)?;
        self.previous_interaction = out.interaction;
        let residual = *wrench - op.resultant(&out.forces);
        let status = if clipped
            && end.status == Status::Solved
            && residual.max_abs() > SOLVED_RESIDUAL_TOL * wrench.max_abs().max(1.0)
        {
            Status::Degraded
        } else {
            end.status
        };
        Ok(Report {
            status,
            stage: end.stage,
            solver_status: tally.solver_status,
            iterations: tally.iterations,
            fallback: end.fallback,
            newton_steps: tally.newton_steps,
            exact: tally.exact,
            solve_time_us: 0.0,
            residual,
            max_violation,
            max_torque_violation,
        })
    }

    /// Writes q, A and b of the primary or the degraded program for the job's contacts
    /// and wrench.
    fn load(&mut self, job: &Job<'_, N>, degraded: bool) {
        let eps = self.config.regularization;
        let (n, l) = (self.n, Layout::new(self.n, 0));
        let prog = if degraded {
            &mut self.degraded
        } else {
            &mut self.primary
        };
        let (a, b, q) = (&mut prog.a, &mut prog.b, &mut prog.q);
        b[..3].copy_from_slice(job.wrench.force.as_slice());
        b[3..6].copy_from_slice(job.wrench.torque.as_slice());
        let q_scale = if degraded { eps } else { 1.0 };
        for i in 0..n {
            let qi = &mut q[3 * i..3 * i + 3];
            let col = Layout::contact_entries(a, i);
            let Some(c) = job.contacts.get(i).filter(|c| c.in_contact) else {
                qi.iter_mut().for_each(|v| *v = 0.0);
                l.write_swing(i, col, b);
                continue;
            };
            let normal_min = if degraded { degraded_normal_min(c) } else { c.normal_min };
            let frame = l.write_stance(i, c, normal_min, 1.0, col, b);
            // The frame R = (t1, t2, n) is orthonormal: ½‖F − F_eq‖² = ½‖y − Rᵀ F_eq‖².
            for (qj, t) in qi.iter_mut().zip(&frame) {
                *qj = -q_scale * t.dot(&job.f_eq[i]);
            }
        }
    }

    /// Solves the primary or the degraded program, adding to the tally.
    fn run(&mut self, degraded: bool, tally: &mut Tally) -> SolverStatus {
        let prog = if degraded {
            &mut self.degraded
        } else {
            &mut self.primary
        };
        // The data have the pattern and sizes the solver was built with: the
        // updates cannot fail; treat a refusal as a numerical error all the same.
        let st = match prog.solve() {
            Ok(()) => prog.solver.solution.status,
            Err(_) => SolverStatus::NumericalError,
        };
        tally.add(st, prog.solver.info.iterations);
        st
    }

    fn read(&self, degraded: bool, contacts: &ContactSet<N>, out: &mut Forces<N>) {
        let x = if degraded {
            &self.degraded.solver.solution.x
        } else {
            &self.primary.solver.solution.x
        };
        // From the contact frame back to the contacts' common frame: F = R y.
        Layout::new(self.n, 0).read_forces(contacts, x, 1.0, out);
    }

    /// Clarabel's primal solution x, dual solution z and slacks s of the last solve of
    /// the primary (`degraded = false`) or degraded stage, for optimality checks.
    ///
    /// x is in the contacts' frames: x[3i..3i + 3] = (t1·F_i, t2·F_i, n·F_i) with
    /// (t1, t2) = [`cone::tangents`]`(n_i)` (zero for swing contacts), then, for the
    /// degraded stage, the 6 wrench errors. Rows of z and s: the 6 equality rows
    /// (force, moment), 2 limit rows per contact (n·F ≥ f_min, n·F ≤ f_max), then 3
    /// cone rows per contact (μ s n·F, t1·F, t2·F), then 6 torque rows per contact
    /// (for joint k: (Jᵀ F)_k ≤ τ_max,k, then −(Jᵀ F)_k ≤ τ_max,k; inactive, zero
    /// coefficients and b = 1, without a leg or in swing). In the degraded stage the
    /// lower limit row holds the relaxed limit of a contact whose torque limits
    /// exclude `normal_min` (see `Allocator::allocate`).
    pub fn last_dual(&self, degraded: bool) -> (&[f64], &[f64], &[f64]) {
        let s = if degraded {
            &self.degraded.solver.solution
        } else {
            &self.primary.solver.solution
        };
        (&s.x, &s.z, &s.s)
    }

    /// The margin program's last solve: x, z, s as for [`Allocator::last_dual`], with
    /// `x[3n]` = m after the 3n scaled force variables, and S (N) the scale of its forces
    /// (`x[3i..3i + 3]` = (t1·F_i, t2·F_i, n·F_i) / S). Rows: 6 equality rows (w / S),
    /// 2 limit rows per contact, m ≥ 0, 1 − m ≥ 0, then 3 cone rows per contact
    /// (μ s (n·F / S − m N_i / S), t1·F / S, t2·F / S), then 6 torque rows per contact
    /// as in [`Allocator::last_dual`] (b = τ_max,k / S; inactive without a leg or in
    /// swing). See [`crate::margin`].
    pub fn last_margin_solve(&self) -> (&[f64], &[f64], &[f64], f64) {
        let s = &self.margin.solver.solution;
        (&s.x, &s.z, &s.s, self.margin.scale())
    }

    /// The margin m of the margin program's last solve (its optimum when the last
    /// allocation's stage was [`Stage::Margin`]).
    pub fn last_margin(&self) -> f64 {
        self.margin.margin()
    }
}

/// What one stage of [`Allocator::allocate`] did.
#[derive(Clone, Copy, Debug)]
enum Step {
    /// It answered: the forces are in the allocation.
    Done(End),
    /// It did not answer, for this reason.
    Next(Why),
}

impl Step {
    fn done(status: Status, stage: Stage) -> Step {
        Step::Done(End::new(status, stage))
    }
}

/// How the stage that answered ended.
#[derive(Clone, Copy, Debug)]
struct End {
    status: Status,
    stage: Stage,
    fallback: Option<Fallback>,
}

impl End {
    fn new(status: Status, stage: Stage) -> End {
        End {
            status,
            stage,
            fallback: None,
        }
    }
}

/// Why a stage passed the allocation on.
#[derive(Clone, Copy, Debug)]
enum Why {
    /// The stance is degenerate (rank-deficient): only the degraded program applies.
    Degenerate,
    /// The field is not the answer: it leaves a cone or limit, or the objective is the
    /// margin.
    Outside,
    /// The exact path is off or did not certify its answer.
    Uncertified,
    /// The program found the demand infeasible.
    Infeasible,
    /// The solve was late or failed.
    Failed(Failure),
}

/// A late or failed solve: of which program, with which status.
#[derive(Clone, Copy, Debug)]
struct Failure {
    stage: Stage,
    status: SolverStatus,
}

/// One allocation's input and its field.
struct Job<'a, const N: usize> {
    contacts: &'a ContactSet<N>,
    wrench: &'a Wrench,
    op: &'a EquilibratingOperator<N>,
    f_eq: &'a Forces<N>,
}

/// What the stages of one allocation add up for its report.
#[derive(Clone, Copy, Debug, Default)]
struct Tally {
    iterations: u32,
    solver_status: Option<SolverStatus>,
    newton_steps: u32,
    exact: Option<Kkt>,
}

impl Tally {
    /// A Clarabel solve that ended with `status` after `iterations`.
    fn add(&mut self, status: SolverStatus, iterations: u32) {
        self.iterations += iterations;
        self.solver_status = Some(status);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    /// Clarabel's refusal stays the typed source of the setup error.
    #[test]
    fn clarabel_errors_are_kept_as_sources() {
        // Clarabel 0.11 has no indirect KKT solver: it refuses the setting.
        let settings = DefaultSettings {
            direct_kkt_solver: false,
            ..clarabel_settings(&crate::SolverConfig::default())
        };
        let err = Program::build(2, false, &[1.0; 6], settings).err().expect("refused");
        let SetupError::Solver(ref source) = err else {
            panic!("not a solver error: {err:?}")
        };
        assert!(matches!(source, SolverError::SettingsError(_)), "{source:?}");
        let top = err.source().expect("a source");
        assert!(top.is::<SolverError>());
        assert!(top.source().is_some(), "Clarabel's settings error under it");
    }

    /// `torque_limited` is `torque_utilization ≥ 1 − TORQUE_ACTIVE_TOL`, per contact, from
    /// the analysis of the final forces: false without a leg and for swing contacts.
    #[test]
    fn torque_limited_flags_legs_at_or_beyond_their_limits() {
        use helicoid::{Contact, Leg};
        use nalgebra::Matrix3;
        let mut set: ContactSet = ContactSet::new();
        for (x, y) in [
            (0.25, 0.15),
            (0.0, 0.2),
            (-0.25, 0.15),
            (0.25, -0.15),
            (0.0, -0.2),
            (-0.25, -0.15),
        ] {
            let mut c = Contact::at("foot", Vector3::new(x, y, -0.12)).unwrap();
            c.mu = 0.8;
            c.normal_max = 150.0;
            set.push(c).unwrap();
        }
        let j = Matrix3::new(0.0, 0.1, 0.0, 0.0, 0.0, 0.1, 0.1, 0.0, 0.0);
        // Standing on six feet with 60 N: 10 N each (the fast path), τ = −Jᵀ F = (−1, 0, 0) N·m.
        let w = Wrench::new(Vector3::new(0.0, 0.0, 60.0), Vector3::zeros());
        let legs = [
            Some(Leg::new(j, Vector3::repeat(0.5))),                 // 200 %
            Some(Leg::new(j, Vector3::new(1.0, 2.0, 2.0))),          // exactly at the limit
            Some(Leg::new(j, Vector3::new(1.0 + 1.5e-6, 2.0, 2.0))), // just inside
            Some(Leg::new(j, Vector3::repeat(5.0))),                 // 20 %
            None,
            Some(Leg::new(j, Vector3::repeat(0.5))), // in swing below
        ];
        for (i, leg) in legs.into_iter().enumerate() {
            set.set_leg(i, leg).unwrap();
        }
        // The baseline (no cone stage) returns the field as it is, limits exceeded or not,
        // so that the flags are seen on known torques.
        let baseline = AllocatorConfig {
            friction_cones: false,
            ..AllocatorConfig::default()
        };
        let mut alloc: Allocator = Allocator::new(&baseline).unwrap();
        let mut out = Allocation {
            torque_limited: [true; helicoid::DEFAULT_CAPACITY],
            ..Default::default()
        };
        alloc.allocate(&set, &w, &mut out).unwrap();
        let f = out.forces[0];
        assert!((f - Vector3::new(0.0, 0.0, 10.0)).amax() < 1e-9, "{f:?}");
        assert!((out.joint_torques[0] - Vector3::new(-1.0, 0.0, 0.0)).amax() < 1e-9);
        assert!((out.torque_utilization[0] - 2.0).abs() < 1e-9);
        assert!((out.torque_utilization[1] - 1.0).abs() < 1e-12);
        assert_eq!(&out.torque_limited[..6], &[true, true, false, false, false, true]);
        assert_eq!(out.torque_utilization[4], 0.0);
        assert!(out.torque_limited[6..].iter().all(|l| !l));

        // A swing contact with a leg: nothing on it, not limited.
        let mut set2 = set;
        let mut c = *set2.get(5).unwrap();
        c.in_contact = false;
        set2.clear();
        for (i, s) in set.iter().enumerate() {
            set2.push(if i == 5 { c } else { *s }).unwrap();
        }
        alloc.allocate(&set2, &w, &mut out).unwrap();
        assert!(!out.torque_limited[5]);
        assert_eq!(out.torque_utilization[5], 0.0);
        assert_eq!(out.joint_torques[5], Vector3::zeros());
    }
}
