"""CLI commands of a run and a finished run: run, resume, sweep, export, evaluate, view, runs, compare, config."""

from __future__ import annotations

import json
import os
import sys


def _summary(res) -> str:
    last = res.last
    hl = last.get("human_likeness", float("nan"))
    return (f"{res.run_dir}: generation {res.generation}, front of {len(res.F)}, "
            f"HV {last['hypervolume']:.4f}, best {last['best_duration_s']:.2f} s walked, "
            f"{last['best_distance_m']:.2f} m, heading {last['best_heading_deg']:+.1f} deg"
            + (f", human-likeness {hl:.0f}" if hl == hl else ""))


def cmd_run(a) -> int:
    from gaitevo import run
    from gaitevo.runner.run import check, join_processes, writes
    join_processes(a.coordinator, a.num_processes, a.process_id)
    if a.check:
        print(check(a.config, a.set or ()))
        return 0
    sets = list(a.set or ()) + (["export=true"] if a.export else []) \
        + ([f"seed={a.seed}"] if a.seed is not None else [])
    res = run(a.config, out=a.out, overrides=sets, progress=not a.quiet)
    if writes():
        print(_summary(res))
    return 0


def cmd_resume(a) -> int:
    from gaitevo import resume
    from gaitevo.runner.run import join_processes, writes
    join_processes(a.coordinator, a.num_processes, a.process_id)
    res = resume(a.run_dir, generations=a.generations, overrides=a.set or (),
                 progress=not a.quiet)
    if writes():
        print(_summary(res))
    return 0


def cmd_sweep(a) -> int:
    from gaitevo.analysis.sweep import summarise
    from gaitevo.runner.sweep import sweep
    summarise(*sweep(a.sweep, out=a.out))
    return 0


def cmd_export(a) -> int:
    from gaitevo.analysis.export import export
    from gaitevo.errors import GaitevoError
    if not 0 <= a.robustness_trials <= 10_000:
        raise GaitevoError(f"--robustness-trials {a.robustness_trials}: must be in [0, 10000]")
    export(a.run_dir, solutions=a.solution, video=not a.no_video,
           robustness_trials=a.robustness_trials, controller=a.controller,
           embed=not a.linked, compact=a.compact)
    return 0


def cmd_evaluate(a) -> int:
    from gaitevo.errors import GaitevoError
    if (a.similarity or a.robustness) and a.world is not None:
        raise GaitevoError("--world: --similarity is in the robot's own world and "
                           "--robustness in worlds of its own; leave out --world")
    if a.similarity or a.robustness:
        from gaitevo.runner.build import chosen_walker, open_run
        if a.solution is None:
            a.solution = chosen_walker(open_run(a.run_dir))
    if a.similarity:
        from pathlib import Path

        from gaitevo.runner.build import open_run
        from gaitevo.analysis.evaluate import check_request
        from gaitevo.analysis.similarity import similarity, table, write
        files = open_run(a.run_dir)
        check_request(files, a.solution, 1, a.seed)
        sim = similarity(a.run_dir, a.solution, files=files)
        paths = write(Path(a.run_dir), sim, suffix=f"_{a.solution}")
        print(json.dumps(sim) if a.json else table(sim))
        if not a.json:
            print(f"wrote {paths[0]} and {paths[1]}")
        return 0
    if a.robustness:
        from pathlib import Path

        from gaitevo.analysis.robustness import DEFAULT_TRIALS, robustness, table, write
        if a.perturb is not None:
            raise GaitevoError("--robustness draws its own worlds of every kind; "
                               "leave out --perturb")
        rob = robustness(a.run_dir, a.solution, trials=a.trials or DEFAULT_TRIALS, seed=a.seed)
        paths = write(Path(a.run_dir), rob, suffix=f"_{a.solution}")
        print(json.dumps(rob) if a.json else table(rob))
        if not a.json:
            print(f"wrote {paths[0]} and {paths[1]}")
        return 0
    from gaitevo.analysis.evaluate import evaluate, parse_perturb, summary_line
    perturb = parse_perturb(a.perturb) if a.perturb is not None else None
    if perturb is not None and a.world is not None:
        raise GaitevoError("--world and --perturb: give one (--perturb names its worlds)")
    res = evaluate(a.run_dir, a.solution, native=a.native, perturb=perturb,
                   trials=a.trials or 1, seed=a.seed, world=a.world or "own")
    print(json.dumps(res) if a.json else summary_line(res))
    return 0


