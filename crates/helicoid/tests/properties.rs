//! Property tests of the closed form against an independent pseudo-inverse, and
//! two worked examples computed by hand.

mod common;

use helicoid::interaction::{grasp_matrix, null_space_basis, pairwise_basis, rank};
use helicoid::{equilibrating_field, Contact, ContactSet, EquilibratingOperator, Forces, Screw, Wrench};
use nalgebra::{DMatrix, DVector, Rotation3, Unit, Vector3};
use proptest::prelude::*;

const CAP: usize = 8;

fn set_of(points: &[Vector3<f64>]) -> ContactSet<CAP> {
    let v: Vec<Contact> = points.iter().map(|p| Contact::at("p", *p).unwrap()).collect();
    ContactSet::from_contacts(&v).unwrap()
}

fn flat(f: &Forces<CAP>, n: usize) -> DVector<f64> {
    DVector::from_iterator(3 * n, f[..n].iter().flat_map(|v| v.iter().copied()))
}

fn wrench_vec(w: &Wrench) -> DVector<f64> {
    DVector::from_iterator(6, w.force.iter().chain(w.torque.iter()).copied())
}

fn vec3(range: f64) -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(-range..range).prop_map(Vector3::from)
}

fn unit() -> impl Strategy<Value = Unit<Vector3<f64>>> {
    vec3(1.0)
        .prop_filter("non-zero", |v| v.norm() > 0.1)
        .prop_map(Unit::new_normalize)
}

/// General 3-D sets of 3 to 8 contacts within a 1 m cube.
fn general() -> impl Strategy<Value = Vec<Vector3<f64>>> {
    prop::collection::vec(vec3(0.5), 3..=CAP)
}

/// Coplanar sets in a random plane through a random point, in general position
/// within the plane (nearly collinear sets are their own family below).
fn coplanar() -> impl Strategy<Value = Vec<Vector3<f64>>> {
    (
        prop::collection::vec(prop::array::uniform2(-0.5..0.5f64), 3..=CAP)
            .prop_filter("general position", |uv| general_position_2d(uv)),
        unit(),
        vec3(0.3),
    )
        .prop_map(|(uv, n, c)| {
            let rot = Rotation3::rotation_between(&Vector3::z(), &n).unwrap_or_else(Rotation3::identity);
            uv.iter().map(|p| c + rot * Vector3::new(p[0], p[1], 0.0)).collect()
        })
}

/// Nearly collinear sets: along a random line, with perpendicular scatter of
/// 1e-3 to 1e-2 of their length (I conditioned up to about 1e6).
fn nearly_collinear() -> impl Strategy<Value = Vec<Vector3<f64>>> {
    (
        prop::collection::vec((-0.5..0.5f64, vec3(1.0)), 3..=CAP),
        unit(),
        1e-3..1e-2f64,
    )
        .prop_map(|(pts, dir, eps)| {
            pts.iter()
                .map(|(t, jitter)| dir.into_inner() * *t + (jitter - dir.into_inner() * dir.dot(jitter)) * eps)
                .collect()
        })
}

/// General sets 1e3 m from the origin.
fn far() -> impl Strategy<Value = Vec<Vector3<f64>>> {
    (general(), unit()).prop_map(|(pts, d)| pts.iter().map(|p| p + d.into_inner() * 1.0e3).collect())
}

fn wrench() -> impl Strategy<Value = Wrench> {
    (vec3(500.0), vec3(100.0)).prop_map(|(q, t)| Wrench::new(q, t))
}

