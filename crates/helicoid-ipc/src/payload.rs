//! The shared-memory payloads: [`ContactState`] (input of the force allocator, version 1),
//! [`ContactStateV2`] (its input, version 2: per-tick normal ranges and legs) and
//! [`ForceSetpoints`] (its output).
//!
//! All are `#[repr(C)]`, fixed size, `Copy`, contain no pointers and have **no implicit
//! padding**: every gap is an explicit, zero-initialised `_pad` field, and the layout is checked
//! at compile time (see the `const` assertions at the end of this file). A C or Python
//! (`ctypes.Structure`) definition with the same fields in the same order has the same layout on
//! every 64-bit little-endian Linux target (x86_64, aarch64).
//!
//! Units and frames: SI units (m, N, N·m, s); one body-fixed frame for positions, normals and
//! the wrench. `F_i` is the force the ground exerts on the robot at contact `i`; the wrench
//! `(wrench_force, wrench_torque)` is the net force and the net moment *about the body-frame
//! origin* that the contact forces must exert on the body.
//!
//! Time stamps are `CLOCK_MONOTONIC` nanoseconds of the *publishing* process
//! ([`crate::monotonic_now_ns`], Python `time.monotonic_ns()`): all processes on one machine share
//! that clock, so `monotonic_now_ns() - stamp_ns` is the age of a sample. It is not comparable
//! across machines and not wall-clock time.

use helicoid::Status;
use iceoryx2::prelude::ZeroCopySend;

/// Capacity of the contact arrays of both payloads: the core crate's
/// [`helicoid::DEFAULT_CAPACITY`], which the byte layout fixes at 8 (checked at compile time
/// with the layout, at the end of this file).
///
/// The array fields spell the length as the literal `8` rather than this constant: rustc
/// 1.95 hits an internal compiler error ("broken MIR ... UnevaluatedConst") on struct-update
/// syntax (`ForceSetpoints { x, ..other }`) inside a closure in a downstream crate when the
/// array lengths are a path to a constant. The same assertion keeps the two equal.
pub const MAX_CONTACTS: usize = helicoid::DEFAULT_CAPACITY;

/// Value of [`ContactState::version`] this crate writes and accepts.
pub const CONTACT_STATE_VERSION: u32 = 1;

/// Value of [`ContactStateV2::version`] this crate writes and accepts (payload version 2).
pub const CONTACT_STATE_V2_VERSION: u32 = 2;

/// Value of [`ForceSetpoints::version`] this crate writes.
pub const FORCE_SETPOINTS_VERSION: u32 = 1;

/// iceoryx2 type name of [`ContactState`] (every publisher and subscriber, Rust or Python, must
/// use exactly this name, otherwise opening the service fails).
pub const CONTACT_STATE_TYPE_NAME: &str = "helicoid::ContactState";

/// iceoryx2 type name of [`ContactStateV2`].
pub const CONTACT_STATE_V2_TYPE_NAME: &str = "helicoid::ContactStateV2";

/// iceoryx2 type name of [`ForceSetpoints`].
pub const FORCE_SETPOINTS_TYPE_NAME: &str = "helicoid::ForceSetpoints";

/// One (potential) contact point, 64 bytes.
///
/// | offset | size | field        |
/// |-------:|-----:|--------------|
/// |      0 |   24 | `position`   |
/// |     24 |   24 | `normal`     |
/// |     48 |    1 | `in_contact` |
/// |     49 |    1 | `has_mu`     |
/// |     50 |    6 | `_pad`       |
/// |     56 |    8 | `mu`         |
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("helicoid::ContactSample")]
pub struct ContactSample {
    /// Contact point in the body frame, m.
    pub position: [f64; 3],
    /// Outward surface normal at the contact (pointing from the ground into the robot), body
    /// frame. Need not be unit length, but must not be (near) zero for a contact in stance.
    pub normal: [f64; 3],
    /// 1 = foot in stance (may carry load), 0 = swing. Other values are rejected by
    /// [`ContactState::validate`].
    pub in_contact: u8,
    /// 1 = `mu` overrides the allocator's configured friction coefficient for this contact.
    pub has_mu: u8,
    /// Explicit padding, write zeros.
    pub _pad: [u8; 6],
    /// Friction coefficient override, used only when `has_mu != 0`. Must be finite and >= 0 here; the allocator accepts [0.001, 10] and rejects the rest.
    pub mu: f64,
}

