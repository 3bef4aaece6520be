//! # helicoid-node — the helicoid command-line tool and real-time node
//!
//! The binary `helicoid` wires the pure math ([`helicoid`], [`helicoid_qp`]) to files
//! and, in later modules, to iceoryx2 and ROS 2. `helicoid solve SCENARIO` runs one
//! allocation offline:
//!
//! ```
//! use helicoid_node::{scenario::Scenario, solve::solve};
//! let s = Scenario::from_yaml("wrench: {force: [0, 0, 30]}\ncontacts:\n  - {name: a, position: [0.3, 0, 0]}\n  - {name: b, position: [-0.3, 0.2, 0]}\n  - {name: c, position: [-0.3, -0.2, 0]}\n").unwrap();
//! let out = solve(&s).unwrap();
//! assert_eq!(out.status, "fast_path");
//! assert!((out.forces.iter().map(|f| f[2]).sum::<f64>() - 30.0).abs() < 1e-9);
//! ```

#![warn(missing_docs)]

pub mod config;
pub mod controller;
pub mod counters;
pub mod error;
pub mod lifecycle;
pub mod live;
pub mod log_level;
pub mod node;
pub mod params;
pub mod reload;
pub mod result;
pub mod ros;
pub mod ros_args;
pub mod ros_config;
pub mod ros_names;
pub mod rt;
pub mod scenario;
pub mod sim_time;
pub mod solve;
pub mod stats;
pub mod wake;
