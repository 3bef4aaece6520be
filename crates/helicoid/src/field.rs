//! The equilibrating force field: the minimum-norm (Moore–Penrose) solution of
//! G q = w in closed form, its central screw axis, and the decomposition of any force
//! vector into equilibrating and interaction parts.
//!
//! Kumar and Waldron (1988) show that the minimum-norm forces form a helicoidal
//! vector field with no interaction components. With the centroid r̄ of the stance
//! contacts, d_i = r_i − r̄ and the centroidal point-inertia tensor
//! I = (1/n) Σ (|d_i|² E − d_i d_iᵀ):
//!
//! F_i = Q/n + ω × d_i,   ω = (n I)⁻¹ (T − r̄ × Q).
//!
//! In centroidal coordinates G Gᵀ = diag(n E, n I), so the projection onto the row
//! space of G needs only the 3×3 inverse of n I; [`EquilibratingOperator`] keeps it.
//!
//! ```
//! use helicoid::{equilibrating_field, Contact, ContactSet, Forces, Wrench};
//! use nalgebra::Vector3;
//!
//! let set: ContactSet = ContactSet::from_contacts(&[
//!     Contact::at("a", Vector3::new(0.3, 0.0, 0.0))?,
//!     Contact::at("b", Vector3::new(-0.3, 0.2, 0.0))?,
//!     Contact::at("c", Vector3::new(-0.3, -0.2, 0.0))?,
//! ])?;
//! let w = Wrench::new(Vector3::new(0.0, 0.0, 30.0), Vector3::zeros());
//! let mut f: Forces = [Vector3::zeros(); 8];
//! let field = equilibrating_field(&set, &w, &mut f)?;
//! assert!(field.solvability.is_full());
//! // The forces reproduce the wrench ...
//! assert!((set.resultant(&f) - w).max_abs() < 1e-12);
//! // ... and have no interaction components: (F_i − F_j)·(r_i − r_j) = 0.
//! let (r, q) = (set.get(0).unwrap().position - set.get(1).unwrap().position, f[0] - f[1]);
//! assert!(r.dot(&q).abs() < 1e-12);
//! # Ok::<(), helicoid::InputError>(())
//! ```

use crate::contact::{ContactSet, Forces, InputError, Quantity, Site, Wrench};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Relative conditioning threshold of the centroidal inertia tensor I: a principal
/// direction whose eigenvalue is at most `CONDITION_LIMIT · λ_max(I)` is treated as
/// rank-deficient (nearly collinear contacts), and moments about it as unreachable.
/// 1e-10 keeps ω accurate to about 1e-6 relative at the threshold.
pub const CONDITION_LIMIT: f64 = 1.0e-10;

/// Contacts closer together than `LENGTH_TOLERANCE · max(1 m, |r̄|)` (RMS distance
/// from their centroid) are treated as coincident: no moment is reachable.
pub const LENGTH_TOLERANCE: f64 = 1.0e-9;

/// Below this, relative to |Q|/(n · √trace I), the field's rotation |ω| is taken
/// as zero and the field as a pure translation (the pitch is infinite).
pub const TRANSLATION_TOLERANCE: f64 = 1.0e-12;

const AXES: [Vector3<f64>; 3] = [
    Vector3::new(1.0, 0.0, 0.0),
    Vector3::new(0.0, 1.0, 0.0),
    Vector3::new(0.0, 0.0, 1.0),
];

/// The solvability of a set with no stance contact: nothing is reachable.
const NO_STANCE: Solvability = Solvability::Deficient {
    rank: 0,
    unreachable: Unreachable {
        force: true,
        moment_axes: AXES,
        moment_axis_count: 3,
    },
};

/// The solvability of coincident contacts (or one contact): no moment about r̄.
const COINCIDENT: Solvability = Solvability::Deficient {
    rank: 3,
    unreachable: Unreachable {
        force: false,
        moment_axes: AXES,
        moment_axis_count: 3,
    },
};

/// Wrench directions that no force on the stance contacts can produce.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unreachable {
    /// `true` when there is no stance contact: no force at all can be produced.
    pub force: bool,
    /// Unit axes (body frame) of the moments about the centroid r̄ that cannot be
    /// produced; the first `moment_axis_count` entries are valid, the rest zero.
    pub moment_axes: [Vector3<f64>; 3],
    /// Number of valid entries in `moment_axes`: 0 to 3.
    pub moment_axis_count: u8,
}

