"""A ROS 2 node driving a robot with Bessel's controller (besselnav.ros.Nav2Controller).

Needs a ROS 2 installation (rclpy, nav_msgs, geometry_msgs, nav2_msgs; Humble or later) and
besselnav in the same Python (pip install besselnav).  It cannot run without ROS; every decision
it makes is the tested class's (tests/test_ros_nav2.py), the node only converts messages.

nav2's controller server loads C++ plugins only, so this node stands in its place: it takes the
global plan on /plan (nav_msgs/Path, as nav2's planner server publishes it), the robot's pose and
velocity on /odom (nav_msgs/Odometry, in the plan's frame), the speed limit on /speed_limit
(nav2_msgs/SpeedLimit), and publishes /cmd_vel (geometry_msgs/Twist) at controller_frequency.
Its parameters are Nav2Parameters' (docs/ros2.md):

    python3 bessel_controller_node.py --ros-args -p max_vel_x:=0.4 -p controller_frequency:=20.0
"""

import math

import rclpy
from geometry_msgs.msg import Twist
from nav2_msgs.msg import SpeedLimit
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node

from besselnav.ros import Nav2Controller
from besselnav.ros.nav2 import ControllerException, Nav2Parameters

#: The parameters a node may set (plain numbers; obstacles are not taken from parameters).
NUMBERS = [f for f in Nav2Parameters.__dataclass_fields__ if f != "obstacles"]


def yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class BesselControllerNode(Node):
    def __init__(self):
        super().__init__("bessel_controller")
        defaults = Nav2Parameters()
        for name in NUMBERS:
            value = getattr(defaults, name)
            self.declare_parameter(name, value if value is not None else 0.0)
        given = {n: self.get_parameter(n).value for n in NUMBERS}
        given["gain"] = given["gain"] or None  # 0: each segment's own gain
        self.controller = Nav2Controller()
        self.controller.configure(given)
        self.controller.activate()
        self.odometry = None
        self.create_subscription(Path, "plan", self.on_plan, 1)
        self.create_subscription(Odometry, "odom", self.on_odom, 10)
        self.create_subscription(SpeedLimit, "speed_limit", self.on_speed_limit, 1)
        self.publisher = self.create_publisher(Twist, "cmd_vel", 1)
        self.create_timer(1.0 / given["controller_frequency"], self.on_timer)
        self.planned = False

    def on_plan(self, path):
        poses = [
            (p.pose.position.x, p.pose.position.y, yaw(p.pose.orientation)) for p in path.poses
        ]
        if poses:
            self.controller.set_plan(poses)
            self.planned = True

    def on_odom(self, odometry):
        self.odometry = odometry

    def on_speed_limit(self, message):
        self.controller.set_speed_limit(message.speed_limit, message.percentage)

    def on_timer(self):
        if self.odometry is None or not self.planned:
            return
        p, t = self.odometry.pose.pose, self.odometry.twist.twist
        pose = (p.position.x, p.position.y, yaw(p.orientation))
        try:
            v, omega = self.controller.compute_velocity_commands(pose, (t.linear.x, t.angular.z))
        except ControllerException as error:
            self.get_logger().error(str(error))
            v, omega = 0.0, 0.0
        command = Twist()
        command.linear.x, command.angular.z = v, omega
        self.publisher.publish(command)


def main():
    rclpy.init()
    node = BesselControllerNode()
    try:
        rclpy.spin(node)
    finally:
        node.controller.cancel()
        node.publisher.publish(Twist())  # stop the robot
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
