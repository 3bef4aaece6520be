//! # helicoid-node — the helicoid command-line tool and real-time node
//!
//! The binary `helicoid` wires the pure math ([`helicoid`], [`helicoid_qp`]) to files
//! and, in later modules, to iceoryx2 and ROS 2. Its `helicoid solve SCENARIO`, one
//! allocation offline, is the crate [`helicoid_solve`] (no DDS, no iceoryx2).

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
pub mod sim_time;
pub mod stats;
pub mod wake;
