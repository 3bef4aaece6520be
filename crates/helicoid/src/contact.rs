//! Contacts, contact sets of fixed capacity, the body wrench, and input validation.
//!
//! Every value that enters the math passes through this module's checks once: a
//! [`ContactSet`] only ever holds finite, bounded positions, unit normals and
//! consistent friction and force limits, so the per-tick code needs no checks of its
//! own beyond the wrench.
//!
//! ```
//! use helicoid::{Contact, ContactSet, Wrench};
//! use nalgebra::Vector3;
//!
//! let mut set: ContactSet = ContactSet::new();
//! set.push(Contact::at("lf", Vector3::new(0.25, 0.15, -0.12))?)?;
//! assert_eq!(set.len(), 1);
//! // A zero normal is refused with an error that names the contact and the field.
//! let err = set.set_pose(0, Vector3::zeros(), Vector3::zeros()).unwrap_err();
//! assert_eq!(err.to_string(), "contact 0: normal is zero or too short to normalise");
//! let w = Wrench::new(Vector3::new(0.0, 0.0, 196.2), Vector3::zeros());
//! assert!(w.validate().is_ok());
//! # Ok::<(), helicoid::InputError>(())
//! ```

use core::fmt;
use nalgebra::{Matrix3, Vector3};

/// Default compile-time capacity of a [`ContactSet`]: eight contacts.
pub const DEFAULT_CAPACITY: usize = 8;

/// Largest accepted |coordinate| of a contact position, m. Positions are in the body
/// frame, so anything beyond this is corrupt input rather than a robot.
pub const POSITION_LIMIT: f64 = 1.0e5;
/// Largest accepted |component| of a force (wrench force, normal-force limits), N.
pub const FORCE_LIMIT: f64 = 1.0e8;
/// Largest accepted |component| of a moment, N·m.
pub const TORQUE_LIMIT: f64 = 1.0e13;
/// Largest accepted friction coefficient. Real contacts stay below about 2; a larger
/// value is a configuration mistake, not a very sticky floor.
pub const MU_LIMIT: f64 = 10.0;
/// Smallest accepted friction coefficient. Lubricated steel and wet ice stay above
/// about 0.01; below this a value is corrupt, and it would make the friction
/// utilisation ‖F_t‖/(μ s F_n) of numerically zero tangential forces meaningless.
pub const MU_MIN: f64 = 1.0e-3;
/// Smallest accepted friction safety factor s (the usable cone is μ·s).
pub const FRICTION_SAFETY_MIN: f64 = 1.0e-2;
/// A normal shorter than this (before normalisation) is refused as zero.
pub const NORMAL_MIN_NORM: f64 = 1.0e-6;
/// Longest contact name, bytes of UTF-8.
pub const NAME_CAPACITY: usize = 23;
/// Largest accepted |entry| of a leg Jacobian, m (an entry is a lever arm: joint torque
/// per unit foot force). Real legs stay below a few metres; beyond this it is corrupt.
pub const JACOBIAN_LIMIT: f64 = 100.0;
/// Largest accepted joint-torque limit, N·m.
pub const JOINT_TORQUE_LIMIT: f64 = 1.0e6;
/// Smallest accepted joint-torque limit, N·m. Below it a limit is corrupt (a subnormal one
/// made the torque utilisation |τ|/τ_max infinite: found by fuzzing).
pub const JOINT_TORQUE_MIN: f64 = 1.0e-6;

/// The quantity an [`InputError`] is about. `Display` gives the configuration key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Contact position, m.
    Position,
    /// Contact surface normal.
    Normal,
    /// Friction coefficient μ.
    Mu,
    /// Friction safety factor s.
    FrictionSafety,
    /// Lower normal-force limit, N.
    NormalMin,
    /// Upper normal-force limit, N.
    NormalMax,
    /// Net force of the wrench, N.
    Force,
    /// Net moment of the wrench, N·m.
    Torque,
    /// Contact name.
    Name,
    /// A force vector handed to [`crate::EquilibratingOperator::decompose`].
    Forces,
    /// A leg Jacobian (foot velocity per joint velocity), m.
    Jacobian,
    /// Per-joint torque limit τ_max, N·m.
    JointTorqueMax,
}

