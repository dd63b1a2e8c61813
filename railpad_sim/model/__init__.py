"""What the track is, no solving: parameter groups and their guard, the pad law, the rail, pads,
sleepers and ends as components, the finite-element assembly (bands, dof map), rail roughness."""
