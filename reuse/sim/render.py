"""Storyboard PNG and GIF of one episode, drawn by pybullet's CPU renderer (TinyRenderer)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from ._bullet import pb
from PIL import Image, ImageDraw

from . import arm_model
from ..files.atomic import atomic_path
from .scene import MM

WIDTH, HEIGHT = 480, 360


class _Stage:
    """A render-only world: table, arena outline, the object, the marker and the whole arm."""

    def __init__(self, task):
        self.client = c = pb.connect(pb.DIRECT)
        self.task = task
        cx, cy = task.arena_centre_mm
        half = task.arena_mm / 2
        table = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[half * MM, half * MM, 0.002],
                                     rgbaColor=[0.85, 0.8, 0.7, 1], physicsClientId=c)
        pb.createMultiBody(0, -1, table, [cx * MM, cy * MM, task.table_z_mm * MM - 0.002], physicsClientId=c)
        h = task.size_mm / 2 * MM
        if task.shape == "cube":
            shape = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[h] * 3, rgbaColor=[0.8, 0.2, 0.2, 1],
                                         physicsClientId=c)
        else:
            shape = pb.createVisualShape(pb.GEOM_SPHERE, radius=h, rgbaColor=[0.2, 0.4, 0.8, 1], physicsClientId=c)
        self.object = pb.createMultiBody(0, -1, shape, physicsClientId=c)
        marker = pb.createVisualShape(pb.GEOM_SPHERE, radius=task.marker_diameter_mm / 2 * MM,
                                      rgbaColor=[1, 0.85, 0, 1], physicsClientId=c)
        self.marker = pb.createMultiBody(0, -1, marker, physicsClientId=c)
        self.arm = arm_model.build_arm(c, visual=True)
        self.view = pb.computeViewMatrix(cameraEyePosition=[0.62, -0.42, 0.52],
                                         cameraTargetPosition=[0.16, 0.0, 0.17],
                                         cameraUpVector=[0, 0, 1], physicsClientId=c)
        self.proj = pb.computeProjectionMatrixFOV(50, WIDTH / HEIGHT, 0.01, 3.0, physicsClientId=c)

    def frame(self, recording, k: int) -> Image.Image:
        c = self.client
        arm_model.set_pose(self.arm, recording.q_deg[k], c)
        quat = recording.object_quat[k] if recording.object_quat is not None else [0, 0, 0, 1]
        pb.resetBasePositionAndOrientation(self.object, recording.object_mm[k] * MM, quat, physicsClientId=c)
        pb.resetBasePositionAndOrientation(self.marker, recording.marker_mm[k] * MM, [0, 0, 0, 1], physicsClientId=c)
        _, _, rgb, _, _ = pb.getCameraImage(WIDTH, HEIGHT, self.view, self.proj,
                                            renderer=pb.ER_TINY_RENDERER, physicsClientId=c)
        img = Image.fromarray(np.reshape(np.asarray(rgb, dtype=np.uint8), (HEIGHT, WIDTH, 4))[:, :, :3])
        ImageDraw.Draw(img).text((8, 8), f"t = {recording.time_s[k]:.2f} s", fill=(0, 0, 0))
        return img

    def close(self):
        pb.disconnect(self.client)


def render_episode(env, command, out_dir, frames: int = 6, gif_frames: int = 40) -> list[Path]:
    """Write storyboard.png (a grid of `frames` frames) and episode.gif; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    recording = env.execute(command, record=True).recording
    stage = _Stage(env.task)
    try:
        n = len(recording.time_s)
        board = [stage.frame(recording, k) for k in np.linspace(0, n - 1, frames).round().astype(int)]
        anim = [stage.frame(recording, k) for k in np.linspace(0, n - 1, gif_frames).round().astype(int)]
    finally:
        stage.close()
    cols = min(3, frames)
    rows = -(-frames // cols)
    sheet = Image.new("RGB", (cols * WIDTH, rows * HEIGHT), "white")
    for i, img in enumerate(board):
        sheet.paste(img, ((i % cols) * WIDTH, (i // cols) * HEIGHT))
    png, gif = out / "storyboard.png", out / "episode.gif"
    with atomic_path(png, suffix=".png") as tmp:
        sheet.save(tmp, format="PNG")
    with atomic_path(gif, suffix=".gif") as tmp:
        anim[0].save(tmp, format="GIF", save_all=True, append_images=anim[1:], duration=250, loop=0)
    return [png, gif]