impl Unreachable {
    /// The valid unreachable moment axes.
    pub fn moment_axes(&self) -> &[Vector3<f64>] {
        &self.moment_axes[..self.moment_axis_count as usize]
    }
}

/// Whether the stance set can produce every wrench.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Solvability {
    /// G has full rank 6: the forces reproduce the wrench exactly.
    Full,
    /// G loses rank (fewer than three stance contacts, collinear or coincident
    /// contacts, or I below [`CONDITION_LIMIT`]): the forces are the least-squares
    /// minimum-norm answer and the residual wrench is reported.
    Deficient {
        /// Rank of G, 0 to 5.
        rank: u8,
        /// The wrench directions out of reach.
        unreachable: Unreachable,
    },
}

impl Solvability {
    /// `true` for [`Solvability::Full`].
    pub fn is_full(&self) -> bool {
        matches!(self, Solvability::Full)
    }

    /// Rank of G (0 to 6).
    pub fn rank(&self) -> u8 {
        match self {
            Solvability::Full => 6,
            Solvability::Deficient { rank, .. } => *rank,
        }
    }
}

/// The central screw axis of the equilibrating field (Kumar and Waldron, eqs. 17–20).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Screw {
    /// Q = 0 and ω = 0: the zero field.
    Zero,
    /// ω = 0, Q ≠ 0: every contact carries Q/n; the pitch is infinite and the axis
    /// has a direction but no location.
    Translation {
        /// Unit direction of Q.
        direction: Vector3<f64>,
    },
    /// The general helicoidal field F(r) = Q/n + ω × (r − r̄) = L (h u + u × (r − ρ)).
    Helix {
        /// Unit axis direction u = ω/L.
        u: Vector3<f64>,
        /// Field magnitude L = |ω|, N/m.
        l: f64,
        /// Pitch h = u·Q/(n L), m.
        h: f64,
        /// The point of the axis ρ = r̄ + u × Q/(n L), m. (The paper's eq. 20 picks
        /// the point nearest the origin instead; both lie on the same line.)
        rho: Vector3<f64>,
    },
}

impl Screw {
    /// The point of the axis nearest the frame origin (the paper's choice), if the
    /// axis has a location.
    pub fn point_nearest_origin(&self) -> Option<Vector3<f64>> {
        match self {
            Screw::Helix { u, rho, .. } => Some(rho - u * u.dot(rho)),
            _ => None,
        }
    }
}

/// The equilibrating field of one wrench on one stance set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EquilibratingField {
    /// Number of stance contacts n.
    pub stance_count: usize,
    /// Centroid r̄ of the stance contacts, m (zero when there are none).
    pub centroid: Vector3<f64>,
    /// The field's rotation ω, N/m.
    pub omega: Vector3<f64>,
    /// The central screw axis.
    pub screw: Screw,
    /// Full rank, or which directions are out of reach.
    pub solvability: Solvability,
    /// Residual wrench w − G F that the forces fail to produce. Exactly zero (not
    /// computed) when `solvability` is full.
    pub residual: Wrench,
}

/// The closed-form projection operator of one stance set: centroid, centroidal
/// offsets and (n I)⁺. Build it once per tick (`new` is O(n) and allocation-free),
/// then apply it to the wrench and to any force vector.
#[derive(Clone, Copy, Debug)]
pub struct EquilibratingOperator<const N: usize> {
    /// Stance flags copied from the set.
    stance: [bool; N],
    /// Offsets d_i = r_i − r̄ of stance contacts (zero for swing contacts and the
    /// unused capacity).
    d: [Vector3<f64>; N],
    len: usize,
    n: usize,
    centroid: Vector3<f64>,
    /// (n I)⁺: the inverse when I is well conditioned, else the truncated
    /// pseudo-inverse.
    inv_n_i: Matrix3<f64>,
    /// √trace(I), the RMS distance of the contacts from the centroid, m.
    spread: f64,
    solvability: Solvability,
}

