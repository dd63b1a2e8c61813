"""What a ROS 2 MCAP recording of railpad_sim declares: its metadata keys, the message types
(definitions and type hashes of the messages it records) and their QoS (rosbag2's form)."""
from __future__ import annotations

import zlib
from collections.abc import Iterable, Mapping
from typing import Any

import yaml
from mcap.writer import LIBRARY_IDENTIFIER
from mcap_ros2 import __version__ as _MCAP_ROS2_VERSION

from railpad_sim.errors import RailpadSimError

MCAP_MAGIC = b'\x89MCAP0\r\n'
METADATA_NAME = 'railpad_sim'
METADATA_KEY = 'config_json'
#: the CRC32 (8 hex digits) of METADATA_KEY's text (UTF-8), in the same record
METADATA_CRC_KEY = 'config_json_crc32'
LIBRARY = f'railpad_sim.recording; {LIBRARY_IDENTIFIER}; mcap-ros2-support/{_MCAP_ROS2_VERSION}'
_SEPARATOR = '=' * 80 + '\n'

# Bare .msg texts (comments dropped) of the message types railpad_sim uses.
_MSG_DEFS = {
    'builtin_interfaces/msg/Time': 'int32 sec\nuint32 nanosec\n',
    'std_msgs/msg/Header': 'builtin_interfaces/Time stamp\nstring frame_id\n',
    'std_msgs/msg/MultiArrayDimension': 'string label\nuint32 size\nuint32 stride\n',
    'std_msgs/msg/MultiArrayLayout': 'MultiArrayDimension[] dim\nuint32 data_offset\n',
    'std_msgs/msg/Float64MultiArray': 'MultiArrayLayout layout\nfloat64[] data\n',
    'std_msgs/msg/Float64': 'float64 data\n',
    'std_msgs/msg/String': 'string data\n',
    'geometry_msgs/msg/Vector3': 'float64 x\nfloat64 y\nfloat64 z\n',
    'geometry_msgs/msg/Vector3Stamped': 'std_msgs/Header header\nVector3 vector\n',
    'rosgraph_msgs/msg/Clock': 'builtin_interfaces/Time clock\n',
    'rcl_interfaces/msg/ParameterEvent':
        'builtin_interfaces/Time stamp\nstring node\nParameter[] new_parameters\n'
        'Parameter[] changed_parameters\nParameter[] deleted_parameters\n',
    'rcl_interfaces/msg/Parameter': 'string name\nParameterValue value\n',
    'rcl_interfaces/msg/ParameterValue':
        'uint8 type\nbool bool_value\nint64 integer_value\nfloat64 double_value\n'
        'string string_value\nbyte[] byte_array_value\nbool[] bool_array_value\n'
        'int64[] integer_array_value\nfloat64[] double_array_value\n'
        'string[] string_array_value\n',
}
# RIHS01 type hashes, copied from the installed packages' share/<pkg>/msg/<Type>.json.
TYPE_HASHES = {
    'std_msgs/msg/Float64MultiArray':
        'RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f',
    'std_msgs/msg/Float64':
        'RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a',
    'std_msgs/msg/String':
        'RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18',
    'std_msgs/msg/Header':
        'RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01',
    'geometry_msgs/msg/Vector3':
        'RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d',
    'geometry_msgs/msg/Vector3Stamped':
        'RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a',
    'rosgraph_msgs/msg/Clock':
        'RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564',
    'builtin_interfaces/msg/Time':
        'RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197',
    'rcl_interfaces/msg/ParameterEvent':
        'RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204',
}
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
               'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}

# rmw enum values -> rosbag2 (metadata v9) policy names.
_POLICIES = {
    'history': ('system_default', 'keep_last', 'keep_all', 'unknown'),
    'reliability': ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available'),
    'durability': ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available'),
    'liveliness': ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic',
                   'unknown', 'best_available'),
}
_DURATIONS = ('deadline', 'lifespan', 'liveliness_lease_duration')
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}  # RMW_DURATION_INFINITE
DEFAULT_QOS = {  # what rosbag2 records for a default rclpy/rclcpp publisher (depth 10)
    'history': 'keep_last', 'depth': 10, 'reliability': 'reliable', 'durability': 'volatile',
    'deadline': INFINITE_DURATION, 'lifespan': INFINITE_DURATION, 'liveliness': 'automatic',
    'liveliness_lease_duration': INFINITE_DURATION, 'avoid_ros_namespace_conventions': False,
}


class RecordingError(RailpadSimError):
    """A recording cannot be written or read (bad file, unknown topic/type, bad message)."""


# --------------------------------------------------------------------------- types


