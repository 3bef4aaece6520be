//! # helicoid — the helicoidal equilibrating force field
//!
//! The mathematical core of the helicoid force-allocation controller: pure math on
//! nalgebra, no I/O, no heap allocation in per-tick calls.
//!
//! A walking robot standing on n feet (point contacts, three force components each)
//! must produce a body wrench w = (Q, T) with its foot forces: G q = w, six equations
//! in 3n unknowns. The minimum-norm solution is the *equilibrating force field* of
//! V. R. Kumar and K. J. Waldron, "Force Distribution in Closed Kinematic Chains",
//! IEEE J. Robotics and Automation, 1988: a helicoidal vector field
//! F_i = Q/n + ω × (r_i − r̄) with no interaction components,
//! (F_i − F_j)·(r_i − r_j) = 0. Everything else is an interaction field with zero net
//! wrench ([`interaction`]).
//!
//! ## Conventions
//! - F_i is the force the **ground exerts on the robot** at contact i, N.
//! - w = (Q, T) is the net force Q and the net moment T **about the frame origin**
//!   that the contact forces must exert on the body: Σ F_i = Q, Σ r_i × F_i = T.
//! - Positions, normals and the wrench are expressed in **one body-fixed frame**.
//! - Normals point out of the ground into the foot; a pushing foot has n_i·F_i > 0.
//!
//! ```
//! use helicoid::{Contact, ContactSet, EquilibratingOperator, Forces, Wrench};
//! use nalgebra::Vector3;
//!
//! // A hexapod standing, body weight 196.2 N carried by six feet.
//! let feet = [[0.25, 0.15, -0.12], [0.0, 0.2, -0.12], [-0.25, 0.15, -0.12],
//!             [0.25, -0.15, -0.12], [0.0, -0.2, -0.12], [-0.25, -0.15, -0.12]];
//! let mut set: ContactSet = ContactSet::new();
//! for p in feet {
//!     set.push(Contact::at("foot", Vector3::from(p))?)?;
//! }
//! let w = Wrench::new(Vector3::new(0.0, 0.0, 196.2), Vector3::zeros());
//! let op = EquilibratingOperator::new(&set);
//! let mut f: Forces = [Vector3::zeros(); 8];
//! let field = op.field(&w, &mut f)?;
//! assert!((f[0].z - 32.7).abs() < 1e-9); // 196.2 N / 6
//! assert_eq!(field.stance_count, 6);
//! # Ok::<(), helicoid::InputError>(())
//! ```

#![warn(missing_docs)]

pub mod contact;
pub mod field;
pub mod interaction;
pub mod status;

pub use contact::{
    Contact, ContactSet, Forces, InputError, Leg, Name, Quantity, Site, Wrench, DEFAULT_CAPACITY, FORCE_LIMIT,
    FRICTION_SAFETY_MIN, JACOBIAN_LIMIT, JOINT_TORQUE_LIMIT, JOINT_TORQUE_MIN, MU_LIMIT, MU_MIN, POSITION_LIMIT,
    TORQUE_LIMIT,
};
pub use field::{
    equilibrating_field, EquilibratingField, EquilibratingOperator, Screw, Solvability, Unreachable, CONDITION_LIMIT,
    LENGTH_TOLERANCE,
};
pub use status::Status;
