//! The two-stage allocator with persistent Clarabel solvers.

use crate::cone;
use crate::config::{AllocatorConfig, ConfigError};
use crate::exact::{DualNewton, Kkt};
use crate::fallback::{self, Fallback};
use crate::margin::MarginProgram;
use crate::Objective;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DataUpdateError, DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverError, SolverStatus,
    SupportedConeT,
};
use helicoid::{
    ContactSet, EquilibratingField, EquilibratingOperator, Forces, InputError, Screw, Solvability, Status, Wrench,
};
use nalgebra::{Matrix3, Vector3};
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

/// Entries of A per contact. The variables are the contact-frame components
/// y_i = (t1·F_i, t2·F_i, n·F_i) (see [`cone::tangents`]): each tangential column
/// has the 6 equality rows, its cone row and the 6 torque rows (13 entries), the
/// normal column the 6 equality rows, the 2 limit rows, the cone's first row and the
/// 6 torque rows (15).
const PER_CONTACT: usize = 41;

/// Entries of one tangential column of a contact (see [`PER_CONTACT`]).
const TANGENT_COLUMN: usize = 13;

/// Offsets in a contact's [`PER_CONTACT`] entries of A: of the three columns' first
/// torque entry.
const TORQUE_ENTRIES: [usize; 3] = [7, TANGENT_COLUMN + 7, 2 * TANGENT_COLUMN + 9];

/// First of the [`cone::TORQUE_ROWS`] torque rows of contact `i` of `n`: after the 6
/// equality rows, the 2n limit rows and the 3n cone rows.
pub(crate) const fn torque_row(n: usize, i: usize) -> usize {
    6 + 5 * n + cone::TORQUE_ROWS * i
}

