"""Helpers shared by the robot-model tests: load a project URDF with plain pydrake."""

from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

import diagrams.urdf

URDF_DIR = Path(diagrams.urdf.__file__).resolve().parent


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
