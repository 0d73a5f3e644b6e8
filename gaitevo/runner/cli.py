"""CLI commands of the runner: run, resume (sweep, export, evaluate join them)."""

from __future__ import annotations


def cmd_run(a) -> int:
    from gaitevo.runner.run import run
    res = run(a.config, out=a.out, overrides=a.set or (), progress=not a.quiet)
    last = res.history[-1]
    print(f"{res.run_dir}: generation {res.generation}, front of {len(res.F)}, "
          f"HV {last['hypervolume']:.4f}, best duration {last['best_duration_s']:.2f} s")
    return 0


def cmd_resume(a) -> int:
    from gaitevo.runner.run import resume
    res = resume(a.run_dir, generations=a.generations, progress=not a.quiet)
    last = res.history[-1]
    print(f"{res.run_dir}: generation {res.generation}, front of {len(res.F)}, "
          f"HV {last['hypervolume']:.4f}, best duration {last['best_duration_s']:.2f} s")
    return 0


def cmd_sweep(a) -> int:
    from gaitevo.runner.sweep import sweep
    sweep(a.sweep, out=a.out)
    return 0


def add_run_commands(sub) -> None:
    p = sub.add_parser("run", help="run an experiment from a config file")
    p.add_argument("config", help="YAML config (configs/default.yaml)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key")
    p.add_argument("--out", help="run directory (default output_dir/name)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)
    r = sub.add_parser("resume", help="continue a run from its newest checkpoint")
    r.add_argument("run_dir")
    r.add_argument("--generations", type=int, help="run up to this many generations in all")
    r.add_argument("--quiet", action="store_true")
    r.set_defaults(func=cmd_resume)
    s = sub.add_parser("sweep", help="run a grid/zip of configs (resumable)")
    s.add_argument("sweep", help="sweep YAML (configs/sweep_example.yaml)")
    s.add_argument("--out", help="sweep directory (default output_dir/<sweep name>)")
    s.set_defaults(func=cmd_sweep)
    try:
        from gaitevo.runner.export import add_export_commands
    except ImportError:
        return
    add_export_commands(sub)
