"""pybullet, imported once with its build banner kept off stderr (errors stay one line), and
the physics-only client the scenes use."""

import os
import sys


def _quiet_import():
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


pb = _quiet_import()


def physics_client() -> int:
    """A DIRECT client without pybullet's CPU renderer (no part in the physics, tested): the
    renderer meshes every body created, and episodes create two. reuse.sim.render draws in a
    client of its own."""
    client = pb.connect(pb.DIRECT)
    plugin = pb.loadPlugin("tinyRendererPlugin", physicsClientId=client)  # the built-in one's id
    if plugin >= 0:
        pb.unloadPlugin(plugin, physicsClientId=client)
    return client