impl ContactSample {
    /// A contact in stance at `position` with surface normal `normal` and no friction override.
    pub const fn stance(position: [f64; 3], normal: [f64; 3]) -> Self {
        Self {
            position,
            normal,
            in_contact: 1,
            has_mu: 0,
            _pad: [0; 6],
            mu: 0.0,
        }
    }

    /// An all-zero entry (swing, no override).
    pub const ZERO: Self = Self {
        position: [0.0; 3],
        normal: [0.0; 3],
        in_contact: 0,
        has_mu: 0,
        _pad: [0; 6],
        mu: 0.0,
    };

    /// The friction override, if any.
    pub fn mu_override(&self) -> Option<f64> {
        (self.has_mu != 0).then_some(self.mu)
    }

    /// Whether the foot is in stance.
    pub fn is_in_contact(&self) -> bool {
        self.in_contact != 0
    }
}

/// Input of the force allocator: contact state and desired body wrench, 584 bytes.
///
/// Only the first `contact_count` entries of `contacts` are meaningful; the rest should be
/// zero and are ignored. See the crate documentation for the full byte layout.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("helicoid::ContactState")]
pub struct ContactState {
    /// Must be [`CONTACT_STATE_VERSION`].
    pub version: u32,
    /// Number of valid entries in `contacts`, 0..=[`MAX_CONTACTS`].
    pub contact_count: u32,
    /// Incremented by one per published sample; the subscriber counts gaps.
    pub sequence: u64,
    /// Publisher's `CLOCK_MONOTONIC` time in ns when the state was valid.
    pub stamp_ns: u64,
    /// Desired net force on the body, N, body frame.
    pub wrench_force: [f64; 3],
    /// Desired net moment on the body about the body-frame origin, N·m.
    pub wrench_torque: [f64; 3],
    /// Contact points; entries `contact_count..` are ignored.
    pub contacts: [ContactSample; 8],
}

impl Default for ContactState {
    fn default() -> Self {
        Self {
            version: CONTACT_STATE_VERSION,
            contact_count: 0,
            sequence: 0,
            stamp_ns: 0,
            wrench_force: [0.0; 3],
            wrench_torque: [0.0; 3],
            contacts: [ContactSample::ZERO; MAX_CONTACTS],
        }
    }
}

/// The feet of the reference hexapod standing, m, body frame, in the leg order of
/// `config/hexapod.yaml` (lf, lm, lr, rf, rm, rr).
pub const HEXAPOD_FEET: [[f64; 3]; 6] = [
    [0.25, 0.15, -0.12],
    [0.0, 0.2, -0.12],
    [-0.25, 0.15, -0.12],
    [0.25, -0.15, -0.12],
    [0.0, -0.2, -0.12],
    [-0.25, -0.15, -0.12],
];

impl ContactState {
    /// The valid contact entries (`contacts[..contact_count]`, clamped to [`MAX_CONTACTS`]).
    pub fn active_contacts(&self) -> &[ContactSample] {
        let n = (self.contact_count as usize).min(MAX_CONTACTS);
        &self.contacts[..n]
    }

    /// A hexapod standing on flat ground, feet in the order of `config/hexapod.yaml` (lf, lm, lr,
    /// rf, rm, rr): six feet at (±0.25, ±0.15, −0.12) and (0, ±0.2, −0.12)
    /// m, normals +z, wrench (0, 0, `mass_kg`·9.81) N and zero moment. Used by the examples and
    /// tests.
    pub fn standing_hexapod(mass_kg: f64) -> Self {
        let mut s = Self {
            contact_count: HEXAPOD_FEET.len() as u32,
            ..Self::default()
        };
        for (c, p) in s.contacts.iter_mut().zip(HEXAPOD_FEET) {
            *c = ContactSample::stance(p, [0.0, 0.0, 1.0]);
        }
        s.wrench_force = [0.0, 0.0, mass_kg * 9.81];
        s
    }
}

