"""The simulated environment f: M -> S: a task as data, the pybullet scene and its episodes, the
environment that chains motor primitive, arm and scene, the arm model and the renderer."""
