"""Stage 1: motion capture files -> segment kinematics.

Readers for Acclaim ASF/AMC (CMU) and Biovision BVH, keyed by suffix
(:mod:`gaitevo.mocap.formats`), forward kinematics into one
:class:`Kinematics` form, skeletons mapped by meaning
(:mod:`gaitevo.mocap.skeleton`), captures by name (:mod:`gaitevo.mocap.data`)
and a downloader for the CMU database layout.
"""

from gaitevo.mocap.asf import AmcMotion, Bone, Skeleton, read_amc, read_asf
from gaitevo.mocap.bvh import BvhMotion, read_bvh
from gaitevo.mocap.formats import READERS, load_kinematics, register_reader
from gaitevo.mocap.kinematics import Kinematics, amc_kinematics, bvh_kinematics, with_segments

__all__ = ["AmcMotion", "Bone", "Skeleton", "read_amc", "read_asf", "BvhMotion", "read_bvh",
           "READERS", "load_kinematics", "register_reader", "Kinematics", "amc_kinematics",
           "bvh_kinematics", "with_segments"]