/// One (potential) contact point of payload version 2, 176 bytes: the fields of
/// [`ContactSample`], then an optional normal-force range for this tick and an optional leg
/// (Jacobian and joint-torque limits).
///
/// | offset | size | field              |
/// |-------:|-----:|--------------------|
/// |      0 |   24 | `position`         |
/// |     24 |   24 | `normal`           |
/// |     48 |    1 | `in_contact`       |
/// |     49 |    1 | `has_mu`           |
/// |     50 |    1 | `has_normal_range` |
/// |     51 |    1 | `has_leg`          |
/// |     52 |    4 | `_pad`             |
/// |     56 |    8 | `mu`               |
/// |     64 |    8 | `normal_min`       |
/// |     72 |    8 | `normal_max`       |
/// |     80 |   72 | `jacobian`         |
/// |    152 |   24 | `torque_max`       |
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("helicoid::ContactSampleV2")]
pub struct ContactSampleV2 {
    /// Contact point in the body frame, m.
    pub position: [f64; 3],
    /// Outward surface normal (from the ground into the robot), body frame; as in
    /// [`ContactSample::normal`].
    pub normal: [f64; 3],
    /// 1 = stance, 0 = swing; other values are rejected.
    pub in_contact: u8,
    /// 1 = `mu` overrides the configured friction coefficient; 0 or 1.
    pub has_mu: u8,
    /// 1 = `normal_min`/`normal_max` replace the configured normal-force range of this contact
    /// for this tick (tighter or looser); 0 = the configured range; other values are rejected.
    pub has_normal_range: u8,
    /// 1 = `jacobian`/`torque_max` are this contact's leg for this tick (the allocation keeps
    /// |(Jᵀ F)_k| ≤ τ_max,k); 0 = no torque limit; other values are rejected.
    pub has_leg: u8,
    /// Explicit padding, write zeros.
    pub _pad: [u8; 4],
    /// Friction coefficient override, used only when `has_mu == 1` (as in [`ContactSample::mu`]).
    pub mu: f64,
    /// Smallest normal force this tick, N, used only when `has_normal_range == 1`:
    /// finite, 0 ≤ `normal_min` ≤ `normal_max` ≤ [`helicoid::FORCE_LIMIT`] (1e8 N).
    pub normal_min: f64,
    /// Largest normal force this tick, N (0 unloads the foot), used only when
    /// `has_normal_range == 1`.
    pub normal_max: f64,
    /// The leg Jacobian J, body frame (foot velocity = J q̇: rows x, y, z, one column per
    /// joint), row-major: J\[r\]\[c\] = `jacobian[3 r + c]`, m; used only when `has_leg == 1`:
    /// finite, |entry| ≤ [`helicoid::JACOBIAN_LIMIT`] (100 m). The joint torques that hold a
    /// ground reaction F are τ = −Jᵀ F.
    pub jacobian: [f64; 9],
    /// Torque limit of each joint, N·m, used only when `has_leg == 1`: finite, in
    /// (0, [`helicoid::JOINT_TORQUE_LIMIT`]] (1e6 N·m).
    pub torque_max: [f64; 3],
}

impl ContactSampleV2 {
    /// An all-zero entry (swing, no override, no range, no leg).
    pub const ZERO: Self = Self {
        position: [0.0; 3],
        normal: [0.0; 3],
        in_contact: 0,
        has_mu: 0,
        has_normal_range: 0,
        has_leg: 0,
        _pad: [0; 4],
        mu: 0.0,
        normal_min: 0.0,
        normal_max: 0.0,
        jacobian: [0.0; 9],
        torque_max: [0.0; 3],
    };

