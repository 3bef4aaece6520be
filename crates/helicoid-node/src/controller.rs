//! The per-tick logic of the node, apart from any I/O: take the newest input sample
//! (or none), decide freshness, validate, allocate, and fill the [`TickResult`].
//! The loop in [`crate::node`] only moves messages around it.
//!
//! Input handling:
//! - no sample yet: `no_input`, zero forces;
//! - a valid sample with an advancing sequence number: allocate;
//! - an invalid sample (bad version, count, non-finite or absurd values, a stamp from
//!   the future): `rejected_input` until a valid sample arrives, the last good answer
//!   is repeated, the sample is counted and never used;
//! - a sample whose sequence does not advance: ignored and counted as stale — unless
//!   the input has timed out, when it is taken as a restarted publisher;
//! - no fresh sample for `input_timeout_ms` (or a sample older than that by its
//!   stamp): `input_timeout`, the last forces held for `hold_ms` then ramped linearly
//!   to zero over `ramp_ms`.
//!
//! Two clocks: the samples' stamps are judged on CLOCK_MONOTONIC (`now_ns`, the clock of
//! the iceoryx2 payloads), while the input timeout, the hold and the ramp run on the
//! *control clock* ([`Controller::step_at`]'s `control_ns`): CLOCK_MONOTONIC too, or the
//! ROS time of `/clock` under `use_sim_time`, so that a paused or slow simulation pauses or
//! slows them. The control clock jumping backwards (a simulator reset) restarts the input
//! timeout and a running hold; a ramp that has begun goes on (no force rises again without a
//! new sample), and the next sample may restart the sequence, as after a timeout.
//!
//! ```
//! use helicoid_node::{config::{NodeConfig, DEFAULT_CONFIG}, controller::Controller, result::{Status, TickResult}};
//! use helicoid_ipc::ContactState;
//! let cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
//! let mut ctrl = Controller::new(&cfg).unwrap();
//! let mut out = TickResult::default();
//! let mut s = ContactState::standing_hexapod(20.0);
//! s.sequence = 1;
//! s.stamp_ns = 1_000_000;
//! ctrl.step(Some(&s), 1_000_000, 0, &mut out);
//! assert_eq!(out.status, Status::FastPath);
//! assert!((out.forces.iter().map(|f| f.z).sum::<f64>() - 20.0 * 9.81).abs() < 1e-6);
//! ```

use crate::config::{Live, LiveUpdate, NodeConfig};
use crate::result::{Status, TickResult, MAX_CONTACTS};
use helicoid::{ContactSet, Leg, Wrench};
use helicoid_ipc::{ContactState, ContactStateV2};
use helicoid_qp::{Allocation, Allocator};
use nalgebra::Vector3;

/// The newest input sample of a tick, of either payload version (version 1 on
/// `ipc.contact_state_service`, version 2 on `ipc.contact_state_v2_service`). `Copy`, no
/// allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Input<'a> {
    /// Payload version 1: the configured normal-force range and no leg for every contact.
    V1(&'a ContactState),
    /// Payload version 2: per contact, optionally a normal-force range for this tick and a leg.
    V2(&'a ContactStateV2),
}

impl Input<'_> {
    /// The payload version: 1 or 2.
    pub const fn version(&self) -> u8 {
        match self {
            Input::V1(_) => 1,
            Input::V2(_) => 2,
        }
    }

    /// The sample's `sequence`.
    pub const fn sequence(&self) -> u64 {
        match self {
            Input::V1(s) => s.sequence,
            Input::V2(s) => s.sequence,
        }
    }

    /// The sample's `stamp_ns`.
    pub const fn stamp_ns(&self) -> u64 {
        match self {
            Input::V1(s) => s.stamp_ns,
            Input::V2(s) => s.stamp_ns,
        }
    }

    fn contact_count(&self) -> u32 {
        match self {
            Input::V1(s) => s.contact_count,
            Input::V2(s) => s.contact_count,
        }
    }

    fn validate(&self) -> Result<(), helicoid_ipc::PayloadError> {
        match self {
            Input::V1(s) => s.validate(),
            Input::V2(s) => s.validate(),
        }
    }

    fn wrench(&self) -> Wrench {
        let (f, t) = match self {
            Input::V1(s) => (s.wrench_force, s.wrench_torque),
            Input::V2(s) => (s.wrench_force, s.wrench_torque),
        };
        Wrench::new(Vector3::from(f), Vector3::from(t))
    }

    /// Contact `i`: position, normal, stance, μ override, and for version 2 the range and
    /// the leg of this tick (`Some(None)`: no leg; `None`: version 1, the configured leg).
    #[allow(clippy::type_complexity)]
    fn entry(
        &self,
        i: usize,
    ) -> (
        [f64; 3],
        [f64; 3],
        bool,
        Option<f64>,
        Option<(f64, f64)>,
        Option<Option<Leg>>,
    ) {
        match self {
            Input::V1(s) => {
                let p = &s.contacts[i];
                (p.position, p.normal, p.is_in_contact(), p.mu_override(), None, None)
            }
            Input::V2(s) => {
                let p = &s.contacts[i];
                (
                    p.position,
                    p.normal,
                    p.is_in_contact(),
                    p.mu_override(),
                    p.normal_range(),
                    Some(p.leg()),
                )
            }
        }
    }
}

