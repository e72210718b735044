"""Hardware path (paper section V-A): the RX arm on a Dynamixel bus, marker capture, hybrid replay.

Modules: control_table (addresses, units), emulator (byte-level bus on a pty), driver (the arm
on dynamixel-sdk), config (config/hardware.yaml), capture / motive / natnet_client (tip path
sources), journal (per-interaction records), hybrid (the environment), replay (`reuse replay`).
"""
