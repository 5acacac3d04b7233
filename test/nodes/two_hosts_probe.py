"""A probe that test_two_hosts.py runs inside one of its network namespaces ("hosts").

The test process itself stays in the machine's own namespace, where it cannot reach DDS in the
two others; so it runs this script on a host with ``ip netns exec`` and talks to it through
its standard streams: commands on stdin, one per line; events on stdout, one JSON object per
line (``{"event": ...}``).

Roles:

``control [LISTENERS]``
    Beside the suite on the control host (LISTENERS: subscribers of ``target_pose`` to wait
    for, default 1, the planner; 2 with the recorder). Events: ``phase`` (every phase, with
    the wall time), ``ready`` (the simulator's object pose, the phase and the listeners),
    ``moving`` (once the vehicle goes faster than 0.05 m/s, after ``watch_motion``),
    ``joint_states`` (the first one after ``watch_joint_states``), ``answer`` (a service).
    Commands: ``target`` (publish the latest object pose as the target), ``call NAME``
    (a ``std_srvs/srv/Trigger``), ``watch_motion``, ``watch_joint_states``, ``lift``
    (report the object's rise since the first pose, m), ``quit``.
``vehicle``
    Beside the simulator on the vehicle's host. It records when each ``cmd_vel`` arrived (the
    DDS reception time, wall clock ns: what a busy executor here does later does not shift it)
    and, for every ``joint_states``, its stamp (simulation time), the vehicle's speed and when
    it was published (the DDS source time, wall clock ns). One machine, one wall clock.
    Command ``report`` prints them as one ``report`` event.
"""

from __future__ import annotations

import json
import queue
import sys
import threading
import time

import rclpy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
MOVING_SPEED = 0.05  # m/s


def emit(event: str, **values: object) -> None:
    """Write one event line and flush it (the test reads it at once)."""
    print(json.dumps({"event": event, "wall": time.monotonic(), **values}), flush=True)


def stamp_ns(stamp: object) -> int:
    return stamp.sec * 10**9 + stamp.nanosec


class Control:
    """The control host's probe: phases, the target, services, the vehicle's motion."""

    def __init__(self, node: rclpy.node.Node, listeners: int) -> None:
        self.node = node
        self.listeners = listeners
        self.phases: list[str] = []
        self.first_pose: PoseStamped | None = None
        self.pose: PoseStamped | None = None
        self.watch_motion = self.watch_joint_states = False
        self.ready = False
        self.calls: list[tuple[str, object]] = []
        node.create_subscription(String, "/umlm/phase", self.on_phase, LATCHED)
        node.create_subscription(PoseStamped, "/umlm/sim/object_pose", self.on_pose, 10)
        node.create_subscription(Odometry, "/umlm/odom", self.on_odom, 10)
        node.create_subscription(JointState, "/umlm/joint_states", self.on_joint_states, 10)
        self.target = node.create_publisher(PoseStamped, "/umlm/target_pose", 10)

    def on_phase(self, msg: String) -> None:
        self.phases.append(msg.data)
        emit("phase", phase=msg.data)

    def on_pose(self, msg: PoseStamped) -> None:
        self.first_pose = self.first_pose or msg
        self.pose = msg

    def on_odom(self, msg: Odometry) -> None:
        if self.watch_motion and abs(msg.twist.twist.linear.x) > MOVING_SPEED:
            self.watch_motion = False
            emit("moving", x=msg.pose.pose.position.x, speed=msg.twist.twist.linear.x,
                 stamp_ns=stamp_ns(msg.header.stamp))

    def on_joint_states(self, msg: JointState) -> None:
        if self.watch_joint_states:
            self.watch_joint_states = False
            emit("joint_states", stamp_ns=stamp_ns(msg.header.stamp))

    def poll(self) -> None:
        if not self.ready and self.pose is not None and self.phases and \
                self.target.get_subscription_count() >= self.listeners:
            self.ready = True
            emit("ready")
        for name, future in list(self.calls):
            if future.done():
                self.calls.remove((name, future))
                result = future.result()
                emit("answer", name=name, success=result.success, message=result.message)

    def command(self, line: str) -> None:
        word, _, argument = line.partition(" ")
        if word == "target":
            self.target.publish(self.pose)
            emit("target_sent")
        elif word == "call":
            client = self.node.create_client(Trigger, argument)
            if not client.wait_for_service(timeout_sec=10.0):
                emit("answer", name=argument, success=False, message="no such service")
                return
            self.calls.append((argument, client.call_async(Trigger.Request())))
        elif word == "watch_motion":
            self.watch_motion = True
        elif word == "watch_joint_states":
            self.watch_joint_states = True
        elif word == "lift":
            emit("lift", rise=self.pose.pose.position.z - self.first_pose.pose.position.z)


class Vehicle:
    """The vehicle host's probe: when cmd_vel arrived and the vehicle's speed, sim time."""

    def __init__(self, node: rclpy.node.Node) -> None:
        self.cmd_vel: list[tuple[int, float]] = []  # (wall ns received, linear.x)
        self.speeds: list[tuple[int, float, int]] = []  # (stamp ns, speed m/s, wall ns sent)
        node.create_subscription(JointState, "/umlm/joint_states", self.on_joint_states, 1000)
        node.create_subscription(Twist, "/umlm/cmd_vel", self.on_cmd_vel, 1000)

    def on_joint_states(self, msg: JointState, info: dict) -> None:
        index = list(msg.name).index("vehicle_x")
        self.speeds.append((stamp_ns(msg.header.stamp), msg.velocity[index],
                            info["source_timestamp"]))

    def on_cmd_vel(self, msg: Twist, info: dict) -> None:
        self.cmd_vel.append((info["received_timestamp"], msg.linear.x))

    def poll(self) -> None:
        pass

    def command(self, line: str) -> None:
        if line == "report":
            emit("report", cmd_vel=self.cmd_vel, speeds=self.speeds)


def main() -> int:
    role = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node(f"two_hosts_{role}_probe")
    if role == "control":
        probe = Control(node, int(sys.argv[2]) if len(sys.argv) > 2 else 1)
    else:
        probe = Vehicle(node)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    commands: queue.Queue[str] = queue.Queue()

    def read_commands() -> None:
        for line in sys.stdin:
            commands.put(line.strip())
        commands.put("quit")

    threading.Thread(target=read_commands, daemon=True).start()
    emit("started", role=role)
    try:
        while True:
            executor.spin_once(timeout_sec=0.01)
            probe.poll()
            try:
                line = commands.get_nowait()
            except queue.Empty:
                continue
            if line == "quit":
                break
            probe.command(line)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
