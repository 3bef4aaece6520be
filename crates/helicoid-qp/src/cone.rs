//! The friction cone, normal-force limits and joint-torque limits of one contact:
//! membership, friction utilisation, clipping, the torque rows of the conic programs,
//! and a tangent basis. All real-time safe.
//!
//! A contact with a leg ([`helicoid::Leg`], Jacobian J and limits τ_max) also has
//! |(Jᵀ F)_k| ≤ τ_max,k for k = 0..2: six linear inequalities on F (the joint torques
//! that hold F are τ = −Jᵀ F). [`torque_violation`] measures them in N·m, [`clip`]
//! keeps them, and [`torque_rows`] writes them in the allocator's contact-frame
//! variables.
//!
//! ```
//! use helicoid::Contact;
//! use helicoid_qp::cone;
//! use nalgebra::{Matrix3, Vector3};
//!
//! let mut c = Contact::at("lf", Vector3::zeros())?;
//! c.mu = 0.5;
//! c.normal_max = 100.0;
//! let f = Vector3::new(10.0, 0.0, 40.0); // ‖F_t‖ = 10 ≤ 0.5 · 40
//! assert!(cone::violation(&c, &f) <= 0.0);
//! assert!((cone::utilization(&c, &f) - 0.5).abs() < 1e-12);
//! let clipped = cone::clip(&c, &Vector3::new(50.0, 0.0, 40.0));
//! assert!((clipped - Vector3::new(20.0, 0.0, 40.0)).norm() < 1e-12);
//! // A leg whose knee holds at most 5 N·m, 0.2 m from the foot: the clip scales the
//! // force down until that joint is at its limit.
//! c.leg = Some(helicoid::Leg::new(Matrix3::identity() * 0.2, Vector3::repeat(5.0)));
//! let f = Vector3::new(0.0, 0.0, 40.0); // 8 N·m at the third joint
//! assert!((cone::torque_violation(&c, &f).unwrap() - 3.0).abs() < 1e-12);
//! let k = cone::clip(&c, &f);
//! assert!((k - Vector3::new(0.0, 0.0, 25.0)).norm() < 1e-12);
//! assert!(cone::torque_violation(&c, &k).unwrap() <= 1e-12);
//! # Ok::<(), helicoid::InputError>(())
//! ```

use helicoid::{Contact, Leg};
use nalgebra::{Matrix3, Vector3};

/// Torque rows per contact in the allocator's programs: for each joint k the two
/// inequalities (Jᵀ F)_k ≤ τ_max,k and −(Jᵀ F)_k ≤ τ_max,k.
pub const TORQUE_ROWS: usize = 6;

/// Friction utilisation reported for a force that pulls on the ground (negative
/// normal component with a tangential part): far outside any cone, but finite.
pub const UTILIZATION_CAP: f64 = 1.0e3;

/// Normal component n·F and tangential part F − (n·F) n of `f`.
#[inline]
pub fn split(c: &Contact, f: &Vector3<f64>) -> (f64, Vector3<f64>) {
    let fn_ = c.normal.dot(f);
    (fn_, f - c.normal * fn_)
}

/// Friction utilisation ‖F_t‖ / (μ s F_n): 0 inside the cone's axis, 1 on its
/// surface, above 1 outside. Capped at [`UTILIZATION_CAP`]; 0 for a zero force.
pub fn utilization(c: &Contact, f: &Vector3<f64>) -> f64 {
    let (fn_, ft) = split(c, f);
    let t = ft.norm();
    let cap = c.usable_mu() * fn_;
    if t == 0.0 && fn_ >= 0.0 {
        return 0.0;
    }
    if cap <= 0.0 {
        return UTILIZATION_CAP;
    }
    (t / cap).min(UTILIZATION_CAP)
}

/// The largest constraint violation of `f` at contact `c`, N: positive when `f`
/// leaves the cone ‖F_t‖ ≤ μ s F_n or the limits f_min ≤ F_n ≤ f_max, zero or
/// negative inside.
pub fn violation(c: &Contact, f: &Vector3<f64>) -> f64 {
    let (fn_, ft) = split(c, f);
    (ft.norm() - c.usable_mu() * fn_)
        .max(c.normal_min - fn_)
        .max(fn_ - c.normal_max)
}

