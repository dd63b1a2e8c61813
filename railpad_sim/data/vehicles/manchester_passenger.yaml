# The Manchester benchmark passenger vehicle (vehicle 1), vertical values.
# Units are in the key names (SI). The numbers are the three-dimensional vehicle's: whole-vehicle
# masses and pitch inertias, suspension values per side; the one-rail model halves the masses and
# inertias and takes the per-side values as they are (docs/models.md, "Vehicle").
name: manchester_passenger
source: >-
  S. Iwnicki, Manchester Benchmarks for Rail Vehicle Simulation, Vehicle System Dynamics 30
  (1998) 295-313, vehicle 1 (passenger): body mass and pitch inertia, bogie centre spacing, bogie
  frame mass and pitch inertia, wheelbase, wheelset mass, primary and secondary vertical
  stiffness and damping (per side) are the benchmark's.
notes: >-
  length_m (26.4 m, over buffers) is not part of the benchmark: assumed, the UIC-Z1 coach's for
  the same 19 m bogie centres; it only spaces vehicles in a train. wheel_radius_m 0.46 m is the
  package's default rolling radius (sets the default Hertz constant), not checked against the
  benchmark's wheel.
body_mass_kg: 32000.0
body_pitch_inertia_kg_m2: 1.97e+6
bogie_mass_kg: 2615.0
bogie_pitch_inertia_kg_m2: 1476.0
wheelset_mass_kg: 1813.0
bogie_centre_spacing_m: 19.0
bogie_wheelbase_m: 2.56
length_m: 26.4
wheel_radius_m: 0.46
primary_stiffness_N_per_m: 1.2e+6
primary_damping_N_s_per_m: 4.0e+3
secondary_stiffness_N_per_m: 4.3e+5
secondary_damping_N_s_per_m: 2.0e+4
