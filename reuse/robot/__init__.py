"""The robot: its one description (joints, DH rows, servos), the motor primitive (dmp) and the
arm's kinematics and self-collision (arm), with their compiled kernels."""
