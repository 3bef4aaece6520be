//! The fast exact path: the allocation's dual, six variables for any number of feet,
//! solved by a semismooth Newton method and certified from its own multipliers.
//!
//! For multipliers λ of G F = w the Lagrangian of min ½‖F − F_eq‖² over the cones
//! is minimised by F(λ) = Π_C(F_eq + Gᵀλ), contact by contact in closed form
//! ([`project`]). F_eq + Gᵀλ is itself a helicoidal field (F_eq lies in the row
//! space of G), so the optimum is a helicoidal field projected onto the truncated
//! cones; the field is the one whose projection meets the wrench, G F(λ) = w. The
//! dual g(λ) is concave with gradient w − G F(λ), and Newton's step solves
//! (G J_Π Gᵀ) Δλ = w − G F(λ) with the 3×3 Jacobians J_Π of the projections.
//!
//! An answer is returned only with a certificate: equilibrium to
//! [`EQUILIBRIUM_TOL`], every cone and limit, and the KKT conditions (stationarity,
//! dual feasibility, complementarity) and the duality gap recomputed from the
//! multipliers λ, u, ν to [`KKT_TOL`]. Anything else goes to Clarabel.
//!
//! **Joint-torque limits.** The path solves the program *without* the legs'
//! joint-torque limits |(Jᵢᵀ Fᵢ)_k| ≤ τ_max,k: a relaxation, whose projections stay in
//! closed form. Its optimum is the optimum of the program with the limits whenever it
//! also meets them (it is feasible there, and no feasible point of the smaller set
//! can do better than the optimum over the larger one), so the certificate also
//! checks every torque limit ([`Kkt::torque`], to [`KKT_TOL`] relative to the limit);
//! an answer that exceeds one is not certified and Clarabel, which keeps the limits as
//! constraints, answers instead.
//!
//! ```
//! use helicoid::Contact;
//! use helicoid_qp::exact::{project, Face};
//! use nalgebra::Vector3;
//!
//! let mut c = Contact::at("lf", Vector3::zeros())?;
//! c.mu = 0.5;
//! c.normal_max = 100.0;
//! // 30 N sideways on a 20 N normal load: projected onto the cone's surface.
//! let p = project(&c, &Vector3::new(30.0, 0.0, 20.0));
//! assert_eq!(p.face, Face::Cone);
//! assert!((p.force - Vector3::new(14.0, 0.0, 28.0)).norm() < 1e-12);
//! // v − Π(v) is the cone multiplier times the surface's outward normal e − μ n.
//! assert!((Vector3::new(30.0, 0.0, 20.0) - p.force - (Vector3::x() - Vector3::z() * 0.5) * p.cone).norm() < 1e-12);
//! # Ok::<(), helicoid::InputError>(())
//! ```

use helicoid::{Contact, ContactSet, Forces, Wrench};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Largest equilibrium residual |w − G F| of a certified answer, per component,
/// relative to the largest component of w (at least 1 N or N·m).
pub const EQUILIBRIUM_TOL: f64 = 1e-9;

/// Largest KKT error of a certified answer: stationarity per component, relative
/// to the largest force or multiplier involved (at least 1 N); negative multipliers
/// and complementarity products relative to the same scale squared; cone and limit
/// violation relative to the contact's force (at least 1 N).
pub const KKT_TOL: f64 = 1e-9;

/// Backtracking halvings per Newton step before the path gives up.
const MAX_HALVINGS: u32 = 12;

/// The piece of a truncated cone C = {‖F_t‖ ≤ μ s F_n, f_min ≤ F_n ≤ f_max} a
/// projection lands on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    /// Inside C (or on its boundary): the point is its own projection.
    Interior,
    /// The friction cone's surface between the two limits.
    Cone,
    /// The plane F_n = f_max.
    MaxLimit,
    /// The plane F_n = f_min.
    MinLimit,
    /// The circle where the cone meets F_n = f_max.
    MaxRim,
    /// The circle where the cone meets F_n = f_min (the apex when f_min = 0).
    MinRim,
}

