# The cup scene params/gripper_glass.yaml (rigid, glass-like granulate) with a faster protocol: the
# object starts 1 mm below the bag instead of 5 mm and is pushed in at 0.2 m/s instead of 0.1.
# Nothing else differs (test the_fast_cup_scenes_are_the_cup_scenes_with_a_faster_approach).
# The grip process takes 42 % fewer steps: on two threads at full fidelity it is about the
# 3-minute goal of issue 4. What it costs, over the six packings of the cup scenes
# (results/repeatability-cup-fast; README, "A faster protocol"): soft 11.16 +- 2.74 N against
# 11.80 +- 1.38 N (-0.65 +- 1.25 N, not significant, but twice the spread between packings);
# rigid 0.09 +- 0.10 N against 0.35 +- 0.45 N. The README's other studies ran the cup scenes.
gripper_sim:
  ros__parameters:
    gripper:
      seed: 1
      particle_radius: 0.002          # m, Table 1 (EPS beads of the experiment: 4.2 mm diameter)
      bag_radius: 0.04                # m, the paper's bag (the experiment: 73 mm diameter)
      mount_angle: 85.0               # degrees: vertices within 85 deg of the top pole are fixed (a cup)
      fill_fraction: 1.0              # of the bag's dense packing, lowest spheres first
      grain:                          # glass beads
        # Soda-lime glass: E = 63-72 GPa, nu = 0.22, rho = 2500 kg/m^3 (for example Shelby,
        # "Introduction to Glass Science and Technology", RSC 2005, ch. 8). E is capped at 1e9 Pa:
        # the paper finds the holding force no longer changes above about 1e8 Pa (Fig. 10), and
        # the step scales as sqrt(rho / E), so 6.3e10 Pa would cost 8x the steps for no change
        # (the holding-force sweep measures the 1e9 -> 1e10 difference).
        youngs_modulus: 1.0e9         # Pa (glass: 6.3e10, capped)
        poisson_ratio: 0.22
        restitution: 0.5              # Table 1
        friction: 0.16                # Table 1, the paper's value for its grains (EPS on EPS: 0.5, in the EPS cup scene)
        density: 2500.0               # kg/m^3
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
        approach_gap: 0.001           # m below the bag's lowest point (no fluidize inflation here: 1 mm is enough)
        indentation_depth: 0.04       # m of stage travel after first contact (the bag radius: the most validation allows)
        immersion_speed: 0.2          # m/s (the cup scene: 0.1)
        relaxation: { window: 0.01, relative_tolerance: 0.05, absolute_tolerance: 0.02, max_time: 0.05 }
        vacuum_pressure: 90000.0      # Pa, the paper's p_vac
        vacuum_time_constant: 0.02    # s, pump lag
        evacuation: { window: 0.01, relative_tolerance: 0.05, absolute_tolerance: 0.02, max_time: 0.05 }
        pull_speed: 0.1               # m/s
        pull_distance: 0.05           # m at most (at least approach_gap + indentation_depth)
        release_window: 0.002         # s without contact = released