impl Quantity {
    /// The configuration key of this field, as written in scenario and config files.
    pub const fn key(self) -> &'static str {
        match self {
            Quantity::Position => "position",
            Quantity::Normal => "normal",
            Quantity::Mu => "mu",
            Quantity::FrictionSafety => "friction_safety",
            Quantity::NormalMin => "normal_min",
            Quantity::NormalMax => "normal_max",
            Quantity::Force => "force",
            Quantity::Torque => "torque",
            Quantity::Name => "name",
            Quantity::Forces => "forces",
            Quantity::Jacobian => "jacobian",
            Quantity::JointTorqueMax => "torque_max",
        }
    }
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}

/// Where an [`InputError`] was found: a contact index or the body wrench.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Site {
    /// Contact with this index in its set.
    Contact(usize),
    /// The body wrench.
    Wrench,
}

impl fmt::Display for Site {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Site::Contact(i) => write!(f, "contact {i}"),
            Site::Wrench => f.write_str("wrench"),
        }
    }
}

/// Invalid input. Small and `Copy`: it is returned from per-tick code without
/// allocating. `Display` names the site and the field.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum InputError {
    /// A value is NaN or infinite.
    #[error("{site}: {field} is not finite")]
    NonFinite {
        /// Where.
        site: Site,
        /// Which quantity.
        field: Quantity,
    },
    /// A finite value outside its documented range.
    #[error("{site}: {field} = {value:?} is outside [{min:?}, {max:?}]")]
    OutOfRange {
        /// Where.
        site: Site,
        /// Which quantity.
        field: Quantity,
        /// The offending value (the largest |component| for vectors).
        value: f64,
        /// Lowest accepted value.
        min: f64,
        /// Highest accepted value.
        max: f64,
    },
    /// A value that must be strictly positive (μ, the friction safety factor) is not.
    #[error("{site}: {field} = {value:?} must be greater than 0")]
    NotPositive {
        /// Where.
        site: Site,
        /// Which quantity.
        field: Quantity,
        /// The offending value.
        value: f64,
    },
    /// A surface normal of (nearly) zero length.
    #[error("{site}: normal is zero or too short to normalise")]
    ZeroNormal {
        /// Where.
        site: Site,
    },
    /// `normal_min` is greater than `normal_max`.
    #[error("{site}: normal_min = {min} N is greater than normal_max = {max} N")]
    LimitsInverted {
        /// Where.
        site: Site,
        /// The lower limit, N.
        min: f64,
        /// The upper limit, N.
        max: f64,
    },
    /// More contacts than the set's compile-time capacity.
    #[error("contacts: more than the capacity of {capacity} contacts")]
    TooManyContacts {
        /// The capacity.
        capacity: usize,
    },
    /// A contact index past the end of the set.
    #[error("contact {index}: no such contact (the set has {len})")]
    NoSuchContact {
        /// The index asked for.
        index: usize,
        /// Number of contacts in the set.
        len: usize,
    },
    /// A name longer than [`NAME_CAPACITY`] bytes.
    #[error("{site}: name is longer than {NAME_CAPACITY} bytes")]
    NameTooLong {
        /// Where.
        site: Site,
    },
    /// A force vector gives a non-zero force to a contact that is not in stance.
    #[error("{site}: forces has a non-zero force on a swing contact")]
    ForceOnSwingContact {
        /// Where.
        site: Site,
    },
}

impl InputError {
    /// Where the error is, when it is about one contact or the wrench.
    pub const fn site(&self) -> Option<Site> {
        match *self {
            InputError::NonFinite { site, .. }
            | InputError::OutOfRange { site, .. }
            | InputError::NotPositive { site, .. }
            | InputError::ZeroNormal { site }
            | InputError::LimitsInverted { site, .. }
            | InputError::NameTooLong { site }
            | InputError::ForceOnSwingContact { site } => Some(site),
            InputError::TooManyContacts { .. } | InputError::NoSuchContact { .. } => None,
        }
    }

    /// The message without its site, for a caller that names the place itself
    /// (`"mu = 0.0 must be greater than 0"`). Allocates: not for the tick.
    pub fn without_site(&self) -> String {
        let text = self.to_string();
        match self.site() {
            Some(site) => text
                .strip_prefix(&format!("{site}: "))
                .map(str::to_owned)
                .unwrap_or(text),
            None => text,
        }
    }
}

