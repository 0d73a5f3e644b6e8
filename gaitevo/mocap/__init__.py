"""Stage 1: motion capture files -> segment kinematics.

Readers for Acclaim ASF/AMC (CMU) and Biovision BVH, forward kinematics into
one :class:`Kinematics` form, gait-event detection, the built-in normative
gait and a downloader for the CMU database layout.
"""

from gaitevo.mocap.asf import AmcMotion, Bone, Skeleton, read_amc, read_asf
from gaitevo.mocap.bvh import BvhMotion, read_bvh
from gaitevo.mocap.kinematics import Kinematics, amc_kinematics, bvh_kinematics

__all__ = ["AmcMotion", "Bone", "Skeleton", "read_amc", "read_asf", "BvhMotion", "read_bvh",
           "Kinematics", "amc_kinematics", "bvh_kinematics", "load_kinematics"]


def load_kinematics(*paths, bvh_unit="auto") -> Kinematics:
    """Kinematics from ``(asf, amc)`` or ``(bvh,)`` paths, chosen by suffix."""
    from pathlib import Path

    from gaitevo.errors import InputFormatError
    if len(paths) == 1 and str(paths[0]).lower().endswith(".bvh"):
        return bvh_kinematics(read_bvh(paths[0]), bvh_unit)
    if len(paths) == 2:
        asf, amc = paths
        if Path(asf).suffix.lower() == ".amc" and Path(amc).suffix.lower() == ".asf":
            asf, amc = amc, asf
        return amc_kinematics(read_amc(amc, read_asf(asf)))
    raise InputFormatError("expected ASF AMC or one BVH file", " ".join(map(str, paths)))
