"""Offscreen pictures of the robot: one frame, or a strip of frames of a motion.

Used for the docs and for checking by eye that the model is what the numbers say.
Rendering needs an OpenGL backend; EGL works headless, so it is the default.

CLI: ``python -m neony_ros.physics.render --out neony.png [--object-distance 0.3]
[--strip gait.png]``.
"""

from __future__ import annotations

from collections.abc import Sequence
import os
from pathlib import Path
import sys

os.environ.setdefault('MUJOCO_GL', 'egl')

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from neony_ros.params import CommandLine  # noqa: E402
from neony_ros.physics import gait  # noqa: E402
from neony_ros.physics.robot import Robot  # noqa: E402

#: The fixed camera in models/neony.xml that shows the robot and the ball from the front quarter.
DEFAULT_CAMERA = 'side'


def camera_of(robot: Robot, camera: str | mujoco.MjvCamera | None) -> mujoco.MjvCamera | str:
    """Return a named model camera, or a free camera framing the robot and ball when None."""
    if isinstance(camera, mujoco.MjvCamera):
        return camera
    if camera is not None:
        if mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            raise ValueError(f'The model has no camera named {camera!r}.')
        return camera
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    torso, ball = robot.torso_position(), robot.object_position()
    cam.lookat[:] = [(torso[0] + ball[0]) / 2, (torso[1] + ball[1]) / 2, 0.25]
    cam.distance = 0.8 + 0.8 * abs(ball[0] - torso[0])
    cam.azimuth = 110.0
    cam.elevation = -12.0
    return cam


def render_frame(
    robot: Robot,
    width: int = 640,
    height: int = 480,
    camera: str | mujoco.MjvCamera | None = None,
) -> np.ndarray:
    """Render the current state to an RGB array (height, width, 3)."""
    with mujoco.Renderer(robot.model, height=height, width=width) as renderer:
        renderer.update_scene(robot.data, camera=camera_of(robot, camera))
        return renderer.render().copy()


def _save_png(image: np.ndarray, path: str | Path) -> None:
    """Write an RGB array as an optimised PNG (kept small enough to commit)."""
    from PIL import Image

    Image.fromarray(image).save(str(path), optimize=True)


def render_png(
    robot: Robot,
    path: str | Path,
    width: int = 640,
    height: int = 480,
    camera: str | None = None,
) -> None:
    """Render the current state to a PNG file so a person can check the scene."""
    _save_png(render_frame(robot, width, height, camera), path)


def render_strip(
    robot: Robot,
    joint_names: Sequence[str],
    times: Sequence[float],
    positions: np.ndarray,
    path: str | Path,
    frames: int = 6,
    width: int = 320,
    height: int = 360,
    camera: str | None = None,
) -> None:
    """Execute a motion and save ``frames`` evenly spaced snapshots side by side.

    The motion really runs (in lockstep chunks), so the strip shows the physics,
    not the commanded poses. The first frame is the state before the motion; the
    camera stays where it was then (framing the robot and the ball when
    ``camera`` is None), so forward progress is visible across the strip.
    """
    if frames < 2:
        raise ValueError('A strip needs at least 2 frames.')
    camera = camera_of(robot, camera)
    duration = robot.start_motion(joint_names, times, positions)
    images = [render_frame(robot, width, height, camera)]
    for _ in range(frames - 1):
        robot.advance(duration / (frames - 1))
        images.append(render_frame(robot, width, height, camera))
    robot.advance(robot.motion_remaining_s)
    _save_png(np.concatenate(images, axis=1), path)


def main(argv: Sequence[str] | None = None) -> int:
    """Render the robot standing with the ball in front, and optionally a gait strip."""
    parser = CommandLine(prog='neony_render', description=main.__doc__)
    parser.add_argument('--out', required=True, help='PNG file for the standing robot')
    parser.add_argument(
        '--object-distance', type=float, default=0.3,
        help='horizontal torso-to-ball distance, metres (default 0.3)',
    )
    parser.add_argument('--camera', default=DEFAULT_CAMERA, help='model camera name')
    parser.add_argument('--strip', help='PNG file for a strip of four gait cycles')
    parser.add_argument('--frames', type=int, default=6, help='frames in the strip')
    args = parser.parse_args(argv)
    for option, path in (('--out', args.out), ('--strip', args.strip)):
        if path is not None:
            why = _unwritable(path)
            if why:
                parser.error(f'{option} {path}: {why}; give a .png file in a folder you can '
                             'write in.')
    if args.frames < 1:
        parser.error(f'--frames must be at least 1, got {args.frames}.')
    try:
        robot = Robot()
        p = robot.torso_position()
        robot.place_object(p[0] + args.object_distance, p[1])
        render_png(robot, args.out, camera=args.camera)
        if args.strip:
            robot.place_object(p[0] + 0.45, p[1])
            joints, times, positions = gait.cycle(4)
            render_strip(robot, joints, times, positions, args.strip, frames=args.frames)
    except OSError as exc:
        where = exc.filename or args.out
        print(f'neony_render: error: could not write {where} ({exc.strerror or exc}); give a '
              '.png file in a folder you can write in.', file=sys.stderr)
        return 2
    except (ValueError, mujoco.FatalError) as exc:
        print(f'render: {exc}', file=sys.stderr)
        return 1
    return 0


def _unwritable(path: str) -> str:
    """Say why a PNG cannot be written at ``path`` ('' when it can)."""
    target = Path(path)
    if target.suffix.lower() != '.png':
        return 'not a .png file'
    folder = target.parent
    if not folder.is_dir():
        return f'the folder {folder} does not exist'
    if not os.access(folder, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
        return 'not writable here'
    return ''

if __name__ == '__main__':
    sys.exit(main())
