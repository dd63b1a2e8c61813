"""Recordings analysed: every point recomputed from its raw samples, decay rates, per-pass
statistics, comparisons of runs (ROS-free)."""
