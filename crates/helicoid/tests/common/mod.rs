//! Independent references for the closed form, shared by the tests and the benches.
//! They work on the grasp matrix G in the original frame and know nothing of the
//! centroidal decomposition.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector, Vector3};

/// G = [E … E; R_1 … R_n] for positions `r`.
pub fn grasp(r: &[Vector3<f64>]) -> DMatrix<f64> {
    let mut g = DMatrix::zeros(6, 3 * r.len());
    for (k, p) in r.iter().enumerate() {
        g.fixed_view_mut::<3, 3>(0, 3 * k).fill_with_identity();
        g.fixed_view_mut::<3, 3>(3, 3 * k).copy_from(&p.cross_matrix());
    }
    g
}

/// Minimum-norm solution q = Gᵀ (G Gᵀ)⁻¹ w by Cholesky normal equations with
/// iterative refinement (accurate to ~1e-12 relative even 1e3 m from the origin),
/// and its own residual ‖G q − w‖∞.
pub fn min_norm_cholesky_refined(r: &[Vector3<f64>], w: &DVector<f64>) -> (DVector<f64>, f64) {
    let g = grasp(r);
    let ggt = &g * g.transpose();
    let chol = ggt
        .cholesky()
        .expect("G Gᵀ is positive definite for a full-rank reference set");
    let mut y = chol.solve(w);
    let mut q = g.transpose() * &y;
    for _ in 0..4 {
        let res = w - &g * &q;
        y += chol.solve(&res);
        q = g.transpose() * &y;
    }
    let res = (w - &g * &q).amax();
    (q, res)
}

/// Plain Cholesky normal equations (the benchmark baseline).
pub fn min_norm_cholesky(g: &DMatrix<f64>, w: &DVector<f64>) -> Option<DVector<f64>> {
    let chol = (g * g.transpose()).cholesky()?;
    Some(g.transpose() * chol.solve(w))
}

/// nalgebra's SVD pseudo-inverse (the benchmark baseline; not an accuracy reference).
pub fn min_norm_svd(g: &DMatrix<f64>, w: &DVector<f64>) -> Option<DVector<f64>> {
    let pinv = g.clone().pseudo_inverse(1e-12).ok()?;
    Some(pinv * w)
}
