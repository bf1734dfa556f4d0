# The node suite on the full-fidelity EPS cup scene with the faster protocol
# (params/gripper_eps_cup_fast.yaml), the one DEM scene that holds the object: the cycle of
# `jamgrip grip --scene params/gripper_eps_cup_fast.yaml`, run through the five nodes.
#
#   cargo run --release --bin bringup -- --grip --params params/suite_eps_cup_fast.yaml --record bags/cup
#
# Only the values that differ from params/default.yaml are here (every other parameter keeps
# its default). The grip cycle mirrors the scene's process: the object starts 1 mm below the
# bag, goes in at 0.2 m/s to 40 mm past first contact (sim_core's first contact is 3.7 mm above
# the start, so the stage ends at 0.0427 m), holds 0.01 s, evacuates for 0.1 s (5 pump time
# constants), and pulls out at 0.1 m/s. Packing the 4735 grains and settling them in the bag
# take minutes (about 7 and 2): packs/ holds both files for seed 1 on 2 threads (the repository
# ships them, 2 MB), so a run starts from the settled fill, as `jamgrip grip --settled packs
# --threads 2` does. Another seed or thread count, or a changed scene, packs and settles once
# and writes its files there beside them. The clock holds at t = 0 until the cycle's first
# commands are out (start_paused, resume_sim), so the cycle starts from the settled state at
# the same sim time in every run instead of after however long the plant idled.
gripper_sim:
  ros__parameters:
    scene: gripper_eps_cup_fast   # default_fidelity: full
    max_real_time_factor: 0.0     # the full fidelity runs at about 0.002 x real time anyway
    packing_dir: packs            # jamgrip's packing and settled files: read if there, else made and written
    start_paused: true            # the clock holds at t = 0 until grip_cycle resumes it (resume_sim below)
vacuum_controller:
  ros__parameters:
    fluidize_pressure: 0.0        # Pa: the cup scene has no fluidizing inflation
stage_controller:
  ros__parameters:
    max_position: 0.05            # m: room for 0.0427
    force_limit: 200.0            # N: the immersion peaks at about 70 N (sim_core: 70.7 N)
    home_position: -0.001         # m
grip_cycle:
  ros__parameters:
    start_position: -0.001        # m: the scene's approach_gap
    indentation_depth: 0.0427     # m: 40 mm past first contact
    approach_speed: 0.2           # m/s: the scene's immersion_speed
    fluidize_time: 0.01           # s
    relaxation_time: 0.01         # s: sim_core's relaxation settled at its 0.01 s window
    evacuation_time: 0.1          # s
    pull_speed: 0.1               # m/s
    pull_distance: 0.05           # m
    release_window: 0.005         # s
    resume_sim: true              # the cycle starts at t = 0 from the settled fill, so runs repeat
    ready_timeout: 1800.0         # s of wall time: packing (about 7 min) and settling (2 min)
