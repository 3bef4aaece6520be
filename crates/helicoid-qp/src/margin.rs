//! The friction-margin program (`allocator.objective: max_margin`): among the forces that
//! meet the wrench within every cone, normal-force limit and joint-torque limit, those
//! whose tightest foot is furthest from slipping.
//!
//! # Formulation
//!
//! The quantity one would like to minimise, the largest friction utilisation
//! u = max_i ‖F_t,i‖ / (μ_i s F_n,i), is quasi-convex but not convex: its epigraph
//! ‖F_t,i‖ ≤ u μ_i s F_n,i is bilinear in (u, F). helicoid instead measures the margin
//! against a **reference normal load** N_i of each stance foot, fixed before the solve,
//! and solves the convex (second-order cone) program
//!
//! maximise α m − ½ ‖F − F_eq‖² / S²  subject to  G F = w,
//! ‖F_t,i‖ + m μ_i s N_i ≤ μ_i s F_n,i,  f_min,i ≤ F_n,i ≤ f_max,i,
//! |(J_iᵀ F_i)_k| ≤ τ_max,i,k (k = 0..2, each stance contact with a leg),  0 ≤ m ≤ 1,
//!
//! with one variable more than the minimum-interaction program (m). What m means: every
//! stance foot keeps a tangential-force reserve of at least m μ_i s N_i newtons, the
//! fraction m of its cone's radius at the reference load; equivalently its force stays in
//! its cone even if its normal load dropped by m N_i. Where F_n,i = N_i this is
//! u_i ≤ 1 − m, and in general u_i ≤ 1 − m N_i / F_n,i. The program is the cone program
//! of the minimum-interaction stage with each cone's apex lifted by m N_i along its
//! normal. m = 0 is that program's feasible set (torque limits included), so the margin
//! program is feasible exactly when the minimum-interaction one is; an infeasible demand
//! goes to the degraded stage. The joint-torque limits are hard constraints of the program,
//! as in the primary one.
//!
//! - N_i ([`reference_loads`]): the equilibrating field's normal force n_i·F_eq,i, raised
//!   to the foot's `normal_min` and to [`LOAD_FLOOR`] of the mean field normal load (so
//!   that a foot the field unloads is still held to a margin), then capped at its
//!   `normal_max` (a foot ramped towards lift-off, `normal_max` → 0, asks for no margin it
//!   cannot have and does not cap everyone's m at 0) and, with a leg, at the largest
//!   normal force its joint-torque limits allow along its normal,
//!   min_k τ_max,k / |(Jᵀ n)_k| ([`cone::torque_normal_cap`]): likewise a foot its motors
//!   cannot load to its share of the field does not cap everyone's m.
//! - S = max(‖N‖, 1 N): the norm of the reference loads makes the objective dimensionless;
//!   the program's force variables are F / S (Clarabel then sees data of order one).
//! - α (`allocator.margin_weight`, [1e-3, 1e3], default 1): the blend. The margin is
//!   concave in F and has a kink where it reaches its largest value, so for α above a
//!   finite threshold (the multiplier of that kink; ≥ 1 was enough on every case tried) the
//!   answer is exactly the largest margin with the smallest interaction norm among those
//!   forces (an exact penalty); small α blend towards the minimum-interaction answer.
//! - m ≤ 1: on flat ground with no horizontal demand the field carries no tangential
//!   force, reaches m = 1 and is the answer. Without the cap m would reward pressing feet
//!   into the ground (interaction forces raising normal loads) without end where the
//!   normals allow it; with it, and the regulariser, it does so only as far as the margin
//!   needs.
//!
//! The fast path and the exact path do not apply: the field is not the margin optimum
//! (it is the minimum-norm answer), so in `max_margin` mode every allocation with the
//! cones on and a full-rank stance is a Clarabel solve of this program ([`crate::Stage::Margin`]).
//!
//! # Layout
//!
//! Variables: y_i = (t1·F_i, t2·F_i, n·F_i) / S per contact (3n), then m. Rows (A y + s = b):
//!
//! | rows | cone | A | b |
//! |------|------|---|---|
//! | 0..6 | zero | G R_i (t, r_i × t), t = t1, t2, n | w / S |
//! | 6 + 2i, 7 + 2i | nonnegative (2n + 2) | −y_n, +y_n | −f_min / S, f_max / S |
//! | 6 + 2n, 7 + 2n | (same cone) | −m, +m | 0, 1 |
//! | 8 + 2n + 3i .. +3 | second-order (3) | −(μ s (y_n − m N_i / S), y_t1, y_t2) | 0 |
//! | 8 + 5n + 6i .. +6 | nonnegative (6n) | for joint k: ±(J_i e_k)ᵀ R_i y_i (rows 2k, 2k + 1) | τ_max,k / S |
//!
//! The torque rows are [`cone::torque_rows`]'s (coefficients in the contact frame, so
//! unchanged by the scaling) with b divided by S, since y = Rᵀ F / S; a contact without a
//! leg or in swing has inactive rows (zero coefficients, b = 1), as in the primary program.
//! A swing contact keeps all its entries with zero values and constant interior slacks, so
//! the sparsity (41 entries of A per contact, then the m column's 2 + n) does not depend on
//! stance, normals or legs and every tick only overwrites data. The contacts' rows and
//! columns are the layout every program shares (`rows`, with the two rows of m as its
//! own rows).
//!
//! ```
//! use helicoid::{Contact, ContactSet, EquilibratingOperator, Wrench};
//! use helicoid_qp::margin;
//! use nalgebra::Vector3;
//!
//! let mut set: ContactSet = ContactSet::new();
//! for (x, y) in [(0.2, 0.15), (0.2, -0.15), (-0.4, 0.0)] {
//!     set.push(Contact::at("foot", Vector3::new(x, y, -0.1))?)?;
//! }
//! let w = Wrench::new(Vector3::new(0.0, 0.0, 90.0), Vector3::zeros());
//! let mut f_eq = [Vector3::zeros(); 8];
//! EquilibratingOperator::new(&set).field(&w, &mut f_eq)?;
//! let loads = margin::reference_loads(&set, &f_eq);
//! assert!((loads[0] - 30.0).abs() < 1e-9);
//! // Upright forces have the whole margin; the capped value is 1.
//! assert_eq!(margin::friction_margin(&set, &loads, &f_eq), 1.0);
//! # Ok::<(), helicoid::InputError>(())
//! ```

