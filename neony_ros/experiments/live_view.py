"""Render the scene markers offscreen (matplotlib 3D): the picture of docs/viewer.md.

``python -m neony_ros.experiments.live_view --bag runs/x/trials-seed0/bag --out
docs/live_view.png`` draws the last ``/neony/scene`` MarkerArray of a bag (what the 3D panel of
Foxglove shows from the same message): cubes, spheres and cylinders with the markers' scale,
pose and colour, the floor cropped to the view. Without ``--bag`` it draws the markers of the
model in its stand pose with the ball 0.3 m ahead (:mod:`neony_ros.physics.scene`, no ROS).
"""

import argparse
from pathlib import Path
import sys
from typing import Optional, Sequence

import numpy as np

from neony_ros.names import SCENE
from neony_ros.physics.scene import CUBE, CYLINDER, SPHERE

#: Half-width of the view around the torso (m); the floor is drawn this wide.
VIEW_HALF_M = 0.35


def markers_of_bag(bag: Path) -> list:
    """Return the last /neony/scene of a bag as (kind, scale, pose row, rgba) tuples."""
    from neony_ros.bag import BagReader
    last = None
    with BagReader(bag) as reader:
        for topic, msg, _t in reader.deserialized(topics=[SCENE]):
            last = msg
    if last is None:
        raise ValueError(f'{bag} holds no {SCENE} message.')
    return [(m.type, (m.scale.x, m.scale.y, m.scale.z),
             (m.pose.position.x, m.pose.position.y, m.pose.position.z, m.pose.orientation.x,
              m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w),
             (m.color.r, m.color.g, m.color.b, m.color.a)) for m in last.markers]


def markers_of_model(ball_m: float = 0.3) -> list:
    """Return the model's markers in the stand pose, the ball ``ball_m`` ahead of the torso."""
    from neony_ros.physics.robot import Robot
    from neony_ros.physics.scene import scene_poses, scene_shapes
    robot = Robot()
    x, y, _ = robot.torso_position()
    robot.place_object(x + ball_m, y, 0.375)
    robot.step(1)  # MuJoCo's geom poses of the placed ball
    shapes = scene_shapes(robot.model)
    return [(s.kind, s.scale, tuple(row), s.rgba)
            for s, row in zip(shapes, scene_poses(shapes, robot.data))]


def _rotation(qx, qy, qz, qw) -> np.ndarray:
    import mujoco
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.array([qw, qx, qy, qz]))
    return out.reshape(3, 3)


def draw(markers, out: Path, title: str = '') -> None:
    """Draw the markers into a PNG (Agg backend, no display)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(6, 6), dpi=120)
    # Drawn in order, the floor first (matplotlib's depth sort put it over the feet).
    ax = fig.add_subplot(projection='3d', computed_zorder=False)
    body = [m for m in markers if m[1][2] > 0.01 or m[0] != CUBE]
    centre = np.mean([m[2][:3] for m in body], axis=0) if body else np.zeros(3)
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    floors = [m for m in markers if m not in body]
    # far from the camera (azimuth -60 deg looks along +x, +y) first
    view = np.array([np.cos(np.radians(-60)), np.sin(np.radians(-60)), 0.0])
    for kind, scale, pose, rgba in floors + sorted(body, key=lambda m: np.dot(m[2][:3], view)):
        sx, sy, sz = (s / 2 for s in scale)
        rot, at = _rotation(*pose[3:7]), np.array(pose[:3])
        if kind == CUBE and sz < 0.01 and max(sx, sy) > VIEW_HALF_M:  # the floor, cropped
            sx = sy = VIEW_HALF_M
            at = np.array([centre[0], centre[1], at[2]])
            rgba = (*(0.8 * c for c in rgba[:3]), rgba[3])  # a lit floor, not the paper's white
        if kind == CUBE:
            corners = np.array([[i, j, k] for i in (-sx, sx) for j in (-sy, sy)
                                for k in (-sz, sz)]) @ rot.T + at
            faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4],
                     [1, 3, 7, 5]]
            ax.add_collection3d(Poly3DCollection([corners[f] for f in faces], facecolor=rgba,
                                                 edgecolor=(0, 0, 0, 0.3), linewidth=0.4))
            continue
        if kind == SPHERE:
            local = np.stack([sx * np.cos(u) * np.sin(v), sy * np.sin(u) * np.sin(v),
                              sz * np.cos(v)], axis=-1)
        elif kind == CYLINDER:
            h = np.linspace(-sz, sz, 2)
            uu, hh = np.meshgrid(np.linspace(0, 2 * np.pi, 24), h)
            local = np.stack([sx * np.cos(uu), sy * np.sin(uu), hh], axis=-1)
        else:
            continue
        world = local @ rot.T + at
        world[..., 2] = np.maximum(world[..., 2], 0.0)  # what is under the floor is hidden
        ax.plot_surface(world[..., 0], world[..., 1], world[..., 2], color=rgba[:3],
                        alpha=rgba[3], linewidth=0, shade=True)
    ax.set_xlim(centre[0] - VIEW_HALF_M, centre[0] + VIEW_HALF_M)
    ax.set_ylim(centre[1] - VIEW_HALF_M, centre[1] + VIEW_HALF_M)
    ax.set_zlim(0.0, 2 * VIEW_HALF_M)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=18, azim=-60)
    for pane in (ax.xaxis.pane, ax.yaxis.pane, ax.zaxis.pane):  # the floor is the ground
        pane.set_facecolor((1, 1, 1, 0))
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_zlabel('z (m)')
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Render a bag's last scene (or the model's) to a PNG."""
    parser = argparse.ArgumentParser(prog='python -m neony_ros.experiments.live_view',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--bag', type=Path, default=None,
                        help='a bag with /neony/scene (default: the model in its stand pose)')
    parser.add_argument('--out', type=Path, default=Path('runs/live_view.png'),
                        help='the PNG (default runs/live_view.png; make docs-figures: docs/)')
    args = parser.parse_args(argv)
    try:
        if args.bag is not None:
            markers = markers_of_bag(args.bag)
            title = f'the last {SCENE} of the bag {args.bag.parent.name}/{args.bag.name}'
        else:
            markers = markers_of_model()
            title = f'{SCENE}: the model in its stand pose'
    except Exception as exc:  # a missing or unreadable bag: one sentence
        print(f'live_view: {exc}', file=sys.stderr)
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    draw(markers, args.out, title)
    print(f'live_view: {len(markers)} markers drawn into {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
