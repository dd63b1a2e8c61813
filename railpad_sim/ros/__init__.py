"""Everything of railpad_sim that imports rclpy: the nodes and their message conversions."""
import os

#: discovery stays on this machine unless the user says otherwise (ROS 2's own default is the
#: whole subnet): the default of every railpad_sim executable
DISCOVERY_RANGE_DEFAULT = "LOCALHOST"


def default_environment() -> None:
    """Set ``ROS_AUTOMATIC_DISCOVERY_RANGE`` to :data:`DISCOVERY_RANGE_DEFAULT` unless it is
    set; called by every entry point before ``rclpy.init``."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", DISCOVERY_RANGE_DEFAULT)