/// Why a sample was not used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SampleFault {
    /// The payload failed its own validation (version, count, flags, non-finite).
    Payload(helicoid_ipc::PayloadError),
    /// `contact_count` differs from the configured leg count.
    ContactCount {
        /// In the sample.
        got: u32,
        /// Configured.
        legs: usize,
    },
    /// A value the core refuses (absurd position or wrench, μ override out of range).
    Value(helicoid::InputError),
    /// Stamped further in the future than `future_tolerance_ms`.
    FutureStamp,
}

/// Counters of the controller, for the statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Samples refused.
    pub rejected: u64,
    /// Samples ignored: sequence did not advance, or older than the timeout by stamp.
    pub stale: u64,
    /// Sequence restarts accepted after an input timeout.
    pub restarts: u64,
    /// The last fault, if any.
    pub last_fault: Option<SampleFaultCode>,
}

/// A `Copy` + `Eq` code of the last [`SampleFault`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleFaultCode {
    /// See [`SampleFault::Payload`].
    Payload,
    /// See [`SampleFault::ContactCount`].
    ContactCount,
    /// See [`SampleFault::Value`].
    Value,
    /// See [`SampleFault::FutureStamp`].
    FutureStamp,
}

/// The controller state. Built once; [`Controller::step`] is real-time safe: after warm-up
/// it allocates nothing (see docs/reliability.md).
pub struct Controller {
    live: Live,
    allocator: Allocator<MAX_CONTACTS>,
    set: ContactSet<MAX_CONTACTS>,
    out: Allocation<MAX_CONTACTS>,
    /// The last answer computed from a valid sample.
    last_good: Option<TickResult>,
    /// Control time since the last valid sample was taken, ns.
    since_rx_ns: u64,
    /// The control time of the previous step, ns.
    prev_control_ns: Option<u64>,
    /// [`Controller::clock_jumped_back`] was called: the next step restarts the timing.
    jump_pending: bool,
    /// The control clock jumped back since the last valid sample: a sequence that does not
    /// advance is a restarted publisher (as after a timeout).
    clock_reset: bool,
    last_sequence: Option<u64>,
    /// The newest sample was rejected: `rejected_input` until a valid one arrives.
    newest_rejected: bool,
    /// The last step computed its answer from its sample.
    answered: bool,
    counters: Counters,
    last_fault: Option<SampleFault>,
}

impl Controller {
    /// Builds the allocator for the configured legs. Not real-time safe.
    pub fn new(cfg: &NodeConfig) -> Result<Controller, crate::error::NodeError> {
        let live = cfg.live()?;
        let mut allocator = Allocator::with_contacts(&cfg.allocator, live.leg_count)?;
        warm_up(&mut allocator, &live);
        Ok(Controller {
            live,
            allocator,
            set: ContactSet::new(),
            out: Allocation::default(),
            last_good: None,
            since_rx_ns: 0,
            prev_control_ns: None,
            jump_pending: false,
            clock_reset: false,
            last_sequence: None,
            newest_rejected: false,
            answered: false,
            counters: Counters::default(),
            last_fault: None,
        })
    }

    /// The counters.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Whether the last [`step`](Self::step) computed its answer from its sample (otherwise it
    /// repeated, held or ramped an earlier answer, or had none). Real-time safe.
    pub fn answered(&self) -> bool {
        self.answered
    }

    /// The last sample fault with its detail (for a payload fault the [`PayloadError`]
    /// naming contact and field), if any sample was refused. Real-time safe.
    ///
    /// [`PayloadError`]: helicoid_ipc::PayloadError
    pub fn last_fault(&self) -> Option<SampleFault> {
        self.last_fault
    }

    /// The allocation of the last tick that computed one (joint torques and their
    /// utilisation included). Real-time safe.
    pub fn allocation(&self) -> &Allocation<MAX_CONTACTS> {
        &self.out
    }

    /// The live parameters in force.
    pub fn live(&self) -> &Live {
        &self.live
    }

    /// The allocator's settings in force (they follow [`Live::allocator`]). Real-time safe.
    pub fn allocator_config(&self) -> &helicoid_qp::AllocatorConfig {
        self.allocator.config()
    }

    /// Takes over a live change (a reload or a parameter set) made ready off the real-time
    /// thread. Real-time safe: allocates and frees nothing. When the allocator's settings
    /// changed they are exchanged with the update's ([`Allocator::apply_settings`]), which
    /// then holds the previous ones for the thread that built it to drop; friction and
    /// limits are plain copies. The leg count must not change (the reload thread checks).
    /// On error nothing changed.
    pub fn apply_update(&mut self, update: &mut LiveUpdate) -> Result<(), helicoid_qp::SetupError> {
        if update.live.allocator != self.live.allocator {
            self.allocator.apply_settings(&mut update.settings)?;
        }
        self.live = update.live;
        Ok(())
    }

    /// [`apply_update`](Self::apply_update) of [`LiveUpdate::new`]`(live)`, on one thread.
    /// Not real-time safe (builds and drops the allocator's settings).
    pub fn apply_live(&mut self, live: &Live) -> Result<(), helicoid_qp::SetupError> {
        self.apply_update(&mut LiveUpdate::new(live)?)
    }

