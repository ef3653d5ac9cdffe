"""The committed URDF tree and closure file: regeneration identity, loading, loop closure."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import yourdfpy
from conftest import random_states

from pusupu.description.robot import TREE_JOINTS
from pusupu.description.urdf import (
    CLOSURES_NAME,
    URDF_NAME,
    closures_text,
    repo_urdf_dir,
    urdf_text,
)

CLOSURE_TOL = 1e-12  # [m], [m/s], [m/s^2]


def test_committed_files_equal_regenerated(robot):
    """The committed urdf/ files are exactly what the generator writes from the parameters."""
    d = repo_urdf_dir()
    assert (d / URDF_NAME).read_text() == urdf_text(robot)
    assert (d / CLOSURES_NAME).read_text() == closures_text(robot)


def test_loads_in_yourdfpy_with_visuals():
    """The yourdfpy parser reads the URDF; every link that moves mass carries a visual."""
    u = yourdfpy.URDF.load(str(repo_urdf_dir() / URDF_NAME), build_scene_graph=False,
                           load_meshes=False)
    for name, link in u.link_map.items():
        if link.inertial is not None and link.inertial.mass > 0:
            assert link.visuals, f"link {name} has mass but no visual"
    assert len(u.joint_map) == 23


def test_every_moving_link_has_mass_and_positive_definite_inertia():
    """Each child link has mass > 0 and an inertia with positive eigenvalues (MuJoCo, Drake)."""
    u = yourdfpy.URDF.load(str(repo_urdf_dir() / URDF_NAME), build_scene_graph=False,
                           load_meshes=False)
    children = {j.child for j in u.joint_map.values()}
    assert len(children) == 23
    for name in children:
        inertial = u.link_map[name].inertial
        assert inertial is not None and inertial.mass > 0.0, name
        ev = np.linalg.eigvalsh(inertial.inertia)
        assert ev.min() > 0.0, name
        assert ev.max() <= ev.sum() - ev.max() + 1e-15, name  # triangle inequality


def test_pinocchio_tree_order_and_dofs():
    """Pinocchio sees a 23-DoF tree whose joints follow TREE_JOINTS."""
    m = pin.buildModelFromUrdf(str(repo_urdf_dir() / URDF_NAME))
    assert m.nq == m.nv == 23
    assert tuple(m.names[1:]) == TREE_JOINTS


def _point_state(model, data, joint, offset):
    M = data.oMi[joint]
    v, a = data.v[joint], data.a[joint]
    vl = v.linear + np.cross(v.angular, offset)
    al = a.linear + np.cross(a.angular, offset) + np.cross(v.angular, vl)
    return M.act(offset), M.rotation @ vl, M.rotation @ al


def test_tree_state_closes_every_loop(robot):
    """robot.tree_state gives q, v, a for which all six spherical joints close to 1e-12."""
    m = pin.buildModelFromUrdf(str(repo_urdf_dir() / URDF_NAME))
    d = m.createData()
    closures = json.loads((repo_urdf_dir() / CLOSURES_NAME).read_text())["closures"]
    pose, vel, acc = random_states(robot, 20, seed=11)
    q, v, a = robot.tree_state(pose, vel, acc)
    worst = 0.0
    for k in range(pose.shape[0]):
        pin.forwardKinematics(m, d, q[k], v[k], a[k])
        for c in closures:
            p1 = _point_state(m, d, m.getJointId(c["joint1"]), np.array(c["placement1"]))
            p2 = _point_state(m, d, m.getJointId(c["joint2"]), np.array(c["placement2"]))
            worst = max(worst, max(np.max(np.abs(x - y)) for x, y in zip(p1, p2, strict=True)))
        oM = d.oMi[m.getJointId("m_u5")]
        assert np.allclose(oM.translation, pose[k, :3], atol=CLOSURE_TOL)
    assert worst < CLOSURE_TOL
