"""How human a walker walks: its gait against the capture's, with one set of definitions.

:func:`similarity` re-simulates one front solution in the robot's own world
(native MuJoCo), takes its feet, root, torso and joint angles after every
control step, and compares them with the human's walk
(:func:`gaitevo.reference.capture.human_walk`: the capture retargeted onto the
robot's joints as the reference is, without the robot's stance, amplitude,
crouch and time scaling) and with the reference the robot was asked to follow:

- the gait figures of :func:`gaitevo.reference.gait_metrics.gait_metrics`
  (Froude-normalised stride length and time, step width, stance and double
  support, step symmetry, foot clearance, torso sway) for human, reference
  and robot, and the robot-to-human ratios;
- per hip, knee and ankle joint over the normalised gait cycle: RMSE and DTW
  (degrees) of the robot's mean stride against the human's mean stride
  (``vs_human``, no robot changes) and against the reference (``vs_reference``,
  with them), and the human's between-stride band (one standard deviation);
- heading and sideways drift: the robot's, and the human path's own;
- where the feet pass through each other (a model without foot-to-foot contacts
  lets them): the share of the steps walked and the deepest overlap, under
  ``limits``.

``gaitevo evaluate RUN --solution K --similarity`` prints it and writes
``similarity_K.json`` and ``similarity_K.png``; every export writes
``similarity.json`` and ``similarity.png`` for its best walker;
``gaitevo.load_run(RUN).similarity(k)`` returns the dict.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np

from gaitevo.objectives import gait as G
from gaitevo.reference import gait_metrics as GM
from gaitevo.reference.gait import debounce
from gaitevo.reference.capture import human_walk
from gaitevo.robot.spec import GAIT_CHANNELS as CURVE_CHANNELS
from gaitevo.robot.model import feet_collide
from gaitevo.rollout.layout import lowest_point
from gaitevo.runner.files import atomic_text
from gaitevo.runner.build import load_robot_of, open_run, resimulate

CONTACT_M = 0.004  # a robot foot is on the floor when its lowest point is this low
FEET_GAP_M = 0.05  # the feet's distance is measured up to this (m); further reads as this

#: The walker's targets: (feature, what is compared, the bound, how it reads).
#: ``ratio``: robot / human within [lo, hi]; ``diff``: |robot - human| <= bound;
#: ``abs``: |robot| <= bound. ``joints`` is the mean DTW of the joint curves.
TARGETS = (("stride_length", "ratio", (0.85, np.inf), "stride >= 0.85x the human's"),
           ("step_width", "ratio", (0.0, 1.5), "step width <= 1.5x"),
           ("double_support", "ratio", (0.0, 1.5), "double support <= 1.5x"),
           ("pitch_sway", "ratio", (0.0, 2.0), "torso pitch sway <= 2x"),
           ("asymmetry", "diff", 10.0, "stance asymmetry within 10 points"),
           ("heading", "abs", 5.0, "heading within 5 deg"),
           ("lateral", "abs", 0.3, "sideways drift within 0.3 m"),
           ("joint_dtw_deg", "abs", 3.0, "joint curves within 3 deg (DTW)"))


def narrowest_step(pb) -> float:
    """The narrowest step width the robot's feet allow (m): the sideways
    distance of the feet's origins at which their geoms' inner edges meet
    (the feet level, side by side, as at the start)."""
    m = pb.model
    inner = []
    for side, b in zip((1, -1), pb.layout.feet_body):
        edges = []
        for g in range(m.ngeom):
            if m.geom_bodyid[g] != b:
                continue
            y, t, size = m.geom_pos[g, 1], m.geom_type[g], m.geom_size[g]
            half = size[1] if t == mujoco.mjtGeom.mjGEOM_BOX else size[0]
            edges.append(-(y - half) if side > 0 else (y + half))
        inner.append(max(edges) if edges else 0.0)
    return float(sum(inner))


def targets(gait: dict, human: dict, dtw: float | None, reach: dict | None = None) -> list[dict]:
    """Each of :data:`TARGETS`: the robot's and the human's values, the bound and
    whether it is met (None where a value is missing). ``reach``: a feature's
    measured limit (:func:`limits`, robot units) where it is past the human's: the
    ratio is then taken to the limit, and the target says so."""
    out = []
    reach = reach or {}
    for name, kind, bound, text in TARGETS:
        r = dtw if name == "joint_dtw_deg" else gait.get(name)
        h = 0.0 if kind == "abs" else human.get(name)
        if name in reach and h is not None and reach[name] > h:
            h, text = reach[name], text.replace("x", "x the robot's limit", 1)
        ok = None
        if r is not None and h is not None and np.isfinite(r) and np.isfinite(h):
            if kind == "ratio":
                ok = h > 0 and bound[0] <= r / h <= bound[1]
            elif kind == "diff":
                ok = abs(r - h) <= bound
            else:
                ok = abs(r) <= bound
        out.append({"feature": name, "target": text, "robot": r, "human": h,
                    "ratio": r / h if kind == "ratio" and r is not None and h else None,
                    "met": ok})
    return out


def limits(pb, spec, meta: dict, human: dict, robot: dict | None = None) -> list[dict]:
    """Where the robot or its reference cannot reach the human's gait, measured:
    the narrowest step its feet allow against the human's step width (and how
    often and how deep the walker's feet pass through each other, which a model
    without foot-to-foot contacts lets them: ``robot``'s ``feet_overlap_share``
    and ``feet_overlap_m``), the stride the reference asks for (its amplitude)
    and the joints its range clips for more than 5 % of the gait."""
    out = []
    w = narrowest_step(pb) / spec.leg_length_m
    hw = human.get("step_width")
    if hw is not None and np.isfinite(hw) and w > hw:
        out.append({"feature": "step_width", "limit": "foot width",
                    "value": w, "human": hw, "reachable_ratio": w / hw,
                    "note": f"the feet's own width: their edges meet at a step of {w:.3f} leg "
                            f"lengths ({w / hw:.2f}x the human's {hw:.3f})"})
    share, depth = (robot or {}).get("feet_overlap_share"), (robot or {}).get("feet_overlap_m")
    if share:  # measured: the feet's geoms pass through each other
        out.append({"feature": "step_width", "limit": "feet overlap", "value": share,
                    "depth_m": depth,
                    "note": f"the feet pass through each other in {100 * share:.0f} % of the "
                            f"steps walked, by up to {100 * depth:.1f} cm: the model has no "
                            "foot-to-foot contact, so this step width is narrower than the "
                            "robot could walk"})
    amp = meta.get("amplitude")
    if amp is not None and amp < 0.999:
        out.append({"feature": "stride_length", "limit": "reference amplitude", "value": amp,
                    "note": f"the reference moves the joints {amp:.2f} of the human's "
                            f"excursion (reference.stride_legs {meta.get('stride_legs', '-')})"})
    for name, share in (meta.get("clipped_fraction") or {}).items():
        if share > 0.05:
            j = spec.joint_names.index(name) if name in spec.joint_names else None
            rng = "" if j is None else (f" to [{spec.joint_lower[j]:.2f}, "
                                        f"{spec.joint_upper[j]:.2f}] rad")
            out.append({"feature": "joints", "limit": f"{name} range", "value": share,
                        "note": f"{name}'s range{rng} clips the human's angle "
                                f"{100 * share:.0f} % of the time"})
    return out


def robot_walk(pb, spec, qpos: np.ndarray) -> dict:
    """Per control step of ``qpos[T, nq]``: joints, contact, feet, root, torso roll/pitch."""
    m, L = pb.model, pb.layout
    d = mujoco.MjData(m)
    feet_b = [m.body(n).id for n in spec.feet]
    geoms = [[g for g in L.foot_geoms if m.geom_bodyid[g] == b] for b in feet_b]
    # where the feet collide in the model, what they sink into each other is the
    # contact's softness, not a step no robot could take: no gap is measured
    apart = not feet_collide(m, spec)
    solid = [[g for g in range(m.ngeom) if m.geom_bodyid[g] == b] for b in feet_b]
    T = len(qpos)
    feet, low, rp = np.zeros((T, 2, 3)), np.zeros((T, 2)), np.zeros((T, 2))
    gap, fromto = (np.zeros(T) if apart else None), np.zeros(6)
    for t in range(T):
        d.qpos[:] = qpos[t]
        mujoco.mj_kinematics(m, d)
        for f in range(2):
            feet[t, f] = d.xpos[feet_b[f]]
            low[t, f] = min(lowest_point(m, d, g) for g in geoms[f])
        if apart:
            gap[t] = min(mujoco.mj_geomDistance(m, d, a, b, FEET_GAP_M, fromto)
                         for a in solid[0] for b in solid[1])
        R = d.xmat[L.torso_body].reshape(3, 3)
        rp[t] = [np.arcsin(np.clip(R[2, 1], -1, 1)), -np.arcsin(np.clip(R[2, 0], -1, 1))]
    contact = np.stack([debounce(low[:, f] < CONTACT_M, 3) for f in range(2)], axis=1)
    return {"q": qpos[:, L.qpos_joint], "contact": contact, "feet": feet,
            "root": qpos[:, L.root_qpos:L.root_qpos + 3], "torso_rp": rp, "fs": 1.0 / pb.dt,
            "feet_gap_m": gap}


def _curve_joints(spec) -> list[tuple[int, str]]:
    out = []
    for j, name in enumerate(spec.joint_names):
        e = spec.joint_map.get(name)
        if e is not None and e.channel and e.channel[2:] in CURVE_CHANNELS:
            out.append((j, name))
    return out


def _deg(curve) -> list:
    """A curve in degrees for the report, to a thousandth of a degree."""
    return np.round(np.asarray(curve, float), 3).tolist()


def _curves(q, spans, joints):
    c = GM.cycle_curves(np.asarray(q)[:, [j for j, _ in joints]], spans)
    return np.degrees(c)


def similarity(run_dir, solution: int, files=None) -> dict:
    """Solution ``solution``'s gait against the human's (module docstring), JSON-ready."""
    files = files or open_run(run_dir)
    from gaitevo.analysis.standalone import own_world
    cfg = own_world(files.cfg)
    spec = load_robot_of(cfg)
    res = resimulate(cfg, files.ref, files.X[solution:solution + 1], "native", record=True)
    pb, row = res.problem, res.row(0)
    standing, _ = res.recorder.motion(0)
    rob = robot_walk(pb, spec, standing)
    from gaitevo.mocap.data import resolve_files
    human = human_walk([str(p) for p in resolve_files(cfg.reference.files)]
                       if cfg.reference.files else [], spec, cfg.reference)
    ref_q = np.asarray(files.ref.arrays.q[:len(standing)], float)
    ph = np.asarray(files.ref.arrays.phase[:len(standing)])
    pos = res.recorder.ref_positions(0)
    if pos is not None:  # a phase-rate output: the reference where the controller read it
        from gaitevo.rollout.step import reference_at, tables
        ref_q, ph = reference_at(np, tables(np, pb, np.float64), pos)
        ph = ph % 1.0
    joints = _curve_joints(spec)
    fig = {}
    # strides: the human's from its left heel strikes; the robot's and the
    # reference's by the reference's gait phase (0 at the left heel strike: the
    # clock the controller walks to; a shuffling robot foot that never leaves
    # the floor has no heel strike to count)
    wraps = np.flatnonzero(np.diff(ph) < -0.5) + 1  # the phase returns to 0
    p_spans = [(int(a), int(b)) for a, b in zip(wraps[:-1], wraps[1:])]
    h_spans = GM.strides(human.contact[:, 0])
    m_h = GM.gait_metrics(human.fs, human.contact, human.feet if human.feet is not None
                          else np.zeros(human.contact.shape + (3,)), human.root, human.leg_m,
                          human.torso_rp)
    if human.feet is None:
        for k in ("step_width", "foot_clearance"):
            m_h[k] = float("nan")
    m_r = GM.gait_metrics(rob["fs"], rob["contact"], rob["feet"], rob["root"],
                          spec.leg_length_m, rob["torso_rp"], spans=p_spans)
    ratios = {k: (m_r[k] / m_h[k] if np.isfinite(m_h[k]) and m_h[k] != 0 and
                  np.isfinite(m_r[k]) else None)
              for k in ("stride_length", "stride_time", "step_width", "double_support",
                        "foot_clearance")}
    out_joints = {}
    robot_spans = p_spans
    if robot_spans and h_spans:
        cr = _curves(rob["q"], robot_spans, joints)
        ch = _curves(human.q, h_spans, joints)
        cf = _curves(ref_q, p_spans, joints) if p_spans else None
        for i, (_, name) in enumerate(joints):
            r_mean, h_mean = cr[:, :, i].mean(0), ch[:, :, i].mean(0)
            j = {"vs_human_rmse_deg": float(np.sqrt(np.mean((r_mean - h_mean) ** 2))),
                 "vs_human_dtw_deg": GM.dtw(r_mean, h_mean),
                 "human_band_deg": float(ch[:, :, i].std(0).mean())}
            if cf is not None:
                f_mean = cf[:, :, i].mean(0)
                j["vs_reference_rmse_deg"] = float(np.sqrt(np.mean((r_mean - f_mean) ** 2)))
                j["vs_reference_dtw_deg"] = GM.dtw(r_mean, f_mean)
            out_joints[name] = j
            fig[name] = {"robot": _deg(r_mean), "human_mean": _deg(h_mean),
                         "human_std": _deg(ch[:, :, i].std(0)),
                         "reference": None if cf is None else _deg(cf[:, :, i].mean(0))}
    turn_h, drift_h = GM.heading_and_drift(human.root)
    meta = files.ref.meta
    ref_stride = meta.get("stride_length_m")
    ref_ratio = (ref_stride / spec.leg_length_m) / m_h["stride_length"] \
        if ref_stride and np.isfinite(m_h["stride_length"]) and m_h["stride_length"] else None
    summary = {"stride_length_ratio": ratios["stride_length"],
               "reference_stride_length_ratio": ref_ratio,
               "stride_time_ratio": ratios["stride_time"],
               "joint_dtw_deg": float(np.mean([j["vs_human_dtw_deg"]
                                               for j in out_joints.values()]))
               if out_joints else None,
               "heading_deg": row["heading_deg"], "lateral_m": row["lateral_m"]}
    hg = files.ref.meta.get("human_gait_features") or {}
    h_feats = {k: v["value"] for k, v in hg.items()}
    gait = {k[5:]: v for k, v in row.items() if k.startswith("gait_")}
    target = {n: {"value": h, "tolerance": t} for n, h, t in pb.context.gait_target or ()}
    z = G.deviations(np, {k: np.float64(np.nan if v is None else v) for k, v in gait.items()},
                     pb.context.gait_target or ())
    summary["human_likeness"] = row.get("human_likeness")
    overlap = {}
    if rob["feet_gap_m"] is not None:  # the feet do not collide in the model
        walked = rob["feet_gap_m"][pb.ramp_steps:]  # the steps the gait features count
        overlap = {"feet_overlap_share": float(np.mean(walked < 0)) if len(walked) else 0.0,
                   "feet_overlap_m": float(max(0.0, -walked.min())) if len(walked) else 0.0}
    lims = limits(pb, spec, {**files.ref.meta, "stride_legs": cfg.reference.stride_legs},
                  h_feats, {**gait, **overlap})
    # the capture as the run's config names it (portable: cmu:35_01, data:...), not
    # where it was found on this machine
    source = " + ".join(cfg.reference.files) or human.source
    return {"solution": int(solution), "human_source": source,
            "walked_s": row["duration_s"], "distance_m": row["distance_m"],
            "human_likeness": row.get("human_likeness"),
            "gait": {k: {"robot": v, "human": h_feats.get(k, target.get(k, {}).get("value")),
                         "tolerance": target.get(k, {}).get("tolerance"),
                         "z": float(z[k]) if k in z else None} for k, v in gait.items()},
            "targets": targets(gait, h_feats, summary["joint_dtw_deg"],
                               {lim["feature"]: lim["value"] for lim in lims
                                if lim["limit"] == "foot width"}),
            "limits": lims,
            "summary": summary,
            "metrics": {k: {"robot": m_r[k], "human": m_h[k], "ratio": ratios.get(k)}
                        for k in m_r},
            "joints": out_joints,
            "path": {"robot_heading_deg": row["heading_deg"], "robot_lateral_m": row["lateral_m"],
                     "human_heading_change_deg": turn_h, "human_lateral_drift_m": drift_h},
            "curves": fig, "strides": {"robot": len(robot_spans), "human": len(h_spans)}}


def table(sim: dict) -> str:
    """The similarity dict as plain text."""
    hl = sim.get("human_likeness")
    lines = [f"solution {sim['solution']}: gait against {sim['human_source']} "
             f"({sim['strides']['robot']} robot strides, {sim['strides']['human']} human)"
             + ("" if hl is None else f"; human-likeness {hl:.0f} of 100")]
    if sim.get("gait"):
        lines.append(f"{'gait feature':22s} {'robot':>8s} {'human':>8s} {'tol':>6s} {'z':>6s}")
        for k, v in sim["gait"].items():
            def f(x, w=8, p=3):
                return f"{'-':>{w}s}" if x is None else f"{x:{w}.{p}f}"
            lines.append(f"{k:22s} {f(v['robot'])} {f(v['human'])} {f(v['tolerance'], 6, 2)} "
                         f"{f(v['z'], 6, 2)}")
    for t in sim.get("targets", ()):
        mark = {True: "met", False: "NOT met", None: "-"}[t["met"]]
        val = "-" if t["robot"] is None else (f"{t['ratio']:.2f}x" if t["ratio"] is not None
                                              else f"{t['robot']:+.2f}")
        lines.append(f"target: {t['target']:36s} {val:>8s}  {mark}")
    for lim in sim.get("limits", ()):
        lines.append(f"limit: {lim['note']}")
    lines.append(f"{'clinical measure':22s} {'robot':>8s} {'human':>8s} {'ratio':>6s}")
    for k, v in sim["metrics"].items():
        if k == "strides":
            continue
        r = "-" if v["ratio"] is None else f"{v['ratio']:.2f}"
        lines.append(f"{k:22s} {v['robot']:8.3f} {v['human']:8.3f} {r:>6s}")
    for name, j in sim["joints"].items():
        lines.append(f"{name:22s} DTW {j['vs_human_dtw_deg']:5.1f} deg to the human, "
                     f"{j.get('vs_reference_dtw_deg', float('nan')):5.1f} to the reference "
                     f"(human band {j['human_band_deg']:.1f})")
    p = sim["path"]
    lines.append(f"heading {p['robot_heading_deg']:+.1f} deg, {p['robot_lateral_m']:+.2f} m "
                 f"sideways (the human's path: {p['human_heading_change_deg']:+.1f} deg, "
                 f"{p['human_lateral_drift_m']:+.2f} m)")
    return "\n".join(lines)


def write(out_dir, sim: dict, suffix: str = "") -> tuple[Path, Path]:
    """``similarity{suffix}.json`` and ``similarity{suffix}.png`` in ``out_dir``."""
    from gaitevo.viz.plots import plot_gait_cycle
    out_dir = Path(out_dir)
    j = out_dir / f"similarity{suffix}.json"
    atomic_text(j, json.dumps(sim, indent=1))
    png = plot_gait_cycle(out_dir / f"similarity{suffix}.png", sim["curves"],
                          title=f"solution {sim['solution']} against {Path(sim['human_source']).name}")
    return j, png
