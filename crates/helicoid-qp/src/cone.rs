//! The friction cone and normal-force limits of one contact: membership, friction
//! utilisation, clipping, and a tangent basis. All real-time safe.
//!
//! ```
//! use helicoid::Contact;
//! use helicoid_qp::cone;
//! use nalgebra::Vector3;
//!
//! let mut c = Contact::at("lf", Vector3::zeros())?;
//! c.mu = 0.5;
//! c.normal_max = 100.0;
//! let f = Vector3::new(10.0, 0.0, 40.0); // ‖F_t‖ = 10 ≤ 0.5 · 40
//! assert!(cone::violation(&c, &f) <= 0.0);
//! assert!((cone::utilization(&c, &f) - 0.5).abs() < 1e-12);
//! let clipped = cone::clip(&c, &Vector3::new(50.0, 0.0, 40.0));
//! assert!((clipped - Vector3::new(20.0, 0.0, 40.0)).norm() < 1e-12);
//! # Ok::<(), helicoid::InputError>(())
//! ```

use helicoid::Contact;
use nalgebra::Vector3;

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

/// The nearest-in-spirit force inside the cone and limits: the normal component
/// clamped to [f_min, f_max], the tangential part scaled down to μ s F_n.
pub fn clip(c: &Contact, f: &Vector3<f64>) -> Vector3<f64> {
    let (fn_, ft) = split(c, f);
    let fn_ = fn_.clamp(c.normal_min, c.normal_max);
    let t = ft.norm();
    let cap = c.usable_mu() * fn_;
    let ft = if t > cap && t > 0.0 { ft * (cap / t) } else { ft };
    c.normal * fn_ + ft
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
}
