"""Hardware path (paper section V-A): the RX arm on a Dynamixel bus, marker capture, hybrid replay.

Modules: control_table (addresses, units), emulator and emulated_servo (byte-level bus on a pty),
driver (the arm on dynamixel-sdk) with bus (serial port, errors), readings (what a servo
reading can be), joint_log (what a trajectory did) and realtime (the slot clock, stop signals),
config (config/hardware.yaml; the IDs and models are reuse/robot/description.py's), capture / motive /
natnet_client (tip path sources; natnet_stream: what a NatNet packet must pass; capture_bounds:
where a captured marker can be), journal (per-interaction records), hybrid (the environment),
replay (`reuse replay`).
"""
