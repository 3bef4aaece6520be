"""Real ROS 2 Jazzy in the test venv (launch_scripts/setup_venv.sh: PyPI wheels, helicoid_msgs
built by launch_scripts/setup_ros.sh): rclpy on Fast DDS, helicoid_msgs through an rclpy
publisher and subscription in this process, the REP-2011 type descriptions, and the
environment python/helicoid_ros gives subprocesses."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import helicoid_ros
from helicoid_testing import dds_domain

ROOT = Path(__file__).resolve().parent.parent

DOMAIN = dds_domain()
# rclpy's Node() imports lark 0.12, which imports the deprecated sre_parse / sre_constants.
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")


@pytest.fixture
def node(monkeypatch):
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # read by rcl at init
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    n = Node("helicoid_test_ros_env", context=ctx)
    try:
        yield n
    finally:
        n.destroy_node()
        rclpy.shutdown(context=ctx)


def test_helicoid_msgs_round_trip_through_rclpy(node):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.utilities import get_rmw_implementation_identifier
    from helicoid_msgs.msg import ContactForce, FootForces

    assert get_rmw_implementation_identifier() == "rmw_fastrtps_cpp"
    assert node.context.get_domain_id() == DOMAIN
    got = []
    node.create_subscription(FootForces, "/test_ros_env/foot_forces", got.append, 10)
    pub = node.create_publisher(FootForces, "/test_ros_env/foot_forces", 10)
    msg = FootForces(input_sequence=2**40 + 7, status=FootForces.STATUS_SOLVED, iterations=12,
                     solve_time_us=41.5, screw_translation=True)
    msg.header.frame_id = "base_link"
    msg.fallback = FootForces.FALLBACK_LAST_ITERATE
    msg.contacts = [ContactForce(name="left_front", in_contact=True, normal_force=98.1,
                                 friction_utilization=0.25, has_leg=True,
                                 joint_torques=[-4.9, 0.5, 1e-3], torque_utilization=0.98,
                                 torque_limited=False),
                    ContactForce(name="right_rear", in_contact=False)]
    msg.contacts[0].force.z = 98.1
    msg.residual.torque.x = -1e-9
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + 10.0
    while not got and time.monotonic() < deadline:
        pub.publish(msg)
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    assert got, "no FootForces came back through Fast DDS within 10 s"
    assert got[0] == msg
    assert [c.name for c in got[0].contacts] == ["left_front", "right_rear"]
    assert list(got[0].contacts[0].joint_torques) == [-4.9, 0.5, 1e-3] and got[0].fallback == 1
    # The endpoint announces the hash that the build wrote into the type description.
    (info,) = node.get_publishers_info_by_topic("/test_ros_env/foot_forces")
    assert info.topic_type == "helicoid_msgs/msg/FootForces"
    assert str(info.topic_type_hash) == helicoid_ros.type_hash("helicoid_msgs/msg/FootForces")
    assert rclpy.ok(context=node.context)


def test_type_descriptions_carry_rihs01_hashes():
    v = helicoid_ros.check()
    assert Path(sys.prefix) == v, "pytest should run in the venv that holds ROS"
    share = helicoid_ros.share_dir("helicoid_msgs") / "msg"
    assert sorted(p.name for p in share.glob("*.json")) == ["ContactForce.json", "FootForces.json"]
    ff = helicoid_ros.type_hashes("helicoid_msgs/msg/FootForces")
    for t in ("helicoid_msgs/msg/FootForces", "helicoid_msgs/msg/ContactForce", "std_msgs/msg/Header",
              "geometry_msgs/msg/Wrench", "builtin_interfaces/msg/Time"):
        assert ff[t].startswith("RIHS01_") and len(ff[t]) == 7 + 64, t
    # Referenced types carry the hashes of their own packages' descriptions.
    assert ff["helicoid_msgs/msg/ContactForce"] == helicoid_ros.type_hash("helicoid_msgs/msg/ContactForce")
    assert ff["std_msgs/msg/Header"] == helicoid_ros.type_hash("std_msgs/msg/Header")
    assert helicoid_ros.type_hash("rcl_interfaces/srv/GetParameters").startswith("RIHS01_")


def test_subprocess_environment():
    code = "import rclpy; from helicoid_msgs.msg import FootForces; print(FootForces.__module__)"
    # A child that inherits the wheels' bootstrap mark without their library path (another
    # venv's process, an environment built by hand) cannot load the type support...
    bare = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), helicoid_ros.BOOTSTRAP_MARK: "1"}
    r = subprocess.run([helicoid_ros.python(), "-c", code], env=bare, capture_output=True, text=True,
                       timeout=60, cwd="/")
    assert r.returncode != 0
    # ...and helicoid_ros.env() gives one that can.
    e = helicoid_ros.env(bare, domain_id=DOMAIN, localhost=True)
    assert helicoid_ros.BOOTSTRAP_MARK not in e and e["ROS_DOMAIN_ID"] == str(DOMAIN)
    assert e["AMENT_PREFIX_PATH"].split(os.pathsep)[0] == str(helicoid_ros.prefix())
    r = subprocess.run([helicoid_ros.python(), "-c", code], env=e, capture_output=True, text=True,
                       timeout=60, cwd="/")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "helicoid_msgs.msg._foot_forces"

