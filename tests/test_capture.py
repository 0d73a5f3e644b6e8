"""Any walking capture: skeletons by meaning (alias tables, topology, a map file), walk
detection, and refusal of captures that do not walk, on every real file in ../shared/mocap."""

import re

import numpy as np
import pytest
from conftest import AMC, ASF, BVH, CMU

from gaitevo.cli import main
from gaitevo.errors import InputFormatError
from gaitevo.mocap import load_kinematics
from gaitevo.mocap.bvh import read_bvh
from gaitevo.mocap.kinematics import bvh_kinematics
from gaitevo.mocap.skeleton import REQUIRED, by_convention, by_topology, hang
from gaitevo.reference import ReferenceOptions, build_reference

MORE = CMU.parent / "more"
CAPTURES = {
    "35_01": ([ASF, AMC], "cmu_asf"),
    "02_01": ([BVH], "cmu_bvh"),
    "16_15": ([MORE / "16.asf", MORE / "16_15.amc"], "cmu_asf"),
    "sfu_0007": ([MORE / "0007_Walking001.bvh"], "sfu"),
    "bandai_1": ([MORE / "dataset-1_walk_normal_001.bvh"], "truebones"),
    "bandai_2": ([MORE / "dataset-2_walk_normal_001.bvh"], "truebones"),
}


@pytest.mark.parametrize("name", sorted(CAPTURES))
def test_every_real_walk_maps_by_its_convention_and_by_topology(name):
    files, conv = CAPTURES[name]
    kin = load_kinematics(*files)
    got_conv, by_name = by_convention(kin.names)
    assert got_conv == conv and all(s in by_name for s in REQUIRED)
    mid = kin.n_frames // 2
    topo = by_topology(kin.parents, kin.start[mid], kin.end[mid], hang(kin.start, kin.end))
    # Topology alone finds the same legs, arms, chest and pelvis as the names do.
    for seg in REQUIRED:
        if seg != "head":  # a head of two links (neck + head) may be either
            assert topo[seg] == by_name[seg], (seg, kin.names[topo[seg]], kin.names[by_name[seg]])
    assert kin.leg_length_m() == pytest.approx(0.83, abs=0.06)  # units found: metres


@pytest.mark.parametrize("name", sorted(CAPTURES))
def test_every_real_walk_imports_from_its_steady_walk(name):
    ref = build_reference(CAPTURES[name][0], _robot())
    m = ref.meta
    a, b = m["walk_span_s"]
    assert b - a >= 1.5 and 0.9 < m["stride_s_human"] < 1.4
    assert m["reference_distance_m"] > 4.0  # travels: about 0.25 m/s robot pace over 20 s
    assert abs(m["walk_turn_deg_s"]) < 20 and not m["walk_curving"]
    if name == "bandai_2":  # starts from standing and speeds up over about 1.5 s
        assert a >= 1.0
    if name == "sfu_0007":  # circles the room; its one straight stretch is used
        assert 10 < a < 30


def _robot():
    from gaitevo.robot import load_robot
    return load_robot("qrio")


def _renamed_bvh(tmp_path, src, table, fname):
    text = src.read_text()
    for old, new in table.items():
        text = re.sub(rf"\b(ROOT|JOINT) {re.escape(old)}\b", rf"\1 {new}", text)
    p = tmp_path / fname
    p.write_text(text)
    return p


THREEDSMAX = {"LeftUpLeg": "LeftHip", "LeftLeg": "LeftKnee", "LeftFoot": "LeftAnkle",
              "LeftToeBase": "LeftToe", "RightUpLeg": "RightHip", "RightLeg": "RightKnee",
              "RightFoot": "RightAnkle", "RightToeBase": "RightToe", "LowerBack": "lowerback",
              "Spine": "Chest", "Spine1": "Chest2", "LeftShoulder": "LeftCollar",
              "LeftArm": "LeftShoulder", "LeftForeArm": "LeftElbow", "LeftHand": "LeftWrist",
              "RightShoulder": "RightCollar", "RightArm": "RightShoulder",
              "RightForeArm": "RightElbow", "RightHand": "RightWrist"}