    /// One tick with a version-1 sample: [`step_input`](Self::step_input) with
    /// [`Input::V1`].
    pub fn step(&mut self, sample: Option<&ContactState>, now_ns: u64, wall_ns: i64, out: &mut TickResult) {
        self.step_input(sample.map(Input::V1), now_ns, wall_ns, out);
    }

    /// One tick: `sample` is the newest input since the previous tick (if any), of either
    /// payload version, `now_ns` CLOCK_MONOTONIC and `wall_ns` CLOCK_REALTIME:
    /// [`step_at`](Self::step_at) with the monotonic clock as the control clock. Real-time
    /// safe.
    pub fn step_input(&mut self, sample: Option<Input<'_>>, now_ns: u64, wall_ns: i64, out: &mut TickResult) {
        self.step_at(sample, now_ns, now_ns, wall_ns, out);
    }

    /// One tick on a control clock: `sample` is the newest input since the previous tick
    /// (if any), of either payload version; `now_ns` is CLOCK_MONOTONIC (the samples'
    /// stamps are judged on it, and it becomes `mono_ns`); `control_ns` is the control clock
    /// that measures the input timeout, the hold and the ramp (CLOCK_MONOTONIC, or ROS time
    /// under `use_sim_time`; it going backwards is a clock reset, see the module docs);
    /// `stamp_ns` is the ROS header stamp (`wall_ns`: CLOCK_REALTIME or ROS time). Fills
    /// `out` completely; every value in it is finite. Both versions share one sequence and
    /// freshness state (a publisher may switch versions). Reads no clock. Real-time safe.
    pub fn step_at(
        &mut self,
        sample: Option<Input<'_>>,
        now_ns: u64,
        control_ns: u64,
        stamp_ns: i64,
        out: &mut TickResult,
    ) {
        let wall_ns = stamp_ns;
        let ctl = self.live.control;
        let timeout_ns = (ctl.input_timeout_ms * 1e6) as u64;
        self.advance_control(control_ns, timeout_ns, (ctl.hold_ms * 1e6) as u64);
        let timed_out = self.last_good.is_some() && self.since_rx_ns > timeout_ns;
        let mut rejected = false;
        self.answered = false;
        if let Some(s) = sample {
            match self.admit(s, now_ns, timeout_ns, timed_out || self.clock_reset) {
                Admission::Use => match self.compute(s, now_ns, wall_ns, out) {
                    Ok(()) => {
                        self.last_good = Some(*out);
                        self.since_rx_ns = 0;
                        self.clock_reset = false;
                        self.last_sequence = Some(s.sequence());
                        self.newest_rejected = false;
                        self.answered = true;
                        return;
                    }
                    Err(f) => {
                        self.fault(f);
                        rejected = true;
                    }
                },
                Admission::Reject(f) => {
                    self.fault(f);
                    rejected = true;
                }
                Admission::Stale => self.counters.stale += 1,
            }
        }
        // No fresh, valid sample this tick.
        rejected |= self.newest_rejected;
        self.newest_rejected = rejected;
        let Some(good) = self.last_good else {
            *out = TickResult {
                status: if rejected {
                    Status::RejectedInput
                } else {
                    Status::NoInput
                },
                ..TickResult::default()
            };
            self.fill_legs(out);
            self.stamp(out, now_ns, wall_ns);
            return;
        };
        *out = good;
        self.stamp(out, now_ns, wall_ns);
        let age = self.since_rx_ns;
        if age <= timeout_ns {
            if rejected {
                out.status = Status::RejectedInput;
            }
            return;
        }
        // Input timeout: hold, then ramp to zero.
        let t_ms = (age - timeout_ns) as f64 / 1e6;
        let factor = if t_ms <= ctl.hold_ms {
            1.0
        } else if ctl.ramp_ms > 0.0 {
            (1.0 - (t_ms - ctl.hold_ms) / ctl.ramp_ms).max(0.0)
        } else {
            0.0
        };
        out.status = Status::InputTimeout;
        for i in 0..MAX_CONTACTS {
            out.forces[i] *= factor;
            out.equilibrating[i] *= factor;
            out.interaction[i] *= factor;
            out.normal_force[i] *= factor;
            // τ = −Jᵀ F and its utilisation scale with the forces; the flag follows.
            out.joint_torques[i] *= factor;
            out.torque_utilization[i] *= factor;
            out.torque_limited[i] = helicoid_qp::torque_limit_active(out.torque_utilization[i]);
            if factor == 0.0 {
                out.utilization[i] = 0.0;
            }
        }
        out.iterations = 0;
        out.exact = false;
        out.solve_time_us = 0.0;
    }

    /// The control clock jumped backwards (a simulator reset), as the caller learnt from
    /// the clock's source: the next step restarts the timing as described in the module
    /// docs (a step whose `control_ns` is below the previous one does so by itself).
    /// Real-time safe.
    pub fn clock_jumped_back(&mut self) {
        self.jump_pending = true;
    }

