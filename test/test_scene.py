"""/neony/scene: the markers are MuJoCo's geoms, at the poses MuJoCo computed."""

import mujoco
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from test_sim_node import as_sent, ns, Sim
from visualization_msgs.msg import Marker, MarkerArray

from neony_ros.model.reaching import reach_motion, ReachingConfig
from neony_ros.physics import gait, scene
from neony_ros.physics.robot import Robot
from neony_ros.ros import topics as ifc
from neony_ros.ros.scene_wire import SceneWire

KINDS = {Marker.CUBE: scene.CUBE, Marker.SPHERE: scene.SPHERE, Marker.CYLINDER: scene.CYLINDER}


def geom_id(model, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)


def expected_poses(robot: Robot, shapes) -> np.ndarray:
    """Each shape's pose from the geom's xpos/xmat, computed independently of scene.py.

    Orientation: the rotation matrix back from the marker's quaternion is compared, so the
    quaternion's sign (q and -q are one rotation) does not matter.
    """
    d = robot.data
    rows = []
    for s in shapes:
        xmat = d.geom_xmat[s.geom].reshape(3, 3)
        rows.append(d.geom_xpos[s.geom] + s.offset_z * xmat[:, 2])
    return np.array(rows)


def rotation(qx, qy, qz, qw) -> np.ndarray:
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.array([qw, qx, qy, qz]))
    return out.reshape(3, 3)


def test_every_visible_geom_becomes_its_shapes():
    robot = Robot()
    m = robot.model
    shapes = scene.scene_shapes(m)
    by_geom = {}
    for s in shapes:
        by_geom.setdefault(s.geom, []).append(s)
    assert sorted(by_geom) == list(range(m.ngeom))  # every geom of the model is drawn
    for g, parts in by_geom.items():
        kind, size = int(m.geom_type[g]), m.geom_size[g]
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            assert [p.kind for p in parts] == [scene.CYLINDER, scene.SPHERE, scene.SPHERE]
            assert parts[0].scale == pytest.approx((2 * size[0], 2 * size[0], 2 * size[1]))
            assert [p.offset_z for p in parts] == pytest.approx([0.0, -size[1], size[1]])
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            assert [p.kind for p in parts] == [scene.CUBE]
            assert parts[0].scale == pytest.approx(tuple(2 * size))
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            assert [p.kind for p in parts] == [scene.SPHERE]
            assert parts[0].scale == pytest.approx((2 * size[0],) * 3)
        elif kind == mujoco.mjtGeom.mjGEOM_PLANE:
            assert [p.kind for p in parts] == [scene.CUBE]
            assert parts[0].scale[:2] == pytest.approx((2 * size[0], 2 * size[1]))
            assert parts[0].scale[2] == scene.PLANE_THICKNESS_M
    ball = by_geom[geom_id(m, 'object_ball')]
    assert ball[0].kind == scene.SPHERE and ball[0].name == 'object_ball'
    floor = by_geom[geom_id(m, 'floor')][0]
    assert floor.rgba == tuple(float(v) for v in m.mat_rgba[m.geom_matid[floor.geom]])


def test_poses_are_mujocos_geom_poses_mid_walk():
    robot = Robot()
    robot.place_object(0.4, 0.0, 0.375)
    robot.execute(*gait.cycle(1))  # the robot has moved and turned a little
    shapes = scene.scene_shapes(robot.model)
    poses = scene.scene_poses(shapes, robot.data)
    assert np.array_equal(poses[:, 0:3], expected_poses(robot, shapes))
    for s, row in zip(shapes, poses):
        assert np.allclose(rotation(*row[3:7]), robot.data.geom_xmat[s.geom].reshape(3, 3),
                           atol=1e-12)
        assert np.linalg.norm(row[3:7]) == pytest.approx(1.0)
    torso = next(r for s, r in zip(shapes, poses) if s.name == 'torso')
    assert np.allclose(torso[0:3], robot.data.geom_xpos[geom_id(robot.model, 'torso')])


def test_the_wire_bytes_decode_to_the_markers():
    robot = Robot()
    shapes = scene.scene_shapes(robot.model)
    wire = SceneWire(shapes, 'world')
    poses = scene.scene_poses(shapes, robot.data)
    msg = deserialize_message(wire.encode(12, 345, poses), MarkerArray)
    assert len(msg.markers) == len(shapes)
    for k, (m, s, row) in enumerate(zip(msg.markers, shapes, poses)):
        assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (
            12, 345, 'world')
        assert (m.ns, m.id, KINDS[m.type], m.action) == (s.name, k, s.kind, Marker.ADD)
        assert (m.scale.x, m.scale.y, m.scale.z) == pytest.approx(s.scale)
        assert (m.color.r, m.color.g, m.color.b, m.color.a) == pytest.approx(s.rgba)
        p, q = m.pose.position, m.pose.orientation
        assert [p.x, p.y, p.z, q.x, q.y, q.z, q.w] == row.tolist()
    with pytest.raises(ValueError, match='34 markers'):
        wire.encode(0, 0, poses[:3])


@pytest.fixture
def sim():
    s = Sim(ros_args=('-p', 'sim:scene_rate_hz:=30.0'))  # not the default 10: 7 steps
    s.scene = []
    ifc.subscribe(s.graph.probe, ifc.SCENE, s.scene.append, depth=10000)
    yield s
    s.close()


def test_the_sim_publishes_the_scene_at_the_capped_rate_with_mujocos_poses(sim):
    """A motion's scene comes every 7 steps (30 Hz cap at 5 ms) and ends at MuJoCo's poses."""
    command = reach_motion(ReachingConfig(lean_deg=0.0))
    robot = Robot()
    robot.place_object(0.4, 0.0, 0.375)
    t0 = sim.now_ns()
    assert sim.graph.spin_until(lambda: sim.scene, 5.0)  # the start-up scene
    final = sim.move(*command)
    robot.execute(*as_sent(command))
    end = ns(final.header.stamp)
    assert sim.graph.spin_until(lambda: any(
        ns(m.markers[0].header.stamp) == end for m in sim.scene), 5.0)
    stamps = sorted({ns(m.markers[0].header.stamp) for m in sim.scene
                     if t0 < ns(m.markers[0].header.stamp) < end})
    step_ns = sim.node.dt_ns
    assert sim.node.steps_per_scene == 7
    period = 7 * step_ns
    assert stamps == list(range((t0 // period + 1) * period, end, period))
    last = next(m for m in reversed(sim.scene) if ns(m.markers[0].header.stamp) == end)
    shapes = scene.scene_shapes(robot.model)
    got = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                    for m in last.markers])
    # The node's physics is Robot.execute's bit for bit: the same geom poses.
    assert np.array_equal(got, expected_poses(robot, shapes))
    for m, s in zip(last.markers, shapes):
        q = m.pose.orientation
        assert np.allclose(rotation(q.x, q.y, q.z, q.w),
                           robot.data.geom_xmat[s.geom].reshape(3, 3), atol=1e-12)
