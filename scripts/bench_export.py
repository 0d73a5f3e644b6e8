"""What ``gaitevo export`` spends its time on: one video frame with gaitevo's renderer
settings against the earlier shadowed one and MuJoCo's defaults, the BVH rotations of a recorded walk, and the whole
export of a run folder. Prints a table, writes JSON.

    python scripts/bench_export.py runs/default --json bench_export.json

The run folder must be finished (``gaitevo run`` done); its ``export/`` is rewritten.
Like ``gaitevo export`` it uses the compilation cache (:mod:`gaitevo.runner.xla_cache`):
run it twice to see a cold and a warm export (the JSON names the cache's folder).
"""

import argparse
import json
import platform
import time
import warnings

import gaitevo  # noqa: F401 - picks the headless OpenGL backend before MuJoCo loads
import mujoco

from gaitevo.runner.build import open_run, resimulate
from gaitevo.analysis.export import export
from gaitevo.analysis.motion_export import bvh_rotations
from gaitevo.runner import xla_cache
from gaitevo.viz.video import renderer


def frame_ms(model, data, n: int, settings: str) -> float:
    if settings == "gaitevo":
        r = renderer(model)
    elif settings == "shadows":  # gaitevo's before: shadows from a 1024 px map, no samples
        model.vis.quality.shadowsize, model.vis.quality.offsamples = 1024, 0
        r = mujoco.Renderer(model, 360, 480)
    else:  # MuJoCo's own: 4096 px shadow map, 4 samples
        model.vis.quality.shadowsize, model.vis.quality.offsamples = 4096, 4
        r = mujoco.Renderer(model, 360, 480)
    r.update_scene(data, camera="track")
    r.render()  # warm-up
    t = time.perf_counter()
    for _ in range(n):
        r.update_scene(data, camera="track")
        r.render()
    r.close()
    return (time.perf_counter() - t) / n * 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="a finished run folder")
    ap.add_argument("--frames", type=int, default=40, help="frames timed per setting")
    ap.add_argument("--json", default="bench_export.json")
    a = ap.parse_args()
    cache = xla_cache.enable()  # as the command line does, before anything compiles
    warnings.filterwarnings("ignore", message=".*os.fork.*", category=RuntimeWarning)
    files = open_run(a.run)
    res = resimulate(files.cfg, files.ref, files.X[:1], "native", record=True)
    pb, (traj, _) = res.problem, res.recorder.motion(0)
    data = mujoco.MjData(pb.model)
    data.qpos[:] = traj[len(traj) // 2]
    mujoco.mj_forward(pb.model, data)
    rows = {"frame_ms_mujoco_defaults": frame_ms(pb.model, data, a.frames, "mujoco"),
            "frame_ms_shadows_1024": frame_ms(pb.model, data, a.frames, "shadows"),
            "frame_ms_gaitevo": frame_ms(pb.model, data, a.frames, "gaitevo")}
    t = time.perf_counter()
    bvh_rotations(pb.model, traj)
    rows["bvh_rotations_s"] = time.perf_counter() - t
    rows["bvh_frames"] = len(traj)
    t = time.perf_counter()
    export(a.run, log=lambda *_: None)
    rows["export_s"] = time.perf_counter() - t
    print(f"{'what':34s} {'value':>10s}")
    print(f"{'frame 480x360, MuJoCo defaults':34s} {rows['frame_ms_mujoco_defaults']:8.1f} ms")
    print(f"{'frame 480x360, shadows, 1024 px map':34s} {rows['frame_ms_shadows_1024']:8.1f} ms")
    print(f"{'frame 480x360, gaitevo renderer':34s} {rows['frame_ms_gaitevo']:8.1f} ms")
    print(f"{'BVH rotations, ' + str(len(traj)) + ' frames':34s} {rows['bvh_rotations_s']:8.2f} s")
    print(f"{'whole export':34s} {rows['export_s']:8.1f} s")
    rows.update({"machine": platform.node(), "run": str(a.run), "xla_cache": cache})
    with open(a.json, "w") as f:
        json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