use crate::cone;
use crate::rows::{Layout, PER_CONTACT};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DataUpdateError, DefaultSettings, DefaultSolver, IPSolver, SolverError};
use helicoid::{ContactSet, Forces, Wrench};

/// Share of the mean normal load of the field below which no reference load N_i falls
/// (unless the foot's `normal_max` is lower).
pub const LOAD_FLOOR: f64 = 0.1;

/// The reference normal loads N_i of the stance contacts (0 for swing contacts and
/// beyond the set), N: n_i·F_eq,i raised to `normal_min` and to [`LOAD_FLOOR`] times the
/// mean of the field's positive normal loads, then capped at `normal_max` and, for a
/// contact with a leg, at the largest normal force its joints allow along its normal
/// ([`cone::torque_normal_cap`]).
pub fn reference_loads<const N: usize>(contacts: &ContactSet<N>, f_eq: &Forces<N>) -> [f64; N] {
    let mut loads = [0.0; N];
    let (mut sum, mut count) = (0.0, 0usize);
    for (c, f) in contacts.iter().zip(f_eq) {
        if c.in_contact {
            sum += c.normal.dot(f).max(0.0);
            count += 1;
        }
    }
    let floor = if count > 0 {
        LOAD_FLOOR * sum / count as f64
    } else {
        0.0
    };
    for (i, (c, f)) in contacts.iter().zip(f_eq).enumerate() {
        if c.in_contact {
            loads[i] = c
                .normal
                .dot(f)
                .max(c.normal_min)
                .max(floor)
                .min(c.normal_max)
                .min(cone::torque_normal_cap(c))
                .max(0.0);
        }
    }
    loads
}

