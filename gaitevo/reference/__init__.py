"""Stage 2: kinematics -> fixed-length robot reference arrays (a JAX pytree)."""

from gaitevo.reference.arrays import (Reference, ReferenceArrays, load_reference, save_reference,
                                      sha256_file)
from gaitevo.reference.build import build_reference, reference_from_cycle
from gaitevo.reference.options import ReferenceOptions

__all__ = ["Reference", "ReferenceArrays", "load_reference", "save_reference", "sha256_file",
           "ReferenceOptions", "build_reference", "reference_from_cycle"]
