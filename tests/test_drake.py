"""Drake's URDF parser loads the committed URDF and its multibody plant is Pinocchio's tree.

Drake is optional (the ``drake`` extra, ~220 MB with its MOSEK wheel, kept out of ``test``):
these tests skip when ``pydrake`` is not installed.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_states

pydrake = pytest.importorskip("pydrake")

from pydrake.math import RigidTransform  # noqa: E402
from pydrake.multibody.parsing import Parser  # noqa: E402
from pydrake.multibody.plant import MultibodyPlant  # noqa: E402

from pusupu.description.robot import TREE_JOINTS  # noqa: E402
from pusupu.description.urdf import URDF_NAME, repo_urdf_dir  # noqa: E402
from pusupu.dynamics import PinocchioModel  # noqa: E402

#: Mass matrix [kg, kg m, kg m^2] and bias forces [N, N m] against Pinocchio's tree.
TREE_TOL = 1e-8


@pytest.fixture(scope="module")
def drake_plant():
    plant = MultibodyPlant(0.0)
    (model,) = Parser(plant).AddModels(str(repo_urdf_dir() / URDF_NAME))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", model), RigidTransform())
    plant.Finalize()
    return plant


def test_drake_parses_every_body_with_mass(robot, drake_plant):
    """Drake reads all 23 joints and gives every moving link the URDF's positive mass."""
    assert drake_plant.num_positions() == drake_plant.num_velocities() == len(TREE_JOINTS)
    bodies = [drake_plant.get_body(b) for b in drake_plant.GetBodyIndices(
        drake_plant.GetModelInstanceByName("6pus_upu"))]
    masses = {b.name(): b.default_mass() for b in bodies}
    moving = {k: v for k, v in masses.items() if k != "base"}
    assert len(moving) == len(TREE_JOINTS) and min(moving.values()) > 0.0
    assert moving["platform"] == robot.params.inertia.platform_mass
    assert moving["cross_1"] == robot.params.inertia.cross_mass


def test_drake_mass_matrix_and_bias_equal_pinocchio(robot, drake_plant):
    """Drake's mass matrix and C v - tau_g equal Pinocchio's crba and rnea(q, v, 0)."""
    rng = np.random.default_rng(51)
    pose, vel, _ = random_states(robot, 20, seed=51)
    q, v, _ = robot.tree_state(pose, vel)
    q = q + rng.normal(scale=0.05, size=q.shape)
    v = v + rng.normal(scale=0.2, size=v.shape)
    pm = PinocchioModel(robot)
    order = np.array([drake_plant.GetJointByName(n).position_start() for n in TREE_JOINTS])
    vorder = np.array([drake_plant.GetJointByName(n).velocity_start() for n in TREE_JOINTS])
    qp = np.empty_like(q)
    vp = np.empty_like(v)
    qp[:, pm.tree_q_indices] = q
    vp[:, pm.tree_v_indices] = v
    M_p = pm.mass_matrix(qp)[:, pm.tree_v_indices][:, :, pm.tree_v_indices]
    b_p = pm.bias_forces(qp, vp)[:, pm.tree_v_indices]
    ctx = drake_plant.CreateDefaultContext()
    for k in range(q.shape[0]):
        qd = np.empty(len(TREE_JOINTS))
        vd = np.empty(len(TREE_JOINTS))
        qd[order], vd[vorder] = q[k], v[k]
        drake_plant.SetPositions(ctx, qd)
        drake_plant.SetVelocities(ctx, vd)
        M = drake_plant.CalcMassMatrix(ctx)[np.ix_(vorder, vorder)]
        bias = (drake_plant.CalcBiasTerm(ctx) - drake_plant.CalcGravityGeneralizedForces(ctx))
        assert np.max(np.abs(M - M_p[k])) < TREE_TOL
        assert np.max(np.abs(bias[vorder] - b_p[k])) < TREE_TOL
