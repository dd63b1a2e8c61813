"""Starting a node: discovery confined (:func:`railpad_sim.ros.default_environment`), the
``--params-file`` arguments checked and rclpy started, with one-line errors."""
from __future__ import annotations

import sys


def init_rclpy(node: str, args=None) -> bool:
    """Check the ``--params-file`` arguments, confine discovery and ``rclpy.init``; False after
    one line on stderr when any of it fails (a file rcl could not parse, say)."""
    import rclpy

    from ..config import check_params_files
    from . import default_environment
    try:
        check_params_files(sys.argv if args is None else args)
        default_environment()
        rclpy.init(args=args)
    except Exception as exc:
        print(f"{node}: error: {exc}", file=sys.stderr)
        return False
    return True
