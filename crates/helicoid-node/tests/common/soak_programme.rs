//! The soak programme's synthetic hexapod (see `examples/soak_publisher.rs`): a 25.3 s
//! cycle of gaits, slopes, friction and wrenches as `ContactState` samples. Shared by
//! the soak publisher and the tests that replay the programme.
#![allow(dead_code)]

use helicoid_ipc::{ContactSample, ContactState};
use std::f64::consts::PI;

/// Feet of the reference hexapod, payload order lf, lm, lr, rf, rm, rr (m, body frame).
const FEET: [[f64; 3]; 6] = helicoid_ipc::HEXAPOD_FEET;
const FOOT_Z: f64 = FEET[0][2];
const G: f64 = 9.81;

/// What a generated sample exercised (counted in the report).
#[derive(Clone, Copy)]
pub struct Shape {
    pub stance: usize,
    pub phase: &'static str,
    pub beyond_cones: bool,
    pub mu_override: bool,
}

pub const PHASES: [(&str, f64); 7] = [
    ("stand", 3.0),
    ("tripod", 5.0),
    ("ripple", 5.0),
    ("wave", 5.0),
    ("slope", 4.0),
    ("ice", 3.0),
    ("two_feet", 0.3),
];

fn stance_of(phase: &str, tp: f64) -> [bool; 6] {
    let all = [true; 6];
    match phase {
        "stand" | "ice" => all,
        "tripod" => {
            // 300 ms half cycles; the first 30 ms of each on all six feet.
            let half = (tp / 0.3).floor() as u64;
            if tp - half as f64 * 0.3 < 0.03 {
                return all;
            }
            let a = half.is_multiple_of(2); // A = lf, lr, rm; B = lm, rf, rr
            [a, !a, a, !a, a, !a]
        }
        "ripple" => {
            // Two feet (one per side) in swing, the pair changing every 250 ms.
            const PAIRS: [(usize, usize); 3] = [(0, 4), (2, 3), (1, 5)];
            let (i, j) = PAIRS[(tp / 0.25).floor() as usize % 3];
            let mut s = all;
            s[i] = false;
            s[j] = false;
            s
        }
        "wave" => {
            const ORDER: [usize; 6] = [2, 1, 0, 5, 4, 3];
            let mut s = all;
            s[ORDER[(tp / 0.2).floor() as usize % 6]] = false;
            s
        }
        "slope" => {
            if tp < 2.0 {
                all
            } else {
                stance_of("tripod", tp - 2.0)
            }
        }
        _ => [true, false, false, false, false, true], // two diagonal feet: lf, rr
    }
}

/// Fills `s` (contacts, wrench) for time `t` s since publishing began; `mass` in kg.
pub fn generate(t: f64, mass: f64, s: &mut ContactState) -> Shape {
    let cycle: f64 = PHASES.iter().map(|p| p.1).sum();
    let mut tc = t % cycle;
    let mut phase = PHASES[0].0;
    for (name, d) in PHASES {
        if tc < d {
            phase = name;
            break;
        }
        tc -= d;
    }
    let stance = stance_of(phase, tc);
    let wave = |period: f64, off: f64| (2.0 * PI * t / period + off).sin();

    // Ground plane z = FOOT_Z + gx x + gy y: tilt up to 15°, direction turning once a minute.
    let tilt = (15f64).to_radians() * wave(47.0, 0.0).powi(2);
    let dir = 2.0 * PI * t / 60.0;
    let (gx, gy) = (tilt.tan() * dir.cos(), tilt.tan() * dir.sin());

    s.contact_count = 6;
    let mut mu_override = false;
    for (i, xy) in FEET.iter().enumerate() {
        let fi = i as f64;
        // Stance feet drift back and forth as the body walks over them.
        let x = xy[0] + 0.03 * wave(0.6, fi);
        let y = xy[1] + 0.01 * wave(0.9, 2.0 * fi);
        let z = FOOT_Z + gx * x + gy * y;
        // Per-foot unevenness of ±3°.
        let bump = (3f64).to_radians();
        let n = [
            -gx + bump * wave(7.0 + fi, fi),
            -gy + bump * wave(5.0 + fi, 3.0 * fi),
            1.0,
        ];
        let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let mut c = ContactSample::stance([x, y, z], [n[0] / norm, n[1] / norm, n[2] / norm]);
        if !stance[i] {
            c = ContactSample {
                in_contact: 0,
                position: [x, y, z + 0.05],
                ..c
            };
        }
        let mu = match phase {
            "stand" => None,
            "ice" if i == 1 || i == 4 => Some(0.1),
            "slope" => Some(0.45 + 0.15 * wave(11.0, fi).abs()),
            _ => Some(0.625 + 0.275 * wave(13.0 + 2.0 * fi, fi)),
        };
        if let Some(mu) = mu {
            c.has_mu = 1;
            c.mu = mu;
            mu_override = true;
        }
        s.contacts[i] = c;
    }
    for c in s.contacts.iter_mut().skip(6) {
        *c = ContactSample::ZERO;
    }

    let mg = mass * G;
    // A 0.9 m g lateral shove for 400 ms every 9 s, alternating sides: beyond every cone.
    let shove_k = (t / 9.0).floor();
    let shove = t - shove_k * 9.0 < 0.4 && t > 1.0;
    let shove_y = if shove {
        0.9 * mg * if (shove_k as u64).is_multiple_of(2) { 1.0 } else { -1.0 }
    } else {
        0.0
    };
    s.wrench_force = [
        0.15 * mg * wave(3.7, 0.0),
        0.2 * mg * wave(5.3, 1.0) + shove_y,
        mg * (1.0 + 0.15 * wave(2.9, 2.0)),
    ];
    s.wrench_torque = [
        0.02 * mg * wave(4.1, 0.5),
        0.03 * mg * wave(6.7, 1.5),
        0.01 * mg * wave(3.1, 2.5),
    ];
    Shape {
        stance: stance.iter().filter(|&&b| b).count(),
        phase,
        beyond_cones: shove,
        mu_override,
    }
}