/// The checks shared by every family of sets.
fn check_against_reference(points: &[Vector3<f64>], w: &Wrench) -> Result<(), TestCaseError> {
    let n = points.len();
    let set = set_of(points);
    let mut f = [Vector3::zeros(); CAP];
    let field = equilibrating_field(&set, w, &mut f).unwrap();
    prop_assert!(field.solvability.is_full(), "{:?}", field.solvability);
    prop_assert!(f[n..].iter().all(|v| *v == Vector3::zeros()));

    // Forces agree with the independent reference.
    let wv = wrench_vec(w);
    let (q_ref, ref_res) = common::min_norm_cholesky_refined(points, &wv);
    let scale_f = q_ref.amax().max(1e-300);
    let g = common::grasp(points);
    // Every check holds to what the conditioning allows: 1e-9 relative, or the
    // first-order bound ε κ(G Gᵀ) for ill-conditioned sets (a CI run drew nearly
    // collinear triples with κ ≈ 5e9 whose results were off by 2e-9 to 6e-9).
    let kappa = {
        let e = (&g * g.transpose()).symmetric_eigen().eigenvalues;
        e.amax() / e.amin()
    };
    let tol = 1e-9f64.max(f64::EPSILON * kappa);
    let scale_w = (g.abs() * q_ref.abs()).amax().max(wv.amax());
    prop_assert!(
        ref_res <= 1e-10 * scale_w,
        "reference residual {ref_res:e} (scale {scale_w:e})"
    );
    let q = flat(&f, n);
    let err = (&q - &q_ref).amax();
    prop_assert!(
        err <= tol * scale_f,
        "force error {err:e} relative to {scale_f:e} (κ {kappa:e})"
    );

    // Equilibrium.
    let res = (&g * &q - &wv).amax();
    prop_assert!(res <= tol * scale_w, "equilibrium residual {res:e} (scale {scale_w:e})");

    // No interaction components: (F_i − F_j)·(r_i − r_j) = 0 for every pair.
    for i in 0..n {
        for j in i + 1..n {
            let dr = points[i] - points[j];
            let dot = (f[i] - f[j]).dot(&dr);
            prop_assert!(dot.abs() <= tol * scale_f * dr.norm(), "pair ({i},{j}): {dot:e}");
        }
    }

    // The screw axis reproduces the field: F(r_i) = L (h u + u × (r_i − ρ)).
    if let Screw::Helix { u, l, h, rho } = field.screw {
        for i in 0..n {
            let fi = (u * h + u.cross(&(points[i] - rho))) * l;
            prop_assert!((fi - f[i]).amax() <= 10.0 * tol * scale_f, "screw at {i}");
        }
    }

    // Decomposition of an arbitrary force vector: the equilibrating part is the
    // reference minimum-norm solution for the vector's own resultant, the parts are
    // orthogonal and sum back, the interaction part has zero resultant.
    // (At least 1 N: a zero wrench gives scale_f = 1e-300, and forces of 1e-301 N would
    // test subnormal arithmetic, not the decomposition; found by a CI run.)
    let mut any = [Vector3::zeros(); CAP];
    for (i, v) in any[..n].iter_mut().enumerate() {
        let pattern = Vector3::new(3.0 * i as f64 - 7.0, (i * i) as f64 - 5.0, 11.0 - 2.0 * i as f64);
        *v = f[i] + pattern * (scale_f.max(1.0) / 10.0);
    }
    let op = EquilibratingOperator::new(&set);
    let (mut eq, mut int) = ([Vector3::zeros(); CAP], [Vector3::zeros(); CAP]);
    op.decompose(&any, &mut eq, &mut int).unwrap();
    let any_v = flat(&any, n);
    let scale_any = any_v.amax();
    let (eq_ref, _) = common::min_norm_cholesky_refined(points, &(&g * &any_v));
    let err_any = (flat(&eq, n) - eq_ref).amax();
    prop_assert!(
        err_any <= tol * scale_any,
        "decomposition error {err_any:e} (κ {kappa:e})"
    );
    prop_assert!((flat(&eq, n) + flat(&int, n) - &any_v).amax() <= 1e-12 * scale_any);
    let ortho = flat(&eq, n).dot(&flat(&int, n));
    prop_assert!(
        ortho.abs() <= tol * scale_any * scale_any * n as f64,
        "parts not orthogonal: {ortho:e}"
    );
    let int_res = (&g * flat(&int, n)).amax();
    prop_assert!(
        int_res <= tol * (g.abs() * any_v.abs()).amax(),
        "interaction resultant {int_res:e}"
    );
    Ok(())
}

