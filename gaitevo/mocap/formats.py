"""Capture readers keyed by file suffix, each giving the same :class:`Kinematics`.

A reader takes the files of one capture (sorted by suffix, as its key lists
them) and returns raw kinematics (the source's names, no segment map);
:func:`load_kinematics` then maps the skeleton onto semantic segments
(:mod:`gaitevo.mocap.skeleton`) and fixes the length unit. Adding a format is
one function and one :func:`register_reader` line::

    register_reader((".c3d",), lambda paths, opts: c3d_kinematics(read_c3d(paths[0])))
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from gaitevo.errors import InputFormatError, warn
from gaitevo.mocap.kinematics import Kinematics, with_segments

#: suffixes (lowercase, sorted) -> reader(paths, unit) -> raw Kinematics.
READERS: dict[tuple[str, ...], Callable] = {}


def register_reader(suffixes: tuple[str, ...], reader: Callable) -> None:
    READERS[tuple(sorted(s.lower() for s in suffixes))] = reader


def _asf_amc(paths, unit):
    from gaitevo.mocap.asf import check_amc_fits_asf, read_amc, read_asf
    amc, asf = sorted(paths, key=lambda p: p.suffix.lower())  # .amc sorts first
    sk = read_asf(asf)
    motion = read_amc(amc, sk)
    from gaitevo.mocap.kinematics import amc_kinematics
    kin = amc_kinematics(motion)
    for note in check_amc_fits_asf(motion):
        warn(note)
    return kin


def _bvh(paths, unit):
    from gaitevo.mocap.bvh import read_bvh
    from gaitevo.mocap.kinematics import bvh_kinematics
    return bvh_kinematics(read_bvh(paths[0]), 1.0)


register_reader((".asf", ".amc"), _asf_amc)
register_reader((".bvh",), _bvh)


def supported() -> str:
    """The capture formats a reader is registered for, in words."""
    return " or ".join(" + ".join(k) for k in READERS)


def unsupported(path) -> str:
    """The one line for a capture of a format no reader takes."""
    suffix = Path(path).suffix.lower() or "(no suffix)"
    return (f"{suffix} captures are not supported; gaitevo reads {supported()} "
            "(convert to BVH, e.g. in Blender)")


def load_kinematics(*paths, bvh_unit="auto", skeleton_map: str | None = None) -> Kinematics:
    """Kinematics of a capture's files, chosen by their suffixes (any order),
    mapped onto semantic segments, in metres."""
    paths = sorted((Path(p) for p in paths), key=lambda p: p.suffix.lower())
    key = tuple(p.suffix.lower() for p in paths)
    if key not in READERS:
        if len(paths) == 1 or any(p.suffix.lower() not in {s for k in READERS for s in k}
                                  for p in paths):
            bad = next((p for p in paths if p.suffix.lower() not in
                        {s for k in READERS for s in k}), paths[0])
            raise InputFormatError(unsupported(bad), " ".join(map(str, paths)))
        raise InputFormatError(f"expected {supported()} files", " ".join(map(str, paths)))
    kin = with_segments(READERS[key](paths, bvh_unit), skeleton_map)
    if key == (".bvh",):
        from gaitevo.mocap.kinematics import guess_unit
        unit = guess_unit(kin) if bvh_unit == "auto" else float(bvh_unit)
        kin = kin.scaled(unit)
    return check_lengths(kin)


def check_lengths(kin: Kinematics) -> Kinematics:
    """Refuse a skeleton whose legs have no length or whose links are not a human's."""
    import numpy as np
    leg = kin.leg_length_m()
    seg = np.linalg.norm(kin.rest_end - kin.rest_start, axis=1) if kin.rest_start is not None \
        else np.linalg.norm(kin.end[0] - kin.start[0], axis=1)
    if not (np.isfinite(leg) and 0.1 <= leg <= 3.0):
        raise InputFormatError(f"the legs are {leg:.3g} m long (hip to ankle); a person's are "
                               "0.3 to 1.2 m (wrong units, or bone lengths of 0?)", kin.source)
    if not np.all(np.isfinite(seg)) or seg.max() > 5 * leg:
        i = int(np.nanargmax(np.where(np.isfinite(seg), seg, np.inf)))
        raise InputFormatError(f"segment {kin.names[i]!r} is {seg[i]:.3g} m long, over five "
                               f"legs ({leg:.2f} m each): a damaged skeleton", kin.source)
    if not (np.all(np.isfinite(kin.start)) and np.all(np.isfinite(kin.rot))):
        raise InputFormatError("the motion has non-finite positions", kin.source)
    return kin
