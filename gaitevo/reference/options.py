"""How a capture becomes reference arrays (config section ``reference``)."""

from __future__ import annotations

import dataclasses

from gaitevo.schema import finite, param, require


@dataclasses.dataclass(frozen=True)
class ReferenceOptions:
    """Attributes are the YAML keys; see each field's description.

    ``files``: empty for the built-in normative gait; one ``.npz`` reference;
    one ``.bvh``; ``[ASF, AMC]``; or a capture by name (``cmu:35_01``, found on
    the data search path, :mod:`gaitevo.mocap.data`). ``sole_tilt``: a robot's
    foot is long for its ankle height, so the human's toe-off pitch pushes its
    toes through the floor; 0 keeps the soles level.
    """

    files: tuple[str, ...] = param((), "", "capture files or name (empty: built-in normative "
                                   "gait)")
    control_hz: float = param(50.0, "Hz", "control rate: one reference row per control step")
    duration_s: float = param(20.0, "s", "time the arrays cover (the gait cycle looped)",
                              max_value=3600.0)
    time_scale: str = param("froude", "", "'froude' (sqrt of the leg-length ratio) or robot "
                            "seconds per human second")
    speed: float = param(1.0, "", "playback speed factor on top of time_scale")
    ramp_in_s: float = param(1.0, "s", "blend from a standing pose into the gait")
    limit_margin_rad: float = param(0.02, "rad", "targets stay this far inside joint limits")
    contact_height_m: float = param(0.025, "m", "foot-contact height threshold in the capture")
    sole_tilt: float = param(0.0, "", "share of the human's heel-strike and toe-off sole tilt")
    symmetric: bool = param(True, "", "mirror-average the stride (left-right symmetric gait: "
                            "a capture's limp, lean or constant turn removed)")
    amplitude: str = param("auto", "", "scale of every joint's excursion from the stance pose, "
                           "or auto: a stride of stride_legs leg lengths")
    stride_legs: float = param(1.2, "", "amplitude auto: the robot's stride length in leg "
                               "lengths")
    trim_s: tuple[float, float] | None = param(None, "s", "use only this span of the capture "
                                               "(null: the longest steady walk, found)")
    skeleton_map: str | None = param(None, "", "YAML mapping segments to the capture's bone "
                                     "names (gaitevo.mocap.skeleton)")
    bvh_unit: str = param("auto", "m", "BVH length unit in metres, or auto")
    frame_time_s: float | None = param(None, "s", "the capture's time per frame, where its "
                                       "file states it wrongly (null: the file's own)")

    def check(self):
        require(finite(self.control_hz) and 1 <= self.control_hz <= 1000, "control_hz",
                "must be in [1, 1000] Hz")
        require(finite(self.duration_s) and 0 < self.duration_s <= 3600, "duration_s",
                "must be in (0, 3600] s")
        require(finite(self.speed) and 0.1 <= self.speed <= 10, "speed", "must be in [0.1, 10]")
        require(finite(self.ramp_in_s) and 0 <= self.ramp_in_s <= 60, "ramp_in_s",
                "must be in [0, 60] s")
        require(finite(self.limit_margin_rad) and 0 <= self.limit_margin_rad <= 0.5,
                "limit_margin_rad", "must be in [0, 0.5] rad")
        require(finite(self.contact_height_m) and 0 < self.contact_height_m <= 0.2,
                "contact_height_m", "must be in (0, 0.2] m")
        require(finite(self.sole_tilt) and 0 <= self.sole_tilt <= 1, "sole_tilt",
                "must be in [0, 1]")
        if self.amplitude != "auto":
            try:
                amp = float(self.amplitude)
            except ValueError:
                amp = None
            require(amp is not None and finite(amp) and 0 < amp <= 1.5, "amplitude",
                    "'auto' or a number in (0, 1.5]")
        require(finite(self.stride_legs) and 0.1 <= self.stride_legs <= 3, "stride_legs",
                "must be in [0.1, 3]")
        require(len(self.files) <= 2, "files", "at most two files (ASF and AMC)")
        if self.time_scale != "froude":
            try:
                ts = float(self.time_scale)
            except ValueError:
                ts = None
            require(ts is not None and finite(ts) and 0.05 <= ts <= 20, "time_scale",
                    "'froude' or a number in [0.05, 20]")
        if self.trim_s is not None:
            a, b = self.trim_s
            require(finite(a, b) and 0 <= a < b, "trim_s", "must be [start, end] s, start < end")
        require(self.frame_time_s is None or (finite(self.frame_time_s)
                                              and 1e-4 <= self.frame_time_s <= 1.0),
                "frame_time_s", "must be in [0.0001, 1] s (or null)")
        if self.bvh_unit != "auto":
            try:
                u = float(self.bvh_unit)
            except ValueError:
                u = None
            require(u is not None and finite(u) and 1e-4 <= u <= 10, "bvh_unit",
                    "'auto' or metres per file unit in [1e-4, 10]")
        require(self.control_hz * self.duration_s <= 200_000, "duration_s",
                f"{self.control_hz * self.duration_s:.0f} control steps; at most 200,000")

    @property
    def time_scale_value(self) -> str | float:
        """``"froude"`` or the factor as a float."""
        return self.time_scale if self.time_scale == "froude" else float(self.time_scale)

    def amplitude_for(self, stride_length_m: float, leg_length_m: float) -> float:
        """The amplitude: as given, or (auto) the one that makes a stride of
        ``stride_length_m`` on legs of ``leg_length_m`` (the human's) into
        ``stride_legs`` leg lengths, within [0.3, 1]. A stride scales with the
        leg under Froude similarity, so this makes the robot's stride the same
        share of its legs whatever the capture's pace."""
        if self.amplitude != "auto":
            return float(self.amplitude)
        ratio = stride_length_m / max(leg_length_m, 1e-6)
        return float(min(1.0, max(0.3, self.stride_legs / max(ratio, 1e-6))))

    @property
    def bvh_unit_value(self) -> str | float:
        return self.bvh_unit if self.bvh_unit == "auto" else float(self.bvh_unit)