def cmd_view(a) -> int:
    from gaitevo.errors import GaitevoError
    from gaitevo.analysis.view import view
    if a.seconds is not None and not (0 < a.seconds <= 1e6):
        raise GaitevoError(f"--seconds {a.seconds:g}: must be in (0, 1e6]")
    if not 0 <= a.push <= 1000:
        raise GaitevoError(f"--push {a.push:g}: must be in [0, 1000] N")
    view(a.run_dir, a.solution, a.seconds, a.push, human=a.human)
    # MuJoCo's passive viewer can crash in its GLFW teardown at interpreter exit
    # (seen under Xvfb): the session is over and everything is printed, so leave now
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def cmd_runs(a) -> int:
    from gaitevo.analysis.runs import runs_table
    print(runs_table(a.dir))
    return 0


def cmd_compare(a) -> int:
    from gaitevo.analysis.runs import compare
    text, out = compare(a.run_dirs, a.out)
    print(text)
    print(f"wrote {out}")
    return 0


def cmd_config(a) -> int:
    import yaml

    from gaitevo.errors import GaitevoError
    from gaitevo.runner.shipped import config_path, shipped
    if a.action == "list":
        for sweeps in (False, True):
            if sweeps:
                print("\nsweep files (gaitevo sweep NAME.yaml, from configs/):")
            for name, path in shipped(sweeps=sweeps).items():
                first = next((ln.lstrip("# ").strip() for ln in path.read_text().splitlines()
                              if ln.startswith("#")), "")
                print(f"{name:28s} {first}")
    elif a.action == "show":
        from pathlib import Path
        target = a.name or "default"
        run_cfg = Path(target) / "config.yaml"
        if run_cfg.is_file():  # a run folder: its resolved config, every key
            print(run_cfg.read_text(), end="")
        elif a.resolved:
            from gaitevo.runner.config import load_config, to_dict
            cfg = load_config(config_path(target), a.set or ())
            print(yaml.safe_dump(to_dict(cfg), sort_keys=False), end="")
        else:
            if a.set:
                raise GaitevoError("--set: with --resolved only (the file is shown as written)")
            print(config_path(target).read_text(), end="")
    else:
        from gaitevo.runner.config import Config
        from gaitevo.schema import describe
        word = (a.name or "").lower()
        for key, unit, doc, default in describe(Config):
            if word and word not in key.lower() and word not in doc.lower():
                continue
            print(f"{key:34s} {unit:4s} {json.dumps(default):24s} {doc}")
    return 0


def _process_options(p) -> None:
    g = p.add_argument_group("several processes (jax.distributed; every process runs the same "
                             "command, process 0 writes the run folder)")
    g.add_argument("--coordinator", metavar="HOST:PORT", help="process 0's address")
    g.add_argument("--num-processes", type=int, metavar="N", help="processes in all")
    g.add_argument("--process-id", type=int, metavar="I", help="this process, 0 to N-1")