/// The friction margin of `forces`: the smallest over stance contacts with a positive
/// reference load of (μ s F_n,i − ‖F_t,i‖) / (μ s N_i), capped at 1 (the margin program's
/// m at its optimum). 1 − u_i where F_n,i = N_i; negative when a force leaves its cone.
/// 1 when no stance contact has a positive reference load.
pub fn friction_margin<const N: usize>(contacts: &ContactSet<N>, loads: &[f64; N], forces: &Forces<N>) -> f64 {
    let mut m = 1.0f64;
    for (i, c) in contacts.iter().enumerate() {
        if c.in_contact && loads[i] > 0.0 {
            let (fn_, ft) = cone::split(c, &forces[i]);
            let mus = c.usable_mu();
            m = m.min((mus * fn_ - ft.norm()) / (mus * loads[i]));
        }
    }
    m
}

/// The rows of the program for `n` contacts: the shared layout with the two rows of m
/// (m ≥ 0, 1 − m ≥ 0) after the limit rows.
const fn layout(n: usize) -> Layout {
    Layout::new(n, 2)
}

/// The column-compressed pattern of A for `n` contacts, independent of stance, normals
/// and legs: the contacts' columns ([`PER_CONTACT`] entries each), then the m column
/// (its two bound rows, then every contact's first cone row).
fn pattern(n: usize) -> (Vec<usize>, Vec<usize>) {
    let l = layout(n);
    let (mut colptr, mut rowval) = l.pattern();
    rowval.extend_from_slice(&[l.extra_row(), l.extra_row() + 1]);
    rowval.extend((0..n).map(|i| l.cone_row(i)));
    colptr.push(rowval.len());
    (colptr, rowval)
}

/// The persistent margin program: built once, its q, A and b overwritten every tick.
pub(crate) struct MarginProgram {
    pub(crate) solver: DefaultSolver<f64>,
    n: usize,
    q: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    /// S of the loaded data, N.
    scale: f64,
}

impl MarginProgram {
    /// Builds the program for `n` contacts (all in swing, w = 0) and solves it once, so that
    /// the first real solve (maybe after a live switch of the objective) allocates nothing.
    /// Not real-time safe.
    pub(crate) fn build(n: usize, settings: DefaultSettings<f64>) -> Result<MarginProgram, SolverError> {
        let nx = 3 * n + 1;
        // P = diag(1, ..., 1, 0): the regulariser on the scaled forces, nothing on m.
        let p = CscMatrix::new(
            nx,
            nx,
            (0..nx).chain([nx - 1]).collect(),
            (0..nx - 1).collect(),
            vec![1.0; nx - 1],
        );
        let l = layout(n);
        let (colptr, rowval) = pattern(n);
        let mut a = vec![0.0; rowval.len()];
        let mut b = vec![0.0; l.rows()];
        for i in 0..n {
            l.write_swing(i, Layout::contact_entries(&mut a, i), &mut b);
        }
        a[PER_CONTACT * n] = -1.0;
        a[PER_CONTACT * n + 1] = 1.0;
        b[l.extra_row() + 1] = 1.0;
        let mut q = vec![0.0; nx];
        q[nx - 1] = -1.0;
        let am = CscMatrix::new(l.rows(), nx, colptr, rowval, a.clone());
        let mut solver = DefaultSolver::new(&p, &q, &am, &b, &l.cones(), settings)?;
        solver.solve();
        Ok(MarginProgram {
            solver,
            n,
            q,
            a,
            b,
            scale: 1.0,
        })
    }

