# A loaded bogie freight wagon: an Sgns-type container wagon on two Y25 bogies, 22.5 t axle load.
# Units are in the key names (SI); three-dimensional values (whole masses and inertias,
# suspension per side), as for every vehicle file (docs/models.md, "Vehicle").
name: y25_freight_wagon
source: >-
  Geometry: the Y25 bogie of UIC leaflet 510-1 (1.80 m wheelbase, 920 mm wheels: radius 0.46 m)
  and the Sgns container wagon's 14.20 m bogie centres and 19.74 m length over buffers
  (manufacturers' type sheets). Loaded mass: 4 x 22.5 t (EN 15528 line category D4, the Y25's
  rated axle load).
notes: >-
  Only the geometry and the gross mass above are published values. The split of the 90 t
  (body 81.2 t, bogie frame 2.0 t, wheelset 1.2 t), the pitch inertias (body: 81.2 t spread
  evenly over 19.74 m, m L^2 / 12; frame: over 2.6 m) and the suspension are ESTIMATES made for
  this file, not taken from a publication: primary 2.1 MN/m per axlebox is a ~50 mm static
  deflection of the loaded Y25's coil nest; its Lenoir friction damping is replaced by a viscous
  60 kN s/m (about 20 % of critical); the Y25 has no secondary suspension, so the secondary is a
  stiff centre-pivot contact (50 MN/m, 10 kN s/m per side). Replace them with measured or
  published values before relying on results beyond the static wheel loads.
body_mass_kg: 81200.0
body_pitch_inertia_kg_m2: 2.64e+6
bogie_mass_kg: 2000.0
bogie_pitch_inertia_kg_m2: 1100.0
wheelset_mass_kg: 1200.0
bogie_centre_spacing_m: 14.2
bogie_wheelbase_m: 1.8
length_m: 19.74
wheel_radius_m: 0.46
primary_stiffness_N_per_m: 2.1e+6
primary_damping_N_s_per_m: 6.0e+4
secondary_stiffness_N_per_m: 5.0e+7
secondary_damping_N_s_per_m: 1.0e+4