impl<const N: usize> EquilibratingOperator<N> {
    /// Prepares the operator for the stance contacts of `set`. Real-time safe: no
    /// allocation, O(n); the symmetric eigen-decomposition of I runs only for
    /// ill-conditioned sets.
    // Always inlined, like `forces`: for a small capacity the loops over it unroll and
    // the operator stays in registers between `new` and `forces`, with no copy of the
    // offsets into the returned value (that copy alone measured ~15 % of new + forces
    // for n = 6).
    #[inline(always)]
    pub fn new(set: &ContactSet<N>) -> Self {
        let contacts = set.as_slice();
        let len = contacts.len();
        let mut sum = Vector3::zeros();
        let mut n = 0usize;
        for c in contacts {
            if c.in_contact {
                sum += c.position;
                n += 1;
            }
        }
        let nf = n as f64;
        // Without stance contacts the centroid and the spread are zero, not 0/0.
        let centroid = if n == 0 { Vector3::zeros() } else { sum / nf };
        // n I = Σ (|d|² E − d dᵀ), accumulated as the symmetric matrix S = Σ d dᵀ. The
        // loop is bounded by the capacity so that it unrolls for small N; it stops at
        // the set's length, and swing contacts and the unused capacity keep d = 0.
        let mut stance = [false; N];
        let mut d = [Vector3::zeros(); N];
        let (mut sxx, mut sxy, mut sxz, mut syy, mut syz, mut szz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..N {
            if i >= len {
                break;
            }
            if contacts[i].in_contact {
                let v = contacts[i].position - centroid;
                stance[i] = true;
                d[i] = v;
                sxx += v.x * v.x;
                sxy += v.x * v.y;
                sxz += v.x * v.z;
                syy += v.y * v.y;
                syz += v.y * v.z;
                szz += v.z * v.z;
            }
        }
        let spread = ((sxx + syy + szz) / nf.max(1.0)).sqrt();
        let (inv_n_i, solvability) = moment_block_inverse(n, &centroid, spread, [sxx, sxy, sxz, syy, syz, szz]);
        EquilibratingOperator {
            stance,
            d,
            len,
            n,
            centroid,
            inv_n_i: symmetric(inv_n_i),
            spread,
            solvability,
        }
    }

    /// Number of stance contacts n.
    pub fn stance_count(&self) -> usize {
        self.n
    }

    /// Centroid r̄ of the stance contacts.
    pub fn centroid(&self) -> Vector3<f64> {
        self.centroid
    }

    /// Rank and unreachable directions of this stance set.
    pub fn solvability(&self) -> Solvability {
        self.solvability
    }

    /// (n I)⁺, the centroidal moment block of (G Gᵀ)⁺.
    pub fn inverse_moment_block(&self) -> Matrix3<f64> {
        self.inv_n_i
    }

    /// ω = (n I)⁺ (T − r̄ × Q) for the wrench `w`.
    #[inline]
    pub fn omega(&self, w: &Wrench) -> Vector3<f64> {
        self.inv_n_i * (w.torque - self.centroid.cross(&w.force))
    }

    /// Writes the minimum-norm forces F_i = Q/n + ω × d_i for `w` into `out` (zeros for
    /// swing contacts) without validating `w`. Real-time safe.
    // Always inlined: see `new`. The loop is bounded by the capacity (it unrolls for
    // small N) and writes every slot of `out`, zero past the set's length.
    #[inline(always)]
    #[allow(
        clippy::needless_range_loop,
        reason = "one index into three arrays (stance, d, out), unrolled for small N: the closed form's hot loop"
    )]
    pub fn forces_unchecked(&self, w: &Wrench, out: &mut Forces<N>) -> Vector3<f64> {
        let omega = self.omega(w);
        // Not finite without stance contacts, but then unused: every slot is zero.
        let q = w.force / self.n as f64;
        for i in 0..N {
            out[i] = if self.stance[i] {
                q + omega.cross(&self.d[i])
            } else {
                Vector3::zeros()
            };
        }
        omega
    }

    /// The minimum-norm forces for `w` into `out` and the field's rotation ω, without
    /// the screw axis and residual: the leanest validated call. Real-time safe.
    // Always inlined: see `new`.
    #[inline(always)]
    pub fn forces(&self, w: &Wrench, out: &mut Forces<N>) -> Result<Vector3<f64>, InputError> {
        w.validate()?;
        Ok(self.forces_unchecked(w, out))
    }

    /// The equilibrating field of `w`: forces into `out`, screw axis, solvability
    /// and residual. Validates `w` first. Real-time safe: no allocation.
    #[inline]
    pub fn field(&self, w: &Wrench, out: &mut Forces<N>) -> Result<EquilibratingField, InputError> {
        w.validate()?;
        let omega = self.forces_unchecked(w, out);
        let residual = if self.solvability.is_full() {
            Wrench::zero()
        } else {
            *w - self.resultant(out)
        };
        Ok(EquilibratingField {
            stance_count: self.n,
            centroid: self.centroid,
            omega,
            screw: self.screw(&w.force, &omega),
            solvability: self.solvability,
            residual,
        })
    }

    /// The central screw axis for net force `q` and rotation `omega`.
    #[inline]
    pub fn screw(&self, q: &Vector3<f64>, omega: &Vector3<f64>) -> Screw {
        let l = omega.norm();
        let qn = if self.n == 0 {
            Vector3::zeros()
        } else {
            q / self.n as f64
        };
        let qn_len = qn.norm();
        if self.n == 0 || l * self.spread <= TRANSLATION_TOLERANCE * qn_len || l == 0.0 {
            return if qn_len == 0.0 {
                Screw::Zero
            } else {
                Screw::Translation { direction: qn / qn_len }
            };
        }
        let u = omega / l;
        Screw::Helix {
            u,
            l,
            h: u.dot(&qn) / l,
            rho: self.centroid + u.cross(&qn) / l,
        }
    }

    /// The net wrench of `forces` over the stance contacts. Real-time safe.
    #[allow(clippy::needless_range_loop, reason = "one index into stance, d and forces")]
    pub fn resultant(&self, forces: &Forces<N>) -> Wrench {
        // Σ r_i × F_i = Σ d_i × F_i + r̄ × Σ F_i.
        let mut w = Wrench::zero();
        for i in 0..self.len {
            if self.stance[i] {
                w.force += forces[i];
                w.torque += self.d[i].cross(&forces[i]);
            }
        }
        w.torque += self.centroid.cross(&w.force);
        w
    }

    /// Splits any force vector `f` on the stance contacts into its equilibrating
    /// part (the projection onto the row space of G: the closed form applied to f's
    /// own resultant) and its interaction part (zero net force and moment), with
    /// `f = equilibrating + interaction`. The two parts are orthogonal. Swing entries
    /// of `f` must be zero. Real-time safe.
    pub fn decompose(
        &self,
        f: &Forces<N>,
        equilibrating: &mut Forces<N>,
        interaction: &mut Forces<N>,
    ) -> Result<(), InputError> {
        for (i, v) in f.iter().enumerate() {
            if !v.iter().all(|x| x.is_finite()) {
                return Err(InputError::NonFinite {
                    site: Site::Contact(i),
                    field: Quantity::Forces,
                });
            }
            if !(i < self.len && self.stance[i]) && *v != Vector3::zeros() {
                return Err(InputError::ForceOnSwingContact { site: Site::Contact(i) });
            }
        }
        let w = self.resultant(f);
        self.forces_unchecked(&w, equilibrating);
        for i in 0..N {
            interaction[i] = f[i] - equilibrating[i];
        }
        Ok(())
    }
}

