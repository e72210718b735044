# Object-interaction tasks (docs/method.md section 4). Lengths in mm, mass in kg, positions in the robot
# base frame. `physics` values are the implementer's choice (docs/method.md section 4.5): see
# config/README.md. Every key is validated by reuse.sim.task.Task.from_dict.
defaults: &defaults
  mass_kg: 0.05
  table_z_mm: 133.0
  arena_mm: 300.0
  marker_diameter_mm: 11.0
  physics:
    time_step_s: 0.004166666666666667   # 240 Hz
    lateral_friction: 0.5
    rolling_friction: 0.0001
    spinning_friction: 0.0001
    restitution: 0.0
    sleep_threshold: 0.001              # m/s, Bullet's own sleeping
    solver_iterations: 50
    rest_speed_mm_s: 1.0                # the rest rule: slower than this ...
    rest_spin_rad_s: 0.05               # ... and this ...
    rest_time_s: 0.1                    # ... for this long, marker away: the object sleeps
ball_physics: &ball_physics
  time_step_s: 0.004166666666666667
  lateral_friction: 0.5
  rolling_friction: 0.001               # a ball rolls, but not forever
  spinning_friction: 0.0001
  restitution: 0.0
  sleep_threshold: 0.001
  solver_iterations: 50
  rest_speed_mm_s: 1.0
  rest_spin_rad_s: 0.05
  rest_time_s: 0.1
tasks:
  cube:   {<<: *defaults, shape: cube, size_mm: 25.0, position_mm: [245.0, 0.0]}
  ball:   {<<: *defaults, shape: ball, size_mm: 25.0, position_mm: [245.0, 0.0], physics: *ball_physics}
  cube2:  {<<: *defaults, shape: cube, size_mm: 25.0, position_mm: [245.0, -100.0]}
  cube45: {<<: *defaults, shape: cube, size_mm: 45.0, position_mm: [245.0, 0.0]}
  ball45: {<<: *defaults, shape: ball, size_mm: 45.0, position_mm: [245.0, 0.0], physics: *ball_physics}
