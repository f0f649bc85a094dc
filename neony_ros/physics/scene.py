"""The robot's scene as plain shapes, one or more per MJCF geom (no rclpy).

:func:`scene_shapes` reads the geoms of a MuJoCo model once: each visible geom becomes the
shapes an RViz/Foxglove marker can draw (``CUBE``, ``SPHERE``, ``CYLINDER``): a box is a cube, a
sphere a sphere, an ellipsoid a scaled sphere, a cylinder a cylinder, a capsule a cylinder and
two spheres at its ends, a plane a flat cube (a plane of size 0, MuJoCo's infinite plane, is
drawn ``INFINITE_PLANE_HALF_M`` wide). Meshes, height fields and geoms in a group MuJoCo does
not show by default (groups 3-5) are left out. :func:`scene_poses` gives every shape's pose
from the poses MuJoCo computed (``data.geom_xpos``, ``data.geom_xmat``; quaternions from
the bodies' ``data.xquat`` and the geoms' ``model.geom_quat``), as one array
(:class:`ScenePoses` for repeated calls): the sim node writes them into its MarkerArray.
"""

from dataclasses import dataclass

import mujoco
import numpy as np

#: The marker types of visualization_msgs/Marker that the shapes use (its constants).
CUBE, SPHERE, CYLINDER = 1, 2, 3
#: Half-width drawn for a plane MuJoCo makes infinite (size 0): the floor seen around the robot.
INFINITE_PLANE_HALF_M = 5.0
#: Thickness of a plane drawn as a flat cube (m).
PLANE_THICKNESS_M = 0.002
#: Geom groups MuJoCo's viewer shows by default; the others are usually collision-only.
VISIBLE_GROUPS = (0, 1, 2)


@dataclass(frozen=True)
class Shape:
    """One drawable part of a geom: its marker type, size and colour (fixed for a model)."""

    geom: int            # geom id in the model
    name: str            # the geom's name ('' if none), with ':end0'/':end1' for capsule ends
    kind: int            # CUBE, SPHERE or CYLINDER
    scale: tuple         # marker scale (m): full extents along the shape's x, y, z
    rgba: tuple          # colour, 0..1 (the geom's material colour if it has one)
    offset_z: float = 0.0  # centre along the geom's local z (m): a capsule's end spheres


def _rgba(model, geom: int) -> tuple:
    mat = int(model.geom_matid[geom])
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom]
    return tuple(float(v) for v in rgba)


def scene_shapes(model) -> list:
    """Return the shapes of every visible geom of ``model`` in geom order (capsule: 3)."""
    shapes = []
    g = mujoco.mjtGeom
    for i in range(model.ngeom):
        if int(model.geom_group[i]) not in VISIBLE_GROUPS:
            continue
        kind = int(model.geom_type[i])
        size = [float(v) for v in model.geom_size[i]]
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or ''
        rgba = _rgba(model, i)
        if kind == g.mjGEOM_PLANE:
            hx = size[0] if size[0] > 0 else INFINITE_PLANE_HALF_M
            hy = size[1] if size[1] > 0 else INFINITE_PLANE_HALF_M
            # Its top face is the plane itself: the cube's centre half a thickness below.
            shapes.append(Shape(i, name, CUBE, (2 * hx, 2 * hy, PLANE_THICKNESS_M), rgba,
                                -PLANE_THICKNESS_M / 2))
        elif kind == g.mjGEOM_BOX:
            shapes.append(Shape(i, name, CUBE, tuple(2 * s for s in size), rgba))
        elif kind == g.mjGEOM_SPHERE:
            shapes.append(Shape(i, name, SPHERE, (2 * size[0],) * 3, rgba))
        elif kind == g.mjGEOM_ELLIPSOID:
            shapes.append(Shape(i, name, SPHERE, tuple(2 * s for s in size), rgba))
        elif kind == g.mjGEOM_CYLINDER:
            shapes.append(Shape(i, name, CYLINDER, (2 * size[0], 2 * size[0], 2 * size[1]),
                                rgba))
        elif kind == g.mjGEOM_CAPSULE:
            r, half = size[0], size[1]
            shapes.append(Shape(i, name, CYLINDER, (2 * r, 2 * r, 2 * half), rgba))
            for end, z in ((0, -half), (1, half)):
                shapes.append(Shape(i, f'{name}:end{end}', SPHERE, (2 * r,) * 3, rgba, z))
    return shapes


class ScenePoses:
    """Computes the poses of a fixed list of shapes from MuJoCo's data (see :func:`scene_poses`).

    The layout (which geom each shape belongs to, its body, its offset) is worked out at the
    first call, so a call is a few numpy operations: a geom's world orientation is its body's
    (``data.xquat``, which MuJoCo computes) times the geom's fixed one in the body
    (``model.geom_quat``), the same rotation as ``geom_xmat``.
    """

    def __init__(self, shapes):
        self.shapes = tuple(shapes)
        self._geoms = np.array([s.geom for s in self.shapes], dtype=int)
        self._offset = np.array([s.offset_z for s in self.shapes])[:, None]
        self._bodies = self._times_local = None  # from the model, at the first call
        self._quat = np.empty((len(self.shapes), 4, 1))

    def __call__(self, data, out: np.ndarray = None) -> np.ndarray:
        """Return (or fill ``out`` with) the rows ``[x, y, z, qx, qy, qz, qw]``."""
        if self._bodies is None:
            model = data.model
            self._bodies = np.asarray(model.geom_bodyid[self._geoms], dtype=int)
            gw, gx, gy, gz = np.array(model.geom_quat[self._geoms]).T  # (w, x, y, z) each
            # body quaternion (w, x, y, z) -> (body * geom) as (x, y, z, w): a 4x4 per shape
            self._times_local = np.stack([
                np.stack([gx, gw, gz, -gy], axis=1),
                np.stack([gy, -gz, gw, gx], axis=1),
                np.stack([gz, gy, -gx, gw], axis=1),
                np.stack([gw, -gx, -gy, -gz], axis=1)], axis=1)
        out = np.empty((len(self.shapes), 7)) if out is None else out
        np.matmul(self._times_local, data.xquat[self._bodies][:, :, None], out=self._quat)
        out[:, 3:7] = self._quat[:, :, 0]
        # the third column of a row-major rotation matrix is the geom's local z axis
        xmat = data.geom_xmat[self._geoms]
        out[:, 0:3] = data.geom_xpos[self._geoms] + self._offset * xmat[:, 2::3]
        return out


def scene_poses(shapes, data, out: np.ndarray = None) -> np.ndarray:
    """Return every shape's pose as rows ``[x, y, z, qx, qy, qz, qw]`` (world frame).

    The quaternion is the geom's world orientation (the rotation of ``geom_xmat``) in the
    message's x, y, z, w order; a capsule end sits ``offset_z`` along the geom's
    local z axis. ``out`` (len(shapes) x 7) is filled in place when given. A caller that
    computes them often builds one :class:`ScenePoses` instead.
    """
    return ScenePoses(shapes)(data, out)
