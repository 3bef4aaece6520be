//! The fallbacks after a solve that ran out of budget (or failed) and whose last
//! iterate cannot be used: the cold one, the equilibrating forces clipped into the
//! cones and limits, and the warm one, the previous allocation's interaction forces
//! carried onto the current stance (projected onto the null space of the current
//! grasp matrix G, so that they add no wrench) plus the equilibrating forces, clipped
//! the same way. [`choose`] keeps whichever meets the wrench better. Every function
//! here is real-time safe (no heap allocation).
//!
//! ```
//! use helicoid::{Contact, ContactSet, EquilibratingOperator, Wrench};
//! use helicoid_qp::fallback::{self, Fallback};
//! use nalgebra::Vector3;
//!
//! let mut set: ContactSet = ContactSet::new();
//! for (x, y, mu) in [(0.3, 0.2, 0.8), (0.3, -0.2, 0.1), (-0.3, 0.2, 0.8), (-0.3, -0.2, 0.8)] {
//!     let mut c = Contact::at("foot", Vector3::new(x, y, -0.1))?;
//!     c.mu = mu;
//!     set.push(c)?;
//! }
//! let w = Wrench::new(Vector3::new(0.0, 30.0, 100.0), Vector3::zeros());
//! let op = EquilibratingOperator::new(&set);
//! let mut f_eq = [Vector3::zeros(); 8];
//! op.field(&w, &mut f_eq)?;
//! // No previous interaction: the cold fallback.
//! let none = [Vector3::zeros(); 8];
//! let weights = helicoid_qp::WrenchPriorities::default().weights();
//! let (f, kind) = fallback::choose(&set, &op, &w, &f_eq, &none, &weights);
//! assert_eq!(kind, Fallback::Cold);
//! assert_eq!(Fallback::ALL[kind.index()], kind);
//! assert!(Fallback::ALL.iter().enumerate().all(|(i, f)| f.index() == i));
//! assert_eq!(f, fallback::cold(&set, &f_eq));
//! assert!(set.iter().zip(&f).all(|(c, f)| helicoid_qp::cone::violation(c, f) <= 1e-12));
//! # Ok::<(), helicoid::InputError>(())
//! ```

use crate::cone;
use helicoid::{ContactSet, EquilibratingOperator, Forces, Wrench};
use nalgebra::Vector3;

/// Which answer a fallback gave (after a solve that ran out of budget or failed).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Fallback {
    /// The solver's last iterate: it met every cone and limit (and, in the primary
    /// stage, the wrench) to 1e-6 relative.
    Iterate,
    /// Warm: the previous allocation's interaction forces carried onto the current
    /// stance (projected onto the null space of the current G, so they add no
    /// wrench) plus the current equilibrating forces, clipped into the cones and
    /// limits. Chosen when it meets the wrench strictly better than [`Fallback::Cold`]
    /// (the priority-weighted squared error of the degraded stage).
    Warm,
    /// Cold: the equilibrating forces clipped into the cones and limits.
    Cold,
}

impl Fallback {
    /// Every fallback, in the order of [`Fallback::index`].
    pub const ALL: [Fallback; 3] = [Fallback::Iterate, Fallback::Warm, Fallback::Cold];

    /// The position in [`Fallback::ALL`], for counters kept by kind.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Stable snake_case name: "iterate", "warm" or "cold".
    pub const fn as_str(self) -> &'static str {
        match self {
            Fallback::Iterate => "iterate",
            Fallback::Warm => "warm",
            Fallback::Cold => "cold",
        }
    }
}

/// Σ_k W_k r_k²: the degraded stage's measure of a wrench error `r` (weights in
/// wrench order, [`crate::WrenchPriorities::weights`]).
pub fn weighted_error(weights: &[f64; 6], r: &Wrench) -> f64 {
    let v = [r.force.x, r.force.y, r.force.z, r.torque.x, r.torque.y, r.torque.z];
    weights.iter().zip(v).map(|(w, x)| w * x * x).sum()
}

/// `previous` (the last allocation's interaction forces, indexed like the contacts)
/// carried onto the current stance: zero on swing contacts, then projected onto the
/// null space of the current G (its interaction part, [`EquilibratingOperator::decompose`]),
/// so that it adds no net force or moment. `None` when nothing is carried (zero or
/// not finite).
pub fn carried<const N: usize>(
    contacts: &ContactSet<N>,
    op: &EquilibratingOperator<N>,
    previous: &Forces<N>,
) -> Option<Forces<N>> {
    let mut on_stance = [Vector3::zeros(); N];
    for (i, c) in contacts.iter().enumerate() {
        if c.in_contact {
            on_stance[i] = previous[i];
        }
    }
    if on_stance.iter().all(|v| *v == Vector3::zeros()) {
        return None;
    }
    let mut eq = [Vector3::zeros(); N];
    let mut interaction = [Vector3::zeros(); N];
    op.decompose(&on_stance, &mut eq, &mut interaction).ok()?;
    Some(interaction)
}

/// The cold fallback: `f_eq` clipped contact by contact into the cones and limits
/// ([`cone::clip`]); zero on swing contacts.
pub fn cold<const N: usize>(contacts: &ContactSet<N>, f_eq: &Forces<N>) -> Forces<N> {
    clipped_sum(contacts, f_eq, None)
}

/// The warm fallback: `f_eq` plus [`carried`]`(previous)`, clipped like [`cold`].
/// `None` when nothing is carried (it would equal the cold one).
pub fn warm<const N: usize>(
    contacts: &ContactSet<N>,
    op: &EquilibratingOperator<N>,
    f_eq: &Forces<N>,
    previous: &Forces<N>,
) -> Option<Forces<N>> {
    carried(contacts, op, previous).map(|c| clipped_sum(contacts, f_eq, Some(&c)))
}

/// The warm fallback when it meets `wrench` strictly better than the cold one by
/// [`weighted_error`], else the cold one. Both keep every cone and limit.
pub fn choose<const N: usize>(
    contacts: &ContactSet<N>,
    op: &EquilibratingOperator<N>,
    wrench: &Wrench,
    f_eq: &Forces<N>,
    previous: &Forces<N>,
    weights: &[f64; 6],
) -> (Forces<N>, Fallback) {
    let cold = cold(contacts, f_eq);
    let error = |f: &Forces<N>| weighted_error(weights, &(*wrench - op.resultant(f)));
    match warm(contacts, op, f_eq, previous) {
        Some(warm) if error(&warm) < error(&cold) => (warm, Fallback::Warm),
        _ => (cold, Fallback::Cold),
    }
}

fn clipped_sum<const N: usize>(contacts: &ContactSet<N>, f_eq: &Forces<N>, extra: Option<&Forces<N>>) -> Forces<N> {
    let mut out = [Vector3::zeros(); N];
    for (i, c) in contacts.iter().enumerate() {
        if c.in_contact {
            let f = f_eq[i] + extra.map_or_else(Vector3::zeros, |e| e[i]);
            out[i] = cone::clip(c, &f);
        }
    }
    out
}