fn check_null_space(points: &[Vector3<f64>]) -> Result<(), TestCaseError> {
    let n = points.len();
    let set = set_of(points);
    let b = null_space_basis(&set);
    prop_assert_eq!(b.nrows(), 3 * n);
    prop_assert_eq!(b.ncols(), 3 * n - 6);
    let gram = b.transpose() * &b;
    prop_assert!((gram - DMatrix::identity(3 * n - 6, 3 * n - 6)).amax() < 1e-9);
    let g = grasp_matrix(&set);
    let scale = g.amax();
    prop_assert!((&g * &b).amax() < 1e-9 * scale);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn general_sets_match_the_reference(points in general(), w in wrench()) {
        check_against_reference(&points, &w)?;
    }

    #[test]
    fn coplanar_sets_match_the_reference(points in coplanar(), w in wrench()) {
        check_against_reference(&points, &w)?;
    }

    #[test]
    fn nearly_collinear_sets_match_the_reference(points in nearly_collinear(), w in wrench()) {
        check_against_reference(&points, &w)?;
    }

    #[test]
    fn far_sets_match_the_reference(points in far(), w in wrench()) {
        check_against_reference(&points, &w)?;
    }

    #[test]
    fn null_space_basis_is_orthonormal_with_dimension_3n_minus_6(points in general()) {
        check_null_space(&points)?;
    }

    #[test]
    fn null_space_basis_far_and_coplanar(points in coplanar()) {
        check_null_space(&points)?;
    }

    #[test]
    fn pairwise_forces_span_3n_minus_6_off_the_plane(points in prop::collection::vec(vec3(0.5), 4..=CAP)) {
        let n = points.len();
        let set = set_of(&points);
        prop_assert_eq!(rank(&pairwise_basis(&set), 1e-7), 3 * n - 6);
    }

    /// The case the paper leaves open: on a plane the pairwise forces span only the
    /// 2n − 3 in-plane interaction directions; the other n − 3 null-space directions
    /// are out-of-plane redistributions, each foot's force along the plane normal.
    #[test]
    fn coplanar_pairwise_forces_miss_n_minus_3_out_of_plane_directions(
        uv in prop::collection::vec(prop::array::uniform2(-0.5..0.5f64), 4..=CAP).prop_filter("general position", |uv| general_position_2d(uv)),
        normal in unit(),
    ) {
        let rot = Rotation3::rotation_between(&Vector3::z(), &normal).unwrap_or_else(Rotation3::identity);
        let points: Vec<Vector3<f64>> = uv.iter().map(|p| rot * Vector3::new(p[0], p[1], 0.0)).collect();
        let n = points.len();
        let set = set_of(&points);
        let pw = pairwise_basis(&set);
        prop_assert_eq!(rank(&pw, 1e-7), 2 * n - 3);
        // The null-space directions orthogonal to every pairwise force. (The span of
        // the pairwise forces from the eigenvectors of pw pwᵀ: nalgebra's SVD U was
        // seen to be inaccurate here.)
        let b = null_space_basis(&set);
        let eig = (&pw * pw.transpose()).symmetric_eigen();
        let emax = eig.eigenvalues.amax();
        let cols: Vec<_> = (0..3 * n)
            .filter(|&k| eig.eigenvalues[k] > 1e-12 * emax)
            .map(|k| eig.eigenvectors.column(k).into_owned())
            .collect();
        prop_assert_eq!(cols.len(), 2 * n - 3);
        let span = DMatrix::from_columns(&cols);
        let rest = &b - &span * (span.transpose() * &b);
        let rest_eig = (&rest * rest.transpose()).symmetric_eigen();
        let out_of_plane: Vec<_> = (0..3 * n)
            .filter(|&k| rest_eig.eigenvalues[k] > 0.5)
            .map(|k| rest_eig.eigenvectors.column(k).into_owned())
            .collect();
        prop_assert_eq!(out_of_plane.len(), n - 3);
        for v in &out_of_plane {
            for i in 0..n {
                let fi = Vector3::new(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
                // Only a component along the plane normal.
                prop_assert!((fi - normal.into_inner() * normal.dot(&fi)).norm() < 1e-9);
            }
        }
    }
}

/// No two points closer than 2 cm and no three within 1 cm² of a line.
fn general_position_2d(uv: &[[f64; 2]]) -> bool {
    let n = uv.len();
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (uv[i], uv[j]);
            if ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() < 0.02 {
                return false;
            }
            for c in &uv[j + 1..] {
                let area = ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs() / 2.0;
                if area < 1e-4 {
                    return false;
                }
            }
        }
    }
    true
}

