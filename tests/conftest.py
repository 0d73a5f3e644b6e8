import atexit
import importlib.util
import os
import shutil
import tempfile
from pathlib import Path

import pytest

# numpy picks its SIMD kernels at import by the processor: with AVX-512 its tanh
# and exp give other last bits than with AVX2, and a 20 s walk carries them on
# (measured: the committed qrio_nominal walker 0.09 m further, its human-likeness
# 2.8 points lower). The committed runs (results/) were made with the AVX2 kernels,
# so the suite uses them on every processor: re-simulation is bit for bit on one
# kernel set (docs/RESULTS.md). Set before numpy loads; the processes the tests
# start inherit it.
os.environ.setdefault("NPY_DISABLE_CPU_FEATURES", "X86_V4 AVX512_ICL AVX512_SPR")

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
CMU = SHARED / "mocap" / "cmu"
ASF = CMU / "35.asf"
AMC = CMU / "35_01.amc"
BVH = CMU / "02_01.bvh"
#: a walker of gaitevo 0.4's first world (its feet pass through each other; 1.6 leg
#: lengths, once results/qrio_gpu_stride16), with its export for the player's tests
OLD_WORLD = ROOT / "tests" / "data" / "stride16_0_4"
NEEDED = [ASF, AMC, BVH, SHARED / "mocap" / "more" / "16_15.amc",
          SHARED / "robots" / "robotis_op3" / "scene.xml"]


#: A test of MuJoCo Warp (``physics.impl: warp``; warp-lang runs on a CPU too), skipped
#: with one line where warp-lang is not installed (CI).
NEEDS_WARP = pytest.mark.skipif(importlib.util.find_spec("warp") is None,
                                reason="warp-lang is not installed (pip install 'gaitevo[gpu]')")


#: What in a test module's source says it reads ../shared (captures by path or
#: name, the OP3, the committed results that name it).
READS_SHARED = ("ASF", "AMC", "BVH", "CMU", "SHARED", "cmu:", "data:", "ref35", "kin35",
                "robotis_op3", "results/", "MORE")


#: The longest tests, longest first (20-150 s each on 2 cores, a module fixture
#: included), started first: with ``-n 2`` the suite then ends when the short ones run
#: out, not on one of these started last (one started last cost 60-90 s of the suite).
LONGEST = ("test_run_on_two_processes_equals_1_device_bit_for_bit",
           "test_a_newcomers_path_from_the_wheel",
           "test_mjx_and_native_agree_on_the_robot",
           "test_mjx_and_native_implement_every_perturbation_alike",
           "test_flagship_robustness_table_re_simulates_row_by_row",
           "test_the_walker_check_is_deterministic_and_resumes_bit_for_bit",
           "test_default_run_starts_its_curriculum_and_exports",
           "test_adversarial_weights_give_finite_objectives",
           "test_the_walker_check_in_the_next_generations_batch",
           "test_a_copied_run_folder_gives_the_same_numbers",
           "test_a_sweep_of_captures_is_one_batch_whose_members_stop_as_their_solo_runs",
           "test_readme_api_example_runs",
           "test_a_run_folder_written_by_an_earlier_version_evaluates_and_exports",
           "test_sweep_groups_resume_and_summary",
           "test_run_with_islands_resumes_exactly")


def pytest_collection_modifyitems(config, items):
    """The longest tests first (:data:`LONGEST`). Without ../shared, the tests that
    read real captures or the OP3 skip, each saying in one line what it needs and
    where; the rest (the built-in gait and robot, the search, the configs) run."""
    rank = {name: i for i, name in enumerate(LONGEST)}
    items.sort(key=lambda item: rank.get(item.originalname, len(LONGEST)))  # the rest in order
    missing = [p for p in NEEDED if not p.is_file()]
    if not missing:
        return
    why = (f"reads real data from {SHARED} (mocap/cmu, mocap/more, robots/robotis_op3); "
           f"missing: {', '.join(str(p.relative_to(SHARED.parent)) for p in missing)}")
    reads = {}
    for item in items:
        path = Path(str(item.fspath))
        if path not in reads:
            text = path.read_text()
            reads[path] = any(word in text for word in READS_SHARED)
        if reads[path]:
            item.add_marker(pytest.mark.skip(reason=why))


def _raw():
    from gaitevo.reference import ReferenceOptions
    return ReferenceOptions(symmetric=False, amplitude="1")

os.environ.setdefault("MUJOCO_GL", "egl")
# What the tests compile runs for seconds, not hours: XLA's CPU backend without
# LLVM's costly passes compiles MJX's programs in about two thirds of the time,
# and without its fusion emitters, in one piece of code (no parallel codegen
# split, which on 2 cores only adds work), about a quarter less again (the OP3's
# episode: 27 s against 37-42 s; tests/test_results.py re-simulates the committed
# runs under them to their committed numbers). Set before JAX loads; the CLI
# processes the tests start inherit it. Then most programs compile in under the 1 s below which JAX's
# persistent cache keeps nothing: it keeps all of them here (suite: 604 -> 440 s).
FAST_COMPILE = ("--xla_backend_optimization_level=0 --xla_llvm_disable_expensive_passes=true "
                "--xla_cpu_use_fusion_emitters=false --xla_cpu_parallel_codegen_split_count=1")
if "xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {FAST_COMPILE}".strip()
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
# Many tests (and the CLI processes they start) compile the same MJX programs:
# one persistent XLA cache for the session, removed at exit. Set before JAX loads.
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="gaitevo-xla-cache-")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _cache
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)


@pytest.fixture(scope="session")
def robot():
    from gaitevo.robot import load_robot
    return load_robot("qrio")


@pytest.fixture(scope="session")
def ref35(robot):
    """35_01 retargeted as captured: not mirror-averaged, full amplitude."""
    from gaitevo.reference import build_reference
    return build_reference([ASF, AMC], robot, _raw())


@pytest.fixture(scope="session")
def kin35():
    from gaitevo.mocap import load_kinematics
    return load_kinematics(ASF, AMC)