    /// A contact in stance at `position` with surface normal `normal`, nothing overridden.
    pub const fn stance(position: [f64; 3], normal: [f64; 3]) -> Self {
        let mut c = Self::ZERO;
        c.position = position;
        c.normal = normal;
        c.in_contact = 1;
        c
    }

    /// The version-2 entry of a version-1 one (no range, no leg).
    pub const fn from_v1(c: &ContactSample) -> Self {
        let mut v = Self::ZERO;
        v.position = c.position;
        v.normal = c.normal;
        v.in_contact = c.in_contact;
        v.has_mu = c.has_mu;
        v.mu = c.mu;
        v
    }

    /// The friction override, if any.
    pub fn mu_override(&self) -> Option<f64> {
        (self.has_mu != 0).then_some(self.mu)
    }

    /// Whether the foot is in stance.
    pub fn is_in_contact(&self) -> bool {
        self.in_contact != 0
    }

    /// The normal-force range of this tick `(normal_min, normal_max)` N, if given.
    pub fn normal_range(&self) -> Option<(f64, f64)> {
        (self.has_normal_range != 0).then_some((self.normal_min, self.normal_max))
    }

    /// Sets (or with `None` clears) the normal-force range of this tick, N.
    pub fn set_normal_range(&mut self, range: Option<(f64, f64)>) {
        let (flag, (lo, hi)) = match range {
            Some(r) => (1, r),
            None => (0, (0.0, 0.0)),
        };
        self.has_normal_range = flag;
        self.normal_min = lo;
        self.normal_max = hi;
    }

    /// The leg of this tick as the core's [`helicoid::Leg`], if given (unchecked: validate the
    /// state first). Real-time safe.
    pub fn leg(&self) -> Option<helicoid::Leg> {
        (self.has_leg != 0).then(|| {
            let j = &self.jacobian;
            helicoid::Leg::new(
                nalgebra::Matrix3::new(j[0], j[1], j[2], j[3], j[4], j[5], j[6], j[7], j[8]),
                nalgebra::Vector3::from(self.torque_max),
            )
        })
    }

    /// Sets (or with `None` clears) the leg: J row-major from `leg.jacobian`, the limits from
    /// `leg.torque_max`.
    pub fn set_leg(&mut self, leg: Option<&helicoid::Leg>) {
        match leg {
            Some(l) => {
                self.has_leg = 1;
                for r in 0..3 {
                    for c in 0..3 {
                        self.jacobian[3 * r + c] = l.jacobian[(r, c)];
                    }
                }
                self.torque_max = [l.torque_max.x, l.torque_max.y, l.torque_max.z];
            }
            None => {
                self.has_leg = 0;
                self.jacobian = [0.0; 9];
                self.torque_max = [0.0; 3];
            }
        }
    }
}

/// Input of the force allocator, payload version 2, 1480 bytes: the header of
/// [`ContactState`] (with `version` = [`CONTACT_STATE_V2_VERSION`]) and eight
/// [`ContactSampleV2`]. Published on its own service
/// ([`DEFAULT_CONTACT_STATE_V2_SERVICE`](crate::DEFAULT_CONTACT_STATE_V2_SERVICE)); see the
/// crate documentation for the byte layout.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("helicoid::ContactStateV2")]
pub struct ContactStateV2 {
    /// Must be [`CONTACT_STATE_V2_VERSION`].
    pub version: u32,
    /// Number of valid entries in `contacts`, 0..=[`MAX_CONTACTS`].
    pub contact_count: u32,
    /// Incremented by one per published sample; the subscriber counts gaps.
    pub sequence: u64,
    /// Publisher's `CLOCK_MONOTONIC` time in ns when the state was valid.
    pub stamp_ns: u64,
    /// Desired net force on the body, N, body frame.
    pub wrench_force: [f64; 3],
    /// Desired net moment on the body about the body-frame origin, N·m.
    pub wrench_torque: [f64; 3],
    /// Contact points; entries `contact_count..` are ignored.
    pub contacts: [ContactSampleV2; 8],
}

