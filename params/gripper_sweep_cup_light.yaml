# The E sweep of params/gripper_sweep.yaml (paper Fig. 10, cup scene, Table 1's grains with
# their friction 0.16) with one change: the grains weigh 30 kg/m^3, EPS's density (the citation is
# in params/gripper_eps.yaml), instead of 2500 kg/m^3. Table 1 gives no density. At grain
# friction 0.5 the light grains held 78 % more at 1e7 Pa than the heavy ones
# (params/gripper_sweep_cup_friction_light.yaml); this scene asks the same at the paper's own
# friction, where the heavy sweep showed no trend in E. The default scene of `jamgrip
# holding-force-sweep` (Fig. 10): `--fidelity full --seeds 10 --jobs 2 --threads 1 --resume
# --packing-dir packs` writes and resumes results/holding-force-sweep (README, "Grain friction";
# its first cycles ran as `jamgrip grip --youngs E` on this file with seed: S). Ten packings:
# slope over [1e7, 1e8] Pa -0.62 (95 % over the packings [-1.07, -0.34]), plateau above 1e8 0.26 N.
gripper_sim:
  ros__parameters:
    gripper:
      seed: 1
      particle_radius: 0.002          # m, Table 1 (EPS beads of the experiment: 4.2 mm diameter)
      bag_radius: 0.04                # m, the paper's bag (the experiment: 73 mm diameter)
      mount_angle: 85.0               # degrees: vertices within 85 deg of the top pole are fixed (a cup)
      fill_fraction: 1.0              # of the bag's dense packing, lowest spheres first
      grain:                          # Table 1
        youngs_modulus: 1.0e8         # Pa, overridden by the sweep
        poisson_ratio: 0.245
        restitution: 0.5
        friction: 0.16
        # Not given by the paper: EPS's. The time step goes as sqrt(rho / E), so a cycle costs
        # 9.1 x the steps of the heavy sweep.
        density: 30.0                 # kg/m^3, EPS (params/gripper_eps.yaml); the heavy sweep: 2500
      membrane_surface:               # the paper: latex membrane, friction 1.16, restitution 0.926
        restitution: 0.926
        friction: 1.16
      membrane:                       # as in the hollow-sphere scene: k = 324.76 N/m
        level: 3                      # 642 vertices, 1280 triangles
        thickness: 3.0e-4             # m
        youngs_modulus: 1.25e6        # Pa
        poisson_ratio: 0.33
        density: 1000.0               # kg/m^3, latex
        spring_damping_ratio: 0.3
        bending_scale: 1.0
      object:                         # Table 2; density of the experiment's steel sphere
        youngs_modulus: 2.8e9         # Pa
        poisson_ratio: 0.38
        restitution: 0.67
        friction: 1.2                 # object-membrane pair: min(1.2, 1.16) = 1.16
        density: 7800.0               # kg/m^3 (only the contact damping scale uses it)
      object_radius: 0.01             # m, Table 2
      membrane_slack: 0.9             # the settled shape with springs 10 % shorter: a stretched bag
      suction: false                  # air-tight object contact (the paper roughens the object: no)
      bulk_poisson_ratio: 0.3         # continuum comparison (Eq. 8): drained nu of a granulate
      time_step: null                 # s; null: time_step_fraction x the critical step
      time_step_fraction: null        # null: 0.1
      process_mass_scale: 1.0         # inertia x this in the grip process (the coarse level: 10)
      # Only the full level resolves the wrap (the coarser bags' facets are as large as the
      # object: README, the gripping scene).
      default_fidelity: full
      neighbor_skin: 0.0004           # m
      max_overlap_ratio: 0.1
      settle:                         # the fill settles under gravity at ambient pressure
        rest_speed: 0.005             # m/s, rms
        window: 0.005                 # s
        min_time: 0.03                # s
        max_time: 0.15                # s
        consolidation_pressure: 10000.0 # Pa on the frictionless fill
      control_period: 0.0002          # s: process update and signal sample period
      process:
        fluidize_overpressure: 0.0    # Pa: none (an inflated bag only wraps a 33 deg cap)
        fluidize_time: 0.01           # s
        approach_gap: 0.005           # m below the bag's lowest point (the 1 kPa fluidize inflation must not reach it)
        indentation_depth: 0.04       # m of stage travel after first contact (the bag radius: the most validation allows)
        immersion_speed: 0.1          # m/s
        relaxation: { window: 0.01, relative_tolerance: 0.05, absolute_tolerance: 0.02, max_time: 0.05 }
        vacuum_pressure: 90000.0      # Pa, the paper's p_vac
        vacuum_time_constant: 0.02    # s, pump lag
        evacuation: { window: 0.01, relative_tolerance: 0.05, absolute_tolerance: 0.02, max_time: 0.05 }
        pull_speed: 0.1               # m/s
        pull_distance: 0.05           # m at most (at least approach_gap + indentation_depth)
        release_window: 0.002         # s without contact = released