/// Hand calculation, three contacts r1 = (2,0,0), r2 = (−1,1,0), r3 = (−1,−1,0):
/// r̄ = 0; Σ d dᵀ has xx = 6, yy = 2, xy = 0, so n I = diag(yy+zz, xx+zz, xx+yy)
/// = diag(2, 6, 8). With Q = (0,0,30), T = (4,−12,16): ω = (4/2, −12/6, 16/8)
/// = (2,−2,2). F_i = (0,0,10) + ω × r_i:
/// ω × r1 = (0,4,4), ω × r2 = (−2,−2,0), ω × r3 = (2,−2,−4), so
/// F1 = (0,4,14), F2 = (−2,−2,10), F3 = (2,−2,6). Check: Σ F = (0,0,30);
/// Σ r × F = (0,−28,8) + (10,10,4) + (−6,6,4) = (4,−12,16).
/// Screw: L = 2√3, u = (1,−1,1)/√3, h = u·Q/(nL) = (30/√3)/(6√3) = 5/3 m,
/// ρ = u × Q/(nL) = (−30,−30,0)/18 = (−5/3,−5/3,0).
#[test]
fn worked_example_three_contacts() {
    let set = set_of(&[
        Vector3::new(2.0, 0.0, 0.0),
        Vector3::new(-1.0, 1.0, 0.0),
        Vector3::new(-1.0, -1.0, 0.0),
    ]);
    let w = Wrench::new(Vector3::new(0.0, 0.0, 30.0), Vector3::new(4.0, -12.0, 16.0));
    let mut f = [Vector3::zeros(); CAP];
    let field = equilibrating_field(&set, &w, &mut f).unwrap();
    let expect = [
        Vector3::new(0.0, 4.0, 14.0),
        Vector3::new(-2.0, -2.0, 10.0),
        Vector3::new(2.0, -2.0, 6.0),
    ];
    for i in 0..3 {
        assert!((f[i] - expect[i]).norm() < 1e-12, "F{} = {:?}", i + 1, f[i]);
    }
    assert!((field.omega - Vector3::new(2.0, -2.0, 2.0)).norm() < 1e-12);
    let Screw::Helix { u, l, h, rho } = field.screw else {
        panic!("{:?}", field.screw)
    };
    assert!((l - 2.0 * 3f64.sqrt()).abs() < 1e-12);
    assert!((u - Vector3::new(1.0, -1.0, 1.0) / 3f64.sqrt()).norm() < 1e-12);
    assert!((h - 5.0 / 3.0).abs() < 1e-12);
    assert!((rho - Vector3::new(-5.0 / 3.0, -5.0 / 3.0, 0.0)).norm() < 1e-12);
}