/// The upper triangle [i00, i01, i02, i11, i12, i22] of the symmetric (n I)⁺, and
/// the solvability, from n, r̄, the spread √trace(I) and the upper triangle
/// [sxx, sxy, sxz, syy, syz, szz] of S = Σ d dᵀ. Returned as plain values (not a
/// `Matrix3` written by the cold eigen-decomposition call) so that the inlined
/// well-conditioned path keeps them in registers.
#[inline(always)]
fn moment_block_inverse(n: usize, centroid: &Vector3<f64>, spread: f64, s: [f64; 6]) -> ([f64; 6], Solvability) {
    let [sxx, sxy, sxz, syy, syz, szz] = s;
    // n I: a = syy+szz, d = sxx+szz, f = sxx+syy; off-diagonals −S.
    let (a, b, c, d, e, f) = (syy + szz, -sxy, -sxz, sxx + szz, -syz, sxx + syy);
    let trace = 2.0 * (sxx + syy + szz); // trace(n I)
    let length_floor = LENGTH_TOLERANCE * centroid.norm().max(1.0);
    if spread <= length_floor {
        // No stance contact: nothing is reachable. Coincident contacts (or one
        // contact): moments about r̄ are unreachable.
        return ([0.0; 6], if n == 0 { NO_STANCE } else { COINCIDENT });
    }
    // Cofactors of the symmetric matrix [[a b c] [b d e] [c e f]].
    let (ca, cb, cc) = (d * f - e * e, c * e - b * f, b * e - c * d);
    let (cd, ce, cf) = (a * f - c * c, b * c - a * e, a * d - b * b);
    let det = a * ca + b * cb + c * cc;
    // λ_min/λ_max ≥ 4 det / trace³ for a symmetric positive semi-definite 3×3
    // matrix; when the bound passes, the adjugate inverse is accurate.
    if det > 0.0 && 4.0 * det >= CONDITION_LIMIT * trace * trace * trace {
        return (
            [ca / det, cb / det, cc / det, cd / det, ce / det, cf / det],
            Solvability::Full,
        );
    }
    let (m, count, axes) = deficient_inverse(
        Matrix3::new(a, b, c, b, d, e, c, e, f),
        length_floor * length_floor * n as f64,
    );
    let solvability = if count == 0 {
        Solvability::Full
    } else {
        Solvability::Deficient {
            rank: 6 - count,
            unreachable: Unreachable {
                force: false,
                moment_axes: axes,
                moment_axis_count: count,
            },
        }
    };
    // Σ v vᵀ/λ is exactly symmetric (v_i v_j = v_j v_i): its upper triangle is all of it.
    (
        [m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 1)], m[(1, 2)], m[(2, 2)]],
        solvability,
    )
}