/// The projection of one point onto one contact's truncated cone, with the
/// multipliers of the constraints it lands on: v − Π(v) = u (e − μ s n) + (ν_max −
/// ν_min) n, u and ν ≥ 0, each zero unless its constraint is active.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Π(v), N.
    pub force: Vector3<f64>,
    /// Where it landed.
    pub face: Face,
    /// Cone multiplier u ≥ 0 (the second-order-cone dual (u, −u e)).
    pub cone: f64,
    /// Unit tangential direction e of v (zero when v has no tangential part).
    pub tangent: Vector3<f64>,
    /// Multiplier of F_n ≥ f_min, ≥ 0.
    pub min_limit: f64,
    /// Multiplier of F_n ≤ f_max, ≥ 0.
    pub max_limit: f64,
    /// ‖v_t‖, N.
    radius: f64,
}

/// Projects `v` onto the friction cone and normal-force limits of `c`: the nearest
/// point of C in the Euclidean norm, in closed form (a 2-D problem in (F_n, ‖F_t‖)).
/// Real-time safe.
pub fn project(c: &Contact, v: &Vector3<f64>) -> Projection {
    let n = c.normal;
    let (mu, lo, hi) = (c.usable_mu(), c.normal_min, c.normal_max);
    let a = n.dot(v);
    let vt = v - n * a;
    let b = vt.norm();
    let e = if b > 0.0 { vt / b } else { Vector3::zeros() };
    let mut p = Projection {
        force: *v,
        face: Face::Interior,
        cone: 0.0,
        tangent: e,
        min_limit: 0.0,
        max_limit: 0.0,
        radius: b,
    };
    if a >= lo && a <= hi && b <= mu * a {
        return p;
    }
    let on = |fn_: f64, ft: f64| n * fn_ + e * ft;
    let t = (a + mu * b) / (1.0 + mu * mu);
    if a > hi && b <= mu * hi {
        p.face = Face::MaxLimit;
        p.force = n * hi + vt;
        p.max_limit = a - hi;
    } else if a < lo && b <= mu * lo {
        p.face = Face::MinLimit;
        p.force = n * lo + vt;
        p.min_limit = lo - a;
    } else if b > mu * a && t >= lo && t <= hi {
        p.face = Face::Cone;
        p.force = on(t, mu * t);
        p.cone = (b - mu * a) / (1.0 + mu * mu);
    } else if t > hi {
        p.face = Face::MaxRim;
        p.force = on(hi, mu * hi);
        p.cone = b - mu * hi;
        p.max_limit = a - hi + mu * p.cone;
    } else {
        p.face = Face::MinRim;
        p.force = on(lo, mu * lo);
        p.cone = b - mu * lo;
        p.min_limit = lo - a - mu * p.cone;
    }
    p
}

/// The Jacobian ∂Π/∂v at the projection `p` of contact `c` (an element of the
/// generalised Jacobian where Π is not differentiable): symmetric, eigenvalues in
/// [0, 1].
fn jacobian(c: &Contact, p: &Projection) -> Matrix3<f64> {
    let n = c.normal;
    let e = p.tangent;
    // Projector onto the tangential direction normal to e (the rotation of e).
    let across = |scale: f64| (Matrix3::identity() - n * n.transpose() - e * e.transpose()) * scale;
    match p.face {
        Face::Interior => Matrix3::identity(),
        Face::MaxLimit | Face::MinLimit => Matrix3::identity() - n * n.transpose(),
        Face::Cone => {
            let mu = c.usable_mu();
            let g = n + e * mu;
            g * g.transpose() / (1.0 + mu * mu) + across(p.force.dot(&e) / p.radius)
        }
        Face::MaxRim | Face::MinRim => {
            if p.radius > 0.0 {
                across(p.force.dot(&e) / p.radius)
            } else {
                Matrix3::zeros()
            }
        }
    }
}

