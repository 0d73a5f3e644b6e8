"""gaitevo: human walking capture -> a balanced humanoid walk, by Pareto evolution.

Data flows through one package folder per stage:
``mocap`` (ASF/AMC, BVH, kinematics) -> ``reference`` (retargeting, looped
fixed-length arrays) -> ``rollout`` (ANN-corrected episodes on MJX or native
MuJoCo) -> ``objectives`` -> ``evo`` (NSGA-II, hypervolume, evosax baselines)
-> ``runner`` (configs, checkpoints, export). ``robot`` holds the MJCF models
and joint maps, ``policy`` the controller, ``viz`` plots and video.
"""

from gaitevo.viz.video import ensure_gl as _ensure_gl

_ensure_gl()  # before anything imports MuJoCo, which reads MUJOCO_GL once

__version__ = "0.1.0"


def run(config, **kwargs):
    """Run an experiment from a config (path, dict or Config); see :mod:`gaitevo.runner`."""
    from gaitevo.runner.run import run as _run
    return _run(config, **kwargs)
