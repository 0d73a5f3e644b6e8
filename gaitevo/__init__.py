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

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("gaitevo")
except _metadata.PackageNotFoundError:  # pragma: no cover - a source tree not installed
    __version__ = "0.4.0"


def run(config, out=None, overrides=(), progress: bool = True):
    """Run an experiment; returns a :class:`~gaitevo.analysis.result.RunResult`.

    Args:
      config: a config file, a shipped config's name (``"default"``), a dict or a
        :class:`~gaitevo.runner.config.Config`.
      out: the run folder (default ``output_dir/name``).
      overrides: ``"key=value"`` strings, as ``--set`` takes them.
      progress: show a progress bar.
    """
    from gaitevo.analysis.result import finish
    from gaitevo.runner.run import run as _run
    return finish(_run(config, out=out, overrides=overrides, progress=progress))


def resume(run_dir, generations=None, overrides=(), progress: bool = True):
    """Continue a run from its newest checkpoint (``overrides``: the loop's settings,
    :data:`gaitevo.runner.RESUME_KEYS`); returns a :class:`~gaitevo.analysis.result.RunResult`."""
    from gaitevo.analysis.result import finish
    from gaitevo.runner.run import resume as _resume
    return finish(_resume(run_dir, generations=generations, progress=progress,
                          overrides=overrides))


def load_run(path):
    """A run folder read back: the front in natural units, ``simulate(k)``,
    ``video(k, path)``, ``export()``; see :mod:`gaitevo.analysis.result`."""
    from gaitevo.analysis.result import load_run as _load
    return _load(path)