/// The KKT errors of one answer, each relative as [`KKT_TOL`] says (equilibrium as
/// [`EQUILIBRIUM_TOL`] says).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Kkt {
    /// |w − G F| per component, relative.
    pub equilibrium: f64,
    /// Largest cone or limit violation, relative.
    pub primal: f64,
    /// Largest stationarity error, relative.
    pub stationarity: f64,
    /// Most negative multiplier (as a positive number), relative.
    pub dual: f64,
    /// Largest complementarity product, relative.
    pub complementarity: f64,
    /// Duality gap ½‖F − F_eq‖² − g(λ) = λᵀ(G F − w), relative to the objective (at
    /// least 1 N²): with large multipliers (a demand near what the cones allow) a
    /// tiny equilibrium residual can still be worth objective.
    pub gap: f64,
    /// Largest joint-torque violation max_k |(Jᵀ F)_k| − τ_max,k over the stance
    /// contacts with a leg, relative to that limit (at least 1 N·m); 0 when every
    /// joint holds or no contact has a leg. Above [`KKT_TOL`]: the
    /// relaxation's optimum is not the program's (see the module docs).
    pub torque: f64,
}

impl Kkt {
    /// `true` when every error is within its tolerance (and none is NaN).
    pub fn certified(&self) -> bool {
        self.equilibrium <= EQUILIBRIUM_TOL
            && self.primal <= KKT_TOL
            && self.stationarity <= KKT_TOL
            && self.dual <= KKT_TOL
            && self.complementarity <= KKT_TOL
            && self.gap <= KKT_TOL
            && self.torque <= KKT_TOL
    }
}

/// What one run of the exact path gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Outcome {
    /// Newton steps taken.
    pub steps: u32,
    /// The certificate's figures.
    pub kkt: Kkt,
}

/// The semismooth Newton workspace for up to `N` contacts: fixed size, no heap.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DualNewton<const N: usize> {
    /// Multipliers of the last certified answer, (λ_F at the frame origin, λ_T): the
    /// force field λ_F + λ_T × r they add. Zero when there is none.
    warm: (Vector3<f64>, Vector3<f64>),
    /// Offsets of the stance contacts from their centroid.
    d: [Vector3<f64>; N],
    proj: [Projection; N],
}

/// A point of the dual: λ in centroidal form, its residual G F(λ) − w and value g(λ).
#[derive(Clone, Copy)]
struct Point {
    lf: Vector3<f64>,
    lt: Vector3<f64>,
    r: Vector6<f64>,
    g: f64,
}

impl<const N: usize> DualNewton<N> {
    pub(crate) fn new() -> Self {
        let zero = Projection {
            force: Vector3::zeros(),
            face: Face::Interior,
            cone: 0.0,
            tangent: Vector3::zeros(),
            min_limit: 0.0,
            max_limit: 0.0,
            radius: 0.0,
        };
        DualNewton {
            warm: (Vector3::zeros(), Vector3::zeros()),
            d: [Vector3::zeros(); N],
            proj: [zero; N],
        }
    }

    /// Forgets the warm start (after an answer the path did not give).
    pub(crate) fn reset(&mut self) {
        self.warm = (Vector3::zeros(), Vector3::zeros());
    }

    /// Sets the warm start from multipliers of G F = w in the frame origin's form
    /// (for instance Clarabel's, negated).
    pub(crate) fn set_warm(&mut self, lf: Vector3<f64>, lt: Vector3<f64>) {
        if lf.iter().chain(lt.iter()).all(|x| x.is_finite()) {
            self.warm = (lf, lt);
        } else {
            self.reset();
        }
    }

    /// Projects the field F_eq + λ_F + λ_T × d onto every stance cone; residual
    /// and dual value. Fills `self.proj`.
    fn eval(
        &mut self,
        contacts: &ContactSet<N>,
        f_eq: &Forces<N>,
        q: &Vector3<f64>,
        t: &Vector3<f64>,
        lf: Vector3<f64>,
        lt: Vector3<f64>,
    ) -> Point {
        let mut r = Vector6::zeros();
        let mut g = lf.dot(q) + lt.dot(t);
        for (i, c) in contacts.iter().enumerate() {
            if !c.in_contact {
                continue;
            }
            let field = lf + lt.cross(&self.d[i]);
            let p = project(c, &(f_eq[i] + field));
            let f = p.force;
            let m = self.d[i].cross(&f);
            r[0] += f.x;
            r[1] += f.y;
            r[2] += f.z;
            r[3] += m.x;
            r[4] += m.y;
            r[5] += m.z;
            g += 0.5 * (f - f_eq[i]).norm_squared() - field.dot(&f);
            self.proj[i] = p;
        }
        for k in 0..3 {
            r[k] -= q[k];
            r[k + 3] -= t[k];
        }
        Point { lf, lt, r, g }
    }