/// Writes the coefficients `a` of a contact's torque rows ([`cone::torque_rows`]) into
/// its [`PER_CONTACT`] entries of A `col`: column j (y_t1, y_t2, y_n) holds a[r][j] at
/// its torque entries, rows in order.
pub(crate) fn write_torque_entries(col: &mut [f64], a: &[[f64; 3]; cone::TORQUE_ROWS]) {
    for (j, start) in TORQUE_ENTRIES.iter().enumerate() {
        for (r, row) in a.iter().enumerate() {
            col[start + r] = row[j];
        }
    }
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

/// Rows of A: 6 equality, 2 per contact for the limits, 3 per contact for the cone,
/// 6 per contact for the joint torques.
const fn rows(n: usize) -> usize {
    6 + 5 * n + cone::TORQUE_ROWS * n
}

/// The column-compressed pattern of A for `n` contacts, the same whatever the
/// contacts' stance, normals or legs: per contact the columns y_t1, y_t2 (equality
/// rows, cone rows 1 and 2, torque rows) and y_n (equality rows, limit rows, cone row
/// 0, torque rows), [`PER_CONTACT`] entries; `extra` error columns (degraded stage)
/// add −1 on the equality rows.
fn pattern(n: usize, extra: bool) -> (Vec<usize>, Vec<usize>) {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for i in 0..n {
        let base = 6 + 2 * n + 3 * i;
        let torque = torque_row(n, i)..torque_row(n, i) + cone::TORQUE_ROWS;
        for k in 1..3 {
            rowval.extend_from_slice(&[0, 1, 2, 3, 4, 5, base + k]);
            rowval.extend(torque.clone());
            colptr.push(rowval.len());
        }
        rowval.extend_from_slice(&[0, 1, 2, 3, 4, 5, 6 + 2 * i, 7 + 2 * i, base]);
        rowval.extend(torque);
        colptr.push(rowval.len());
    }
    if extra {
        for r in 0..6 {
            rowval.push(r);
            colptr.push(rowval.len());
        }
    }
    (colptr, rowval)
}

fn cones(n: usize) -> Vec<SupportedConeT<f64>> {
    let mut c = vec![SupportedConeT::ZeroConeT(6), SupportedConeT::NonnegativeConeT(2 * n)];
    c.extend((0..n).map(|_| SupportedConeT::SecondOrderConeT(3)));
    c.push(SupportedConeT::NonnegativeConeT(cone::TORQUE_ROWS * n));
    c
}

impl Program {
    fn build(n: usize, extra: bool, p_diag: &[f64], settings: DefaultSettings<f64>) -> Result<Program, SetupError> {
        let nx = p_diag.len();
        let p = CscMatrix::new(nx, nx, (0..=nx).collect(), (0..nx).collect(), p_diag.to_vec());
        let (colptr, rowval) = pattern(n, extra);
        // A feasible, well-posed initial problem: every contact in swing, w = 0.
        let mut a = vec![0.0; rowval.len()];
        let mut b = vec![0.0; rows(n)];
        for i in 0..n {
            swing_rows(n, i, &mut b);
        }
        if extra {
            a[PER_CONTACT * n..].iter_mut().for_each(|v| *v = -1.0);
        }
        let q = vec![0.0; nx];
        let am = CscMatrix::new(rows(n), nx, colptr, rowval, a.clone());
        let solver = DefaultSolver::new(&p, &q, &am, &b, &cones(n), settings)?;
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

/// b entries of a swing contact: limit, cone and torque slacks held at a constant
/// interior point (rows of A are zero).
fn swing_rows(n: usize, i: usize, b: &mut [f64]) {
    b[6 + 2 * i] = 1.0;
    b[7 + 2 * i] = 1.0;
    let base = 6 + 2 * n + 3 * i;
    b[base] = 1.0;
    b[base + 1] = 0.0;
    b[base + 2] = 0.0;
    let t = torque_row(n, i);
    b[t..t + cone::TORQUE_ROWS].iter_mut().for_each(|v| *v = 1.0);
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
        let mut fallback = None;

        let mut iterations = 0;
        let mut newton_steps = 0;
        let mut exact = None;
        let mut solver_status = None;
        let full = out.field.solvability.is_full();
        // The field is the minimum-interaction optimum, not the margin one: in max_margin
        // mode only the margin program answers (see crate::margin).
        let margin_mode = self.config.objective == Objective::MaxMargin;
        let fast = !self.config.friction_cones
            || !margin_mode
                && full
                && contacts.iter().zip(&f_eq).all(|(c, f)| {
                    !c.in_contact
                        || cone::violation(c, f) <= 0.0 && cone::torque_violation(c, f).is_none_or(|v| v <= 0.0)
                });
        let (status, stage) = if fast {
            out.forces = f_eq;
            // λ = 0 is the optimum's multiplier.
            self.exact.reset();
            (Status::FastPath, Stage::Field)
        } else {
            let mut outcome = None;
            if full && margin_mode {
                self.exact.reset();
                self.margin.load(contacts, wrench, &f_eq, self.config.margin_weight);
                let st = match self.margin.solve() {
                    Ok(()) => self.margin.solver.solution.status,
                    Err(_) => SolverStatus::NumericalError,
                };
                iterations += self.margin.solver.info.iterations;
                solver_status = Some(st);
                outcome = match st {
                    SolverStatus::Solved | SolverStatus::AlmostSolved => {
                        self.margin.read(contacts, &mut out.forces);
                        Some((Status::Solved, Stage::Margin))
                    }
                    SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => None,
                    other => {
                        let mut iterate = [Vector3::zeros(); N];
                        self.margin.read(contacts, &mut iterate);
                        let (st, fb) =
                            self.fallback_from(other, iterate, false, contacts, &op, wrench, &f_eq, &mut out.forces);
                        fallback = Some(fb);
                        Some((st, Stage::Fallback))
                    }
                };
            }
            if full && !margin_mode && self.config.exact.enabled {
                let o = self.exact.solve(
                    contacts,
                    &out.field.centroid,
                    &f_eq,
                    wrench,
                    self.config.exact.max_steps,
                    &mut out.forces,
                );
                newton_steps = o.steps;
                exact = Some(o.kkt);
                if o.kkt.certified() {
                    outcome = Some((Status::Solved, Stage::Exact));
                }
            }
            if full && !margin_mode && outcome.is_none() {
                self.load(contacts, wrench, &f_eq, false);
                let st = self.run(false, &mut iterations, &mut solver_status);
                outcome = match st {
                    SolverStatus::Solved | SolverStatus::AlmostSolved => {
                        self.read(false, contacts, &mut out.forces);
                        // Clarabel's multipliers of G F = w, negated, warm-start the
                        // exact path next tick.
                        let z = &self.primary.solver.solution.z;
                        self.exact
                            .set_warm(-Vector3::new(z[0], z[1], z[2]), -Vector3::new(z[3], z[4], z[5]));
                        Some((Status::Solved, Stage::Primary))
                    }
                    SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => None,
                    other => {
                        self.exact.reset();
                        let (st, fb) = self.fallback(other, false, contacts, &op, wrench, &f_eq, &mut out.forces);
                        fallback = Some(fb);
                        Some((st, Stage::Fallback))
                    }
                };
            }
            match outcome {
                Some(o) => o,
                None => {
                    self.exact.reset();
                    if iteration_budget > 0 {
                        // The degraded stage gets what the primary stage left.
                        let left = (iteration_budget as u64).saturating_sub(iterations as u64);
                        self.iteration_limit.store(left, Ordering::Relaxed);
                    }
                    self.load(contacts, wrench, &f_eq, true);
                    let st = self.run(true, &mut iterations, &mut solver_status);
                    match st {
                        SolverStatus::Solved | SolverStatus::AlmostSolved => {
                            self.read(true, contacts, &mut out.forces);
                            (Status::Degraded, Stage::Degraded)
                        }
                        other => {
                            let (st, fb) = self.fallback(other, true, contacts, &op, wrench, &f_eq, &mut out.forces);
                            fallback = Some(fb);
                            (st, Stage::Fallback)
                        }
                    }
                }
            }
        };
        self.deadline_ns.store(u64::MAX, Ordering::Relaxed);
        self.iteration_limit.store(u64::MAX, Ordering::Relaxed);

        // Analysis of the final forces. Clarabel's tolerances are relative to the
        // problem's scale: with an extreme demand (say 1e4 N·m on a nearly frictionless
        // foot, found by fuzzing) a solved stage can leave a force outside its cone by
        // more than its usual ~1e-7 N. A force outside by more than CLIP_TOL is clipped
        // into its cone and limits, so that the promise of `Solved` and `Degraded`
        // holds; a primary answer whose equilibrium the clip spoiled is `Degraded`.
        let solved_stage = matches!(stage, Stage::Exact | Stage::Primary | Stage::Degraded | Stage::Margin);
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
            && status == Status::Solved
            && residual.max_abs() > SOLVED_RESIDUAL_TOL * wrench.max_abs().max(1.0)
        {
            Status::Degraded
        } else {
            status
        };
        let report = Report {
            status,
            stage,
            solver_status,
            iterations,
            fallback,
            newton_steps,
            exact,
            solve_time_us: start.elapsed().as_secs_f64() * 1e6,
            residual,
            max_violation,
            max_torque_violation,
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

    /// Writes q, A and b of one stage for the current contacts and wrench.
    fn load(&mut self, contacts: &ContactSet<N>, w: &Wrench, f_eq: &Forces<N>, degraded: bool) {
        let eps = self.config.regularization;
        let n = self.n;
        let prog = if degraded {
            &mut self.degraded
        } else {
            &mut self.primary
        };
        let (a, b, q) = (&mut prog.a, &mut prog.b, &mut prog.q);
        b[..3].copy_from_slice(w.force.as_slice());
        b[3..6].copy_from_slice(w.torque.as_slice());
        let q_scale = if degraded { eps } else { 1.0 };
        for i in 0..n {
            let col = &mut a[PER_CONTACT * i..PER_CONTACT * (i + 1)];
            let qi = &mut q[3 * i..3 * i + 3];
            let Some(c) = contacts.get(i).filter(|c| c.in_contact) else {
                col.iter_mut().for_each(|v| *v = 0.0);
                qi.iter_mut().for_each(|v| *v = 0.0);
                swing_rows(n, i, b);
                continue;
            };
            let (r, normal, mu) = (c.position, c.normal, c.usable_mu());
            let (t1, t2) = cone::tangents(&normal);
            // The frame R = (t1, t2, n) is orthonormal: ½‖F − F_eq‖² = ½‖y − Rᵀ F_eq‖².
            for (j, t) in [t1, t2, normal].iter().enumerate() {
                qi[j] = -q_scale * t.dot(&f_eq[i]);
                // Equality rows: column j of G R, (t, r × t).
                let e = &mut col[TANGENT_COLUMN * j..TANGENT_COLUMN * j + 6];
                e[..3].copy_from_slice(t.as_slice());
                e[3..].copy_from_slice(r.cross(t).as_slice());
            }
            // Cone: s = (μ s y_n, y_t1, y_t2) ∈ SOC; rows 1 and 2 on the tangents.
            col[6] = -1.0;
            col[TANGENT_COLUMN + 6] = -1.0;
            // Limits on y_n: s = y_n − f_min ≥ 0 and s = f_max − y_n ≥ 0; then cone row 0.
            let nc = 2 * TANGENT_COLUMN;
            col[nc + 6] = -1.0;
            col[nc + 7] = 1.0;
            col[nc + 8] = -mu;
            b[6 + 2 * i] = -if degraded { degraded_normal_min(c) } else { c.normal_min };
            b[7 + 2 * i] = c.normal_max;
            let base = 6 + 2 * n + 3 * i;
            b[base..base + 3].iter_mut().for_each(|v| *v = 0.0);
            // Joint torques: |(J e_k)ᵀ R y| ≤ τ_max,k (inactive rows without a leg).
            let (mut ta, mut tb) = ([[0.0; 3]; cone::TORQUE_ROWS], [0.0; cone::TORQUE_ROWS]);
            cone::torque_rows(
                c.leg.as_ref(),
                &Matrix3::from_columns(&[t1, t2, normal]),
                &mut ta,
                &mut tb,
            );
            write_torque_entries(col, &ta);
            let t = torque_row(n, i);
            b[t..t + cone::TORQUE_ROWS].copy_from_slice(&tb);
        }
    }

    fn run(&mut self, degraded: bool, iterations: &mut u32, status: &mut Option<SolverStatus>) -> SolverStatus {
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
        *iterations += prog.solver.info.iterations;
        *status = Some(st);
        st
    }

    fn read(&self, degraded: bool, contacts: &ContactSet<N>, out: &mut Forces<N>) {
        let x = if degraded {
            &self.degraded.solver.solution.x
        } else {
            &self.primary.solver.solution.x
        };
        for i in 0..N {
            out[i] = match contacts.get(i).filter(|c| i < self.n && c.in_contact) {
                // From the contact frame back to the contacts' common frame: F = R y.
                Some(c) => {
                    let (t1, t2) = cone::tangents(&c.normal);
                    t1 * x[3 * i] + t2 * x[3 * i + 1] + c.normal * x[3 * i + 2]
                }
                None => Vector3::zeros(),
            };
        }
    }

    /// After a late or failed solve: the iterate if it meets every constraint (and,
    /// for the primary stage, the wrench) to 1e-6 relative; else whichever of the warm
    /// and the cold fallback (see [`Fallback`]) meets the wrench better, both inside
    /// every cone, limit and joint-torque box ([`cone::clip`]). Allocates nothing.
    #[allow(clippy::too_many_arguments)]
    fn fallback(
        &self,
        st: SolverStatus,
        degraded: bool,
        contacts: &ContactSet<N>,
        op: &EquilibratingOperator<N>,
        wrench: &Wrench,
        f_eq: &Forces<N>,
        out: &mut Forces<N>,
    ) -> (Status, Fallback) {
        let mut iterate = [Vector3::zeros(); N];
        self.read(degraded, contacts, &mut iterate);
        self.fallback_from(st, iterate, degraded, contacts, op, wrench, f_eq, out)
    }

    /// [`Allocator::fallback`] with the stage's iterate given: `degraded` says whether it
    /// need not meet the wrench.
    #[allow(clippy::too_many_arguments)]
    fn fallback_from(
        &self,
        st: SolverStatus,
        iterate: Forces<N>,
        degraded: bool,
        contacts: &ContactSet<N>,
        op: &EquilibratingOperator<N>,
        wrench: &Wrench,
        f_eq: &Forces<N>,
        out: &mut Forces<N>,
    ) -> (Status, Fallback) {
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
        let balanced = degraded || {
            let r = contacts.resultant(&iterate) - contacts.resultant(f_eq);
            r.max_abs() <= 1e-6 * scale
        };
        if feasible && balanced {
            *out = iterate;
            return (status, Fallback::Iterate);
        }
        let (forces, kind) = fallback::choose(
            contacts,
            op,
            wrench,
            f_eq,
            &self.previous_interaction,
            &self.config.priorities.weights(),
        );
        *out = forces;
        (status, kind)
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