    /// Writes q, A and b for `contacts` (at most n of them), `w`, the field `f_eq` and the
    /// margin weight `alpha`. Allocates nothing.
    pub(crate) fn load<const N: usize>(&mut self, contacts: &ContactSet<N>, w: &Wrench, f_eq: &Forces<N>, alpha: f64) {
        let (n, l) = (self.n, layout(self.n));
        let loads = reference_loads(contacts, f_eq);
        let scale = loads.iter().map(|l| l * l).sum::<f64>().sqrt().max(1.0);
        self.scale = scale;
        let (a, b, q) = (&mut self.a, &mut self.b, &mut self.q);
        for k in 0..3 {
            b[k] = w.force[k] / scale;
            b[3 + k] = w.torque[k] / scale;
        }
        let m_col = PER_CONTACT * n;
        for i in 0..n {
            let qi = &mut q[3 * i..3 * i + 3];
            let col = Layout::contact_entries(a, i);
            let Some(c) = contacts.get(i).filter(|c| c.in_contact) else {
                qi.iter_mut().for_each(|v| *v = 0.0);
                l.write_swing(i, col, b);
                a[m_col + 2 + i] = 0.0;
                continue;
            };
            // Cone: s = (μ s (y_n − m N_i / S), y_t1, y_t2) ∈ SOC, the m entry below; the
            // torque rows' b is τ_max,k / S.
            let frame = l.write_stance(i, c, c.normal_min, scale, col, b);
            for (qj, t) in qi.iter_mut().zip(&frame) {
                // ½‖y − Rᵀ F_eq / S‖²: the frame R = (t1, t2, n) is orthonormal.
                *qj = -t.dot(&f_eq[i]) / scale;
            }
            a[m_col + 2 + i] = c.usable_mu() * loads[i] / scale;
        }
        q[3 * n] = -alpha;
    }

    /// Writes the data into the solver and solves. Allocates nothing once warm.
    pub(crate) fn solve(&mut self) -> Result<(), DataUpdateError> {
        self.solver.update_q(&self.q)?;
        self.solver.update_A(&self.a)?;
        self.solver.update_b(&self.b)?;
        self.solver.solve();
        Ok(())
    }

    /// The forces of the last solution (or iterate), indexed like `contacts`, N.
    pub(crate) fn read<const N: usize>(&self, contacts: &ContactSet<N>, out: &mut Forces<N>) {
        layout(self.n).read_forces(contacts, &self.solver.solution.x, self.scale, out);
    }

    /// m of the last solution.
    pub(crate) fn margin(&self) -> f64 {
        self.solver.solution.x[3 * self.n]
    }