def canonical_type(msg_type: str) -> str:
    """Return ``pkg/msg/Type`` for ``pkg/msg/Type`` or ``pkg/Type``."""
    parts = msg_type.strip().split('/')
    if len(parts) == 2:
        parts.insert(1, 'msg')
    if len(parts) != 3 or not all(parts):
        raise RecordingError(f'message type {msg_type!r} is not of the form pkg/msg/Type')
    return '/'.join(parts)


def _dependencies(msg_type: str) -> list[str]:
    """Non-primitive field types of a bare definition, as ``pkg/Type``, sorted."""
    pkg = msg_type.split('/')[0]
    deps = set()
    for line in _MSG_DEFS[msg_type].splitlines():
        tokens = line.split('#')[0].split()
        if not tokens:
            continue
        base = tokens[0].split('[')[0].split('<=')[0]
        if base not in _PRIMITIVES:
            deps.add(base if '/' in base else f'{pkg}/{base}')
    return sorted(deps)


def message_definition(msg_type: str) -> str:
    """Full ros2msg schema text for a built-in type, laid out like rosbag2 does."""
    root = canonical_type(msg_type)
    if root not in _MSG_DEFS:
        raise RecordingError(f'no built-in definition for {root}; pass definition=')
    seen: set[str] = set()

    def expand(name: str) -> str:
        text = _MSG_DEFS[name]
        for dep in _dependencies(name):
            if dep not in seen:
                seen.add(dep)
                text += f'\n{_SEPARATOR}MSG: {dep}\n' + expand(canonical_type(dep))
        return text
    return expand(root)


# --------------------------------------------------------------------------- QoS


def _policy(key: str, value: Any) -> str:
    names = _POLICIES[key]
    if isinstance(value, int) and 0 <= int(value) < len(names):
        return names[int(value)]
    name = str(getattr(value, 'name', value)).lower()
    if name not in names:
        raise RecordingError(f'invalid QoS {key} {value!r}; expected one of {names}')
    return name


def _duration(value: Any) -> dict:
    """Duration as ``{sec, nsec}`` from a mapping, int ns, float s or rclpy Duration."""
    if isinstance(value, Mapping):
        return {'sec': int(value.get('sec', 0)), 'nsec': int(value.get('nsec', 0))}
    if hasattr(value, 'nanoseconds'):
        value = int(value.nanoseconds)
    elif isinstance(value, float):
        value = round(value * 1e9)
    nsec = int(value)
    return {'sec': nsec // 10**9, 'nsec': nsec % 10**9}


def normalize_qos(qos: Any = None) -> dict:
    """Canonical QoS dict (keys of :data:`DEFAULT_QOS`) from a dict, QoS-like object or None.

    Policies may be rmw ints (v8 bags), names (``'best_effort'``) or enums with ``.name``;
    missing keys take :data:`DEFAULT_QOS` values.
    """
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in DEFAULT_QOS.items()}
    if qos is None:
        return out
    if isinstance(qos, Mapping):
        unknown = set(qos) - set(DEFAULT_QOS)
        if unknown:
            raise RecordingError(f'unknown QoS keys {sorted(unknown)}')

    def get(key: str) -> Any:
        return qos.get(key) if isinstance(qos, Mapping) else getattr(qos, key, None)

    for key in DEFAULT_QOS:
        value = get(key)
        if value is None:
            continue
        try:
            if key in _POLICIES:
                out[key] = _policy(key, value)
            elif key in _DURATIONS:
                out[key] = _duration(value)
            else:
                out[key] = int(value) if key == 'depth' else bool(value)
        except (TypeError, ValueError, OverflowError):
            raise RecordingError(f'invalid QoS {key} {value!r}') from None
    return out


def qos_to_yaml(profiles: Iterable[Any]) -> str:
    """Serialize QoS profiles as the ``offered_qos_profiles`` string rosbag2 writes."""
    dumped = yaml.safe_dump([normalize_qos(p) for p in profiles],
                            sort_keys=False, default_flow_style=False)
    return dumped.rstrip('\n')


def parse_qos_yaml(text: str) -> list[dict]:
    """Parse an ``offered_qos_profiles`` string (rosbag2 v8 ints or v9 names)."""
    if not text or not text.strip():
        return []
    try:
        items = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise RecordingError(f'offered_qos_profiles is not YAML: {exc}') from None
    if not isinstance(items, list) or not all(isinstance(i, Mapping) for i in items):
        raise RecordingError('offered_qos_profiles is not a YAML list of mappings')
    return [normalize_qos(item) for item in items]


# --------------------------------------------------------------------------- writing


def metadata_crc(text: str) -> str:
    """The CRC32 of a metadata text (UTF-8), 8 hex digits (:data:`METADATA_CRC_KEY`)."""
    return f'{zlib.crc32(text.encode("utf-8")):08x}'
