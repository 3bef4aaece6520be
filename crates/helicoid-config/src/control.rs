//! What wakes the node's loop (`control.trigger`), and the grace of an input-woken tick.

use serde::{Deserialize, Serialize};

/// What wakes the loop (`control.trigger`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Trigger {
    /// A new input sample, signalled by its publisher on the event service beside the
    /// input service, is answered at once; without one the loop ticks 1.25 periods after a tick
    /// an input woke, then every period, so timeouts, the hold and the ramp run as in `timer`
    /// mode and the output never pauses for longer than 1.25 periods. (The quarter period
    /// keeps a publisher at the loop's rate, jittering less than that, from racing a deadline
    /// tick and doubling the output rate.) A publisher that does not signal is answered at
    /// the next such tick. The default: the answer to a state estimator's or simulator's sample
    /// no longer waits up to a period for the next tick (the phase lag a controller upstream
    /// would otherwise have to model), and nothing is lost for a publisher that does not signal.
    #[default]
    Input,
    /// A fixed grid of absolute deadlines, `rate_hz` apart, as ros2_control's loop: each tick
    /// takes the newest sample since the previous one. For a consumer that needs the output
    /// on a fixed grid whatever the input does.
    Timer,
}

impl Trigger {
    /// `input` or `timer`, as in the configuration.
    pub fn as_str(self) -> &'static str {
        match self {
            Trigger::Input => "input",
            Trigger::Timer => "timer",
        }
    }
}

/// In input mode, a tick an input woke is followed by a deadline one period and
/// `1 / INPUT_GRACE_DIV` of a period later (then every period while no input comes).
pub const INPUT_GRACE_DIV: u64 = 4;