def add_run_commands(sub) -> None:
    from gaitevo.argparsing import sub_parser
    from gaitevo.runner import RESUME_KEYS
    p = sub_parser(sub, "run", "evolve controllers for a config (a file or a shipped name)",
                   "  gaitevo run default\n"
                   "  gaitevo run configs/qrio_cmu35.yaml --set backend=native --set seed=1\n")
    p.add_argument("config", help="config file, or a shipped config's name (gaitevo config list)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a config key (repeatable; gaitevo config keys lists them)")
    p.add_argument("--out", help="run folder (default: output_dir/name, numbered name-2, "
                   "name-3, ... where that holds a run)")
    p.add_argument("--seed", type=int, help="the run's random seed (--set seed=N)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--export", action="store_true", help="export the front when done")
    p.add_argument("--check", action="store_true", help="only check the config, robot, "
                   "reference and memory, as a run does before it starts; make no folder")
    _process_options(p)
    p.set_defaults(func=cmd_run)
    r = sub_parser(sub, "resume", "continue a run from its newest checkpoint",
                   "  gaitevo resume runs/default --generations 60\n")
    r.add_argument("run_dir", help="a run folder")
    r.add_argument("--generations", type=int, help="run up to this many generations in all "
                   "(default: the config's)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="change a setting that leaves the run's shapes alone (repeatable): "
                   + ", ".join(RESUME_KEYS))
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    _process_options(r)
    r.set_defaults(func=cmd_resume)
    s = sub_parser(sub, "sweep", "run a grid/zip of configs (resumable)",
                   "  gaitevo sweep configs/sweep_example.yaml --out runs/sweep\n")
    s.add_argument("sweep", help="sweep file (configs/sweep_example.yaml)")
    s.add_argument("--out", help="sweep folder (default: output_dir/<sweep name>)")
    s.set_defaults(func=cmd_sweep)
    e = sub_parser(sub, "export", "write a run's front tables, plots, motions and videos",
                   "  gaitevo export runs/default\n  gaitevo export runs/default --solution 0\n")
    e.add_argument("run_dir", help="a finished run folder")
    e.add_argument("--solution", type=int, action="append",
                   help="front index to export (repeatable; default: best and least-modified)")
    e.add_argument("--no-video", action="store_true", help="skip the mp4 videos")
    e.add_argument("--linked", action="store_true", help="report.html links to its video "
                   "and pictures beside it instead of holding them (one copy of each, for a "
                   "folder kept whole)")
    e.add_argument("--compact", action="store_true", help="a folder to commit or share: the "
                   "best walker only, no joint tables or AMC/BVH, the report linked")
    e.add_argument("--robustness-trials", type=int, default=50, metavar="N",
                   help="worlds per kind of the best walker's robustness table (0: none)")
    e.add_argument("--controller", type=int, default=None, metavar="K",
                   help="front index written as the standalone controller (controller.json, "
                   "robot.mjb, play_controller.py; default: the best walker)")
    e.set_defaults(func=cmd_export)
    v = sub_parser(sub, "evaluate", "re-simulate one front solution, optionally perturbed",
                   "  gaitevo evaluate runs/default --solution 0 --native\n"
                   "  gaitevo evaluate runs/default --solution 0 --native --perturb push=10 "
                   "--trials 50\n  gaitevo evaluate runs/default --solution 0 --robustness\n")
    v.add_argument("run_dir", help="a finished run folder")
    v.add_argument("--solution", type=int, help="index into the front (default: the run's "
                   "chosen walker: the one its walker check passed, else its longest walk)")
    v.add_argument("--world", choices=("own", "run"), help="own: the robot's own, "
                   "unperturbed world (the default); run: the run's randomised worlds "
                   "(its episode.perturb)")
    v.add_argument("--native", action="store_true", help="native MuJoCo instead of MJX")
    v.add_argument("--perturb", help="exactly these perturbations: push=N or LO:HI (newtons), "
                   "push_dv=M/S or LO:HI (the velocity change of the robot's mass), push_s, "
                   "push_every, noise, init (rad), friction, mass, motor (scales or LO:HI), "
                   "com (m), delay (p); instead of --world")
    v.add_argument("--trials", type=int, help="independent worlds (default: 1; 50 a kind "
                   "with --robustness)")
    v.add_argument("--robustness", action="store_true", help="the share of worlds walked "
                   "under each kind of perturbation and all at once, and where it falls "
                   "(native; writes RUN/robustness_K.json and .png)")
    v.add_argument("--similarity", action="store_true", help="its gait against the human "
                   "capture's: stride, cadence, step width, stance, symmetry, clearance, sway, "
                   "joint curves over the gait cycle (native, robot's own world; writes "
                   "RUN/similarity_K.json and .png)")
    v.add_argument("--seed", type=int, default=0, help="offset of the evaluation worlds' seed")
    v.add_argument("--json", action="store_true", help="print one JSON object")
    v.set_defaults(func=cmd_evaluate)
    w = sub_parser(sub, "view", "watch a walker in MuJoCo's interactive viewer, in real time",
                   "  gaitevo view runs/default\n  gaitevo view runs/default --solution 3\n")
    w.add_argument("run_dir", help="a finished run folder")
    w.add_argument("--solution", type=int, default=None,
                   help="index into the front (default: the run's chosen walker)")
    w.add_argument("--push", type=float, default=20.0, metavar="N",
                   help="force of an arrow key's push on the torso, N (0.1 s)")
    w.add_argument("--seconds", type=float, default=None, help="close after this long")
    w.add_argument("--human", action="store_true", help="the human's walk on the robot's "
                   "body beside it, on the same clock (translucent)")
    w.set_defaults(func=cmd_view)
    n = sub_parser(sub, "runs", "list run folders: status, generation, best walker, "
                   "robustness, human-likeness",
                   "  gaitevo runs\n  gaitevo runs results\n")
    n.add_argument("dir", nargs="?", default="runs", help="a folder of runs (or one run)")
    n.set_defaults(func=cmd_runs)
    m = sub_parser(sub, "compare", "compare runs side by side: a table and a page",
                   "  gaitevo compare runs/default runs/default-2 --out compare.html\n")
    m.add_argument("run_dirs", nargs="+", help="run folders")
    m.add_argument("--out", default="compare.html", help="the page (.html)")
    m.set_defaults(func=cmd_compare)
    c = sub_parser(sub, "config", "list or show the shipped configs, or every config key",
                   "  gaitevo config list\n  gaitevo config show qrio_cmu35\n"
                   "  gaitevo config show gpu --resolved\n  gaitevo config show runs/default\n"
                   "  gaitevo config keys walker\n")
    c.add_argument("action", choices=("list", "show", "keys"), help="what to print")
    c.add_argument("name", nargs="?", help="show: a shipped config's name, a config file or a "
                   "run folder (default: default); keys: a word the key or its description "
                   "holds")
    c.add_argument("--resolved", action="store_true", help="show: every key with its value, "
                   "the defaults filled in")
    c.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="show --resolved: with these overrides")
    c.set_defaults(func=cmd_config)