/// A contact name of fixed capacity ([`NAME_CAPACITY`] bytes of UTF-8), `Copy` and
/// allocation-free.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Name {
    len: u8,
    bytes: [u8; NAME_CAPACITY],
}

impl Name {
    /// A name from a string; `None` when it is longer than [`NAME_CAPACITY`] bytes.
    pub fn new(s: &str) -> Option<Name> {
        let b = s.as_bytes();
        if b.len() > NAME_CAPACITY {
            return None;
        }
        let mut bytes = [0u8; NAME_CAPACITY];
        bytes[..b.len()].copy_from_slice(b);
        Some(Name {
            len: b.len() as u8,
            bytes,
        })
    }

    /// The name as a string slice.
    pub fn as_str(&self) -> &str {
        // Only ever built from a whole &str, so the bytes are valid UTF-8.
        core::str::from_utf8(&self.bytes[..self.len as usize]).unwrap_or("")
    }
}

impl fmt::Debug for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

impl fmt::Display for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One point contact between a foot and the ground, in the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Name of the foot, for reports and messages.
    pub name: Name,
    /// Contact position r_i, m, body frame; each |component| ≤ [`POSITION_LIMIT`].
    pub position: Vector3<f64>,
    /// Outward surface normal n_i (pointing from the ground into the foot), body
    /// frame. Any non-zero length on input; stored normalised.
    pub normal: Vector3<f64>,
    /// Coulomb friction coefficient μ_i, in [[`MU_MIN`], [`MU_LIMIT`]].
    pub mu: f64,
    /// Friction safety factor s in [[`FRICTION_SAFETY_MIN`], 1]: the usable cone is μ·s.
    pub friction_safety: f64,
    /// Lowest normal force while in stance, N, in [0, normal_max].
    pub normal_min: f64,
    /// Highest normal force while in stance, N, in [normal_min, [`FORCE_LIMIT`]].
    pub normal_max: f64,
    /// Stance flag: `true` while the foot is on the ground and may carry load.
    pub in_contact: bool,
    /// The leg behind the foot, when its joint-torque limits are to be kept: the
    /// allocation then keeps |τ_k| ≤ τ_max,k for τ = −Jᵀ F. `None`: no torque limit.
    pub leg: Option<Leg>,
}

/// A leg's Jacobian and motor limits. The joint torques that hold a ground reaction F at
/// the foot are τ = −Jᵀ F; the allocation keeps each |τ_k| ≤ τ_max,k, which is two linear
/// inequalities per joint on F.
///
/// ```
/// use helicoid::Leg;
/// use nalgebra::{Matrix3, Vector3};
///
/// let leg = Leg::new(Matrix3::identity() * 0.1, Vector3::repeat(5.0));
/// let f = Vector3::new(0.0, 0.0, 30.0);
/// assert_eq!(leg.joint_torques(&f), Vector3::new(0.0, 0.0, -3.0));
/// assert!((leg.torque_utilization(&f) - 0.6).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    /// J, body frame: foot velocity = J q̇ (rows x, y, z; one column per joint), m; each
    /// |entry| ≤ [`JACOBIAN_LIMIT`]. A singular J (a straight leg) is valid.
    pub jacobian: Matrix3<f64>,
    /// Torque limit of each joint τ_max,k, N·m, in [[`JOINT_TORQUE_MIN`], [`JOINT_TORQUE_LIMIT`]].
    pub torque_max: Vector3<f64>,
}

impl Leg {
    /// A leg from its Jacobian and its joints' torque limits (unchecked: a contact's
    /// validation checks it).
    pub const fn new(jacobian: Matrix3<f64>, torque_max: Vector3<f64>) -> Leg {
        Leg { jacobian, torque_max }
    }

    /// The joint torques τ = −Jᵀ F that hold the ground reaction `force`, N·m.
    /// Real-time safe.
    #[inline]
    pub fn joint_torques(&self, force: &Vector3<f64>) -> Vector3<f64> {
        -(self.jacobian.tr_mul(force))
    }

