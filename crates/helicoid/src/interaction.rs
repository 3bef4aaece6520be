//! The interaction field: force vectors with zero net force and moment.
//!
//! Every solution of G q = w is the equilibrating field plus an element of the null
//! space of G, of dimension 3n − 6 for three or more non-collinear stance contacts.
//! Kumar and Waldron describe that space by equal and opposite pairwise forces along
//! the lines joining contacts. Those span it only when the contacts are not coplanar:
//! for coplanar contacts (flat ground) they span 2n − 3 in-plane directions, and the
//! remaining n − 3 directions are out-of-plane redistributions (push down on some
//! feet, lift others, with zero net force and moment) that no pairwise force reaches.
//!
//! These are analysis tools, not per-tick code: they return heap matrices.
//!
//! ```
//! use helicoid::{interaction::{null_space_basis, pairwise_basis, rank}, Contact, ContactSet};
//! use nalgebra::Vector3;
//!
//! // Four feet on flat ground: 3n − 6 = 6 interaction directions, 2n − 3 = 5 pairwise.
//! let pts = [[0.3, 0.2, 0.0], [0.3, -0.2, 0.0], [-0.3, 0.2, 0.0], [-0.3, -0.2, 0.0]];
//! let contacts: Vec<Contact> = pts.iter().map(|p| Contact::at("f", Vector3::from(*p)).unwrap()).collect();
//! let set: ContactSet = ContactSet::from_contacts(&contacts)?;
//! assert_eq!(null_space_basis(&set).ncols(), 6);
//! assert_eq!(rank(&pairwise_basis(&set), 1e-9), 5);
//! # Ok::<(), helicoid::InputError>(())
//! ```

use crate::contact::{ContactSet, Forces};
use crate::field::EquilibratingOperator;
use nalgebra::{DMatrix, DVector, SymmetricEigen, Vector3};

/// The stance contacts' indices in `set`, in order.
pub fn stance_indices<const N: usize>(set: &ContactSet<N>) -> Vec<usize> {
    set.iter()
        .enumerate()
        .filter(|(_, c)| c.in_contact)
        .map(|(i, _)| i)
        .collect()
}

/// The grasp matrix G (6 × 3n over the stance contacts, in stance order):
/// G = [E … E; R_1 … R_n] with R_i the skew matrix of r_i.
pub fn grasp_matrix<const N: usize>(set: &ContactSet<N>) -> DMatrix<f64> {
    let idx = stance_indices(set);
    let mut g = DMatrix::zeros(6, 3 * idx.len());
    for (k, &i) in idx.iter().enumerate() {
        let r = set.get(i).map(|c| c.position).unwrap_or_default();
        g.fixed_view_mut::<3, 3>(0, 3 * k).fill_with_identity();
        g.fixed_view_mut::<3, 3>(3, 3 * k).copy_from(&r.cross_matrix());
    }
    g
}

/// An orthonormal basis of the null space of G: columns of length 3n (stance order),
/// 3n − rank(G) of them. Computed from the closed-form projector E − G⁺G, so it
/// needs no SVD of G. Allocates.
pub fn null_space_basis<const N: usize>(set: &ContactSet<N>) -> DMatrix<f64> {
    let idx = stance_indices(set);
    let m = 3 * idx.len();
    if m == 0 {
        return DMatrix::zeros(0, 0);
    }
    let op = EquilibratingOperator::new(set);
    // Columns of P = E − G⁺G: the interaction part of each unit force vector.
    let mut p = DMatrix::zeros(m, m);
    let mut f: Forces<N> = [Vector3::zeros(); N];
    let mut eq: Forces<N> = [Vector3::zeros(); N];
    let mut int: Forces<N> = [Vector3::zeros(); N];
    for col in 0..m {
        f.iter_mut().for_each(|v| *v = Vector3::zeros());
        f[idx[col / 3]][col % 3] = 1.0;
        // Inputs are finite and only on stance contacts: decompose cannot fail.
        if op.decompose(&f, &mut eq, &mut int).is_ok() {
            for (k, &i) in idx.iter().enumerate() {
                p.fixed_view_mut::<3, 1>(3 * k, col).copy_from(&int[i]);
            }
        }
    }
    // P is a symmetric projector: its eigenvectors of eigenvalue 1 span the null space.
    let p = (&p + p.transpose()) * 0.5;
    let eig = SymmetricEigen::new(p);
    let keep: Vec<usize> = (0..m).filter(|&k| eig.eigenvalues[k] > 0.5).collect();
    let mut basis = DMatrix::zeros(m, keep.len());
    for (j, &k) in keep.iter().enumerate() {
        basis.set_column(j, &eig.eigenvectors.column(k));
    }
    basis
}

