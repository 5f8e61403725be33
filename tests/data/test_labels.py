from pathlib import Path

import numpy as np
import pytest

from textop.data import labels as L
from textop.motion.motion import Motion
from textop.robot.g1 import DEFAULT_DOF_POS

FIX = Path(__file__).parent / "fixtures"


def test_bandai_phrases():
    assert L.bandai_text("walk", "happy") == "walk happily"
    assert L.bandai_text("wave-left-hand", "normal") == "wave left hand"
    assert L.bandai_text("raise-up-both-hands", "normal") == "raise up both hands"
    assert L.parse_bandai_name("dataset-1_walk-back_not-confident_001.bvh.gz") == ("walk-back", "not-confident")
    with pytest.raises(L.LabelError, match="content"):
        L.bandai_text("moonwalk", "normal")
    with pytest.raises(L.LabelError):
        L.parse_bandai_name("walk.bvh")
    assert L.unstyled("walk forward and to the left like an old person") == "walk forward and to the left"
    assert L.unstyled(L.bandai_text("bow", "elderly")) == "bow" and L.unstyled("bow") is None
    assert L.unstyled("walk backwards") is None


def test_bandai_table_covers_real_manifest(shared_data):
    import json

    for e in json.loads((shared_data / "manifest.json").read_text()):
        if "content" in e:
            assert L.bandai_text(e["content"], e["style"])


def test_cmu_and_name_tables():
    assert L.cmu_text("playground - forward jumps, turn around") == "forward jumps, turn around"
    assert L.cmu_text("Walk on uneven terrain ") == "walk on uneven terrain"
    assert L.source_text("lafan1", "fallAndGetUp2_subject3.csv.gz") == "fall down and get up"
    assert L.source_text("lafan1", "walk4_subject1.csv.gz") == "walk"
    assert (
        L.source_text("asap", "0-motions_raw_tairantestbed_smpl_video_jump_forward_level2_filter_amass.pkl")
        == "jump forward"
    )
    assert L.source_text("pbhc", "Side_kick.pkl") == "do a side kick"
    with pytest.raises(L.LabelError):
        L.source_text("lafan1", "unknowntake1_subject1.csv")
    assert L.coarse("hiphop 1") == "\u27e8hiphop 1\u27e9"


def test_babel_frame_and_seq_ann():
    spans = L.read_babel(FIX / "babel_sample.json")
    walk = spans["CMU/CMU/01/01_01_poses.npz"]
    assert [(s.start, s.end, s.text) for s in walk] == [(0.0, 2.0, "stand"), (2.0, 7.5, "walk forward"),
                                                         (6.0, 10.0, "wave left hand")]  # fmt: skip
    kick = spans["KIT/KIT/3/kick_high_left02_poses.npz"]  # frame_ann null -> seq_ann over the duration
    assert [(s.start, s.end, s.text) for s in kick] == [(0.0, 3.9, "kick")]
    frames = L.spans_to_frames(walk, 50.0, 400)
    assert frames == [(0, 100, "stand"), (100, 375, "walk forward"), (300, 400, "wave left hand")]


