"""A :class:`railpad_sim.sweep.track_status.Status` as diagnostic_msgs messages."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


def status_msg(st, name: str) -> DiagnosticStatus:
    return DiagnosticStatus(level=bytes([st.level]), name=name, message=st.message,
                            hardware_id="railpad_sim",
                            values=[KeyValue(key=k, value=v) for k, v in st.values])


def diagnostic_array(st, name: str, stamp) -> DiagnosticArray:
    """``/diagnostics``' message of one status, stamped ``stamp`` (builtin_interfaces/Time)."""
    array = DiagnosticArray(status=[status_msg(st, name)])
    array.header.stamp = stamp
    return array