impl Default for ContactStateV2 {
    fn default() -> Self {
        Self {
            version: CONTACT_STATE_V2_VERSION,
            contact_count: 0,
            sequence: 0,
            stamp_ns: 0,
            wrench_force: [0.0; 3],
            wrench_torque: [0.0; 3],
            contacts: [ContactSampleV2::ZERO; MAX_CONTACTS],
        }
    }
}

impl ContactStateV2 {
    /// The valid contact entries (`contacts[..contact_count]`, clamped to [`MAX_CONTACTS`]).
    pub fn active_contacts(&self) -> &[ContactSampleV2] {
        let n = (self.contact_count as usize).min(MAX_CONTACTS);
        &self.contacts[..n]
    }

    /// The same state as version 2: every entry without range and leg.
    pub fn from_v1(v1: &ContactState) -> Self {
        let mut s = Self {
            contact_count: v1.contact_count,
            sequence: v1.sequence,
            stamp_ns: v1.stamp_ns,
            wrench_force: v1.wrench_force,
            wrench_torque: v1.wrench_torque,
            ..Self::default()
        };
        for (d, c) in s.contacts.iter_mut().zip(v1.contacts.iter()) {
            *d = ContactSampleV2::from_v1(c);
        }
        s
    }

    /// [`ContactState::standing_hexapod`] as version 2 (no ranges, no legs).
    pub fn standing_hexapod(mass_kg: f64) -> Self {
        Self::from_v1(&ContactState::standing_hexapod(mass_kg))
    }
}

/// Output of the force allocator, 432 bytes. See the crate documentation for the byte layout.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("helicoid::ForceSetpoints")]
pub struct ForceSetpoints {
    /// [`FORCE_SETPOINTS_VERSION`].
    pub version: u32,
    /// A [`Status`] code ([`Status::code`]) as `u32`; read it with [`ForceSetpoints::status`],
    /// write it with [`ForceSetpoints::set_status`].
    pub status: u32,
    /// Number of valid entries of the per-contact arrays (copied from the input).
    pub contact_count: u32,
    /// Explicit padding, zero.
    pub _pad0: u32,
    /// `sequence` of the [`ContactState`] these forces were computed from (0 if none).
    pub input_sequence: u64,
    /// `stamp_ns` of that input.
    pub input_stamp_ns: u64,
    /// Allocator's `CLOCK_MONOTONIC` time in ns when the tick read its input (a few µs
    /// after the tick's wake-up; the result follows within the tick).
    pub stamp_ns: u64,
    /// Force the ground exerts on the robot at each contact, N, body frame.
    pub forces: [[f64; 3]; 8],
    /// Component of each force along its (unit) contact normal, N.
    pub normal_force: [f64; 8],
    /// Friction-cone utilisation |F_t| / (mu F_n) per contact (0 = pure normal, 1 = on the cone).
    pub utilization: [f64; 8],
    /// Stance flags the forces were computed with (1 = loaded, 0 = swing, force zero).
    pub in_contact: [u8; 8],
    /// Achieved minus desired net force, N.
    pub residual_force: [f64; 3],
    /// Achieved minus desired net moment about the body origin, N·m.
    pub residual_torque: [f64; 3],
    /// Solver iterations (0 on the fast path).
    pub iterations: u32,
    /// Explicit padding, zero.
    pub _pad1: u32,
    /// Wall time of the allocation, µs.
    pub solve_time_us: f64,
}

impl Default for ForceSetpoints {
    fn default() -> Self {
        Self {
            version: FORCE_SETPOINTS_VERSION,
            status: Status::NoInput.code() as u32,
            contact_count: 0,
            _pad0: 0,
            input_sequence: 0,
            input_stamp_ns: 0,
            stamp_ns: 0,
            forces: [[0.0; 3]; MAX_CONTACTS],
            normal_force: [0.0; MAX_CONTACTS],
            utilization: [0.0; MAX_CONTACTS],
            in_contact: [0; MAX_CONTACTS],
            residual_force: [0.0; 3],
            residual_torque: [0.0; 3],
            iterations: 0,
            _pad1: 0,
            solve_time_us: 0.0,
        }
    }
}

