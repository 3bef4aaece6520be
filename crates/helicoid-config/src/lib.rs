//! # helicoid-config — helicoid's configuration types, without ROS or iceoryx2
//!
//! The parts of the configuration that the node (`legs.defaults` in
//! `helicoid_node::config`) and the offline tool (`defaults` of a `helicoid solve`
//! scenario, `helicoid_solve::scenario`) share: the friction and limits every contact
//! gets unless it overrides them. Depends on the core crate, nalgebra and serde only.
//!
//! [`schema`] is the one table of the node's configuration fields (name, type, unit,
//! range, live or restart-only, doc line) from which the node derives its validation, its
//! restart check, its ROS 2 parameters and docs/configuration.md's field table;
//! [`control`] holds `control.trigger` (serde and thiserror, plus serde_norway for the
//! table's checks on YAML trees).
//!
//! ```
//! use helicoid_config::{first_duplicate_name, ContactDefaults};
//! let d = ContactDefaults::default();
//! assert_eq!((d.mu, d.normal_max), (0.6, 150.0));
//! let c = d
//!     .contact(0, helicoid::Name::new("lf").unwrap(), nalgebra::Vector3::zeros(), nalgebra::Vector3::z(), true, [Some(0.4), None, None, None])
//!     .unwrap();
//! assert_eq!((c.mu, c.friction_safety), (0.4, 0.9));
//! assert_eq!(first_duplicate_name(["a", "b", "a"]), Some(2));
//! ```

#![warn(missing_docs)]

pub mod contact;
pub mod control;
pub mod schema;

pub use contact::{first_duplicate_name, ContactDefaults, Overrides};
