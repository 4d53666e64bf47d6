"""A minimal SAPIEN room rendered for real, for perception checks that need rendered frames.

Boxes only (walls, furniture, objects) with a floor; the camera is SAPIEN's, its pictures
are turned into framework :class:`~step_framework.types.Observation` values exactly as an
environment would: depth from the camera-space position picture, instance ids from the
segmentation picture, ``camera_to_world`` converted from SAPIEN's OpenGL camera frame to
OpenCV's. Used by the benchmark and tests when the ``sapien`` environment is not installed.
"""

from __future__ import annotations

import math

import numpy as np
import sapien

from step_framework.types import Observation, Pose2D

from .synthetic import Scene

_GL_TO_CV = np.diag([1.0, -1.0, -1.0, 1.0])


class SapienRoom:
    """Renders a :class:`~.synthetic.Scene` (its boxes, plus a floor) with SAPIEN."""

    def __init__(self, scene: Scene, width: int = 320, height: int = 240, hfov_deg: float = 90.0,
                 camera_height: float = 1.5, pitch_down_deg: float = 30.0) -> None:
        self.layout = scene
        self.camera_height = camera_height
        self.pitch = pitch_down_deg
        self.scene = sapien.Scene()
        self.scene.set_ambient_light([0.6, 0.6, 0.6])
        self.scene.add_directional_light([0.3, 0.2, -1.0], [0.8, 0.8, 0.8])
        self._names: dict[int, str] = {}
        rng = np.random.default_rng(3)
        self._add_box((0.0, 0.0, -0.05), (20.0, 20.0, 0.05), "Floor", (0.65, 0.58, 0.47))
        for box in scene.boxes:
            centre = [(lo + hi) / 2 for lo, hi in zip(box.lo, box.hi)]
            half = [(hi - lo) / 2 for lo, hi in zip(box.lo, box.hi)]
            self._add_box(tuple(centre), tuple(half), box.category, tuple(rng.uniform(0.2, 0.9, 3)))
        vfov = 2 * math.atan(math.tan(math.radians(hfov_deg) / 2) * height / width)
        self.camera = self.scene.add_camera("eye", width, height, vfov, 0.05, 20.0)

    def _add_box(self, centre, half, category: str, colour) -> None:
        builder = self.scene.create_actor_builder()
        builder.add_box_visual(half_size=list(half), material=sapien.render.RenderMaterial(base_color=[*colour, 1.0]))
        entity = builder.build_static(name=category)
        entity.set_pose(sapien.Pose(p=list(centre)))
        self._names[entity.per_scene_id] = category

    def render(self, pose: Pose2D) -> Observation:
        h, p = math.radians(pose.heading_deg) / 2, math.radians(self.pitch) / 2
        # yaw about z, then pitch down about the camera's y (SAPIEN cameras look along +x)
        q = [math.cos(h) * math.cos(p), -math.sin(h) * math.sin(p), math.cos(h) * math.sin(p),
             math.sin(h) * math.cos(p)]
        self.camera.entity.set_pose(sapien.Pose(p=[pose.x, pose.y, self.camera_height], q=q))
        self.scene.update_render()
        self.camera.take_picture()
        rgba = self.camera.get_picture("Color")
        position = self.camera.get_picture("Position")
        seg = self.camera.get_picture("Segmentation")
        depth = (-position[..., 2]).astype(np.float32)
        depth[position[..., 3] >= 1.0] = 0.0  # w = 1 marks pixels where nothing was hit
        ids = seg[..., 1].astype(np.int32)
        rgb = (np.clip(rgba[..., :3], 0, 1) * 255).astype(np.uint8)
        c2w = self.camera.get_model_matrix().astype(np.float64) @ _GL_TO_CV
        # SAPIEN's K puts pixel corners at integers (cx = W/2); OpenCV, and the framework, put
        # pixel centres there, so the principal point moves by half a pixel
        k = self.camera.get_intrinsic_matrix().astype(np.float64)
        k[0, 2] -= 0.5
        k[1, 2] -= 0.5
        return Observation(
            rgb=rgb, depth=depth, intrinsics=k,
            camera_to_world=c2w, pose=pose, instance_ids=ids,
            instance_categories={i: c for i, c in self._names.items() if i in set(np.unique(ids).tolist())},
            camera_pitch_deg=self.pitch,
        )

    def close(self) -> None:
        self.camera = None
        self.scene = None