/// The symmetric 3×3 matrix with upper triangle [i00, i01, i02, i11, i12, i22].
#[inline(always)]
fn symmetric(u: [f64; 6]) -> Matrix3<f64> {
    Matrix3::new(u[0], u[1], u[2], u[1], u[3], u[4], u[2], u[4], u[5])
}

/// Truncated pseudo-inverse of n I by its eigen-decomposition, the number of
/// eigenvalues at or below the floor and their eigenvectors.
#[cold]
#[inline(never)]
fn deficient_inverse(n_i: Matrix3<f64>, abs_floor: f64) -> (Matrix3<f64>, u8, [Vector3<f64>; 3]) {
    let eig = SymmetricEigen::new(n_i);
    let lmax = eig.eigenvalues.amax();
    let floor = (CONDITION_LIMIT * lmax).max(abs_floor);
    let mut inv = Matrix3::zeros();
    let mut axes = [Vector3::zeros(); 3];
    let mut count = 0u8;
    for k in 0..3 {
        let v: Vector3<f64> = eig.eigenvectors.column(k).into();
        let lambda = eig.eigenvalues[k];
        if lambda > floor {
            inv += v * v.transpose() / lambda;
        } else {
            axes[count as usize] = v;
            count += 1;
        }
    }
    (inv, count, axes)
}