    /// S of the last loaded data, N.
    pub(crate) fn scale(&self) -> f64 {
        self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rows::TANGENT_COLUMN;
    use helicoid::Contact;
    use nalgebra::Vector3;

    #[test]
    fn pattern_matches_the_layout() {
        for n in [1, 3, 6, 8] {
            let (colptr, rowval) = pattern(n);
            assert_eq!(colptr.len(), 3 * n + 2);
            assert_eq!(rowval.len(), PER_CONTACT * n + 2 + n);
            assert!(rowval.iter().all(|&r| r < layout(n).rows()));
            // Rows sorted within each column, as CSC requires.
            for c in 0..3 * n + 1 {
                assert!(rowval[colptr[c]..colptr[c + 1]].windows(2).all(|w| w[0] < w[1]));
            }
        }
    }

    /// The torque entries of every contact's columns sit where `Layout::write_stance`
    /// writes them (the primary program's offsets), on that contact's torque rows, and
    /// `load` writes the torque rows with b = τ_max / S (b = 1 without a leg).
    #[test]
    fn torque_rows_are_placed_and_scaled() {
        let n = 3;
        let (colptr, rowval) = pattern(n);
        for i in 0..n {
            let rows_of = |j: usize| &rowval[colptr[3 * i + j]..colptr[3 * i + j + 1]];
            for j in 0..3 {
                let col = rows_of(j);
                let t = &col[col.len() - cone::TORQUE_ROWS..];
                let t0 = layout(n).torque_row(i);
                let want: Vec<usize> = (t0..t0 + cone::TORQUE_ROWS).collect();
                assert_eq!(t, &want[..]);
                // The entries before them: the offsets Layout::write_stance assumes.
                let offset = colptr[3 * i + j] - PER_CONTACT * i + col.len() - cone::TORQUE_ROWS;
                assert_eq!(offset, [7, TANGENT_COLUMN + 7, 2 * TANGENT_COLUMN + 9][j]);
            }
        }
        let mut set: ContactSet<4> = ContactSet::new();
        for x in [0.2, -0.1, 0.0] {
            set.push(Contact::at("f", Vector3::new(x, 0.1 - x, -0.1)).unwrap())
                .unwrap();
        }
        let j = nalgebra::Matrix3::new(0.0, -0.12, 0.05, 0.18, 0.0, 0.0, 0.0, 0.15, 0.1);
        set.set_leg(1, Some(helicoid::Leg::new(j, Vector3::new(4.0, 5.0, 3.0))))
            .unwrap();
        let w = Wrench::new(Vector3::new(0.0, 0.0, 90.0), Vector3::zeros());
        let mut f_eq = [Vector3::zeros(); 4];
        helicoid::EquilibratingOperator::new(&set).field(&w, &mut f_eq).unwrap();
        let settings = crate::clarabel_settings(&crate::SolverConfig::default());
        let mut prog = MarginProgram::build(n, settings).unwrap();
        prog.load(&set, &w, &f_eq, 1.0);
        let s = prog.scale();
        assert!(s > 1.0);
        let t = layout(n).torque_row(1);
        for k in 0..3 {
            let tau = [4.0, 5.0, 3.0][k];
            assert!((prog.b[t + 2 * k] - tau / s).abs() < 1e-15);
            assert!((prog.b[t + 2 * k + 1] - tau / s).abs() < 1e-15);
        }
        let t0 = layout(n).torque_row(0);
        assert!(prog.b[t0..t0 + 6].iter().all(|&b| b == 1.0));
        prog.solve().unwrap();
        let mut out = [Vector3::zeros(); 4];
        prog.read(&set, &mut out);
        let leg = set.get(1).unwrap().leg.unwrap();
        assert!(leg.torque_utilization(&out[1]) <= 1.0 + 1e-6);
    }

    #[test]
    fn reference_loads_follow_the_rules() {
        let mut set: ContactSet<4> = ContactSet::new();
        for (k, x) in [0.0, 1.0, 2.0, 3.0].iter().enumerate() {
            let mut c = Contact::at("f", Vector3::new(*x, 0.0, 0.0)).unwrap();
            c.normal_min = if k == 3 { 0.0 } else { 1.0 };
            c.normal_max = if k == 3 { 0.5 } else { 100.0 };
            set.push(c).unwrap();
        }
        let f = [
            Vector3::new(0.0, 0.0, 40.0),
            Vector3::new(5.0, 0.0, 0.3),
            Vector3::new(0.0, 0.0, -10.0),
            Vector3::new(0.0, 0.0, 40.0),
        ];
        let loads = reference_loads(&set, &f);
        // Mean positive load (40 + 0.3 + 0 + 40) / 4 = 20.075; floor 2.0075.
        assert_eq!(loads[0], 40.0);
        assert!((loads[1] - 2.0075).abs() < 1e-12);
        assert!((loads[2] - 2.0075).abs() < 1e-12);
        assert_eq!(loads[3], 0.5, "capped at normal_max");
        // A leg whose third joint holds 5 N·m on a 0.2 m lever: at most 25 N along n.
        let mut legged = set;
        let leg = helicoid::Leg::new(nalgebra::Matrix3::identity() * 0.2, Vector3::repeat(5.0));
        legged.set_leg(0, Some(leg)).unwrap();
        assert!((reference_loads(&legged, &f)[0] - 25.0).abs() < 1e-12);
        assert_eq!(reference_loads(&legged, &f)[1..], loads[1..]);
        set.set_stance(2, false).unwrap();
        assert_eq!(reference_loads(&set, &f)[2], 0.0);
        // The margin of these forces: contact 1 leaves its cone (5 > 0.6 · 0.9 · 0.3).
        let m = friction_margin(&set, &loads, &f);
        let mus = set.get(1).unwrap().usable_mu();
        assert!((m - (mus * 0.3 - 5.0) / (mus * loads[1])).abs() < 1e-12);
    }
}
