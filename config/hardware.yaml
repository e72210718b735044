# Hardware path: the RX arm on a Dynamixel Protocol 1.0 bus, the marker capture and
# the per-interaction journal. Validated by reuse.hardware.config (unknown keys are errors);
# every key is explained in docs/hardware.md. `--port` on the command line overrides bus.port.
bus:
  port: /dev/ttyUSB0          # USB2Dynamixel / U2D2; `reuse emulate-bus` prints a /dev/pts/N to use instead
  baud_rate: 1000000
  protocol: 1.0
  packet_timeout_ms: null     # null: dynamixel-sdk's own (~34 ms incl. 2 x 16 ms USB latency timer)
servos:                       # per joint, base to tip; the servo IDs and models are reuse/robot/description.py's
  # ticks = 512 + zero_offset + direction * command_deg * 1023 / 300 (see docs/hardware.md)
  zero_offsets_ticks: [0, 0, 0, 0, 0, 0]
  directions: [1, 1, 1, 1, 1, 1]
  # the joint ranges of reuse/robot/description.py +/- 3 deg; also written as the servo angle limits
  soft_limits_deg: [[-113, 113], [-102, 102], [-102, 102], [-123, 123], [-102, 102], [-102, 102]]
  torque_limit_pct: [50, 50, 50, 70, 50, 50]
  compliance_margin: 1        # ticks, both directions
  compliance_slope: 32        # both directions
  return_delay_us: 0
  status_return_level: 2
control:
  rate_hz: 100.0
  speed_factor: 2.0           # moving speed = factor x the trajectory's own speed ...
  min_speed_units: 20         # ... but never below this (0.111 rpm per unit)
  approach_speed_deg_s: 30.0  # slow ramp to the start pose when the arm is elsewhere
  start_tolerance_deg: 2.0
  settle_s: 0.2
  max_following_error_deg: 25.0     # measured vs commanded: beyond it for longer than ...
  following_error_window_s: 0.2     # ... this (a host stall recovers, a blocked arm does not), stop
  hold_between_interactions: true   # false: torque off after every trajectory
capture:
  source: fk                  # fk (measured joints -> forward kinematics) | natnet | motive-csv
  scene_rate_hz: 100.0        # captured paths are resampled to this grid before the scene replay
  max_gap_s: 0.1              # longer occlusions are an error, shorter ones are interpolated
  calibration:                # mocap frame (mm) -> robot base frame (mm), homogeneous 4x4
    matrix:
      - [1.0, 0.0, 0.0, 0.0]
      - [0.0, 1.0, 0.0, 0.0]
      - [0.0, 0.0, 1.0, 0.0]
      - [0.0, 0.0, 0.0, 1.0]
  natnet:
    server: 127.0.0.1         # Motive's address: packets from any other sender are refused
    local: 127.0.0.1          # the interface the client binds (loopback: Motive on this machine)
    local_port: 0             # the client's unicast port; 0: any free port
    multicast: false
    multicast_address: 239.255.42.99
    command_port: 1510
    data_port: 1511
    source_ports: null        # the ports Motive sends from; null: command_port and data_port
    rigid_body_id: 1          # the marker as a one-marker rigid body (or set marker_id instead)
    marker_id: null
    connect_timeout_s: 5.0
  motive_csv:
    directory: data/hardware/motive
    pattern: interaction_{index:05d}.csv
    marker: null              # column name in the export; null: the only marker/rigid body
    wait_s: 120.0             # how long to wait for the export of an interaction
    time_offset_s: auto       # auto: align on the forward-kinematics path of the measured joints
journal:
  directory: data/hardware/journal   # default when the CLI gives none: <directory>/<task name>
