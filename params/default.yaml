# Default parameters of the node suite (DESIGN.md section 4), one entry per node, SI units.
# Every node also starts with these values and no file at all; this file is what a launch
# passes with --params-file and the place to change them. `use_sim_time` is true for every node:
# gripper_sim owns /clock (a deployment on hardware sets it false).
gripper_sim:
  ros__parameters:
    scene: gripper_eps_free       # a name in params/ or a YAML path; applied at sim/reset
    fidelity: default             # default (the scene's default_fidelity) | analytic | coarse | medium | full; applied at sim/reset
    max_real_time_factor: 1.0     # sim s per wall s at most; 0 = unthrottled
    seed: 1                       # packing seed (coarse, full); applied at sim/reset
    control_period: 0.0           # s of sim time per clock tick (the lockstep period); 0: by fidelity (2 ms at coarse, else 1 ms)
    ambient_pressure: 101325.0    # Pa
    marker_period: 0.2            # s of wall time between sim/markers
    lockstep_timeout: 1.0         # s of wall time to wait for a controller's answer
    threads: 0                    # DEM force loop threads, 0: by fidelity (1 at coarse, else 2); applied at sim/reset
    packing_dir: ""               # directory of packing files (jamgrip's): read the fill there or pack and write it; "": pack at every reset
vacuum_controller:
  ros__parameters:
    ambient_pressure: 101325.0    # Pa
    max_vacuum: 90000.0           # Pa below ambient (the paper: 90 kPa)
    time_constant: 0.02           # s, first-order lag of the pump
    fluidize_pressure: 1000.0     # Pa above ambient
stage_controller:
  ros__parameters:
    max_velocity: 0.2             # m/s
    max_acceleration: 5.0         # m/s^2
    min_position: -0.05           # m (stage_z: the object's top above the gripper's lowest point)
    max_position: 0.04            # m
    force_limit: 50.0             # N
    home_position: -0.005         # m
force_estimator:
  ros__parameters:
    cutoff_frequency: 100.0       # Hz
    contact_threshold: 0.05       # N
grip_cycle:
  ros__parameters:
    indentation_depth: 0.015      # m above the gripper's lowest point
    approach_speed: 0.1           # m/s
    relaxation_time: 0.05         # s
    evacuation_time: 0.15         # s (7.5 pump time constants)
    pull_speed: 0.1               # m/s
    pull_distance: 0.03           # m
    timeout: 30.0                 # s of sim time
    fluidize_time: 0.05           # s
    release_window: 0.01          # s
    start_position: -0.005        # m
    lead_time: 0.005              # s
    command_confirm_time: 0.05    # s of sim time before an unanswered stage trajectory is re-sent (each further wait twice the last)
    command_attempts: 6           # sends of one trajectory before the cycle fails (0.05 + 0.1 + ... + 1.6 = 3.15 s of waits)
    ready_timeout: 900.0          # s of wall time to wait for the simulation at the start
    service_timeout: 5.0          # s of wall time