/// The largest joint-torque violation of `f` at contact `c`, N·m:
/// max_k |(Jᵀ F)_k| − τ_max,k, positive when a joint would exceed its limit, zero or
/// negative when every joint holds (the smallest margin). `None` without a leg.
pub fn torque_violation(c: &Contact, f: &Vector3<f64>) -> Option<f64> {
    c.leg.as_ref().map(|leg| {
        let t = leg.jacobian.tr_mul(f);
        (t.abs() - leg.torque_max).max()
    })
}

/// The nearest-in-spirit force inside the cone, the limits and the joint-torque box:
/// the normal component clamped to [f_min, f_max], the tangential part scaled down to
/// μ s F_n, then, for a contact with a leg whose limits that force exceeds, the whole
/// force scaled down by its torque utilisation ([`torque_scaled`]). Scaling keeps the
/// force inside the cone and below f_max but can take its normal component below
/// f_min: the torque limits take precedence over `normal_min` (the motors cannot
/// exceed theirs; the foot is then loaded less than asked, reported as a violation).
pub fn clip(c: &Contact, f: &Vector3<f64>) -> Vector3<f64> {
    let (fn_, ft) = split(c, f);
    let fn_ = fn_.clamp(c.normal_min, c.normal_max);
    let t = ft.norm();
    let cap = c.usable_mu() * fn_;
    let ft = if t > cap && t > 0.0 { ft * (cap / t) } else { ft };
    torque_scaled(c, &(c.normal * fn_ + ft))
}

/// The largest normal force f (N) such that the force f n along the contact's normal
/// meets every joint-torque limit: min_k τ_max,k / |(Jᵀ n)_k| over the joints that n
/// loads; +∞ without a leg or when n loads no joint.
pub fn torque_normal_cap(c: &Contact) -> f64 {
    match &c.leg {
        Some(leg) => {
            let s = leg.jacobian.tr_mul(&c.normal).abs();
            (0..3)
                .filter(|&k| s[k] > 0.0)
                .map(|k| leg.torque_max[k] / s[k])
                .fold(f64::INFINITY, f64::min)
        }
        None => f64::INFINITY,
    }
}

/// `f` scaled down by its torque utilisation max_k |(Jᵀ F)_k| / τ_max,k when that
/// exceeds 1, so that the most loaded joint sits at its limit; `f` itself when every
/// joint holds or the contact has no leg. Keeps the direction of `f`.
pub fn torque_scaled(c: &Contact, f: &Vector3<f64>) -> Vector3<f64> {
    match &c.leg {
        Some(leg) => {
            let u = leg.torque_utilization(f);
            if u > 1.0 && u.is_finite() {
                f / u
            } else {
                *f
            }
        }
        None => *f,
    }
}

/// The six torque rows of contact `c` in the contact-frame variables
/// y = (t1·F, t2·F, n·F) = Rᵀ F, R = (t1, t2, n) (`frame`), written as rows of
/// A y + s = b, s ≥ 0 (Clarabel's form): for joint k, row 2k is
/// (J e_k)ᵀ R y + s = τ_max,k and row 2k + 1 is −(J e_k)ᵀ R y + s = τ_max,k, so that
/// |(Jᵀ F)_k| ≤ τ_max,k. `a[r][j]` is the coefficient of y_j in row r, `b[r]` its
/// right-hand side. A contact without a leg (or in swing) gets inactive rows: zero
/// coefficients and b = 1 (a constant interior slack, as the swing rows of the
/// limits). Shared by every program that keeps the torque limits.
pub fn torque_rows(
    leg: Option<&Leg>,
    frame: &Matrix3<f64>,
    a: &mut [[f64; 3]; TORQUE_ROWS],
    b: &mut [f64; TORQUE_ROWS],
) {
    match leg {
        Some(leg) => {
            // Column k of Rᵀ J is Rᵀ (J e_k): the coefficients of y in (J e_k)ᵀ R y.
            let rj = frame.tr_mul(&leg.jacobian);
            for k in 0..3 {
                for j in 0..3 {
                    a[2 * k][j] = rj[(j, k)];
                    a[2 * k + 1][j] = -rj[(j, k)];
                }
                b[2 * k] = leg.torque_max[k];
                b[2 * k + 1] = leg.torque_max[k];
            }
        }
        None => {
            *a = [[0.0; 3]; TORQUE_ROWS];
            *b = [1.0; TORQUE_ROWS];
        }
    }
}

/// The contact frame R = (t1, t2, n) of normal `n` ([`tangents`]), as columns: the
/// allocator's variables are y = Rᵀ F.
pub fn frame(n: &Vector3<f64>) -> Matrix3<f64> {
    let (t1, t2) = tangents(n);
    Matrix3::from_columns(&[t1, t2, *n])
}