    /// max_k |τ_k| / τ_max,k for the torques that hold `force`: 1 at a limit. Real-time
    /// safe.
    #[inline]
    pub fn torque_utilization(&self, force: &Vector3<f64>) -> f64 {
        self.joint_torques(force).abs().component_div(&self.torque_max).max()
    }

    /// Checks the Jacobian and the limits. `site` only labels the error.
    pub fn validate(&self, site: Site) -> Result<(), InputError> {
        if !self.jacobian.iter().all(|x| x.is_finite()) {
            return Err(InputError::NonFinite {
                site,
                field: Quantity::Jacobian,
            });
        }
        let value = self.jacobian.amax();
        if value > JACOBIAN_LIMIT {
            return Err(InputError::OutOfRange {
                site,
                field: Quantity::Jacobian,
                value,
                min: -JACOBIAN_LIMIT,
                max: JACOBIAN_LIMIT,
            });
        }
        for &t in self.torque_max.iter() {
            check_positive(site, Quantity::JointTorqueMax, t, JOINT_TORQUE_MIN, JOINT_TORQUE_LIMIT)?;
        }
        Ok(())
    }
}

impl Contact {
    /// A stance contact at `position` with the defaults: normal +z, μ 0.5, safety 1,
    /// normal force in [0, 1e4] N. Fails only on a bad name or position.
    pub fn at(name: &str, position: Vector3<f64>) -> Result<Contact, InputError> {
        let site = Site::Contact(0);
        let name = Name::new(name).ok_or(InputError::NameTooLong { site })?;
        check_vector(site, Quantity::Position, &position, POSITION_LIMIT)?;
        Ok(Contact {
            name,
            position,
            normal: Vector3::z(),
            mu: 0.5,
            friction_safety: 1.0,
            normal_min: 0.0,
            normal_max: 1.0e4,
            in_contact: true,
            leg: None,
        })
    }

    /// The usable friction coefficient μ·s of the cone the allocator enforces.
    #[inline]
    pub fn usable_mu(&self) -> f64 {
        self.mu * self.friction_safety
    }

    /// Checks every field and returns the contact with its normal normalised.
    /// `index` only labels the error.
    pub fn validated(mut self, index: usize) -> Result<Contact, InputError> {
        let site = Site::Contact(index);
        check_vector(site, Quantity::Position, &self.position, POSITION_LIMIT)?;
        self.normal = unit_normal(site, &self.normal)?;
        check_positive(site, Quantity::Mu, self.mu, MU_MIN, MU_LIMIT)?;
        check_positive(
            site,
            Quantity::FrictionSafety,
            self.friction_safety,
            FRICTION_SAFETY_MIN,
            1.0,
        )?;
        check_scalar(site, Quantity::NormalMin, self.normal_min, 0.0, FORCE_LIMIT)?;
        check_scalar(site, Quantity::NormalMax, self.normal_max, 0.0, FORCE_LIMIT)?;
        if self.normal_min > self.normal_max {
            return Err(InputError::LimitsInverted {
                site,
                min: self.normal_min,
                max: self.normal_max,
            });
        }
        if let Some(leg) = &self.leg {
            leg.validate(site)?;
        }
        Ok(self)
    }
}

/// The wrench w = (Q, T) that the contact forces must exert on the body: net force
/// Q and net moment T about the body-frame origin.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Wrench {
    /// Net force Q, N, body frame.
    pub force: Vector3<f64>,
    /// Net moment T about the frame origin, N·m, body frame.
    pub torque: Vector3<f64>,
}

impl Wrench {
    /// A wrench from its force and its moment about the origin.
    pub const fn new(force: Vector3<f64>, torque: Vector3<f64>) -> Wrench {
        Wrench { force, torque }
    }

    /// The zero wrench.
    pub fn zero() -> Wrench {
        Wrench::default()
    }

    /// Checks that both parts are finite and within [`FORCE_LIMIT`] and
    /// [`TORQUE_LIMIT`]. Real-time safe.
    #[inline]
    pub fn validate(&self) -> Result<(), InputError> {
        // `|x| ≤ limit` is false for NaN and ±∞, so this one test accepts exactly the
        // valid wrenches; the cold path finds which part fails, and how.
        let (f, t) = (&self.force, &self.torque);
        let valid = (f.x.abs() <= FORCE_LIMIT)
            & (f.y.abs() <= FORCE_LIMIT)
            & (f.z.abs() <= FORCE_LIMIT)
            & (t.x.abs() <= TORQUE_LIMIT)
            & (t.y.abs() <= TORQUE_LIMIT)
            & (t.z.abs() <= TORQUE_LIMIT);
        if valid {
            Ok(())
        } else {
            self.invalid()
        }
    }

