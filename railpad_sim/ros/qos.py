"""The QoS of every railpad_sim topic, chosen once (see README, "Topics and QoS")."""
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

#: load commands: every command matters, few of them
COMMAND = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST)
#: node / pad positions: published once, late joiners get them
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: snapshots of the whole rail: the latest matters, a lost one is replaced by the next
SNAPSHOT = qos_profile_sensor_data
#: what a user looks at (rail/markers, rail/cloud, ...): the latest matters; reliable, so that
#: RViz's and Foxglove's default subscriptions (reliable or best effort) both match
VIEW = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
#: status, results
STATUS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def samples(depth: int) -> QoSProfile:
    """Load-point sample batches: a lossless stream; ``depth`` batches of history."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST)


def clock() -> QoSProfile:
    """/clock: reliable, so recorders see every tick; best-effort subscribers match too."""
    return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
