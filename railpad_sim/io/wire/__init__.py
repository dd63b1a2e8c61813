"""The messages railpad_sim defines on top of std_msgs and geometry_msgs, one module each, so
that every node, the recorder, replay, ``analyze`` and a user's own subscriber read and write
them the same way. Each module has ``TOPIC`` (where it applies), ``MSG_TYPE``, ``to_cdr`` /
``from_cdr`` (bytes, no rclpy), ``to_msg`` / ``from_msg`` (rclpy messages; std_msgs imported
only when called; ``from_msg`` also takes mcap_ros2 decoded objects and dicts):

- :mod:`.command`: the load command (``<ns>/load_command``, Vector3);
- :mod:`.samples`: the load-point sample batch (``<ns>/load_point/samples``) and the gap check
  every receiver uses (:class:`~.samples.GapCheck`);
- :mod:`.results`: a sweep point result (``/sweep/results``);
- :mod:`.arrays`: the track node's labelled one-dimensional arrays;
- :mod:`.cdr`: the CDR of Float64MultiArray and Vector3 they are built on, and
  :func:`~.cdr.reshape`, the std_msgs reading of a layout.

Layouts are documented field by field in ``docs/contracts.md``; :data:`LAYOUT_VERSION` is the
one written (readers take version 1 too). Nothing here imports rclpy.
"""
from railpad_sim.io.wire.samples import LAYOUT_VERSION

__all__ = ["LAYOUT_VERSION"]