    /// The error of a wrench that failed the test in `validate`: the first part
    /// (force, then torque) that is not finite or is out of range.
    #[cold]
    #[inline(never)]
    fn invalid(&self) -> Result<(), InputError> {
        check_vector(Site::Wrench, Quantity::Force, &self.force, FORCE_LIMIT)?;
        check_vector(Site::Wrench, Quantity::Torque, &self.torque, TORQUE_LIMIT)
    }

    /// Largest absolute component of either part.
    pub fn max_abs(&self) -> f64 {
        self.force.amax().max(self.torque.amax())
    }
}

impl core::ops::Sub for Wrench {
    type Output = Wrench;
    fn sub(self, o: Wrench) -> Wrench {
        Wrench::new(self.force - o.force, self.torque - o.torque)
    }
}

/// Contact forces F_i, N, body frame, indexed like the contacts of their set; zero
/// for swing contacts and past the end of the set.
pub type Forces<const N: usize = DEFAULT_CAPACITY> = [Vector3<f64>; N];

/// A set of up to `N` contacts (default [`DEFAULT_CAPACITY`]), stored inline: no heap.
/// Every stored contact has passed [`Contact::validated`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSet<const N: usize = DEFAULT_CAPACITY> {
    contacts: [Contact; N],
    len: usize,
}

impl<const N: usize> Default for ContactSet<N> {
    fn default() -> Self {
        Self::new()
    }
}

const EMPTY_CONTACT: Contact = Contact {
    name: Name {
        len: 0,
        bytes: [0; NAME_CAPACITY],
    },
    position: Vector3::new(0.0, 0.0, 0.0),
    normal: Vector3::new(0.0, 0.0, 1.0),
    mu: 0.5,
    friction_safety: 1.0,
    normal_min: 0.0,
    normal_max: 0.0,
    in_contact: false,
    leg: None,
};

impl<const N: usize> ContactSet<N> {
    /// The compile-time capacity `N`.
    pub const CAPACITY: usize = N;

    /// An empty set.
    pub const fn new() -> Self {
        ContactSet {
            contacts: [EMPTY_CONTACT; N],
            len: 0,
        }
    }

    /// A set holding `contacts` in order, each validated.
    pub fn from_contacts(contacts: &[Contact]) -> Result<Self, InputError> {
        let mut s = Self::new();
        for c in contacts {
            s.push(*c)?;
        }
        Ok(s)
    }

    /// Validates `contact` and appends it; returns its index. Real-time safe.
    pub fn push(&mut self, contact: Contact) -> Result<usize, InputError> {
        if self.len == N {
            return Err(InputError::TooManyContacts { capacity: N });
        }
        self.contacts[self.len] = contact.validated(self.len)?;
        self.len += 1;
        Ok(self.len - 1)
    }

    /// Removes every contact. Real-time safe.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Number of contacts, stance and swing.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` when the set holds no contact.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of contacts in stance.
    pub fn stance_count(&self) -> usize {
        self.iter().filter(|c| c.in_contact).count()
    }

    /// The contacts, in order.
    #[inline]
    pub fn as_slice(&self) -> &[Contact] {
        &self.contacts[..self.len]
    }