/// The paper's pairwise interaction force between stance contacts `i` and `j` (set
/// indices) as a force vector over the whole set: a unit force on i along
/// (r_i − r_j)/|r_i − r_j| and the opposite on j. Positive pushes the two feet apart.
/// `None` when either contact is not in stance or the two coincide.
pub fn pairwise_force<const N: usize>(set: &ContactSet<N>, i: usize, j: usize) -> Option<Forces<N>> {
    let (a, b) = (set.get(i)?, set.get(j)?);
    if !(a.in_contact && b.in_contact) || i == j {
        return None;
    }
    let e = a.position - b.position;
    let len = e.norm();
    if len <= f64::EPSILON * a.position.norm().max(1.0) {
        return None;
    }
    let mut f = [Vector3::zeros(); N];
    f[i] = e / len;
    f[j] = -e / len;
    Some(f)
}

/// All pairwise interaction forces as the columns of a 3n × n(n−1)/2 matrix (stance
/// order). Their span has dimension 3n − 6 for non-coplanar contacts and 2n − 3 for
/// coplanar ones. Allocates.
pub fn pairwise_basis<const N: usize>(set: &ContactSet<N>) -> DMatrix<f64> {
    let idx = stance_indices(set);
    let mut cols: Vec<DVector<f64>> = Vec::new();
    for a in 0..idx.len() {
        for b in a + 1..idx.len() {
            if let Some(f) = pairwise_force(set, idx[a], idx[b]) {
                let mut v = DVector::zeros(3 * idx.len());
                for (k, &i) in idx.iter().enumerate() {
                    v.fixed_rows_mut::<3>(3 * k).copy_from(&f[i]);
                }
                cols.push(v);
            }
        }
    }
    if cols.is_empty() {
        return DMatrix::zeros(3 * idx.len(), 0);
    }
    DMatrix::from_columns(&cols)
}

/// Numerical rank of `m`: singular values above `tol · σ_max`.
pub fn rank(m: &DMatrix<f64>, tol: f64) -> usize {
    if m.is_empty() {
        return 0;
    }
    let sv = m.singular_values();
    let smax = sv.max();
    sv.iter().filter(|&&s| s > tol * smax).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::Contact;

    fn set(pts: &[[f64; 3]]) -> ContactSet {
        let v: Vec<Contact> = pts
            .iter()
            .map(|p| Contact::at("p", Vector3::from(*p)).unwrap())
            .collect();
        ContactSet::from_contacts(&v).unwrap()
    }

    #[test]
    fn pairwise_force_has_zero_resultant() {
        let s = set(&[[0.3, 0.1, -0.1], [-0.2, 0.4, 0.05], [0.0, -0.3, 0.0]]);
        let f = pairwise_force(&s, 0, 2).unwrap();
        assert!(s.resultant(&f).max_abs() < 1e-15);
        assert!(pairwise_force(&s, 1, 1).is_none());
    }

    #[test]
    fn two_contacts_have_one_interaction_direction() {
        // 3n − rank(G) = 6 − 5 = 1: squeezing the two feet together.
        let s = set(&[[0.3, 0.0, 0.0], [-0.3, 0.0, 0.0]]);
        let b = null_space_basis(&s);
        assert_eq!(b.ncols(), 1);
        assert!((b[(0, 0)].abs() - 0.5f64.sqrt()).abs() < 1e-12);
    }
}
