# railpad_sim parameters, ROS 2 parameters-file form. Read by track_node, sweep_node and the
# railpad-sim command line alike. SI units unless the name says otherwise (the pad law keeps the
# paper's kN and mm, as fitted). Defaults: Koroma, Hussein & Owen, 60E1 rail, studded rubber pad.
/**/track_node:        # any namespace: /track_node, /track_1/track_node, ...
  ros__parameters:
    rail:
      bending_stiffness_N_m2: 6.4e+6       # EI
      mass_per_length_kg_per_m: 60.21      # m
      theory: euler_bernoulli              # euler_bernoulli (the paper's) | timoshenko
      shear_modulus_Pa: 8.1e+10            # Timoshenko only: G, 60E1 steel
      shear_coefficient: 0.4               # kappa, 60E1 vertical bending
      section_area_m2: 7.670e-3            # A, 60E1
      rotary_inertia_kg_m: 0.2385          # rho I, 60E1 (7850 kg/m^3 x 3038.3 cm^4)
    track:
      pad_spacing_m: 0.6                   # d
      elements_per_bay: 2                  # q (L = d / q = 0.3 m)
      bays: 200                            # n, even; 120 m: doubling it changes the load-point
                                           # receptance by < 0.03 % up to 1000 Hz
      load_offset_m: 0.0                   # load position from the middle pad, a multiple of
                                           # d / q (0.3 m: mid-span between two pads)
      ends: simply_supported               # simply_supported (the paper's) | absorbing (the
                                           # semi-infinite track's dynamic stiffness at each end)
      features_file: ""                    # where the track is not uniform: a YAML file with a
                                           # features: list (config/features_example.yaml,
                                           # docs/models.md); "" = uniform
    support:
      type: slab                           # slab (rigid, the paper's) | ballasted
      sleeper_mass_kg: 140.0               # ballasted: half a sleeper per rail seat
      ballast_stiffness_N_per_m: 100.0e+6  # per sleeper end
      ballast_damping_N_s_per_m: 80.0e+3   # per sleeper end
    pad:
      a1_kN_per_mm: 20.00                  # p(u) = a1 u + a3 u^3 + a5 u^5 + a7 u^7, kN and mm
      a3_kN_per_mm3: 3.94
      a5_kN_per_mm5: -1.78
      a7_kN_per_mm7: 3.28
      clip_preload_N: 20360.0              # clips + rail weight per bay
      damping_c0_N_s_per_m: 14660.0        # c = c0 (1 + max(beta, 0)^r)
      damping_exponent_r: 1.74
      damping_reference_preload_N: 20360.0 # p_c
      dynamic_factor_gamma: 3.4            # dynamic stiffness gamma k_t + i w c
      dynamic_model: linearised            # time domain: linearised (the paper's) | nonlinear
      relaxation_time_s: 20.0              # nonlinear pads: held loads relax to the static law
                                           # over ~tau; faster increments stiffen by gamma
    static_solver:
      max_iterations: 50
      residual_tolerance_N: 1.0e-6
      increment_tolerance_m: 1.0e-13
    integration:
      dt_s: 2.5e-5                         # 40 steps per period at 1000 Hz
      min_steps_per_period: 20             # commands above 1 / (20 dt) = 2000 Hz are refused
      residual_tolerance_N: 1.0e-6         # nonlinear pads: Newton residual per sub-step,
      relative_tolerance: 1.0e-3           # plus this share of the pad forces' change
      max_iterations: 25                   # nonlinear pads: Newton iterations per sub-step
    real_time_factor: 1.0                  # 0 = as fast as the machine allows
    chunk_period_s: 0.05                   # wall time per stepping chunk
    publish:
      samples_per_message: 2000            # load-point samples batched per message
      array_rate_Hz: 20.0                  # displacement / pad-force arrays, wall rate
      clock_rate_Hz: 100.0                 # /clock, highest wall rate
      status_rate_Hz: 1.0                  # status/real_time_factor, ~/status, /diagnostics
      qos_depth: 1000                      # history of the reliable sample stream
      end_batch_when_settled: false        # true: a batch also ends where the settling.*
                                           # checks find the point steady (railpad-sim sweep
                                           # passes the sweep_node's settling.* below)
      decay_positions: false               # true: also publish transfer/samples, the rail
                                           # displacement at the EN 15461 decay-rate positions
                                           # (railpad-sim sweep --decay sets it)
      visualization: false                 # true: also rail/markers (MarkerArray), rail/cloud
                                           # (PointCloud2), load_point/displacement and
                                           # wheel/contact_force at array_rate_Hz, stamped in
                                           # simulated time (RViz: config/railpad_sim.rviz)
      frame_id: track                      # their frame: x along the rail, z up
      marker_displacement_scale: 1000.0    # rail/markers draw the rail at z = -scale x w
      marker_force_max_N: 100000.0         # pad colours: blue 0 N to red at this force
    load:                                  # command in force at start-up
      static_N: 0.0
      amplitude_N: 0.0
      frequency_Hz: 0.0
    command:
      restart_from_rest: false             # true: each accepted command restarts the track at
                                           # rest in the static equilibrium of its P0 (railpad-sim
                                           # sweep sets it); false: motion carries over
      hold_when_settled_s: 0.0             # > 0: once a harmonic command's response is steady
                                           # by settling.*, stepping stops for up to this long
                                           # (wall s) or until the next command (railpad-sim
                                           # sweep: 0.25); 0: never stops
    step:
      count: 100                           # steps per call of the step service
    wheel:                                 # moving wheels: a command on wheel_command (static
                                           # load N, speed m/s, start m) rolls these wheels
      model: hertz                         # hertz (unsprung mass on a Hertz spring) | force
      mass_kg: 600.0                       # unsprung mass per wheel (hertz)
      radius_m: 0.46                       # rolling radius: Hertz constant, wheel-flat repeat
      hertz_constant_N_per_m15: 0.0        # 0 = Hertz theory for radius_m on a 60E1 head
      count: 1                             # wheels, one behind the other
      axle_spacing_m: 2.5                  # between consecutive wheels
      distance_m: 0.0                      # 0 = until margin_bays before the far end
      margin_bays: 10                      # bays kept free at each rail end
      window_bays: 0                       # a travelling window of N bays (nonlinear pads;
                                           # 30 = the real-time preset); 0 = the whole track
      roughness: none                      # as railpad-sim pass --roughness (sine:..., dip:...,
                                           # flat:..., random:iso3095[:SEED[:OFFSET_DB]])
      vehicle: none                        # none | a library vehicle (railpad-sim vehicle) or a
                                           # vehicle file; NAME+NAME a train: its wheelsets,
                                           # masses and static loads replace count, axle_spacing_m,
                                           # mass_kg and the command's load

