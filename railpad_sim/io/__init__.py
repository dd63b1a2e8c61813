"""What goes in and out: the YAML configuration, the wire schema (:mod:`railpad_sim.io.wire`),
ROS 2 MCAP recordings, tables and plots; the one module of private APIs."""
