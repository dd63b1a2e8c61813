"""Everything of railpad_sim that imports rclpy: the nodes and their message conversions."""
import os
from collections.abc import MutableMapping

from railpad_sim.io.config import packaged_config_path

#: discovery stays on this machine unless the user says otherwise (ROS 2's own default is the
#: whole subnet): the default of every railpad_sim executable
DISCOVERY_RANGE_DEFAULT = "LOCALHOST"


def default_environment() -> None:
    """Set ``ROS_AUTOMATIC_DISCOVERY_RANGE`` to :data:`DISCOVERY_RANGE_DEFAULT` unless it is
    set; called by every entry point before ``rclpy.init``."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", DISCOVERY_RANGE_DEFAULT)


#: the Fast DDS profile that keeps every UDP socket on the loopback interface (in ``config/``,
#: installed to ``share/railpad_sim/config/``; docs/nodes.md)
LOOPBACK_PROFILE = "fastdds_localhost.xml"
#: RMW_IMPLEMENTATION values that mean Fast DDS ("": ROS 2's default, rmw_fastrtps_cpp)
FASTDDS_RMWS = ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")


def confine_transports(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` with Fast DDS, bind the node's sockets
    to the loopback interface: point ``FASTDDS_DEFAULT_PROFILES_FILE`` at the packaged
    :data:`LOOPBACK_PROFILE` and hand rmw_fastrtps the range ``SYSTEM_DEFAULT`` (its own
    LOCALHOST set-up appends a UDPv4 transport bound to 0.0.0.0 whatever the profile says; the
    profile does what that set-up does, on loopback only). Called before ``rclpy.init``;
    returns the profile's path, or None when it leaves everything as it is: another range,
    another RMW, a Fast DDS profile of the user's (either variable, or
    ``DEFAULT_FASTDDS_PROFILES.xml`` in the working directory, or ``SKIP_DEFAULT_XML_FILE``),
    ``ROS_STATIC_PEERS`` set (peers elsewhere need the external interface), or no profile
    installed."""
    if environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        return None
    if environ.get("RMW_IMPLEMENTATION", "") not in FASTDDS_RMWS:
        return None
    if any(environ.get(name) for name in ("FASTDDS_DEFAULT_PROFILES_FILE",
                                          "FASTRTPS_DEFAULT_PROFILES_FILE",
                                          "SKIP_DEFAULT_XML_FILE", "ROS_STATIC_PEERS")):
        return None
    if os.path.isfile("DEFAULT_FASTDDS_PROFILES.xml"):
        return None
    profile = packaged_config_path(LOOPBACK_PROFILE)
    if profile is None:
        return None
    environ["FASTDDS_DEFAULT_PROFILES_FILE"] = profile
    environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    return profile