impl ForceSetpoints {
    /// The decoded status, `None` for an unknown code.
    pub const fn status(&self) -> Option<Status> {
        Status::from_code(self.status)
    }

    /// Writes `status` as its code.
    pub const fn set_status(&mut self, status: Status) {
        self.status = status.code() as u32;
    }
}

// ---------------------------------------------------------------------------------------------
// Compile-time layout checks. A change here is a wire-format change: bump the version constants
// and update python/helicoid_ipc/contact_state.py.
// ---------------------------------------------------------------------------------------------
macro_rules! assert_layout {
    ($t:ty, size = $size:expr, align = $align:expr, { $($field:ident : $fty:ty = $off:expr),* $(,)? }) => {
        const _: () = {
            use core::mem::{align_of, offset_of, size_of};
            assert!(size_of::<$t>() == $size);
            assert!(align_of::<$t>() == $align);
            $( assert!(offset_of!($t, $field) == $off); )*
            // No implicit padding: the fields add up to the whole size.
            assert!(0 $( + size_of::<$fty>() )* == $size);
        };
    };
}

assert_layout!(ContactSample, size = 64, align = 8, {
    position: [f64; 3] = 0,
    normal: [f64; 3] = 24,
    in_contact: u8 = 48,
    has_mu: u8 = 49,
    _pad: [u8; 6] = 50,
    mu: f64 = 56,
});

assert_layout!(ContactState, size = 584, align = 8, {
    version: u32 = 0,
    contact_count: u32 = 4,
    sequence: u64 = 8,
    stamp_ns: u64 = 16,
    wrench_force: [f64; 3] = 24,
    wrench_torque: [f64; 3] = 48,
    contacts: [ContactSample; MAX_CONTACTS] = 72,
});

assert_layout!(ContactSampleV2, size = 176, align = 8, {
    position: [f64; 3] = 0,
    normal: [f64; 3] = 24,
    in_contact: u8 = 48,
    has_mu: u8 = 49,
    has_normal_range: u8 = 50,
    has_leg: u8 = 51,
    _pad: [u8; 4] = 52,
    mu: f64 = 56,
    normal_min: f64 = 64,
    normal_max: f64 = 72,
    jacobian: [f64; 9] = 80,
    torque_max: [f64; 3] = 152,
});

assert_layout!(ContactStateV2, size = 1480, align = 8, {
    version: u32 = 0,
    contact_count: u32 = 4,
    sequence: u64 = 8,
    stamp_ns: u64 = 16,
    wrench_force: [f64; 3] = 24,
    wrench_torque: [f64; 3] = 48,
    contacts: [ContactSampleV2; MAX_CONTACTS] = 72,
});

assert_layout!(ForceSetpoints, size = 432, align = 8, {
    version: u32 = 0,
    status: u32 = 4,
    contact_count: u32 = 8,
    _pad0: u32 = 12,
    input_sequence: u64 = 16,
    input_stamp_ns: u64 = 24,
    stamp_ns: u64 = 32,
    forces: [[f64; 3]; MAX_CONTACTS] = 40,
    normal_force: [f64; MAX_CONTACTS] = 232,
    utilization: [f64; MAX_CONTACTS] = 296,
    in_contact: [u8; MAX_CONTACTS] = 360,
    residual_force: [f64; 3] = 368,
    residual_torque: [f64; 3] = 392,
    iterations: u32 = 416,
    _pad1: u32 = 420,
    solve_time_us: f64 = 424,
});

// The C ABI (and the Python ctypes mirror) fixes the capacity at 8 contacts: the core crate's
// capacity must stay 8 as long as these payloads are version 1.
const _: () = assert!(MAX_CONTACTS == 8);
