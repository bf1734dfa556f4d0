# The node suite on the full-fidelity glass cup scene with the faster protocol
# (params/gripper_glass_cup_fast.yaml): the rigid counterpart of params/suite_eps_cup_fast.yaml,
# the same cycle with glass-like grains, for the paper's soft-against-rigid comparison through
# the nodes.
#
#   cargo run --release --bin bringup -- --grip --params params/suite_glass_cup_fast.yaml --record bags/glass
#
# Only the values that differ from params/default.yaml are here. As in the EPS suite file the
# object starts 1 mm below the bag and goes in at 0.2 m/s to 40 mm past first contact; sim_core's
# first contact with the glass fill is 5.26 mm above the start (EPS: 3.7 mm), so the stage ends
# at 0.0443 m. It holds 0.01 s, evacuates for 0.1 s and pulls out at 0.1 m/s. packs/ ships the
# settled fill for seed 1 on 2 threads (1.8 MB); the packing is the EPS suite's (the same
# geometry and seed). The clock holds at t = 0 until the cycle's first commands are out.
gripper_sim:
  ros__parameters:
    scene: gripper_glass_cup_fast # default_fidelity: full
    max_real_time_factor: 0.0     # the full fidelity runs at about 0.002 x real time anyway
    packing_dir: packs            # jamgrip's packing and settled files: read if there, else made and written
    start_paused: true            # the clock holds at t = 0 until grip_cycle resumes it (resume_sim below)
vacuum_controller:
  ros__parameters:
    fluidize_pressure: 0.0        # Pa: the cup scene has no fluidizing inflation
stage_controller:
  ros__parameters:
    max_position: 0.05            # m: room for 0.0443
    force_limit: 200.0            # N: the immersion peaks at about 54 N (sim_core: 54.1 N)
    home_position: -0.001         # m
grip_cycle:
  ros__parameters:
    start_position: -0.001        # m: the scene's approach_gap
    indentation_depth: 0.0443     # m: 40 mm past first contact
    approach_speed: 0.2           # m/s: the scene's immersion_speed
    fluidize_time: 0.01           # s
    relaxation_time: 0.01         # s
    evacuation_time: 0.1          # s
    pull_speed: 0.1               # m/s
    pull_distance: 0.05           # m
    release_window: 0.005         # s
    resume_sim: true              # the cycle starts at t = 0 from the settled fill, so runs repeat
    ready_timeout: 1800.0         # s of wall time: packing (about 7 min) and settling (2 min)