    /// G J_Π Gᵀ in centroidal coordinates at the projections in `self.proj`.
    fn hessian(&self, contacts: &ContactSet<N>) -> Matrix6<f64> {
        let mut h = Matrix6::zeros();
        for (i, c) in contacts.iter().enumerate() {
            if !c.in_contact {
                continue;
            }
            let j = jacobian(c, &self.proj[i]);
            let dm = self.d[i].cross_matrix();
            let jdt = j * dm.transpose();
            let mut block = h.fixed_view_mut::<3, 3>(0, 0);
            block += j;
            let mut block = h.fixed_view_mut::<3, 3>(0, 3);
            block += jdt;
            let mut block = h.fixed_view_mut::<3, 3>(3, 3);
            block += dm * jdt;
        }
        // Lower-left block by symmetry.
        for r in 3..6 {
            for k in 0..3 {
                h[(r, k)] = h[(k, r)];
            }
        }
        h
    }

    /// Solves the allocation's program for the stance `contacts` (full rank, centroid
    /// `centroid`), equilibrating forces `f_eq` and wrench `w` in at most `max_steps`
    /// Newton steps, writes the forces into `out` (zero for swing contacts) and says
    /// whether they are certified optimal. Real-time safe: no allocation; at most
    /// `max_steps` Jacobians and `14 · max_steps + 3` projections of every contact.
    pub(crate) fn solve(
        &mut self,
        contacts: &ContactSet<N>,
        centroid: &Vector3<f64>,
        f_eq: &Forces<N>,
        w: &Wrench,
        max_steps: u32,
        out: &mut Forces<N>,
    ) -> Outcome {
        for (i, c) in contacts.iter().enumerate() {
            self.d[i] = c.position - centroid;
        }
        // The wrench about the centroid, where G Gᵀ is block-diagonal.
        let q = w.force;
        let t = w.torque - centroid.cross(&q);
        let scale = w.max_abs().max(1.0);
        let target = 0.1 * EQUILIBRIUM_TOL * scale;
        // Converged: equilibrium and duality gap λᵀr (the objective is g + λᵀr) both
        // a tenth of what the certificate demands.
        let converged = |x: &Point| {
            let gap = x.lf.dot(&x.r.fixed_rows::<3>(0)) + x.lt.dot(&x.r.fixed_rows::<3>(3));
            x.r.amax() <= target && gap.abs() <= 0.1 * KKT_TOL * (x.g + gap).max(1.0)
        };

        // Start from the better of λ = 0 (the field itself) and the warm start.
        let (wf, wt) = self.warm;
        let mut x = self.eval(contacts, f_eq, &q, &t, Vector3::zeros(), Vector3::zeros());
        // `self.proj` holds the projections of the last evaluated point; `current`
        // says whether that point is `x`.
        let mut current = true;
        if wf != Vector3::zeros() || wt != Vector3::zeros() {
            let warm = self.eval(contacts, f_eq, &q, &t, wf + wt.cross(centroid), wt);
            if warm.g > x.g {
                x = warm;
            } else {
                current = false;
            }
        }
        let mut steps = 0;
        while !converged(&x) && steps < max_steps {
            steps += 1;
            if !current {
                x = self.eval(contacts, f_eq, &q, &t, x.lf, x.lt);
            }
            let mut h = self.hessian(contacts);
            let damping = 1e-12 * (1.0 + h.trace());
            for k in 0..6 {
                h[(k, k)] += damping;
            }
            let Some(chol) = h.cholesky() else { break };
            let dir = -chol.solve(&x.r);
            // ∇g = −r: the slope of g along dir, > 0.
            let slope = -x.r.dot(&dir);
            if slope.is_nan() || slope <= 0.0 {
                break;
            }
            let mut step = 1.0;
            let mut accepted = None;
            for _ in 0..=MAX_HALVINGS {
                let lf = x.lf + dir.fixed_rows::<3>(0) * step;
                let lt = x.lt + dir.fixed_rows::<3>(3) * step;
                let y = self.eval(contacts, f_eq, &q, &t, lf, lt);
                current = false;
                // Armijo on the concave dual, or a smaller residual (near the
                // optimum g changes below its rounding error).
                if y.g >= x.g + 1e-4 * step * slope || y.r.norm() < x.r.norm() {
                    accepted = Some(y);
                    break;
                }
                step *= 0.5;
            }
            match accepted {
                Some(y) => {
                    x = y;
                    current = true;
                }
                None => break,
            }
        }
        if !current {
            x = self.eval(contacts, f_eq, &q, &t, x.lf, x.lt);
        }
        for (i, f) in out.iter_mut().enumerate() {
            *f = match contacts.get(i) {
                Some(c) if c.in_contact => self.proj[i].force,
                _ => Vector3::zeros(),
            };
        }
        let lf_origin = x.lf - x.lt.cross(centroid);
        let kkt = self.certificate(contacts, f_eq, w, &lf_origin, &x.lt, out);
        if kkt.certified() {
            self.warm = (lf_origin, x.lt);
        } else {
            self.reset();
        }
        Outcome { steps, kkt }
    }

