//! How a set of forces was obtained: the one status type of helicoid, from the
//! allocator to the wire (iceoryx2 `ForceSetpoints.status`, ROS
//! `helicoid_msgs/msg/FootForces.status` and its `STATUS_*` constants).
//!
//! The codes are stable: they are the wire values. The allocator (`helicoid-qp`)
//! produces the allocation outcomes ([`Status::ALLOCATION`]: `FastPath`, `Solved`,
//! `Degraded`, `Timeout`, `SolverFailed`); the node produces the input outcomes
//! (`InputTimeout`, `NoInput`, `RejectedInput`) when it does not allocate.
//!
//! ```
//! use helicoid::Status;
//! assert_eq!(Status::from_code(1), Some(Status::Solved));
//! assert_eq!(Status::Solved.code(), 1);
//! assert_eq!(Status::RejectedInput.as_str(), "rejected_input");
//! assert_eq!(Status::from_name("no_input"), Some(Status::NoInput));
//! assert_eq!(Status::from_code(8), None);
//! assert!(Status::ALL.iter().enumerate().all(|(i, s)| s.code() as usize == i));
//! ```

/// How the forces of one tick were obtained. `#[repr(u8)]`: the discriminant is the
/// wire code ([`Status::code`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Status {
    /// Allocator: the equilibrating (closed-form) forces already satisfied every cone
    /// and limit: they are the optimum, and no solver ran.
    FastPath = 0,
    /// Allocator: the program's optimum was found (by the exact path or Clarabel):
    /// equilibrium, cones and limits hold.
    Solved = 1,
    /// Allocator: the demand was infeasible (certified by the solver) or the stance
    /// set degenerate: every cone and limit holds, the wrench is met as well as the
    /// priorities allow, and the residual says by how much it is missed.
    Degraded = 2,
    /// Allocator: the time budget ran out. Forces: the solver's last iterate if it met
    /// every constraint, else the equilibrating forces clipped into the cones.
    Timeout = 3,
    /// Node: no fresh input within the configured input timeout: the last forces are
    /// held, then ramped to zero.
    InputTimeout = 4,
    /// Node: no input has arrived yet: every force is zero. The default.
    #[default]
    NoInput = 5,
    /// Node: the newest input failed validation and was ignored; the last good answer
    /// is repeated.
    RejectedInput = 6,
    /// Allocator: the solver stopped without an answer (iteration cap, numerical
    /// trouble). Forces: as for `Timeout`.
    SolverFailed = 7,
}

impl Status {
    /// Every status, in code order (`ALL[c]` has code `c`).
    pub const ALL: [Status; 8] = [
        Status::FastPath,
        Status::Solved,
        Status::Degraded,
        Status::Timeout,
        Status::InputTimeout,
        Status::NoInput,
        Status::RejectedInput,
        Status::SolverFailed,
    ];

    /// The statuses the allocator produces, in code order.
    pub const ALLOCATION: [Status; 5] = [
        Status::FastPath,
        Status::Solved,
        Status::Degraded,
        Status::Timeout,
        Status::SolverFailed,
    ];

    /// Number of statuses (the length of per-status tables).
    pub const COUNT: usize = Self::ALL.len();

    /// The wire code, 0 to 7.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The status of a wire code, `None` for an unknown code.
    pub const fn from_code(code: u32) -> Option<Status> {
        if code < Self::COUNT as u32 {
            Some(Self::ALL[code as usize])
        } else {
            None
        }
    }

    /// Stable snake_case name, as in logs, `helicoid solve --json` and the Python
    /// bindings (`"fast_path"`, `"solved"`, ...).
    pub const fn as_str(self) -> &'static str {
        match self {
            Status::FastPath => "fast_path",
            Status::Solved => "solved",
            Status::Degraded => "degraded",
            Status::Timeout => "timeout",
            Status::InputTimeout => "input_timeout",
            Status::NoInput => "no_input",
            Status::RejectedInput => "rejected_input",
            Status::SolverFailed => "solver_failed",
        }
    }

    /// The status of a name of [`Status::as_str`], `None` for any other string.
    pub fn from_name(name: &str) -> Option<Status> {
        Self::ALL.into_iter().find(|s| s.as_str() == name)
    }

    /// `true` for the statuses whose forces produce the demanded wrench (to the
    /// solver's tolerance) inside every cone and limit: `FastPath` and `Solved`.
    pub const fn meets_wrench(self) -> bool {
        matches!(self, Status::FastPath | Status::Solved)
    }

    /// `true` for the statuses the allocator produces ([`Status::ALLOCATION`]).
    pub const fn is_allocation(self) -> bool {
        !matches!(self, Status::InputTimeout | Status::NoInput | Status::RejectedInput)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_names_and_tables_agree() {
        for (i, s) in Status::ALL.into_iter().enumerate() {
            assert_eq!(s.code() as usize, i);
            assert_eq!(Status::from_code(i as u32), Some(s));
            assert_eq!(Status::from_name(s.as_str()), Some(s));
            assert_eq!(s.to_string(), s.as_str());
            assert_eq!(s.is_allocation(), Status::ALLOCATION.contains(&s));
        }
        assert_eq!(Status::from_code(8), None);
        assert_eq!(Status::from_code(u32::MAX), None);
        assert_eq!(Status::from_name("Solved"), None);
        assert_eq!(Status::default(), Status::NoInput);
        let mut names: Vec<_> = Status::ALL.iter().map(|s| s.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Status::COUNT);
    }
}