/// Hand calculation, four contacts on the square (±1, ±1, 0): r̄ = 0, Σ d dᵀ has
/// xx = yy = 4, so n I = diag(4, 4, 8). Q = (0,0,40), T = (8,−4,0): ω = (2,−1,0).
/// ω × (x,y,0) = (0, 0, x + 2y), so F = (0, 0, 10 + x + 2y): 13 N at (1,1), 9 N at
/// (1,−1), 11 N at (−1,1), 7 N at (−1,−1). Σ = 40; Σ y f = 8, −Σ x f = −4.
/// Screw: u ⟂ Q, so h = 0 (a pure rotation field) with L = √5 and
/// ρ = u × Q/(nL) = (−40,−80,0)/20 = (−2,−4,0), where the field vanishes.
#[test]
fn worked_example_four_contacts() {
    let pts = [[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]].map(|p| Vector3::new(p[0], p[1], 0.0));
    let set = set_of(&pts);
    let w = Wrench::new(Vector3::new(0.0, 0.0, 40.0), Vector3::new(8.0, -4.0, 0.0));
    let mut f = [Vector3::zeros(); CAP];
    let field = equilibrating_field(&set, &w, &mut f).unwrap();
    for (i, fz) in [13.0, 9.0, 11.0, 7.0].iter().enumerate() {
        assert!(
            (f[i] - Vector3::new(0.0, 0.0, *fz)).norm() < 1e-12,
            "F{} = {:?}",
            i + 1,
            f[i]
        );
    }
    let Screw::Helix { l, h, rho, .. } = field.screw else {
        panic!("{:?}", field.screw)
    };
    assert!((l - 5f64.sqrt()).abs() < 1e-12);
    assert!(h.abs() < 1e-12);
    assert!((rho - Vector3::new(-2.0, -4.0, 0.0)).norm() < 1e-12);
    // The paper's point of the axis nearest the origin lies on the same line.
    let p = field.screw.point_nearest_origin().unwrap();
    assert!((p - rho).cross(&Vector3::new(2.0, -1.0, 0.0)).norm() < 1e-12);
}

/// A fixture that must fail: forces with an interaction component are caught by the
/// same pairwise check the property tests use.
#[test]
fn interaction_component_is_detected() {
    let pts = [
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(-1.0, 0.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
    ];
    let set = set_of(&pts);
    let w = Wrench::new(Vector3::new(0.0, 0.0, 30.0), Vector3::zeros());
    let mut f = [Vector3::zeros(); CAP];
    equilibrating_field(&set, &w, &mut f).unwrap();
    // Squeeze feet 0 and 1 together: still in equilibrium, no longer minimum-norm.
    f[0].x -= 5.0;
    f[1].x += 5.0;
    assert!((set.resultant(&f) - w).max_abs() < 1e-12);
    assert!(((f[0] - f[1]).dot(&(pts[0] - pts[1]))).abs() > 1.0);
    let op = EquilibratingOperator::new(&set);
    let (mut eq, mut int) = ([Vector3::zeros(); CAP], [Vector3::zeros(); CAP]);
    op.decompose(&f, &mut eq, &mut int).unwrap();
    assert!((int[0] - Vector3::new(-5.0, 0.0, 0.0)).norm() < 1e-12);
}

/// Swing contacts carry nothing and do not enter the field.
#[test]
fn swing_contacts_are_excluded() {
    let pts = [[0.3, 0.2, 0.0], [0.3, -0.2, 0.0], [-0.3, 0.0, 0.0], [5.0, 5.0, 5.0]].map(Vector3::from);
    let mut set = set_of(&pts);
    set.set_stance(3, false).unwrap();
    let w = Wrench::new(Vector3::new(1.0, 2.0, 30.0), Vector3::new(0.5, -0.5, 0.1));
    let mut f = [Vector3::zeros(); CAP];
    equilibrating_field(&set, &w, &mut f).unwrap();
    assert_eq!(f[3], Vector3::zeros());
    let three = set_of(&pts[..3]);
    let mut g = [Vector3::zeros(); CAP];
    equilibrating_field(&three, &w, &mut g).unwrap();
    assert_eq!(f, g);
}