    /// Iterates over the contacts in order.
    pub fn iter(&self) -> core::slice::Iter<'_, Contact> {
        self.as_slice().iter()
    }

    /// Contact `index`.
    pub fn get(&self, index: usize) -> Option<&Contact> {
        self.as_slice().get(index)
    }

    /// Replaces contact `index` after validating it. Real-time safe.
    pub fn set(&mut self, index: usize, contact: Contact) -> Result<(), InputError> {
        self.check_index(index)?;
        self.contacts[index] = contact.validated(index)?;
        Ok(())
    }

    /// Sets the position and normal of contact `index` (the per-tick update from a
    /// state estimator). Real-time safe.
    pub fn set_pose(&mut self, index: usize, position: Vector3<f64>, normal: Vector3<f64>) -> Result<(), InputError> {
        self.check_index(index)?;
        let site = Site::Contact(index);
        check_vector(site, Quantity::Position, &position, POSITION_LIMIT)?;
        let normal = unit_normal(site, &normal)?;
        let c = &mut self.contacts[index];
        c.position = position;
        c.normal = normal;
        Ok(())
    }

    /// Sets the stance flag of contact `index`. Real-time safe.
    pub fn set_stance(&mut self, index: usize, in_contact: bool) -> Result<(), InputError> {
        self.check_index(index)?;
        self.contacts[index].in_contact = in_contact;
        Ok(())
    }

    /// Sets the normal-force range of contact `index` for this tick (a gait's load
    /// transfer: `normal_max` towards 0 before lift-off, up again after touchdown),
    /// replacing the configured one; checked as [`Contact::validated`] does. Real-time
    /// safe.
    pub fn set_normal_range(&mut self, index: usize, normal_min: f64, normal_max: f64) -> Result<(), InputError> {
        self.check_index(index)?;
        let site = Site::Contact(index);
        check_scalar(site, Quantity::NormalMin, normal_min, 0.0, FORCE_LIMIT)?;
        check_scalar(site, Quantity::NormalMax, normal_max, 0.0, FORCE_LIMIT)?;
        if normal_min > normal_max {
            return Err(InputError::LimitsInverted {
                site,
                min: normal_min,
                max: normal_max,
            });
        }
        let c = &mut self.contacts[index];
        c.normal_min = normal_min;
        c.normal_max = normal_max;
        Ok(())
    }

    /// Sets (or, with `None`, removes) the leg Jacobian and torque limits of contact
    /// `index` for this tick, after checking them. Real-time safe.
    pub fn set_leg(&mut self, index: usize, leg: Option<Leg>) -> Result<(), InputError> {
        self.check_index(index)?;
        if let Some(l) = &leg {
            l.validate(Site::Contact(index))?;
        }
        self.contacts[index].leg = leg;
        Ok(())
    }

    /// The net wrench (Σ F_i, Σ r_i × F_i) that `forces` exert, over stance contacts
    /// only. Real-time safe.
    pub fn resultant(&self, forces: &Forces<N>) -> Wrench {
        let mut w = Wrench::zero();
        for (c, f) in self.iter().zip(forces.iter()) {
            if c.in_contact {
                w.force += f;
                w.torque += c.position.cross(f);
            }
        }
        w
    }

    fn check_index(&self, index: usize) -> Result<(), InputError> {
        if index < self.len {
            Ok(())
        } else {
            Err(InputError::NoSuchContact { index, len: self.len })
        }
    }
}

pub(crate) fn check_scalar(site: Site, field: Quantity, v: f64, min: f64, max: f64) -> Result<(), InputError> {
    if !v.is_finite() {
        return Err(InputError::NonFinite { site, field });
    }
    if v < min || v > max {
        return Err(InputError::OutOfRange {
            site,
            field,
            value: v,
            min,
            max,
        });
    }
    Ok(())
}

/// A quantity that must be positive and within [min, max]: ≤ 0 is `NotPositive`,
/// NaN and ±∞ `NonFinite`, the rest outside the range `OutOfRange`.
fn check_positive(site: Site, field: Quantity, v: f64, min: f64, max: f64) -> Result<(), InputError> {
    if v.is_finite() && v <= 0.0 {
        return Err(InputError::NotPositive { site, field, value: v });
    }
    check_scalar(site, field, v, min, max)
}

#[inline]
pub(crate) fn check_vector(site: Site, field: Quantity, v: &Vector3<f64>, limit: f64) -> Result<(), InputError> {
    let value = v.x.abs().max(v.y.abs()).max(v.z.abs());
    if !(v.x.is_finite() && v.y.is_finite() && v.z.is_finite()) {
        return Err(InputError::NonFinite { site, field });
    }
    if value > limit {
        return Err(InputError::OutOfRange {
            site,
            field,
            value,
            min: -limit,
            max: limit,
        });
    }
    Ok(())
}

