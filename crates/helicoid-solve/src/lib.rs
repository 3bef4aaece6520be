//! # helicoid-solve — `helicoid solve`, the offline tool
//!
//! One allocation of a scenario file (a wrench and a contact set in YAML or JSON,
//! [`scenario`]), by the node's allocator, printed as a table or as JSON ([`solve`]). The
//! `helicoid` binary of `helicoid-node` runs it as `helicoid solve SCENARIO [--json]`; this
//! crate depends on neither RustDDS/ros2-client nor iceoryx2, so the tool and its fuzz target
//! build without them.
//!
//! ```
//! use helicoid_solve::{scenario::Scenario, solve::solve};
//! let s = Scenario::from_yaml("wrench: {force: [0, 0, 30]}\ncontacts:\n  - {name: a, position: [0.3, 0, 0]}\n  - {name: b, position: [-0.3, 0.2, 0]}\n  - {name: c, position: [-0.3, -0.2, 0]}\n").unwrap();
//! let out = solve(&s).unwrap();
//! assert_eq!(out.status, "fast_path");
//! assert!((out.forces.iter().map(|f| f[2]).sum::<f64>() - 30.0).abs() < 1e-9);
//! ```

#![warn(missing_docs)]

pub mod scenario;
pub mod solve;