/// The equilibrating field of `w` on the stance contacts of `set`: the minimum-norm
/// forces into `out` (zeros for swing contacts) and the field's screw axis.
/// Real-time safe: no allocation, 12n + 50 multiplications or so for a well-conditioned
/// set (the paper counts 12n + 87).
pub fn equilibrating_field<const N: usize>(
    set: &ContactSet<N>,
    w: &Wrench,
    out: &mut Forces<N>,
) -> Result<EquilibratingField, InputError> {
    EquilibratingOperator::new(set).field(w, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::Contact;

    fn set<const N: usize>(pts: &[[f64; 3]]) -> ContactSet<N> {
        let v: Vec<Contact> = pts
            .iter()
            .map(|p| Contact::at("p", Vector3::from(*p)).unwrap())
            .collect();
        ContactSet::from_contacts(&v).unwrap()
    }

    #[test]
    fn no_contacts_reports_everything_unreachable() {
        let s: ContactSet<4> = ContactSet::new();
        let w = Wrench::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(4.0, 5.0, 6.0));
        let mut f = [Vector3::repeat(9.0); 4];
        let field = equilibrating_field(&s, &w, &mut f).unwrap();
        assert!(f.iter().all(|v| *v == Vector3::zeros()));
        assert_eq!(field.residual, w);
        match field.solvability {
            Solvability::Deficient { rank: 0, unreachable } => assert!(unreachable.force),
            other => panic!("{other:?}"),
        }
        assert_eq!(field.screw, Screw::Zero);
    }

    #[test]
    fn one_contact_carries_the_force_and_reports_the_moment() {
        let s: ContactSet<4> = set(&[[1.0, 0.0, 0.0]]);
        let w = Wrench::new(Vector3::new(0.0, 0.0, 10.0), Vector3::zeros());
        let mut f = [Vector3::zeros(); 4];
        let field = equilibrating_field(&s, &w, &mut f).unwrap();
        assert_eq!(f[0], Vector3::new(0.0, 0.0, 10.0));
        // r × F = (1,0,0) × (0,0,10) = (0,−10,0); residual T − r × F = (0, 10, 0).
        assert!((field.residual.torque - Vector3::new(0.0, 10.0, 0.0)).norm() < 1e-12);
        assert_eq!(field.solvability.rank(), 3);
    }

    #[test]
    fn two_contacts_cannot_twist_about_their_line() {
        let s: ContactSet<4> = set(&[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]);
        let w = Wrench::new(Vector3::zeros(), Vector3::new(3.0, 2.0, 1.0));
        let mut f = [Vector3::zeros(); 4];
        let field = equilibrating_field(&s, &w, &mut f).unwrap();
        let Solvability::Deficient { rank: 5, unreachable } = field.solvability else {
            panic!()
        };
        assert_eq!(unreachable.moment_axis_count, 1);
        assert!((unreachable.moment_axes[0].x.abs() - 1.0).abs() < 1e-12);
        assert!((field.residual.torque - Vector3::new(3.0, 0.0, 0.0)).norm() < 1e-12);
        assert!(field.residual.force.norm() < 1e-12);
    }

    #[test]
    fn coincident_contacts_reach_no_moment() {
        let s: ContactSet<4> = set(&[[0.2, 0.1, 0.0], [0.2, 0.1, 0.0], [0.2, 0.1, 0.0]]);
        let w = Wrench::new(Vector3::new(0.0, 0.0, 9.0), Vector3::new(1.0, 0.0, 0.0));
        let mut f = [Vector3::zeros(); 4];
        let field = equilibrating_field(&s, &w, &mut f).unwrap();
        assert_eq!(field.solvability.rank(), 3);
        for v in &f[..3] {
            assert!((v - Vector3::new(0.0, 0.0, 3.0)).norm() < 1e-12);
        }
        assert!(f.iter().all(|v| v.iter().all(|x| x.is_finite())));
    }

    #[test]
    fn nearly_collinear_below_the_threshold_is_deficient_not_huge() {
        let s: ContactSet<4> = set(&[[1.0, 0.0, 0.0], [0.0, 1e-7, 0.0], [-1.0, 0.0, 0.0]]);
        let w = Wrench::new(Vector3::new(0.0, 0.0, 30.0), Vector3::new(1.0, 0.0, 0.0));
        let mut f = [Vector3::zeros(); 4];
        let field = equilibrating_field(&s, &w, &mut f).unwrap();
        assert_eq!(field.solvability.rank(), 5);
        assert!(f.iter().all(|v| v.norm() < 100.0), "{f:?}");
    }

    #[test]
    fn non_finite_wrench_is_an_error_and_writes_nothing() {
        let s: ContactSet<4> = set(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]);
        let w = Wrench::new(Vector3::new(0.0, f64::NAN, 1.0), Vector3::zeros());
        let mut f = [Vector3::repeat(7.0); 4];
        assert!(matches!(
            equilibrating_field(&s, &w, &mut f),
            Err(InputError::NonFinite { .. })
        ));
        assert_eq!(f[0], Vector3::repeat(7.0));
    }

    #[test]
    fn pure_translation_has_no_axis() {
        let s: ContactSet<4> = set(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, -1.0, 0.0]]);
        // Q through the centroid, T = r̄ × Q: ω = 0.
        let q = Vector3::new(1.0, 2.0, 3.0);
        let w = Wrench::new(q, Vector3::zeros());
        let mut f = [Vector3::zeros(); 4];
        let field = equilibrating_field(&s, &w, &mut f).unwrap();
        let Screw::Translation { direction } = field.screw else {
            panic!("{:?}", field.screw)
        };
        assert!((direction - q.normalize()).norm() < 1e-15);
        assert_eq!(field.screw.point_nearest_origin(), None);
    }

    #[test]
    fn decompose_rejects_force_on_swing() {
        let mut s: ContactSet<4> = set(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]);
        s.set_stance(3, false).unwrap();
        let op = EquilibratingOperator::new(&s);
        let mut f = [Vector3::zeros(); 4];
        f[3] = Vector3::x();
        let (mut e, mut i) = ([Vector3::zeros(); 4], [Vector3::zeros(); 4]);
        assert_eq!(
            op.decompose(&f, &mut e, &mut i),
            Err(InputError::ForceOnSwingContact { site: Site::Contact(3) })
        );
    }
}