fn unit_normal(site: Site, n: &Vector3<f64>) -> Result<Vector3<f64>, InputError> {
    if !n.iter().all(|x| x.is_finite()) {
        return Err(InputError::NonFinite {
            site,
            field: Quantity::Normal,
        });
    }
    let len = n.norm();
    // |n| ≤ √3·max|n_k|, so a finite vector has a finite norm unless it is ~1e308.
    if !len.is_finite() || len < NORMAL_MIN_NORM {
        return Err(InputError::ZeroNormal { site });
    }
    Ok(n / len)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(x: f64) -> Contact {
        Contact::at("c", Vector3::new(x, 0.0, 0.0)).unwrap()
    }

    #[test]
    fn an_error_without_its_site() {
        let e = InputError::LimitsInverted {
            site: Site::Contact(2),
            min: 50.0,
            max: 10.0,
        };
        assert_eq!(e.site(), Some(Site::Contact(2)));
        assert_eq!(
            e.to_string(),
            "contact 2: normal_min = 50 N is greater than normal_max = 10 N"
        );
        assert_eq!(e.without_site(), "normal_min = 50 N is greater than normal_max = 10 N");
        let e = InputError::TooManyContacts { capacity: 8 };
        assert_eq!((e.site(), e.without_site()), (None, e.to_string()));
    }

    #[test]
    fn capacity_is_enforced() {
        let mut s: ContactSet<2> = ContactSet::new();
        s.push(c(0.0)).unwrap();
        s.push(c(1.0)).unwrap();
        assert_eq!(s.push(c(2.0)), Err(InputError::TooManyContacts { capacity: 2 }));
        assert_eq!(s.len(), 2);
    }

    #[test]
    fn normals_are_normalised_and_zero_refused() {
        let mut k = c(0.0);
        k.normal = Vector3::new(0.0, 0.0, 3.0);
        assert_eq!(k.validated(0).unwrap().normal, Vector3::z());
        k.normal = Vector3::new(0.0, 1e-9, 0.0);
        assert_eq!(k.validated(4), Err(InputError::ZeroNormal { site: Site::Contact(4) }));
        k.normal = Vector3::new(f64::NAN, 0.0, 1.0);
        assert!(matches!(
            k.validated(0),
            Err(InputError::NonFinite {
                field: Quantity::Normal,
                ..
            })
        ));
    }

    #[test]
    fn every_field_is_checked() {
        let base = c(0.0);
        type Damage = fn(&mut Contact);
        let cases: [(Damage, Quantity); 9] = [
            (|k| k.position.x = f64::INFINITY, Quantity::Position),
            (|k| k.position.y = 1e30, Quantity::Position),
            (|k| k.mu = 0.0, Quantity::Mu),
            (|k| k.mu = -0.3, Quantity::Mu),
            (|k| k.mu = 1e6, Quantity::Mu),
            (|k| k.friction_safety = 1.5, Quantity::FrictionSafety),
            (|k| k.normal_min = -1.0, Quantity::NormalMin),
            (|k| k.normal_max = f64::NAN, Quantity::NormalMax),
            (|k| k.normal_max = 1e30, Quantity::NormalMax),
        ];
        for (mutate, field) in cases {
            let mut k = base;
            mutate(&mut k);
            let e = k.validated(1).unwrap_err();
            match e {
                InputError::NonFinite { field: f, .. }
                | InputError::OutOfRange { field: f, .. }
                | InputError::NotPositive { field: f, .. } => {
                    assert_eq!(f, field, "{e}")
                }
                other => panic!("unexpected {other}"),
            }
            assert!(e.to_string().contains(field.key()), "{e}");
        }
        let mut k = base;
        k.normal_min = 20.0;
        k.normal_max = 10.0;
        assert!(matches!(k.validated(0), Err(InputError::LimitsInverted { .. })));
    }

    #[test]
    fn legs_are_checked() {
        let good = Leg::new(Matrix3::identity() * 0.2, Vector3::repeat(5.0));
        let mut k = c(0.0);
        k.leg = Some(good);
        assert_eq!(k.validated(0).unwrap().leg, Some(good));
        type Damage = fn(&mut Leg);
        let cases: [(Damage, &str); 5] = [
            (|l| l.jacobian[(1, 2)] = f64::NAN, "contact 3: jacobian is not finite"),
            (
                |l| l.jacobian[(0, 0)] = -1e3,
                "contact 3: jacobian = 1000.0 is outside [-100.0, 100.0]",
            ),
            (
                |l| l.torque_max.y = 0.0,
                "contact 3: torque_max = 0.0 must be greater than 0",
            ),
            (
                |l| l.torque_max.z = f64::INFINITY,
                "contact 3: torque_max is not finite",
            ),
            (
                |l| l.torque_max.x = 1e9,
                "contact 3: torque_max = 1000000000.0 is outside [1e-6, 1000000.0]",
            ),
        ];
        for (damage, message) in cases {
            let mut l = good;
            damage(&mut l);
            k.leg = Some(l);
            assert_eq!(k.validated(3).unwrap_err().to_string(), message);
            let mut s: ContactSet<2> = ContactSet::from_contacts(&[c(0.0)]).unwrap();
            assert_eq!(s.set_leg(0, Some(l)).unwrap_err().site(), Some(Site::Contact(0)));
            assert_eq!(s.get(0).unwrap().leg, None, "a refused leg is not stored");
        }
        // τ = −Jᵀ F, and the utilisation is the worst joint's.
        let l = Leg::new(
            Matrix3::new(0.0, 0.1, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.3),
            Vector3::new(1.0, 2.0, 3.0),
        );
        let f = Vector3::new(1.0, 2.0, 3.0);
        assert!((l.joint_torques(&f) + Vector3::new(0.4, 0.1, 0.9)).amax() < 1e-12);
        assert!((l.torque_utilization(&f) - 0.4).abs() < 1e-12);
    }

    #[test]
    fn per_tick_normal_ranges_are_checked() {
        let mut s: ContactSet<2> = ContactSet::from_contacts(&[c(0.0)]).unwrap();
        s.set_normal_range(0, 0.0, 12.5).unwrap();
        assert_eq!(
            (s.get(0).unwrap().normal_min, s.get(0).unwrap().normal_max),
            (0.0, 12.5)
        );
        assert!(matches!(
            s.set_normal_range(0, 5.0, 1.0),
            Err(InputError::LimitsInverted { .. })
        ));
        assert!(matches!(
            s.set_normal_range(0, f64::NAN, 1.0),
            Err(InputError::NonFinite {
                field: Quantity::NormalMin,
                ..
            })
        ));
        assert!(matches!(
            s.set_normal_range(1, 0.0, 1.0),
            Err(InputError::NoSuchContact { .. })
        ));
        assert_eq!(s.get(0).unwrap().normal_max, 12.5, "a refused range changes nothing");
    }

    #[test]
    fn wrench_validation_names_the_part() {
        let w = Wrench::new(Vector3::new(0.0, f64::NAN, 0.0), Vector3::zeros());
        assert_eq!(w.validate().unwrap_err().to_string(), "wrench: force is not finite");
        let w = Wrench::new(Vector3::zeros(), Vector3::new(1e30, 0.0, 0.0));
        assert!(w
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("wrench: torque = 1e30 is outside"));
    }

    #[test]
    fn names_have_fixed_capacity() {
        assert_eq!(Name::new("left_front").unwrap().as_str(), "left_front");
        assert!(Name::new(&"x".repeat(NAME_CAPACITY + 1)).is_none());
        assert!(Contact::at(&"x".repeat(40), Vector3::zeros()).is_err());
    }

    #[test]
    fn resultant_ignores_swing_contacts() {
        let mut s: ContactSet<3> = ContactSet::from_contacts(&[c(1.0), c(-1.0)]).unwrap();
        s.set_stance(1, false).unwrap();
        let mut f = [Vector3::zeros(); 3];
        f[0] = Vector3::new(0.0, 0.0, 2.0);
        f[1] = Vector3::new(0.0, 0.0, 5.0);
        let w = s.resultant(&f);
        assert_eq!(w.force, Vector3::new(0.0, 0.0, 2.0));
        assert_eq!(w.torque, Vector3::new(0.0, -2.0, 0.0));
        assert!(matches!(
            s.set_stance(7, true),
            Err(InputError::NoSuchContact { index: 7, len: 2 })
        ));
    }
}
