"""ROS 2 for besselnav: runs written as ROS 2 bags, bags replayed to a controller, and Bessel's
controller in the shape of a nav2 controller plugin (``docs/ros2.md``).

Nothing here needs a ROS 2 installation.  Bags are written and read with ``rosbags`` (the ``ros``
extra, imported only when a bag is); :class:`Nav2Controller` takes and returns plain Python
types, for a ROS 2 node to wrap (``examples/ros2/bessel_controller_node.py``).
"""

from .nav2 import ControllerException, Nav2Controller, Nav2Parameters
from .recording import PathRecord, Recording, Scan, from_loop, from_simulation

__all__ = [
    "ControllerException",
    "Nav2Controller",
    "Nav2Parameters",
    "PathRecord",
    "Recording",
    "Scan",
    "from_loop",
    "from_simulation",
]