    /// Advances the time since the last valid sample to `control_ns`; after a backwards jump
    /// restarts the input timeout (and a running hold: the timeout stays declared). A ramp
    /// that has begun goes on from where it was.
    fn advance_control(&mut self, control_ns: u64, timeout_ns: u64, hold_ns: u64) {
        let back = self.prev_control_ns.is_some_and(|p| control_ns < p);
        if let Some(p) = self.prev_control_ns {
            self.since_rx_ns = self.since_rx_ns.saturating_add(control_ns.saturating_sub(p));
        }
        self.prev_control_ns = Some(control_ns);
        // (both read: a jump seen both ways restarts once, here)
        let told = std::mem::take(&mut self.jump_pending);
        if back || told {
            self.clock_reset = true;
            if self.since_rx_ns <= timeout_ns {
                self.since_rx_ns = 0;
            } else if self.since_rx_ns <= timeout_ns.saturating_add(hold_ns) {
                self.since_rx_ns = timeout_ns + 1;
            }
        }
    }

    fn fault(&mut self, f: SampleFault) {
        self.last_fault = Some(f);
        self.counters.rejected += 1;
        self.counters.last_fault = Some(match f {
            SampleFault::Payload(_) => SampleFaultCode::Payload,
            SampleFault::ContactCount { .. } => SampleFaultCode::ContactCount,
            SampleFault::Value(_) => SampleFaultCode::Value,
            SampleFault::FutureStamp => SampleFaultCode::FutureStamp,
        });
    }

    fn admit(&mut self, s: Input<'_>, now_ns: u64, timeout_ns: u64, timed_out: bool) -> Admission {
        if let Err(e) = s.validate() {
            return Admission::Reject(SampleFault::Payload(e));
        }
        if s.contact_count() as usize != self.live.leg_count {
            return Admission::Reject(SampleFault::ContactCount {
                got: s.contact_count(),
                legs: self.live.leg_count,
            });
        }
        let future_ns = (self.live.control.future_tolerance_ms * 1e6) as u64;
        if s.stamp_ns() > now_ns.saturating_add(future_ns) {
            return Admission::Reject(SampleFault::FutureStamp);
        }
        if now_ns.saturating_sub(s.stamp_ns()) > timeout_ns {
            return Admission::Stale;
        }
        match self.last_sequence {
            Some(prev) if s.sequence() <= prev => {
                if timed_out {
                    // The publisher restarted (its sequence began again) after going
                    // quiet: a new stream.
                    self.counters.restarts += 1;
                    Admission::Use
                } else {
                    Admission::Stale
                }
            }
            _ => Admission::Use,
        }
    }

    /// Builds the contact set from the sample and the legs, and allocates.
    ///
    /// Every tick starts from the configured legs, so a version-1 sample, or a version-2
    /// contact without `has_normal_range`, has the configured normal-force range; a
    /// version-2 range replaces it for this tick ([`ContactSet::set_normal_range`]), and a
    /// version-2 contact's leg is its `has_leg` leg or none ([`ContactSet::set_leg`]).
    fn compute(&mut self, s: Input<'_>, now_ns: u64, wall_ns: i64, out: &mut TickResult) -> Result<(), SampleFault> {
        self.set.clear();
        for i in 0..self.live.leg_count {
            let (position, normal, in_contact, mu, range, leg) = s.entry(i);
            let mut c = self.live.legs[i];
            c.position = Vector3::from(position);
            let n = Vector3::from(normal);
            // A swing foot may carry no normal.
            c.normal = if in_contact || n.norm() > helicoid_ipc::MIN_NORMAL_NORM {
                n
            } else {
                Vector3::z()
            };
            c.in_contact = in_contact;
            if let Some(mu) = mu {
                c.mu = mu;
            }
            self.set.push(c).map_err(SampleFault::Value)?;
            if let Some((lo, hi)) = range {
                self.set.set_normal_range(i, lo, hi).map_err(SampleFault::Value)?;
            }
            if let Some(leg) = leg {
                self.set.set_leg(i, leg).map_err(SampleFault::Value)?;
            }
        }
        let w = s.wrench();
        let report = self
            .allocator
            .allocate(&self.set, &w, &mut self.out)
            .map_err(SampleFault::Value)?;
        out.set_allocation(&self.set, &self.out, &report);
        out.input_sequence = s.sequence();
        out.input_stamp_ns = s.stamp_ns();
        out.input_version = s.version();
        self.stamp(out, now_ns, wall_ns);
        if !finite(out) {
            // Cannot happen for validated input; never let it reach the wire.
            let zero = TickResult {
                status: Status::SolverFailed,
                ..TickResult::default()
            };
            *out = TickResult {
                input_sequence: s.sequence(),
                input_stamp_ns: s.stamp_ns(),
                input_version: s.version(),
                ..zero
            };
            self.fill_legs(out);
            self.stamp(out, now_ns, wall_ns);
        }
        Ok(())
    }

    fn fill_legs(&self, out: &mut TickResult) {
        out.contact_count = self.live.leg_count;
        for i in 0..self.live.leg_count {
            out.names[i] = self.live.legs[i].name;
            out.usable_mu[i] = self.live.legs[i].usable_mu();
        }
    }

    fn stamp(&self, out: &mut TickResult, now_ns: u64, wall_ns: i64) {
        out.mono_ns = now_ns;
        out.wall_ns = wall_ns;
    }
}

