# The hollow-sphere scene of the paper (section "Simulation technique", Fig. 9): granulate
# between two membranes (r = 0.02 m and 0.034 m, 1280 triangles each) around a rigid sphere of
# r = 0.02 m, evacuated to 90 kPa. Read by `jamgrip hollow-sphere --scene` and by gripper_sim.
gripper_sim:
  ros__parameters:
    hollow_sphere:
      seed: 1
      particle_radius: 0.002          # m, Table 1
      inner_radius: 0.02              # m, rigid sphere (the inner membrane wraps it)
      outer_radius: 0.034             # m, outer membrane
      inner_gap: 0.0                  # m, initial gap inner membrane - rigid sphere (beyond a 1e-4 r clearance)
      sphere_touches_grains: true     # grains touch the rigid sphere through the zero-thickness inner membrane (false: only its triangles do; README, "Contacts through the membrane")
      pressure_difference: 90000.0    # Pa, the paper's delta p
      pressure_ramp_time: 0.005       # s, linear ramp from 0
      grain:                          # Table 1; the sweep overrides youngs_modulus
        youngs_modulus: 1.0e8         # Pa, between 1e6 and 1e10 in the paper
        poisson_ratio: 0.245
        restitution: 0.5
        friction: 0.16
        density: 2500.0               # kg/m^3, not given by the paper (glass); the result at rest does not depend on it
      object:                         # Table 2 (the gripped sphere's material)
        youngs_modulus: 2.8e9
        poisson_ratio: 0.38
        restitution: 0.67
        friction: 1.2
        density: 1200.0
      membrane:                       # k = 3 t E / (2 sqrt 3) = 324.76 N/m
        level: 3                      # 642 vertices, 1280 triangles
        thickness: 3.0e-4             # m
        youngs_modulus: 1.25e6        # Pa
        poisson_ratio: 0.33
        density: 1000.0               # kg/m^3, latex
        spring_damping_ratio: 0.3
        bending_scale: 1.0            # x 12 D (Bridson bending, discrete-shell stiffness)
      time_step: null                 # s; null: time_step_fraction x the critical step
      time_step_fraction: null        # null: 0.1 (stable to 0.2 here, fails at 0.4: results/speed-accuracy)
      neighbor_skin: 0.0004           # m
      max_overlap_ratio: 0.1          # overlap / radius beyond which Hertz is not valid
      rest:
        kinetic_energy_ratio: 1.0e-6  # KE < ratio * N * dp * V_particle ...
        window: 0.002                 # s ... for this long
        max_time: 0.2                 # s of simulated time at most
      bulk_poisson_ratio: 0.3         # the analytic level's Eq. 3 (drained nu of a granulate, as in the gripper scenes)
      # The cheapest level within 15 % of full on the pressure at this E (jamgrip speed-accuracy
      # --scene hollow_sphere): analytic, 12.5 % (README, "Fidelity levels"). The continuum model
      # does not depend on E, so a sweep over E (--sweep) runs coarse (0.6 %).
      default_fidelity: analytic