/**/sweep_node:
  ros__parameters:
    # The receptance experiment run over the live track_node(s): every static load x every
    # frequency, amplitude and phase at the load point, all recorded into one MCAP file.
    static_loads_N: [0.0, 25.0e+3, 50.0e+3, 75.0e+3, 100.0e+3]   # P0, the paper's five
    amplitude_N: 1.0                     # P1, harmonic amplitude of every point (unit load)
    frequency:                           # start, start + step, ... stop (included)
      start_Hz: 10.0
      stop_Hz: 1000.0
      step_Hz: 10.0
      # list_Hz: [200.0, 210.0, 220.0]   # optional: exactly these frequencies instead
    point_timeout_s: 30.0                # longest wait for a track_node's answer (s)
    point_attempts: 3                    # tries of a point before it is reported failed
    track_namespaces: ["/"]              # track_nodes to drive, one namespace each
    track_config: ""                     # YAML describing the track if a track_node does
                                         # not answer get_parameters; "" = this packaged file
    output:
      mcap_path: sweep.mcap              # relative paths: from the sweep_node's directory
      plot_path: receptance.png          # "" = no plot (railpad-sim sweep --out DIR:
      csv_path: receptance.csv           # "" = no CSV   the same names in DIR)
      overwrite: false                   # true: an existing mcap_path is replaced (railpad-sim
                                         # sweep --force); false: refused, one-line error
    static_settling:                     # before the first point under a new static load:
      max_s: 5.0                         # wait (simulated s) for the load step's ringing to
      window_s: 0.02                     # decay, measured over windows of window_s (s)

/**:                     # every node: the steady-state rule, one source for the sweep_node (its
  ros__parameters:       # decision), track_node (end_batch_when_settled, hold_when_settled_s), CLI
    settling:
      steps_per_period: 40                 # CLI time method: dt = 1 / (40 f); the sweep_node
                                           # steps at the track_node's integration.dt_s
      window_periods: 2                    # whole periods per amplitude/phase fit
      min_periods: 4
      max_periods: 400
      tolerance: 1.0e-4                    # relative change between successive fits