/// Runs both solver stages once before the loop starts, so that the first real
/// solve does not pay for cold caches and first-touch page faults.
fn warm_up(allocator: &mut Allocator<MAX_CONTACTS>, live: &Live) {
    let mut set = ContactSet::<MAX_CONTACTS>::new();
    let n = live.leg_count;
    for i in 0..n {
        let a = i as f64 * std::f64::consts::TAU / n as f64;
        let mut c = live.legs[i];
        c.position = Vector3::new(0.25 * a.cos(), 0.2 * a.sin(), -0.12);
        c.in_contact = true;
        let _ = set.push(c);
    }
    let mut out = Allocation::default();
    let weight: f64 = live.legs[..n].iter().map(|c| c.normal_max).sum::<f64>() * 0.5;
    for lateral in [0.3, 5.0] {
        // Strong enough to need interaction forces, then beyond every cone.
        let w = Wrench::new(
            Vector3::new(lateral * weight * 0.5, 0.0, weight),
            Vector3::new(0.0, 0.0, 0.3),
        );
        let _ = allocator.allocate(&set, &w, &mut out);
    }
}

enum Admission {
    Use,
    Reject(SampleFault),
    Stale,
}

fn finite(r: &TickResult) -> bool {
    let v = |a: &[Vector3<f64>; MAX_CONTACTS]| a.iter().all(|x| x.iter().all(|c| c.is_finite()));
    v(&r.forces)
        && v(&r.joint_torques)
        && v(&r.equilibrating)
        && v(&r.interaction)
        && v(&r.positions)
        && r.normal_force
            .iter()
            .chain(&r.utilization)
            .chain(&r.torque_utilization)
            .all(|x| x.is_finite())
        && r.residual
            .force
            .iter()
            .chain(r.residual.torque.iter())
            .all(|x| x.is_finite())
        && r.solve_time_us.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DEFAULT_CONFIG;

    const MS: u64 = 1_000_000;

    fn setup() -> (Controller, ContactState) {
        let mut cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
        // Logic tests, not timing: a budget no loaded test machine can miss.
        cfg.allocator.time_budget_us = 1e5;
        let ctrl = Controller::new(&cfg).unwrap();
        (ctrl, ContactState::standing_hexapod(20.0))
    }

    fn sample(base: &ContactState, seq: u64, stamp: u64) -> ContactState {
        ContactState {
            sequence: seq,
            stamp_ns: stamp,
            ..*base
        }
    }

    fn total_z(r: &TickResult) -> f64 {
        r.forces.iter().map(|f| f.z).sum()
    }

    #[test]
    fn no_input_then_input_then_timeout_hold_and_ramp() {
        let (mut c, s) = setup();
        let mut out = TickResult::default();
        c.step(None, 10 * MS, 0, &mut out);
        assert_eq!(out.status, Status::NoInput);
        assert_eq!(total_z(&out), 0.0);
        assert_eq!(out.contact_count, 6);
        c.step(Some(&sample(&s, 1, 10 * MS)), 10 * MS, 0, &mut out);
        assert_eq!(out.status, Status::FastPath);
        let full = total_z(&out);
        assert!((full - 196.2).abs() < 1e-6);
        // Within the timeout (50 ms) the answer is repeated.
        c.step(None, 50 * MS, 0, &mut out);
        assert_eq!(out.status, Status::FastPath);
        // Timed out, holding (hold 100 ms).
        c.step(None, 100 * MS, 0, &mut out);
        assert_eq!(out.status, Status::InputTimeout);
        assert!((total_z(&out) - full).abs() < 1e-9);
        // Half-way down the 400 ms ramp: 60 + 100 + 200 ms after the sample.
        c.step(None, 10 * MS + 50 * MS + 100 * MS + 200 * MS, 0, &mut out);
        assert!((total_z(&out) - full / 2.0).abs() < 1e-6, "{}", total_z(&out));
        // Past the ramp: zero.
        c.step(None, 2000 * MS, 0, &mut out);
        assert_eq!(total_z(&out), 0.0);
        assert_eq!(out.status, Status::InputTimeout);
    }

    #[test]
    fn stale_sequences_are_ignored_until_a_timeout_then_taken_as_a_restart() {
        let (mut c, s) = setup();
        let mut out = TickResult::default();
        c.step(Some(&sample(&s, 5, 10 * MS)), 10 * MS, 0, &mut out);
        let mut heavier = sample(&s, 4, 11 * MS);
        heavier.wrench_force[2] = 300.0;
        c.step(Some(&heavier), 11 * MS, 0, &mut out);
        assert_eq!(c.counters().stale, 1);
        assert!((total_z(&out) - 196.2).abs() < 1e-6, "the stale sample was used");
        // After a timeout, sequence 1 is a restarted publisher.
        let restarted = ContactState {
            sequence: 1,
            stamp_ns: 200 * MS,
            ..heavier
        };
        c.step(Some(&restarted), 200 * MS, 0, &mut out);
        assert_eq!(c.counters().restarts, 1);
        assert!((total_z(&out) - 300.0).abs() < 1e-6);
        assert_eq!(out.input_sequence, 1);
    }

    #[test]
    fn invalid_samples_are_rejected_and_the_last_good_answer_kept() {
        let (mut c, s) = setup();
        let mut out = TickResult::default();
        c.step(Some(&sample(&s, 1, 10 * MS)), 10 * MS, 0, &mut out);
        let good = out;
        let mut bad = vec![];
        let mut nan = sample(&s, 2, 11 * MS);
        nan.contacts[2].position[1] = f64::NAN;
        bad.push((nan, SampleFaultCode::Payload));
        let mut version = sample(&s, 3, 11 * MS);
        version.version = 99;
        bad.push((version, SampleFaultCode::Payload));
        let mut count = sample(&s, 4, 11 * MS);
        count.contact_count = 4;
        bad.push((count, SampleFaultCode::ContactCount));
        bad.push((sample(&s, 5, 500 * MS), SampleFaultCode::FutureStamp));
        let mut huge = sample(&s, 6, 11 * MS);
        huge.wrench_force[0] = 1e30;
        bad.push((huge, SampleFaultCode::Value));
        let mut far = sample(&s, 7, 11 * MS);
        far.contacts[0].position[0] = 1e30;
        bad.push((far, SampleFaultCode::Value));
        let mut mu = sample(&s, 8, 11 * MS);
        mu.contacts[0].has_mu = 1;
        mu.contacts[0].mu = 1e6;
        bad.push((mu, SampleFaultCode::Value));
        for (k, (b, code)) in bad.iter().enumerate() {
            c.step(Some(b), 11 * MS, 0, &mut out);
            assert_eq!(out.status, Status::RejectedInput, "case {k}");
            assert_eq!(c.counters().last_fault, Some(*code), "case {k}");
            assert_eq!(out.forces, good.forces, "case {k}");
            assert!(finite(&out));
        }
        assert_eq!(c.counters().rejected, bad.len() as u64);
        // The status stays until a valid sample arrives.
        c.step(None, 12 * MS, 0, &mut out);
        assert_eq!(out.status, Status::RejectedInput);
        c.step(Some(&sample(&s, 20, 13 * MS)), 13 * MS, 0, &mut out);
        assert_eq!(out.status, Status::FastPath);
        c.step(None, 14 * MS, 0, &mut out);
        assert_eq!(out.status, Status::FastPath);
    }

    #[test]
    fn swing_legs_carry_nothing_and_friction_overrides_apply() {
        let (mut c, s) = setup();
        let mut out = TickResult::default();
        let mut tripod = sample(&s, 1, 10 * MS);
        for i in [1, 3, 5] {
            tripod.contacts[i].in_contact = 0;
            tripod.contacts[i].normal = [0.0; 3];
        }
        // A strong lateral push needs friction; the override on leg 0 limits it there.
        tripod.wrench_force[1] = 60.0;
        tripod.contacts[0].has_mu = 1;
        tripod.contacts[0].mu = 0.2;
        c.step(Some(&tripod), 10 * MS, 0, &mut out);
        assert!(
            matches!(out.status, Status::Solved | Status::Degraded),
            "{:?}",
            out.status
        );
        for i in [1, 3, 5] {
            assert_eq!(out.forces[i], Vector3::zeros());
            assert!(!out.in_contact[i]);
        }
        assert!((out.usable_mu[0] - 0.2 * 0.9).abs() < 1e-12);
        assert!(out.utilization[0] <= 1.0 + 1e-6);
    }

    #[test]
    fn v2_ranges_and_legs_apply_for_their_tick_and_v1_restores_the_configuration() {
        let (mut c, s) = setup();
        let mut out = TickResult::default();
        let mut v2 = ContactStateV2::from_v1(&sample(&s, 1, 10 * MS));
        // Foot 4 unloaded by its range; foot 0 with a leg (J = 0.1 I: τ = −0.1 F).
        v2.contacts[4].set_normal_range(Some((0.0, 0.0)));
        let leg = Leg::new(nalgebra::Matrix3::identity() * 0.1, Vector3::repeat(100.0));
        v2.contacts[0].set_leg(Some(&leg));
        c.step_input(Some(Input::V2(&v2)), 10 * MS, 0, &mut out);
        assert!(
            matches!(out.status, Status::FastPath | Status::Solved),
            "{:?}",
            out.status
        );
        assert_eq!(out.input_version, 2);
        assert!(out.forces[4].norm() < 1e-6, "{:?}", out.forces[4]);
        assert!((total_z(&out) - 196.2).abs() < 1e-6);
        let a = c.allocation();
        assert!(
            (a.joint_torques[0] + out.forces[0] * 0.1).norm() < 1e-9,
            "{:?}",
            a.joint_torques[0]
        );
        assert!(a.torque_utilization[0] > 0.0);
        assert_eq!(a.joint_torques[1], Vector3::zeros(), "no leg, no torques");
        // A relaxed range: normal_min 40 N on foot 2 (above its share of about 33 N).
        let mut relaxed = ContactStateV2::from_v1(&sample(&s, 2, 11 * MS));
        relaxed.contacts[2].set_normal_range(Some((40.0, 300.0)));
        c.step_input(Some(Input::V2(&relaxed)), 11 * MS, 0, &mut out);
        assert!(out.normal_force[2] >= 40.0 - 1e-6, "{}", out.normal_force[2]);
        assert_eq!(
            c.allocation().joint_torques[0],
            Vector3::zeros(),
            "the leg was for one tick"
        );
        // Version 1 again: the configured range [2, 150] N and no leg.
        c.step(Some(&sample(&s, 3, 12 * MS)), 12 * MS, 0, &mut out);
        assert_eq!(out.status, Status::FastPath);
        assert_eq!(out.input_version, 1);
        assert!(out.normal_force[4] > 2.0 - 1e-9 && out.normal_force[2] < 40.0);
        // A v2 sample whose sequence does not advance is stale, as for v1.
        let old = ContactStateV2::from_v1(&sample(&s, 3, 12 * MS));
        c.step_input(Some(Input::V2(&old)), 13 * MS, 0, &mut out);
        assert_eq!(c.counters().stale, 1);
        assert_eq!(out.input_version, 1);
    }

    #[test]
    fn live_parameters_take_effect() {
        let (mut c, s) = setup();
        let mut out = TickResult::default();
        let mut push = sample(&s, 1, 10 * MS);
        push.wrench_force[1] = 60.0;
        c.step(Some(&push), 10 * MS, 0, &mut out);
        assert_eq!(
            out.status,
            Status::FastPath,
            "60 N sideways on μ s = 0.54 is inside the cones"
        );
        let mut cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
        cfg.allocator.time_budget_us = 1e5;
        cfg.legs.defaults.mu = 0.2;
        cfg.allocator.solver.tol_feas = 1e-8;
        c.apply_live(&cfg.live().unwrap()).unwrap();
        c.step(Some(&sample(&push, 2, 11 * MS)), 11 * MS, 0, &mut out);
        assert_eq!(
            out.status,
            Status::Degraded,
            "60 N sideways on μ s = 0.18 cannot be met"
        );
    }

    /// A control clock (simulated time) that stops while the monotonic clock runs on: no
    /// timeout however long the pause; once it runs again the timeout counts in it.
    #[test]
    fn a_paused_control_clock_pauses_the_timeout() {
        let (mut c, s) = setup();
        let mut out = TickResult::default();
        let sim = 5_000 * MS;
        c.step_at(Some(Input::V1(&sample(&s, 1, 10 * MS))), 10 * MS, sim, 7, &mut out);
        assert_eq!(out.status, Status::FastPath);
        assert_eq!(
            (out.mono_ns, out.wall_ns),
            (10 * MS, 7),
            "mono and the ROS stamp as given"
        );
        // Ten seconds of wall time, no simulated time: still the answer, no timeout.
        for k in 1..=10 {
            c.step_at(None, (10 + k * 1000) * MS, sim, 7, &mut out);
            assert_eq!(out.status, Status::FastPath, "{k}");
        }
        // Simulated time runs on: 50 ms of it is within the timeout, 60 ms is beyond.
        c.step_at(None, 11_000 * MS, sim + 50 * MS, 7, &mut out);
        assert_eq!(out.status, Status::FastPath);
        c.step_at(None, 11_001 * MS, sim + 60 * MS, 7, &mut out);
        assert_eq!(out.status, Status::InputTimeout);
        // A fresh sample (its stamp judged on the monotonic clock) ends it.
        c.step_at(
            Some(Input::V1(&sample(&s, 2, 11_002 * MS))),
            11_002 * MS,
            sim + 61 * MS,
            7,
            &mut out,
        );
        assert_eq!(out.status, Status::FastPath);
    }

    /// A simulator at 0.1x real time: samples every 10 ms of wall time (1 ms of simulated
    /// time), never a timeout; the hold and the ramp, when it stops, last their configured
    /// simulated time (10x as long in wall time).
    #[test]
    fn a_slow_control_clock_slows_the_timeout_hold_and_ramp() {
        let (mut c, s) = setup();
        let mut out = TickResult::default();
        for k in 1..=100u64 {
            let mono = 10 * MS * k;
            c.step_at(Some(Input::V1(&sample(&s, k, mono))), mono, MS * k, 0, &mut out);
            assert_eq!(out.status, Status::FastPath, "{k}");
        }
        let full = total_z(&out);
        // It stops. 50 ms of simulated time (500 ms of wall time) later: within the timeout.
        let (mono0, sim0) = (1_000 * MS, 100 * MS);
        c.step_at(None, mono0 + 500 * MS, sim0 + 50 * MS, 0, &mut out);
        assert_eq!(out.status, Status::FastPath);
        // Holding: 50 + 99 ms.
        c.step_at(None, mono0 + 1_490 * MS, sim0 + 149 * MS, 0, &mut out);
        assert_eq!(out.status, Status::InputTimeout);
        assert!((total_z(&out) - full).abs() < 1e-9);
        // Half-way down the 400 ms ramp: 50 + 100 + 200 ms of simulated time.
        c.step_at(None, mono0 + 3_500 * MS, sim0 + 350 * MS, 0, &mut out);
        assert!((total_z(&out) - full / 2.0).abs() < 1e-6, "{}", total_z(&out));
    }

    /// The control clock jumping backwards: within the timeout, the timeout restarts; in the
    /// hold, the hold restarts (still `input_timeout`); in the ramp, the ramp goes on. The
    /// jump also lets the next sample restart the sequence. `clock_jumped_back` does the
    /// same when the time is not lower than the previous step's.
    #[test]
    fn a_backwards_jump_restarts_the_timeout_and_the_hold() {
        let (mut c, s) = setup();
        let mut out = TickResult::default();
        let t0 = 100_000 * MS;
        c.step_at(Some(Input::V1(&sample(&s, 9, 10 * MS))), 10 * MS, t0, 0, &mut out);
        let full = total_z(&out);
        // 40 ms in, the clock jumps back to 0 (a reset): a whole timeout again from there.
        c.step_at(None, 11 * MS, t0 + 40 * MS, 0, &mut out);
        c.step_at(None, 12 * MS, 0, 0, &mut out);
        assert_eq!(out.status, Status::FastPath);
        c.step_at(None, 13 * MS, 45 * MS, 0, &mut out);
        assert_eq!(out.status, Status::FastPath, "the timeout restarted at the jump");
        // The reset simulator's publisher starts its sequence again: taken at once.
        c.step_at(Some(Input::V1(&sample(&s, 1, 14 * MS))), 14 * MS, 46 * MS, 0, &mut out);
        assert_eq!(out.status, Status::FastPath);
        assert_eq!((out.input_sequence, c.counters().restarts), (1, 1));
        // Timed out and holding (60 + 80 ms), then a jump: the hold restarts.
        c.step_at(None, 15 * MS, 186 * MS, 0, &mut out);
        assert_eq!(out.status, Status::InputTimeout);
        c.step_at(None, 16 * MS, 10 * MS, 0, &mut out);
        assert_eq!(out.status, Status::InputTimeout, "a reset does not end the timeout");
        c.step_at(None, 17 * MS, 105 * MS, 0, &mut out);
        assert!((total_z(&out) - full).abs() < 1e-9, "holding 95 ms after the jump");
        // Half-way down the ramp (another 100 + 200 ms), then a jump: the ramp goes on.
        c.step_at(None, 18 * MS, 310 * MS, 0, &mut out);
        assert!((total_z(&out) - full / 2.0).abs() < 1e-6, "{}", total_z(&out));
        c.step_at(None, 19 * MS, 5 * MS, 0, &mut out);
        assert!((total_z(&out) - full / 2.0).abs() < 1e-6, "no force rises again");
        c.step_at(None, 20 * MS, 105 * MS, 0, &mut out);
        assert!((total_z(&out) - full / 4.0).abs() < 1e-6, "{}", total_z(&out));
        // A jump seen both ways (told, and the time lower) restarts once: 60 ms later the
        // input has timed out.
        c.step_at(
            Some(Input::V1(&sample(&s, 3, 21 * MS))),
            21 * MS,
            5_000 * MS,
            0,
            &mut out,
        );
        c.clock_jumped_back();
        c.step_at(None, 21 * MS, 1_000 * MS, 0, &mut out);
        c.step_at(None, 21 * MS, 1_040 * MS, 0, &mut out);
        assert_eq!(out.status, Status::FastPath);
        c.step_at(None, 21 * MS, 1_060 * MS, 0, &mut out);
        assert_eq!(out.status, Status::InputTimeout, "restarted at the jump, not after");
        // A reset learnt from the clock's source with the time not lower (it caught up).
        c.step_at(
            Some(Input::V1(&sample(&s, 4, 21 * MS))),
            21 * MS,
            1_106 * MS,
            0,
            &mut out,
        );
        c.step_at(None, 22 * MS, 1_146 * MS, 0, &mut out);
        c.clock_jumped_back();
        c.step_at(None, 23 * MS, 1_156 * MS, 0, &mut out);
        c.step_at(None, 24 * MS, 1_200 * MS, 0, &mut out);
        assert_eq!(out.status, Status::FastPath, "44 ms since the restart at 1156 ms");
    }

    /// `allocator.objective` switches live: the same sample, needing friction on μ 0.3,
    /// leaves a foot on its cone edge with min_interaction and every foot inside with
    /// max_margin, and back.
    #[test]
    fn the_objective_switches_live() {
        let (mut c, s) = setup();
        let mut out = TickResult::default();
        let mut cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
        cfg.allocator.time_budget_us = 1e5;
        cfg.legs.defaults.mu = 0.3;
        c.apply_live(&cfg.live().unwrap()).unwrap();
        let mut push = sample(&s, 1, 10 * MS);
        push.wrench_force[1] = 45.0;
        push.wrench_torque[0] = 14.0;
        let max_util = |r: &TickResult| r.utilization.iter().copied().fold(0.0, f64::max);
        c.step(Some(&push), 10 * MS, 0, &mut out);
        assert_eq!(out.status, Status::Solved, "{:?}", out.utilization);
        assert!(max_util(&out) > 1.0 - 1e-6, "{:?}", out.utilization);
        cfg.allocator.objective = helicoid_qp::Objective::MaxMargin;
        c.apply_live(&cfg.live().unwrap()).unwrap();
        c.step(Some(&sample(&push, 2, 11 * MS)), 11 * MS, 0, &mut out);
        assert_eq!(out.status, Status::Solved);
        assert!(!out.exact);
        assert!(max_util(&out) < 0.95, "{:?}", out.utilization);
        cfg.allocator.objective = helicoid_qp::Objective::MinInteraction;
        c.apply_live(&cfg.live().unwrap()).unwrap();
        c.step(Some(&sample(&push, 3, 12 * MS)), 12 * MS, 0, &mut out);
        assert!(max_util(&out) > 1.0 - 1e-6, "{:?}", out.utilization);
    }
}