/// Two unit tangents t1, t2 with (t1, t2, n) a right-handed orthonormal frame,
/// continuous except at n = −z (Duff et al., "Building an orthonormal basis,
/// revisited", 2017).
pub fn tangents(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vector3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vector3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangents_are_orthonormal() {
        for n in [
            Vector3::z(),
            -Vector3::z(),
            Vector3::x(),
            Vector3::new(0.3, -0.5, 0.8).normalize(),
        ] {
            let (t1, t2) = tangents(&n);
            assert!(t1.dot(&t2).abs() < 1e-15 && t1.dot(&n).abs() < 1e-15 && t2.dot(&n).abs() < 1e-15);
            assert!((t1.norm() - 1.0).abs() < 1e-15 && (t2.norm() - 1.0).abs() < 1e-15);
            assert!((t1.cross(&t2) - n).norm() < 1e-15);
        }
    }

    #[test]
    fn pulling_force_is_outside_and_finite() {
        let c = Contact::at("x", Vector3::zeros()).unwrap();
        let f = Vector3::new(1.0, 0.0, -5.0);
        assert!(violation(&c, &f) > 0.0);
        assert_eq!(utilization(&c, &f), UTILIZATION_CAP);
        let k = clip(&c, &f);
        assert_eq!(k, Vector3::zeros());
    }

    /// A 3-joint leg with real lever arms: the clip keeps cone, f_max and every joint.
    #[test]
    fn clip_keeps_cone_limits_and_torques() {
        let mut c = Contact::at("x", Vector3::zeros()).unwrap();
        c.normal = Vector3::new(0.1, -0.2, 1.0).normalize();
        c.mu = 0.6;
        c.normal_min = 2.0;
        c.normal_max = 150.0;
        let j = Matrix3::new(0.0, -0.12, 0.05, 0.18, 0.0, 0.0, 0.0, 0.15, 0.1);
        c.leg = Some(Leg::new(j, Vector3::new(4.0, 5.0, 3.0)));
        let mut worst: f64 = 0.0;
        for k in 0..200 {
            let a = k as f64 * 0.37;
            let f = Vector3::new(
                60.0 * a.sin(),
                40.0 * (1.3 * a).cos(),
                10.0 + 100.0 * (0.7 * a).sin().abs(),
            );
            let g = clip(&c, &f);
            // Inside the cone and below f_max whatever happened to f_min.
            let (fn_, ft) = split(&c, &g);
            assert!(ft.norm() <= c.usable_mu() * fn_ + 1e-12 && fn_ <= c.normal_max + 1e-12);
            let tv = torque_violation(&c, &g).unwrap();
            assert!(tv <= 1e-12, "{tv}");
            worst = worst.max(torque_violation(&c, &f).unwrap());
        }
        assert!(worst > 1.0, "the sample exceeded the limits: {worst}");
    }

    /// The rows say the same as the torques: a y + s = b with s = τ_max ∓ (Jᵀ F)_k.
    #[test]
    fn torque_rows_are_the_joint_torques_in_contact_frame() {
        let n = Vector3::new(0.3, -0.5, 0.8).normalize();
        let r = frame(&n);
        let j = Matrix3::new(0.0, -0.12, 0.05, 0.18, 0.0, 0.0, 0.0, 0.15, 0.1);
        let leg = Leg::new(j, Vector3::new(4.0, 5.0, 3.0));
        let (mut a, mut b) = ([[0.0; 3]; TORQUE_ROWS], [0.0; TORQUE_ROWS]);
        torque_rows(Some(&leg), &r, &mut a, &mut b);
        let f = Vector3::new(3.0, -7.0, 30.0);
        let y = r.transpose() * f;
        let t = j.tr_mul(&f);
        for k in 0..3 {
            let ay = |row: &[f64; 3]| row[0] * y.x + row[1] * y.y + row[2] * y.z;
            assert!((ay(&a[2 * k]) - t[k]).abs() < 1e-12);
            assert!((ay(&a[2 * k + 1]) + t[k]).abs() < 1e-12);
            assert_eq!(b[2 * k], leg.torque_max[k]);
        }
        torque_rows(None, &r, &mut a, &mut b);
        assert_eq!((a, b), ([[0.0; 3]; TORQUE_ROWS], [1.0; TORQUE_ROWS]));
    }
}
