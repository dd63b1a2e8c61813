# Where the track is not uniform: a features list (railpad_sim.model.features, docs/models.md).
# For the packaged track (config/track.yaml: 200 bays of 0.6 m, 120 m, q = 2, slab); use it as
# railpad-sim static --features config/features_example.yaml, or set the parameter
# track.features_file to this file's path (a track_node checks it at start-up and on change).
# Positions in m from the rail's left end; pad i at i * 0.6 m, rail nodes every 0.3 m.
features:
  # a worn pad: its whole static law (a1..a7) at half stiffness
  - {kind: pad, positions_m: [40.2], stiffness_factor: 0.5}
  # a fishplated, dipped joint mid-bay: EI x 0.3 over 0.6 m, dip 2 alpha = 10 mrad over +-0.5 m
  - {kind: rail_joint, position_m: 60.3, length_m: 0.6, bending_stiffness_factor: 0.3,
     dip_angle_rad: 0.005, dip_half_length_m: 0.5}
  # onto a bridge: the pads stiffen by a table (linear between rows, held beyond)
  - {kind: transition, layer: pad, table_positions_m: [80.0, 84.0, 90.0],
     table_stiffness_factors: [1.0, 2.5, 4.0]}
