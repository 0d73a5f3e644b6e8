"""The human's walk of a run: its capture's walk stretch, or the built-in gait's strides.

:func:`human_walk` is what the similarity report and the human-likeness score
compare a robot with (:mod:`gaitevo.reference.human`); it reads the capture as
the reference builder does (:func:`gaitevo.reference.build.walk_stretch`).
"""

from __future__ import annotations

from gaitevo.reference.human import HumanWalk, walk_of
from gaitevo.reference.options import ReferenceOptions
from gaitevo.robot import RobotSpec


def human_walk(files, robot: RobotSpec, opts: ReferenceOptions = ReferenceOptions()) -> HumanWalk:
    """The capture ``files`` (``[asf, amc]`` or ``[bvh]``; empty: the built-in
    normative gait, six strides) as a :class:`~gaitevo.reference.human.HumanWalk`."""
    if not files:
        from gaitevo.reference.normative import normative_walk
        return normative_walk(robot, opts)
    from gaitevo.reference.build import walk_stretch
    kin, _, _ = walk_stretch(files, opts)
    return walk_of(kin, robot, opts)
