# The gripping scene of the paper (section 3.2) as first built, with soft, EPS-like granulate.
# A spherical latex bag (r = 0.04 m, 1280 triangles) mounted at its top, partly filled, is to grip a
# rigid sphere (r = 0.01 m, Table 2) that the stage pushes in from below and pulls out again.
# THE FREE BAG: this scene does not hold the object. Mounted only within 60 deg of its top
# and not stretched, the bag shrinks towards the mount under the vacuum and leaves the object a
# few ms into the evacuation: 0 N at every fidelity (README, the gripping scene). The gripping
# scene is params/gripper_eps.yaml (the upper half in a rigid cup, the bag stretched).
# Kept as the documented failure and as the node suite's interactive default (coarse, about
# real time; params/default.yaml); its materials are cited below.
gripper_sim:
  ros__parameters:
    gripper:
      seed: 1
      particle_radius: 0.002          # m, Table 1 (EPS beads of the experiment: 4.2 mm diameter)
      bag_radius: 0.04                # m, the paper's bag (the experiment: 73 mm diameter)
      mount_angle: 60.0               # degrees: vertices within 60 deg of the top pole are fixed
      fill_fraction: 1.0              # of the bag's dense packing, lowest spheres first
      grain:                          # EPS beads
        # Horvath, "Expanded polystyrene (EPS) geofoam: an introduction to material behavior",
        # Geotextiles and Geomembranes 13 (1994) 263: initial modulus E = (0.45 rho - 3) MPa for
        # rho in kg/m^3 (10.5 MPa at 30 kg/m^3) and nu = 0.1 in the elastic range; bead
        # densities 15-30 kg/m^3. E = 1e7 Pa is also the softest value whose overlaps the paper
        # still trusts (it finds E below 5e6 Pa unreliable).
        youngs_modulus: 1.0e7         # Pa
        poisson_ratio: 0.1
        restitution: 0.5              # Table 1
        friction: 0.16                # Table 1. EPS on EPS is 0.5 (params/gripper_eps.yaml, which has it; README, "Grain friction")
        density: 30.0                 # kg/m^3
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
      suction: false                  # air-tight object contact (the paper roughens the object: no)
      bulk_poisson_ratio: 0.3         # continuum comparison (Eq. 8): drained nu of a granulate
      time_step: null                 # s; null: time_step_fraction x the critical step
      time_step_fraction: null        # null: 0.1
      process_mass_scale: 1.0         # inertia x this in the grip process (the coarse level: 10)
      # The cheapest level within 15 % of full on the largest immersion force (jamgrip
      # speed-accuracy --scene gripper_eps_free): coarse, 4.5 % at 1.1 s a cycle against full's 292 s,
      # its grip process 1.29 x real time (README, "Fidelity levels"). The holding force is 0 N
      # at every DEM level (issue 4).
      default_fidelity: coarse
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
        fluidize_overpressure: 1000.0 # Pa
        fluidize_time: 0.01           # s
        approach_gap: 0.005           # m below the bag's lowest point (the 1 kPa fluidize inflation must not reach it)
        indentation_depth: 0.015      # m of stage travel after first contact
        immersion_speed: 0.1          # m/s
        relaxation: { window: 0.01, relative_tolerance: 0.05, absolute_tolerance: 0.02, max_time: 0.05 }
        vacuum_pressure: 90000.0      # Pa, the paper's p_vac
        vacuum_time_constant: 0.02    # s, pump lag
        evacuation: { window: 0.01, relative_tolerance: 0.05, absolute_tolerance: 0.02, max_time: 0.05 }
        pull_speed: 0.1               # m/s
        pull_distance: 0.04           # m at most
        release_window: 0.002         # s without contact = released