def test_3dsmax_friendly_mixamo_and_unknown_names_give_the_same_reference(tmp_path):
    """CMU's 3dsMax-friendly naming (where LeftShoulder is the upper arm), Mixamo's
    prefixed names and names that mean nothing (topology alone) all retarget as
    the cgspeed names do."""
    base = build_reference([BVH], _robot(), ReferenceOptions(duration_s=4))
    mixamo = {n: f"mixamorig:{n}" for n in ("Hips", "LeftUpLeg", "LeftLeg", "LeftFoot",
                                            "RightUpLeg", "RightLeg", "RightFoot", "Spine",
                                            "Spine1", "Neck", "Head", "LeftArm", "RightArm")}
    names = [ln.split()[1] for ln in BVH.read_text().splitlines()
             if ln.strip().startswith(("ROOT", "JOINT"))]
    opaque = {n: f"bone{i:02d}" for i, n in enumerate(names)}
    for table, fname in ((THREEDSMAX, "max.bvh"), (mixamo, "mixamo.bvh"), (opaque, "bones.bvh")):
        p = _renamed_bvh(tmp_path, BVH, table, fname)
        ref = build_reference([p], _robot(), ReferenceOptions(duration_s=4))
        np.testing.assert_allclose(ref.arrays.q, base.arrays.q, atol=1e-6, err_msg=fname)


