"""Helpers shared by the robot-model tests: load a project URDF with plain pydrake, and
the homogeneous transforms of the independent closed-form kinematics."""

from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex

import diagrams.urdf
from diagrams.scenario import scenarios_dir

URDF_DIR = Path(diagrams.urdf.__file__).resolve().parent

#: A two-link joint-PD scenario that runs in a fraction of a second (the CLI, bad-input
#: and sweep tests edit it).
TINY_PD_YAML = """
name: tiny_pd
description: two-link PD, short
robot: {name: planar_2link}
controller: !JointPd {K_P: [50], K_D: [10], period: 0.0}
initial: {q: [10, 20]}
command: {q: [30, -20]}
duration: 1.5
"""


def load(*, filename=None, text=None):
    """Parse one model strictly (from ``urdf/`` or from URDF text), weld ``base`` to the
    world, finalise; return ``(plant, context)``."""
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.SetStrictParsing()
    parser.package_map().PopulateFromFolder(str(URDF_DIR))
    if filename is not None:
        parser.AddModels(str(URDF_DIR / filename))
    else:
        parser.AddModelsFromString(text, "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base"))
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


def random_q(seed: int, n: int, count: int = 25, span: float = np.pi):
    return np.random.default_rng(seed).uniform(-span, span, size=(count, n))


def frame_pose(plant, context, frame_name: str):
    X = plant.GetFrameByName(frame_name).CalcPoseInWorld(context)
    return X.translation(), X.rotation().matrix()


def all_bodies(plant):
    return [plant.get_body(BodyIndex(i)) for i in range(plant.num_bodies())]


# --------------------------------------------------------------------------
# homogeneous transforms (4x4 numpy arrays)
# --------------------------------------------------------------------------
def rot_x(a):
    """Rotation by ``a`` about x."""
    c, s = np.cos(a), np.sin(a)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def rot_z(a):
    """Rotation by ``a`` about z."""
    c, s = np.cos(a), np.sin(a)
    T = np.eye(4)
    T[0:2, 0:2] = [[c, -s], [s, c]]
    return T


def trans(x=0.0, y=0.0, z=0.0):
    """Translation by ``(x, y, z)``."""
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def modified_dh(alpha, a, theta, d):
    """One modified-DH (Craig) link transform ``Rx(alpha) Tx(a) Rz(theta) Tz(d)``; also
    Duffy's ``^(j-1)T_j`` with ``alpha = alpha_(j-1)j``, ``a = a_(j-1)j``, ``d = S_j``."""
    return rot_x(alpha) @ trans(x=a) @ rot_z(theta) @ trans(z=d)


def shipped(name, *edits):
    """The text of shipped scenario ``name`` with each ``(old, new)`` of ``edits`` made
    (each ``old`` must be there)."""
    text = (scenarios_dir() / f"{name}.yaml").read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    return text


#: The PUMA 560 joint PD of the analysis tests: an equilibrium and per-joint gains.
PD_Q_EQ = np.deg2rad([15, -75, 80, 10, 25, 30])
PD_K_P = np.diag([300.0, 300.0, 150.0, 15.0, 15.0, 8.0])
PD_K_D = np.diag([60.0, 60.0, 30.0, 1.5, 1.5, 0.8])


def pd_poles(plant, K_P=PD_K_P, K_D=PD_K_D, q=PD_Q_EQ):
    """Roots of det(M s² + K_D s + K_P) = 0 at ``q``, from the plant's own mass matrix
    (scipy: the quadratic eigenvalue problem in companion form, solved as a generalized
    one), sorted by real then imaginary part: the reference a linearisation is checked
    against."""
    import scipy.linalg

    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    M = plant.CalcMassMatrix(ctx)
    n = len(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K_P, -K_D]])
    B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    ev = scipy.linalg.eigvals(A, B)
    return ev[np.lexsort((ev.imag, ev.real))]
