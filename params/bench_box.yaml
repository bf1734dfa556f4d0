# The benchmark box: exactly the scene of shared/bench/liggghts_box.in, for `jamgrip bench`.
#
# 5200 spheres of d = 4 mm (r = 2 mm, rho = 2500 kg/m^3) start from box_positions.csv (the
# same positions as box_positions.data, the LIGGGHTS input) and fall under gravity into a
# 0.1 m x 0.1 m box with five plane walls. Hertz normal + Mindlin tangential with history
# (LIGGGHTS `pair_style gran model hertz tangential history`), E = 1e7 Pa, nu = 0.245, e = 0.5,
# mu = 0.16, the walls of the same material (LIGGGHTS `wall/gran ... type 1`), dt = 2e-6 s,
# neighbour skin 0.8 mm (LIGGGHTS `neighbor 0.0008 bin`, `neigh_modify delay 0`),
# 5000 warm-up steps then 40000 timed steps (LIGGGHTS `run 5000`, `run 40000`).
gripper_sim:
  ros__parameters:
    box_scene:
      time_step: 2.0e-6
      warmup_steps: 5000
      steps: 40000
      gravity: [0.0, 0.0, -9.81]
      neighbor_skin: 0.0008
      # A numbering, not physics: at two or more threads the spheres are renumbered into slabs
      # across x, so the thread chunks meet across the box's smallest cross-section (about
      # 0.1 m x 0.04 m instead of the lattice order's 0.1 m x 0.1 m), once at the start (the
      # spheres barely move sideways) and again every 100 cell searches. LIGGGHTS's default
      # processor grid cuts its 2 MPI ranks across the longest side for the same reason.
      # One thread keeps the input order.
      spatial_sort_every: 100
      spatial_order: slabs
      max_overlap_ratio: 0.1
      # The spheres fall at most 6 cm: sqrt(2 g h) = 1.08 m/s.
      impact_velocity: 1.1
      # The LIGGGHTS law exactly: unclamped normal force, b = -ln e / sqrt(ln^2 e + pi^2).
      contact_variant: liggghts
      materials:
        bench:
          youngs_modulus: 1.0e7
          poisson_ratio: 0.245
          restitution: 0.5
          friction: 0.16
          density: 2500.0
      particles:
        positions_csv: box_positions.csv
        radius: 0.002
        material: bench
      walls:
        z_floor: {point: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0], material: bench}
        x_min: {point: [-0.05, 0.0, 0.0], normal: [1.0, 0.0, 0.0], material: bench}
        x_max: {point: [0.05, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], material: bench}
        y_min: {point: [0.0, -0.05, 0.0], normal: [0.0, 1.0, 0.0], material: bench}
        y_max: {point: [0.0, 0.05, 0.0], normal: [0.0, -1.0, 0.0], material: bench}