def test_skeleton_map_file_and_unmappable_skeleton(tmp_path, capsys):
    names = [ln.split()[1] for ln in BVH.read_text().splitlines()
             if ln.strip().startswith(("ROOT", "JOINT"))]
    opaque = {n: f"bone{i:02d}" for i, n in enumerate(names)}
    p = _renamed_bvh(tmp_path, BVH, opaque, "bones.bvh")
    # A map that swaps the forearms: the map wins over the topology.
    m = tmp_path / "map.yaml"
    m.write_text(f"l_forearm: {opaque['RightForeArm']}\nr_forearm: {opaque['LeftForeArm']}\n")
    a = build_reference([p], _robot(), ReferenceOptions(duration_s=4))
    b = build_reference([p], _robot(), ReferenceOptions(duration_s=4, skeleton_map=str(m)))
    assert not np.allclose(a.arrays.q, b.arrays.q)
    bad = tmp_path / "bad.yaml"
    bad.write_text("l_thigh: nobody\n")
    assert main(["mocap", "import", str(p), "--skeleton-map", str(bad), "-o",
                 str(tmp_path / "o.npz")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.yaml" in err and "no bone 'nobody'" in err
    # Legs only (arms and trunk cut away): one line naming what is missing and the option.
    legs = tmp_path / "legs.bvh"
    text = BVH.read_text()
    cut = text.index("JOINT LowerBack")
    depth, i = 0, text.index("{", cut)
    while True:
        depth += {"{": 1, "}": -1}.get(text[i], 0)
        if depth == 0:
            break
        i += 1
    hier = text[:cut] + text[i + 1:text.index("MOTION")]
    n_ch = sum(int(ln.split()[1]) for ln in hier.splitlines() if "CHANNELS" in ln)
    frames = "\n".join(" ".join(["0"] * n_ch) for _ in range(3))
    legs.write_text(hier + f"MOTION\nFrames: 3\nFrame Time: 0.01\n{frames}\n")
    assert main(["mocap", "import", str(legs), "-o", str(tmp_path / "o.npz")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "skeleton lacks segments chest, head" in err and "Hips" in err
    assert "--skeleton-map" in err and not (tmp_path / "o.npz").exists()


def _held_amc(tmp_path, hold_frames, walk_frames=None):
    """35_01 with its first frame held ``hold_frames`` times before the walk."""
    lines = AMC.read_text().splitlines()
    head = [ln for ln in lines[:10] if ln.startswith((":", "#"))]
    frames, cur = [], None
    for ln in lines[len(head):]:
        if ln.strip().isdigit():
            cur = []
            frames.append(cur)
        elif cur is not None:
            cur.append(ln)
    walk = frames[: walk_frames or len(frames)]
    seq = [frames[0]] * hold_frames + walk
    out = head + [x for k, f in enumerate(seq, 1) for x in [str(k), *f]]
    p = tmp_path / "35_01.amc"
    p.write_text("\n".join(out) + "\n")
    return p


def test_standing_start_is_trimmed_and_short_walks_refused(tmp_path, capsys):
    ref = build_reference([ASF, AMC], _robot(), ReferenceOptions(duration_s=4))
    held = build_reference([ASF, _held_amc(tmp_path, 600)], _robot(),
                           ReferenceOptions(duration_s=4))
    a, b = held.meta["walk_span_s"]
    assert a >= 5.0  # the 5 s of standing are not the walk
    assert held.meta["stride_s_human"] == pytest.approx(ref.meta["stride_s_human"], abs=0.03)
    assert held.meta["reference_distance_m"] == pytest.approx(ref.meta["reference_distance_m"],
                                                              rel=0.05)
    # Standing, then less than a stride of walking: refused, with the numbers.
    short = _held_amc(tmp_path, 600, walk_frames=90)
    assert main(["mocap", "import", str(ASF), str(short), "-o", str(tmp_path / "o.npz")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no steady walk" in err and "needs 1.5 s" in err
    stand = _held_amc(tmp_path, 900, walk_frames=1)
    assert main(["mocap", "import", str(ASF), str(stand), "-o", str(tmp_path / "o.npz")]) == 2
    assert "no steady walk" in capsys.readouterr().err
    # trim_s picks a span by hand, and is checked the same way.
    trimmed = build_reference([ASF, AMC], _robot(), ReferenceOptions(duration_s=4,
                                                                     trim_s=(0.5, 2.9)))
    assert trimmed.meta["walk_span_s"] == pytest.approx([0.5, 2.9], abs=0.01)
    with pytest.raises(InputFormatError, match="trim_s ends at 9 s but the capture is 2.98 s"):
        build_reference([ASF, AMC], _robot(), ReferenceOptions(trim_s=(1.0, 9.0)))
    assert not (tmp_path / "o.npz").exists()


def test_amc_against_another_subjects_asf_warns(tmp_path, capsys):
    assert main(["mocap", "import", str(MORE / "16.asf"), str(AMC), "-o",
                 str(tmp_path / "o.npz"), "--duration", "4"]) == 0
    err = capsys.readouterr().err
    assert "warning: 35_01.amc is a trial of CMU subject 35 but 16.asf is subject 16" in err
    assert main(["mocap", "import", str(ASF), str(AMC), "-o", str(tmp_path / "p.npz"),
                 "--duration", "4"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_bvh_position_channels_replace_offsets_as_bvhio_reads_them():
    """Bandai-Namco files carry every joint's translation in its position channels;
    forward kinematics agrees with bvhio, the test oracle."""
    bvhio = pytest.importorskip("bvhio")
    f = MORE / "dataset-1_walk_normal_001.bvh"
    kin = bvh_kinematics(read_bvh(f), 1.0)
    root = bvhio.readAsHierarchy(str(f))
    from gaitevo.mocap.kinematics import P_CMU_TO_ROBOT as P
    for frame in (0, 50, 120):
        root.loadPose(frame)
        for name in ("Hips", "UpperLeg_L", "LowerLeg_R", "Foot_L", "Hand_R", "Head"):
            j = root.filter(name)[0]
            np.testing.assert_allclose(kin.start[frame, kin.names.index(name)] @ P,
                                       np.array(j.PositionWorld), atol=1e-3)
