"""Builds a layout as a SAPIEN 3 scene and renders the egocentric RGB-D + instance view.

Everything is render-only except openables, which are real SAPIEN articulations (a fixed
root link and a revolute door or prismatic drawer) driven by ``set_qpos``. Object poses come
from :class:`~.world.World` and are pushed before every picture. One small anchor scene with a
camera stays alive for the whole process so that a new episode's scene does not pay the
render context's set-up again (SAPIEN drops it when its last scene goes away).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
import sapien

from step_framework.threads import available_cores

from .layout import WALL_HEIGHT, Instance, Layout, Room
from .shader import shader_dir
from .shapes import Part
from .world import World

_ANCHOR: list[object] = []


def add_camera(scene: sapien.Scene, name: str, width: int, height: int, fovy: float, near: float, far: float,
               pack: str | None = None):
    """A camera with our shader pack (:func:`~.shader.shader_dir`: SAPIEN's forward "minimal" pack, one
    pass, colour plus camera-space position and entity id, about twice as fast on lavapipe as
    "default"), or with the pack folder ``pack``. It is set per camera, so other SAPIEN users are
    unaffected."""
    mount = sapien.Entity()
    camera = sapien.render.RenderCameraComponent(width, height, pack or shader_dir())
    camera.set_fovy(fovy, compute_x=True)
    camera.near, camera.far = near, far
    mount.add_component(camera)
    mount.name = camera.name = name
    scene.add_entity(mount)
    return camera


def cap_render_threads(threads: int | None) -> None:
    """Give lavapipe ``threads`` rasterizer threads instead of one per core (``LP_NUM_THREADS``).

    Lavapipe reads the variable once, when SAPIEN opens its device for the process's first
    scene, so this acts only before that. A value already in the environment (the user's) wins,
    and a budget of every core changes nothing."""
    if threads is None or _ANCHOR or "LP_NUM_THREADS" in os.environ or threads >= available_cores():
        return
    os.environ["LP_NUM_THREADS"] = str(threads)


def _keep_render_context_alive() -> None:
    if _ANCHOR:
        return
    scene = sapien.Scene()
    camera = add_camera(scene, "anchor", 8, 8, 1.0, 0.05, 10.0)
    scene.update_render()
    camera.take_picture()
    camera.get_picture("Color")
    _ANCHOR.extend([scene, camera])


def _quat_zy(yaw_deg: float, pitch_deg: float = 0.0) -> list[float]:
    """Quaternion (w, x, y, z) of a yaw about z followed by a pitch about the new y."""
    h, p = math.radians(yaw_deg) / 2, math.radians(pitch_deg) / 2
    cz, sz, cy, sy = math.cos(h), math.sin(h), math.cos(p), math.sin(p)
    return [cz * cy, -sz * sy, cz * sy, sz * cy]


def _quat_rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr = math.cos(math.radians(r) / 2), math.sin(math.radians(r) / 2)
    cp, sp = math.cos(math.radians(p) / 2), math.sin(math.radians(p) / 2)
    cy, sy = math.cos(math.radians(y) / 2), math.sin(math.radians(y) / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


_AXIS_Q = {"x": np.array([1.0, 0, 0, 0]), "z": _quat_rpy(0, -90, 0), "y": _quat_rpy(0, 0, 90)}


def _material(part: Part) -> sapien.render.RenderMaterial:
    color = [*part.color, 1.0]
    mat = sapien.render.RenderMaterial(base_color=color, roughness=part.roughness, metallic=part.metallic)
    if part.emission:
        mat.set_emission([c * part.emission for c in part.color] + [1.0])
    return mat


def _shape(part: Part) -> sapien.render.RenderShape:
    mat = _material(part)
    if part.shape == "box":
        shape = sapien.render.RenderShapeBox([s / 2 for s in part.size], mat)
        q = np.array([1.0, 0, 0, 0])
    elif part.shape == "sphere":
        shape = sapien.render.RenderShapeSphere(part.size[0], mat)
        q = np.array([1.0, 0, 0, 0])
    elif part.shape == "cylinder":
        shape = sapien.render.RenderShapeCylinder(part.size[0], part.size[1] / 2, mat)
        q = _AXIS_Q[part.axis]
    else:
        shape = sapien.render.RenderShapeCapsule(part.size[0], part.size[1] / 2, mat)
        q = _AXIS_Q[part.axis]
    if any(part.rpy):
        q = _qmul(_quat_rpy(*part.rpy), q)
    shape.local_pose = sapien.Pose(list(part.pos), list(q))
    return shape


def _render_entity(scene: sapien.Scene, parts: list[Part], name: str, pose: sapien.Pose) -> sapien.Entity:
    entity = sapien.Entity()
    entity.name = name
    body = sapien.render.RenderBodyComponent()
    for part in parts:
        body.attach(_shape(part))
    entity.add_component(body)
    entity.set_pose(pose)
    scene.add_entity(entity)
    return entity


TEXTURE_M = 1.0  # one floor texture repeat covers 1 m × 1 m


def floor_texture(room: Room, seed: int, size: int = 128) -> np.ndarray:
    """An RGBA uint8 texture for a room's floor: tiles, wooden planks or carpet, in its colour."""
    rng = np.random.default_rng(seed * 131 + room.index)
    base = np.array(room.floor_color, dtype=np.float64)
    img = np.ones((size, size, 3)) * base
    v, u = np.mgrid[0:size, 0:size]
    if room.carpeted:
        img *= 0.92 + 0.16 * rng.random((size, size, 1))
    elif room.floor_tiles:  # 2 × 2 tiles of 0.5 m with grout and slightly different shades
        half = size // 2
        shade = 0.94 + 0.12 * rng.random((2, 2))
        img *= shade[v // half, u // half][..., None]
        grout = (u % half < 2) | (v % half < 2)
        img[grout] = base * 0.6
    else:  # planks 0.2 m wide along x, with seams and grain
        plank = size // 5
        shade = 0.85 + 0.3 * rng.random(5)
        img *= shade[np.minimum(v // plank, 4)][..., None]
        img *= (0.95 + 0.05 * np.sin(u * 0.9 + rng.random() * 6.0) * np.cos(v * 0.3))[..., None]
        img[(v % plank) < 1] = base * 0.55
        offsets = rng.integers(0, size, 5)
        seam = ((u + offsets[np.minimum(v // plank, 4)]) % size) < 1
        img[seam] = base * 0.6
    rgba = np.concatenate([np.clip(img, 0.0, 1.0) * 255.0, np.full((size, size, 1), 255.0)], axis=2)
    return np.ascontiguousarray(rgba.round().astype(np.uint8))


def _floor_material(room: Room, seed: int) -> sapien.render.RenderMaterial:
    texture = sapien.render.RenderTexture2D(floor_texture(room, seed), "R8G8B8A8Unorm", address_mode="repeat")
    roughness = 1.0 if room.carpeted else (0.35 if room.floor_tiles else 0.6)
    material = sapien.render.RenderMaterial(base_color=[1.0, 1.0, 1.0, 1.0], roughness=roughness)
    material.set_base_color_texture(texture)
    return material


def _floor_entity(scene: sapien.Scene, rect: tuple[float, float, float, float], material: sapien.render.RenderMaterial,
                  name: str, z: float = 0.0) -> sapien.Entity:
    """A textured floor quad (world-aligned UVs so tiles line up across rooms and doorways)."""
    x0, y0, x1, y1 = rect
    vertices = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], dtype=np.float32)
    triangles = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
    normals = np.tile(np.array([[0.0, 0.0, 1.0]], dtype=np.float32), (4, 1))
    uvs = (vertices[:, :2] / TEXTURE_M).astype(np.float32)
    entity = sapien.Entity()
    entity.name = name
    body = sapien.render.RenderBodyComponent()
    body.attach(sapien.render.RenderShapeTriangleMesh(vertices, triangles, normals, uvs, material))
    entity.add_component(body)
    scene.add_entity(entity)
    return entity


def _pose(x: float, y: float, z: float, yaw: float) -> sapien.Pose:
    return sapien.Pose([x, y, z], _quat_zy(yaw))


@dataclass
class Frame:
    """One rendered view."""

    rgb: np.ndarray
    depth: np.ndarray
    instance_ids: np.ndarray


@dataclass
class _Handles:
    main: list[sapien.Entity] = field(default_factory=list)
    on: sapien.Entity | None = None
    whole: sapien.Entity | None = None
    sliced: sapien.Entity | None = None
    articulation: object | None = None


class SceneRenderer:
    """The SAPIEN scene of one layout and its egocentric camera."""

    def __init__(self, layout: Layout, width: int, height: int, hfov_deg: float) -> None:
        _keep_render_context_alive()
        self.layout = layout
        self.width, self.height = width, height
        self.fx = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
        fovy = 2 * math.atan((height / 2) / self.fx)
        scene = sapien.Scene()
        scene.set_ambient_light([0.45, 0.45, 0.45])
        scene.add_directional_light([0.3, 0.45, -1.0], [0.75, 0.75, 0.72], shadow=False)
        scene.add_directional_light([-0.5, -0.2, -0.6], [0.25, 0.25, 0.28], shadow=False)
        self.scene = scene
        self.handles: dict[int, _Handles] = {}
        self._entity_iid: dict[int, int] = {}
        self._build_structure()
        for inst in layout.instances.values():
            if inst.model.parts:
                self._build_instance(inst)
        self.camera = add_camera(scene, "agent", width, height, fovy, 0.03, 30.0)
        max_id = max(self._entity_iid) if self._entity_iid else 0
        self._lut = np.zeros(max_id + 2, dtype=np.int32)
        for eid, iid in self._entity_iid.items():
            self._lut[eid] = iid

    # -- building -------------------------------------------------------------------------

    def _register(self, iid: int, entity: sapien.Entity) -> None:
        self._entity_iid[entity.per_scene_id] = iid

    def _build_structure(self) -> None:
        layout = self.layout
        ids = {(i.category, i.room): i.iid for i in layout.instances.values() if i.category in ("Floor", "Carpet", "Wall")
               and not i.model.parts}
        materials = {room.index: _floor_material(room, layout.seed) for room in layout.rooms}
        for room in layout.rooms:
            x0, y0, x1, y1 = room.rect
            floor_iid = ids.get(("Carpet" if room.carpeted else "Floor", room.index))
            self._register(floor_iid, _floor_entity(self.scene, room.rect, materials[room.index], f"floor{room.index}"))
            walls = [Part("box", (r[2] - r[0], r[3] - r[1], WALL_HEIGHT), ((r[0] + r[2]) / 2, (r[1] + r[3]) / 2, WALL_HEIGHT / 2),
                          room.wall_color, roughness=0.9) for r, k in layout.walls if k == room.index]
            # the ceiling belongs to the room's Wall instance (it is above every mapper's height band)
            walls.append(Part("box", (x1 - x0, y1 - y0, 0.02), ((x0 + x1) / 2, (y0 + y1) / 2, WALL_HEIGHT + 0.01),
                              (0.93, 0.93, 0.92), roughness=1.0))
            if walls:
                self._register(ids[("Wall", room.index)], _render_entity(self.scene, walls, f"walls{room.index}", sapien.Pose()))
        for door in layout.doors:  # a floor strip under each doorway belongs to the first room's floor
            x0, y0, x1, y1 = door
            room = next(r for r in layout.rooms if r.rect[0] <= (x0 + x1) / 2 <= r.rect[2] and r.rect[1] <= (y0 + y1) / 2 <= r.rect[3])
            floor_iid = ids.get(("Carpet" if room.carpeted else "Floor", room.index))
            self._register(floor_iid, _floor_entity(self.scene, door, materials[room.index], "doorstrip", z=0.0005))

    def _build_instance(self, inst: Instance) -> None:
        handles = _Handles()
        groups: dict[str, list[Part]] = {}
        for part in inst.model.parts:
            groups.setdefault(part.link, []).append(part)
        pose = _pose(inst.x, inst.y, inst.z, inst.yaw)
        joint = inst.model.joint
        if joint is not None:
            builder = self.scene.create_articulation_builder()
            root = builder.create_link_builder()
            for part in groups.get("body", []):
                root.visual_records.append(_visual_record(part))
            child = builder.create_link_builder(root)
            for part in groups.get(joint.link, []):
                child.visual_records.append(_visual_record(part))
            if joint.kind == "revolute":
                frame = sapien.Pose(list(joint.origin), [0.7071068, 0.0, -0.7071068, 0.0])  # joint x -> local z
                limits = [[min(0.0, joint.open_q), max(0.0, joint.open_q)]]
            else:
                frame = sapien.Pose(list(joint.origin), [0.7071068, 0.0, 0.0, -0.7071068])  # joint x -> local -y
                limits = [[0.0, joint.open_q]]
            child.set_joint_properties(joint.kind, limits=limits, pose_in_parent=frame, pose_in_child=frame)
            art = builder.build(fix_root_link=True)
            art.set_root_pose(pose)
            art.set_qpos(np.zeros(1, dtype=np.float32))
            handles.articulation = art
            for link in art.links:
                self._register(inst.iid, link.entity)
        else:
            body = groups.get("body", [])
            if body:
                entity = _render_entity(self.scene, body, inst.category, pose)
                handles.main.append(entity)
                self._register(inst.iid, entity)
        for key in ("on", "whole", "sliced"):
            if key in groups:
                entity = _render_entity(self.scene, groups[key], f"{inst.category}:{key}", pose)
                self._register(inst.iid, entity)
                setattr(handles, key, entity)
                if key in ("on", "sliced"):
                    _set_visible(entity, False)
        self.handles[inst.iid] = handles

    # -- syncing and rendering -------------------------------------------------------------

    def sync(self, world: World) -> None:
        """Push the world's object poses and open/on/sliced states into the scene."""
        for iid in world.objects:
            x, y, z, yaw = world.pose(iid)
            pose = _pose(x, y, z, yaw)
            h = self.handles.get(iid)
            if h is None:
                continue
            for entity in (*h.main, h.on, h.whole, h.sliced):
                if entity is not None:
                    entity.set_pose(pose)
        for iid, h in self.handles.items():
            if h.articulation is not None:
                h.articulation.set_qpos(np.array([world.joint_q(iid)], dtype=np.float32))
            if h.on is not None:
                _set_visible(h.on, world.is_on.get(iid, False))
            if h.sliced is not None:
                sliced = iid in world.sliced
                _set_visible(h.sliced, sliced)
                if h.whole is not None:
                    _set_visible(h.whole, not sliced)

    def camera_pose(self, x: float, y: float, z: float, heading: float, pitch: float) -> sapien.Pose:
        return sapien.Pose([x, y, z], _quat_zy(heading, pitch))

    def render(self, world: World) -> Frame:
        """Render the agent's view of ``world`` (and update its visible-pixel counts)."""
        self.sync(world)
        a = world.agent
        self.camera.entity.set_pose(self.camera_pose(a.x, a.y, world.eye_height, a.heading, a.pitch))
        self.scene.update_render()
        self.camera.take_picture()
        color = self.camera.get_picture("Color")
        pos_seg = self.camera.get_picture("PositionSegmentation")  # int32: xyz in mm (OpenGL), entity id
        rgb = (color[..., :3] * np.float32(255.0) + np.float32(0.5)).astype(np.uint8)  # shader output is in [0, 1]
        ids = self._lut[np.clip(pos_seg[..., 3], 0, len(self._lut) - 1)]
        depth = np.where(ids > 0, pos_seg[..., 2].astype(np.float32) * np.float32(-0.001), np.float32(0.0))
        counts = np.bincount(ids.ravel(), minlength=1)
        world.visible_pixels = {int(i): int(c) for i, c in enumerate(counts) if c and i}
        return Frame(rgb, depth, ids)

    def intrinsics(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.width / 2], [0.0, self.fx, self.height / 2], [0.0, 0.0, 1.0]])

    def close(self) -> None:
        self.handles.clear()
        self.scene = None  # type: ignore[assignment]
        self.camera = None  # type: ignore[assignment]


def _visual_record(part: Part):
    from sapien.wrapper.actor_builder import VisualShapeRecord

    q = np.array([1.0, 0, 0, 0])
    if part.shape in ("cylinder", "capsule"):
        q = _AXIS_Q[part.axis]
    if any(part.rpy):
        q = _qmul(_quat_rpy(*part.rpy), q)
    pose = sapien.Pose(list(part.pos), list(q))
    mat = _material(part)
    if part.shape == "box":
        return VisualShapeRecord(type="box", pose=pose, scale=[s / 2 for s in part.size], material=mat, name="")
    if part.shape == "sphere":
        return VisualShapeRecord(type="sphere", pose=pose, radius=part.size[0], material=mat, name="")
    return VisualShapeRecord(type=part.shape, pose=pose, radius=part.size[0], length=part.size[1] / 2, material=mat, name="")


def _set_visible(entity: sapien.Entity, visible: bool) -> None:
    body = entity.find_component_by_type(sapien.render.RenderBodyComponent)
    body.visibility = 1.0 if visible else 0.0
