//! Shared fixtures: hexapod stance sets, terrain normals, feasible-by-construction demands.
#![allow(dead_code)]

use helicoid::{Contact, ContactSet, Forces, Wrench};
use nalgebra::{Rotation3, Vector3};

pub const CAP: usize = 8;

/// Hexapod feet (m, body frame).
pub const HEXAPOD: [[f64; 3]; 6] = [
    [0.25, 0.15, -0.12],
    [0.0, 0.2, -0.12],
    [-0.25, 0.15, -0.12],
    [0.25, -0.15, -0.12],
    [0.0, -0.2, -0.12],
    [-0.25, -0.15, -0.12],
];

/// The hexapod standing on flat ground (normals +z), μ per foot, normal force in
/// [`normal_min`, 150] N.
pub fn hexapod_with_mu(mu: [f64; 6], normal_min: f64) -> ContactSet<CAP> {
    let mut set = ContactSet::new();
    for (p, m) in HEXAPOD.iter().zip(mu) {
        let mut c = Contact::at("foot", Vector3::from(*p)).unwrap();
        c.mu = m;
        c.normal_min = normal_min;
        c.normal_max = 150.0;
        set.push(c).unwrap();
    }
    set
}

/// Contacts at `points` with normals tilted by `tilt` (rad) about `axis`, limits
/// [fmin, fmax] N and friction `mu`.
pub fn contacts(
    points: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    mu: &[f64],
    fmin: f64,
    fmax: f64,
) -> ContactSet<CAP> {
    let mut set = ContactSet::new();
    for i in 0..points.len() {
        let mut c = Contact::at("foot", points[i]).unwrap();
        c.normal = normals[i];
        c.mu = mu[i];
        c.normal_min = fmin;
        c.normal_max = fmax;
        set.push(c).unwrap();
    }
    set
}

/// A slope normal: +z tilted by `angle` rad about the horizontal axis at `heading`.
pub fn slope_normal(angle: f64, heading: f64) -> Vector3<f64> {
    let axis = Vector3::new(heading.cos(), heading.sin(), 0.0);
    Rotation3::new(axis * angle) * Vector3::z()
}

/// A force strictly inside contact i's cone and limits: normal part `frac_n` of the
/// way from f_min to f_max, tangential part `frac_t` of the cone radius at angle `phi`.
pub fn inside_force(c: &Contact, frac_n: f64, frac_t: f64, phi: f64) -> Vector3<f64> {
    let (t1, t2) = helicoid_qp::cone::tangents(&c.normal);
    let fn_ = c.normal_min + frac_n * (c.normal_max - c.normal_min);
    let ft = frac_t * c.usable_mu() * fn_;
    c.normal * fn_ + (t1 * phi.cos() + t2 * phi.sin()) * ft
}

pub fn max_rel_residual(set: &ContactSet<CAP>, f: &Forces<CAP>, w: &Wrench) -> f64 {
    let r = set.resultant(f) - *w;
    let scale = set
        .iter()
        .zip(f)
        .map(|(c, v)| v.norm() * (1.0 + c.position.norm()))
        .sum::<f64>()
        .max(w.max_abs())
        .max(1.0);
    r.max_abs() / scale
}
