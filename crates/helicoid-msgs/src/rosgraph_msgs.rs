//! `rosgraph_msgs`: only [`Clock`], the message of `/clock` (simulated time).

use serde::{Deserialize, Serialize};

use crate::{builtin_interfaces::Time, ros_message};

/// `rosgraph_msgs/msg/Clock`: the current time of a simulator (or a bag player), published on
/// `/clock`; a node with `use_sim_time` takes it as its ROS time.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Clock {
    /// The simulated time.
    pub clock: Time,
}
ros_message!(Clock, "rosgraph_msgs", "Clock");

/// The REP 2011 hash rosidl generates for `rosgraph_msgs/msg/Clock` (Jazzy,
/// `share/rosgraph_msgs/msg/Clock.json` of `ros-jazzy-rosgraph-msgs` 2.0.3).
pub const CLOCK_HASH: &str = "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{cdr, RosMessage};

    #[test]
    fn clock_wire_layout_and_hash() {
        let c = Clock {
            clock: Time::new(12, 500_000_000),
        };
        let bytes = cdr::to_payload(&c).unwrap();
        assert_eq!(bytes, [0, 1, 0, 0, 12, 0, 0, 0, 0x00, 0x65, 0xcd, 0x1d]);
        assert_eq!(cdr::from_payload::<Clock>(&bytes).unwrap(), c);
        assert_eq!(Clock::type_hash().unwrap().to_string(), CLOCK_HASH);
        assert_eq!(Clock::type_name().dds_msg_type(), "rosgraph_msgs::msg::dds_::Clock_");
    }
}