    /// The KKT errors of `forces` with the multipliers λ = (`lf`, `lt`) (frame-origin
    /// form) and those of `self.proj`, recomputed in the frame origin's coordinates.
    fn certificate(
        &self,
        contacts: &ContactSet<N>,
        f_eq: &Forces<N>,
        w: &Wrench,
        lf: &Vector3<f64>,
        lt: &Vector3<f64>,
        forces: &Forces<N>,
    ) -> Kkt {
        let r = *w - contacts.resultant(forces);
        let mut objective = 0.0;
        let mut k = Kkt {
            equilibrium: r.max_abs() / w.max_abs().max(1.0),
            ..Kkt::default()
        };
        for (i, c) in contacts.iter().enumerate() {
            if !c.in_contact {
                continue;
            }
            let p = &self.proj[i];
            let f = forces[i];
            objective += 0.5 * (f - f_eq[i]).norm_squared();
            let n = c.normal;
            let mu = c.usable_mu();
            // Gᵀλ at contact i.
            let field = lf + lt.cross(&c.position);
            let scale = f_eq[i]
                .amax()
                .max(field.amax())
                .max(f.amax())
                .max(p.cone.abs() * (1.0 + mu))
                .max(p.min_limit.abs())
                .max(p.max_limit.abs())
                .max(1.0);
            let fn_ = n.dot(&f);
            let ft_vec = f - n * fn_;
            let ft = ft_vec.norm();
            // The cone's outward normal at F is e − μ n with e F's own tangential
            // direction (at the apex or on the axis any unit e serves).
            let e = if ft > 0.0 { ft_vec / ft } else { p.tangent };
            // F − F_eq − Gᵀλ + u (e − μ n) + (ν_max − ν_min) n = 0.
            let stat = f - f_eq[i] - field + (e - n * mu) * p.cone + n * (p.max_limit - p.min_limit);
            let primal = (ft - mu * fn_).max(c.normal_min - fn_).max(fn_ - c.normal_max) / f.amax().max(1.0);
            let dual = (-p.cone).max(-p.min_limit).max(-p.max_limit) / scale;
            let comp = (p.cone * (mu * fn_ - ft))
                .abs()
                .max((p.min_limit * (fn_ - c.normal_min)).abs())
                .max((p.max_limit * (c.normal_max - fn_)).abs())
                / (scale * scale);
            // Any NaN makes the certificate fail (max would drop it).
            let nan = !(stat.amax().is_finite() && primal.is_finite() && comp.is_finite());
            k.stationarity = k
                .stationarity
                .max(if nan { f64::INFINITY } else { stat.amax() / scale });
            k.primal = k.primal.max(primal);
            k.dual = k.dual.max(dual);
            k.complementarity = k.complementarity.max(comp);
            if let Some(leg) = &c.leg {
                let over =
                    (leg.jacobian.tr_mul(&f).abs() - leg.torque_max).component_div(&leg.torque_max.map(|t| t.max(1.0)));
                // NaN fails the certificate.
                k.torque = k.torque.max(if over.iter().all(|x| x.is_finite()) {
                    over.max()
                } else {
                    f64::INFINITY
                });
            }
        }
        k.gap = (lf.dot(&r.force) + lt.dot(&r.torque)).abs() / objective.max(1.0);
        if !k.equilibrium.is_finite() || !k.gap.is_finite() {
            k.equilibrium = f64::INFINITY;
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contact(mu: f64, lo: f64, hi: f64) -> Contact {
        let mut c = Contact::at("x", Vector3::zeros()).unwrap();
        c.normal = Vector3::new(0.2, -0.3, 1.0).normalize();
        c.mu = mu;
        c.normal_min = lo;
        c.normal_max = hi;
        c
    }

    /// Brute force: the nearest of many points of C (its boundary sampled densely in
    /// (F_n, ‖F_t‖) along v's own tangential direction, which holds the projection).
    fn nearest_sampled(c: &Contact, v: &Vector3<f64>) -> f64 {
        let (lo, hi, mu) = (c.normal_min, c.normal_max, c.usable_mu());
        let a = c.normal.dot(v);
        let b = (v - c.normal * a).norm();
        let mut best = f64::INFINITY;
        let k = 4000;
        for i in 0..=k {
            let fn_ = lo + (hi - lo) * i as f64 / k as f64;
            for j in 0..=200 {
                let ft = mu * fn_ * j as f64 / 200.0;
                best = best.min(((a - fn_).powi(2) + (b - ft).powi(2)).sqrt());
            }
            // The cone edge itself at full resolution.
            best = best.min(((a - fn_).powi(2) + (b - mu * fn_).powi(2)).sqrt());
        }
        best
    }

    #[test]
    fn projection_is_the_nearest_point_with_valid_multipliers() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(0x2545_F491_4F6C_DD1D);
        let mut next = || rng.random::<f64>();
        let mut faces = std::collections::HashSet::new();
        for case in 0..400 {
            let (lo, hi) = if case % 3 == 0 { (0.0, 50.0) } else { (5.0, 40.0) };
            let c = contact(0.05 + 1.2 * next(), lo, hi);
            // Uniform in (F_n, ‖F_t‖) around C, so that every face is reached.
            let (t1, t2) = crate::cone::tangents(&c.normal);
            let phi = std::f64::consts::TAU * next();
            let v = c.normal * (-40.0 + 120.0 * next()) + (t1 * phi.cos() + t2 * phi.sin()) * (70.0 * next());
            let p = project(&c, &v);
            faces.insert(p.face as u8);
            let d = (v - p.force).norm();
            assert!(d <= nearest_sampled(&c, &v) + 1e-9, "case {case}: {p:?}");
            assert!(
                crate::cone::violation(&c, &p.force) <= 1e-12 * (1.0 + p.force.norm()),
                "{p:?}"
            );
            // v − Π(v) = u (e − μ n) + (ν_max − ν_min) n with nonnegative multipliers.
            let mu = c.usable_mu();
            let z = (p.tangent - c.normal * mu) * p.cone + c.normal * (p.max_limit - p.min_limit);
            assert!((v - p.force - z).norm() < 1e-9 * (1.0 + v.norm()), "{p:?}");
            assert!(p.cone >= 0.0 && p.min_limit >= 0.0 && p.max_limit >= 0.0, "{p:?}");
        }
        assert_eq!(faces.len(), 6, "every face was exercised");
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let c = contact(0.6, 5.0, 40.0);
        for v in [
            Vector3::new(3.0, 1.0, 20.0),   // interior
            Vector3::new(30.0, 4.0, 20.0),  // cone
            Vector3::new(2.0, 1.0, 60.0),   // max limit
            Vector3::new(1.0, 0.5, 1.0),    // min limit
            Vector3::new(60.0, 20.0, 60.0), // max rim
            Vector3::new(9.0, -6.0, -8.0),  // min rim
        ] {
            let p = project(&c, &v);
            let j = jacobian(&c, &p);
            for k in 0..3 {
                let mut dv = Vector3::zeros();
                dv[k] = 1e-6;
                let fd = (project(&c, &(v + dv)).force - project(&c, &(v - dv)).force) / 2e-6;
                assert!(
                    (j.column(k) - fd).amax() < 1e-6,
                    "{:?} column {k}: {} vs {fd}",
                    p.face,
                    j.column(k)
                );
            }
        }
    }
}