def test_babel_bad_entry(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text('{"1": {"feat_p": "x.npz"}}')
    with pytest.raises(L.LabelError, match="'1'"):
        L.read_babel(p)


def test_kitml_and_humanml3d():
    kit = L.read_kitml(FIX / "kitml_annotations.json")
    assert len(kit["KIT/4/WalkingStraightForward01_poses"]) == 2
    (wave,) = kit["KIT/425/wave_left02_poses"]
    assert (wave.start, wave.end, wave.text) == (0.5, 4.2, "a person waves with the left hand")
    hml = L.read_humanml3d(FIX / "humanml3d_index.csv", FIX / "humanml3d_texts")
    assert set(hml) == {"000000", "000002"}  # 000001 has no text file
    a, b = hml["000000"]["spans"]
    assert a.text == "a person kicks high with the left leg" and (a.start, a.end) == (0.0, 117 / 20)
    assert (b.start, b.end) == (0.0, 2.5)


def test_kitml_real_subset(shared_data):
    kit = L.read_kitml(shared_data / "text_kitml" / "annotations_subset.json")
    assert len(kit) > 1000 and all(isinstance(s.text, str) for v in list(kit.values())[:50] for s in v)


def _motion(segments, fps=50.0, height=0.76):
    """Root x trajectory made of (seconds, speed m/s) pieces, joints at the standing pose."""
    xs = [0.0]
    for dur, speed in segments:
        for _ in range(int(dur * fps)):
            xs.append(xs[-1] + speed / fps)
    n = len(xs)
    pos = np.stack([np.array(xs), np.zeros(n), np.full(n, height)], axis=1)
    quat = np.tile([1.0, 0, 0, 0], (n, 1))
    return Motion(fps, pos, quat, np.tile(DEFAULT_DOF_POS, (n, 1)), contacts=np.ones((n, 2)))


def test_stand_spans_thresholds():
    m = _motion([(2.0, 0.0), (2.0, 1.0), (0.8, 0.0), (1.0, 1.0)])
    spans = L.stand_spans(m)
    assert len(spans) == 1  # the 0.8 s pause is shorter than 1 s
    s, e = spans[0]
    assert s == 0 and abs(e - 100) <= 5
    labels = L.label_clip(m, "walk")
    assert labels[0][2] == "stand" and labels[1][2] == "walk" and labels[-1][1] == m.num_frames
    # just above the root-speed threshold: not still
    assert L.stand_spans(_motion([(2.0, 0.2), (1.0, 1.0)])) == []
    # still but low (lying on the ground): no "stand"
    assert L.stand_spans(_motion([(2.0, 0.0), (1.0, 1.0)], height=0.3)) == []


def test_held_pose_keeps_label():
    m = _motion([(3.0, 0.0)])
    assert L.label_clip(m, "hold a horse stance") == [(0, m.num_frames, "hold a horse stance")]


def test_still_but_not_standing_keeps_the_action():
    from textop.robot import JOINT_NAMES

    # 1.5 s stand, bow down in 0.5 s, hold 2 s at 40 deg, come up in 0.5 s, stand 1.5 s
    m = _motion([(5.99, 0.0)])
    lean = np.interp(np.arange(m.num_frames), [0, 75, 100, 200, 225, 300], np.radians([0, 0, 40, 40, 0, 0]))
    m.dof_pos[:, JOINT_NAMES.index("waist_pitch_joint")] = lean
    labels = L.label_clip(m, "bow")
    assert [t for *_, t in labels] == ["stand", "bow", "stand"]  # the held bow is part of the bow
    assert labels[1][0] <= 90 and labels[1][1] >= 210
    # a right hand held up 2 s: the raise, not a stand
    m = _motion([(5.99, 0.0)])
    m.dof_pos[:, JOINT_NAMES.index("right_shoulder_pitch_joint")] = np.interp(
        np.arange(m.num_frames), [0, 75, 100, 200, 225, 300], [0, 0, -2.8, -2.8, 0, 0]
    )
    assert [t for *_, t in L.label_clip(m, "raise up right hand")] == ["stand", "raise up right hand", "stand"]
    # inside a locomotion take, a bent-over rest is neither "stand" nor the take: no label
    m = _motion([(2.0, 1.0), (2.0, 0.0), (2.0, 1.0)])
    m.dof_pos[100:200, JOINT_NAMES.index("waist_pitch_joint")] = np.radians(50)
    labels = L.label_clip(m, "sprint")
    assert [t for *_, t in labels] == ["sprint", "sprint"] and labels[0][1] <= 110 and labels[1][0] >= 190


def test_joint_motion_is_not_still():
    m = _motion([(3.0, 0.0)])
    t = np.arange(m.num_frames) / m.fps
    m.dof_pos[:, 18] += 0.5 * np.sin(2 * np.pi * 1.0 * t)  # elbow waving at ~3 rad/s peak
    assert L.stand_spans(m) == []  # momentary pauses at the turning points are far below 1 s
    assert L.still_mask(m).mean() < 0.5


def _path_motion(phases, fps=50.0):
    """Heading-frame phases (seconds, forward m/s, leftward m/s, yaw rate rad/s) integrated into a root path."""
    from textop.geometry import quat_from_euler

    yaw, xy, ys, ps = 0.0, np.zeros(2), [], []
    for dur, fwd, left, rate in phases:
        for _ in range(int(dur * fps)):
            ys.append(yaw)
            ps.append(xy.copy())
            c, s = np.cos(yaw), np.sin(yaw)
            xy += np.array([c * fwd - s * left, s * fwd + c * left]) / fps
            yaw += rate / fps
    n = len(ys)
    z = np.zeros(n)
    pos = np.column_stack([np.array(ps), np.full(n, 0.78)])
    return Motion(fps, pos, quat_from_euler(z, z, np.array(ys)), np.tile(DEFAULT_DOF_POS, (n, 1)))


def test_gait_labels_split_a_locomotion_take():
    # a walk take with a turn in place, a backward stretch, sideways steps and a slow stretch, heading rotated
    phases = [(3, 1.0, 0, 0), (2, 0, 0, 1.2), (3, -0.6, 0, 0), (2, 0, 0.5, 0), (2, 0.2, 0, 0), (0.4, 1.0, 0, 0)]
    m = _path_motion(phases)
    labels = L.refine_locomotion(m, [(0, m.num_frames, "walk")])
    texts = [t for _, _, t in labels]
    assert texts == ["walk", "turn left", "walk backwards", "walk sideways to the left", "walk slowly"]
    assert labels[0][0] == 0 and labels[-1][1] == m.num_frames  # the 0.4 s tail joined a neighbour
    assert all(b == c for (_, b, _), (c, _, _) in zip(labels[:-1], labels[1:], strict=True))  # contiguous, no gaps
    assert abs(labels[1][0] - 150) <= 15 and abs(labels[2][0] - 250) <= 15
    # right turns and sides come out mirrored; other texts pass through; a run take keeps fast running
    m = _path_motion([(2, 0, 0, -1.0), (2, 0, -0.5, 0)])
    texts = [t for *_, t in L.refine_locomotion(m, [(0, m.num_frames, "walk")])]
    assert texts == ["turn right", "walk sideways to the right"]
    assert L.refine_locomotion(m, [(0, m.num_frames, "wave right hand")]) == [(0, m.num_frames, "wave right hand")]
    m = _path_motion([(3, 2.5, 0, 0), (3, 0.8, 0, 0)])
    assert [t for *_, t in L.refine_locomotion(m, [(0, m.num_frames, "run")])] == ["run", "walk"]
    # a sprint take too: LAFAN1's "sprint" takes walk back between dashes
    assert [t for *_, t in L.refine_locomotion(m, [(0, m.num_frames, "sprint")])] == ["sprint", "walk"]


def test_a_curving_walk_is_not_labelled_sideways():
    # per frame the lateral speed beats the forward one, but the heading swings 115 deg: a turning walk
    m = _path_motion([(2, 0.3, 0.5, 1.0)])
    assert [t for *_, t in L.refine_locomotion(m, [(0, m.num_frames, "walk")])] == ["walk"]
    m = _path_motion([(2, 0.3, 0.5, 1.0), (2, 1.0, 0.0, 0.0), (2, 0.0, 0.5, 0.0)])  # curve, walk, true side steps
    assert [t for *_, t in L.refine_locomotion(m, [(0, m.num_frames, "walk")])] == ["walk", "walk sideways to the left"]
