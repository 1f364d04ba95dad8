"""The procedural motion generator: conventions, kinematics, plausibility, determinism, API.

Clips are generated once per module (natural-length single-action clips for every family, one
clip touring all families with transitions, and a small corpus) and checked against the body
model's own forward kinematics and skinned mesh (``meva.geometry.body.BodyModel``).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from meva.geometry.body import BodyModel
from meva.motion.clip import MotionClip
from meva.motion.synthetic import (
    ACTION_FAMILIES,
    AnnotatedClip,
    anatomy,
    generate_annotated_clip,
    generate_clip,
    synthetic_corpus,
)
from meva.motion.synthetic.rig import BodyRig, solve_leg
from meva.motion.synthetic.style import sample_subject

FPS = 30.0
L_ANKLE, R_ANKLE, L_WRIST, R_WRIST = 7, 8, 20, 21
TOUR = (
    "walk",
    "run",
    "walk",
    "turn",
    "jump",
    "squat",
    "kick",
    "sit_stand",
    "reach",
    "side_step",
    "arm_circles",
    "wave",
    "idle",
    "run",
    "idle",
)


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return BodyModel.builtin()


@pytest.fixture(scope="module")
def family_clips(body: BodyModel) -> dict[str, AnnotatedClip]:
    """One clip per family, natural length (continuous ones 4 s), subject seed 3, facing +Z."""
    return {
        name: generate_annotated_clip(
            [name], None if not ACTION_FAMILIES[name].continuous else [4.0], seed=3, body=body
        )
        for name in ACTION_FAMILIES
    }


@pytest.fixture(scope="module")
def tour(body: BodyModel) -> AnnotatedClip:
    """Every family in one clip, so every kind of transition is exercised."""
    return generate_annotated_clip(TOUR, seed=11, body=body, initial_heading=1.0)


@pytest.fixture(scope="module")
def corpus(body: BodyModel) -> list[MotionClip]:
    return synthetic_corpus(
        "train",
        seed=5,
        subjects_per_split={"train": 3},
        clips_per_subject=2,
        seconds=8.0,
        body=body,
    )


def _all_clips(family_clips, tour, corpus) -> list[MotionClip]:
    return [a.clip for a in family_clips.values()] + [tour.clip] + list(corpus)


def _vertices(body: BodyModel, clip: MotionClip) -> np.ndarray:
    """Skinned mesh (T, V, 3) of a clip, with the clip's betas."""
    betas = torch.from_numpy(clip.betas.astype(np.float32)).expand(clip.num_frames, 10)
    with torch.no_grad():
        out = body(torch.from_numpy(clip.poses), betas, torch.from_numpy(clip.trans))
    return out.vertices.numpy()


def _joints(body: BodyModel, clip: MotionClip) -> np.ndarray:
    betas = torch.from_numpy(clip.betas.astype(np.float32)).expand(clip.num_frames, 10)
    with torch.no_grad():
        return body.joints(
            torch.from_numpy(clip.poses), betas, torch.from_numpy(clip.trans)
        ).numpy()


def _heading(clip: MotionClip) -> np.ndarray:
    """Facing angle (T,) of the root, unwrapped: atan2 of the rotated +Z axis."""
    forward = Rotation.from_rotvec(clip.poses[:, 0].astype(np.float64)).apply([0.0, 0.0, 1.0])
    return np.unwrap(np.arctan2(forward[:, 0], forward[:, 2]))


# ----------------------------------------------------------------------------- conventions


def _pose_joints(body: BodyModel, **rotations: np.ndarray) -> np.ndarray:
    """Joints (24, 3) of the built-in body with the given local rotations (joint index → R)."""
    local = np.broadcast_to(np.eye(3), (24, 3, 3)).copy()
    for joint, rot in rotations.items():
        local[int(joint[1:])] = rot
    with torch.no_grad():
        return body.joints(torch.from_numpy(local.astype(np.float32))).numpy()


def test_anatomical_angles_move_the_limbs_as_documented(body: BodyModel) -> None:
    a = np.radians(60.0)
    rest = _pose_joints(body)
    bent = _pose_joints(body, j4=anatomy.knee_rotation(a))
    assert bent[7, 2] - bent[4, 2] < -0.25  # knee flexion: the shin swings backwards
    for side in (0, 1):
        hip, knee, elbow, wrist = (
            anatomy.HIP[side],
            anatomy.KNEE[side],
            anatomy.ELBOW[side],
            anatomy.WRIST[side],
        )
        lateral = 1.0 if side == 0 else -1.0
        flexed = _pose_joints(body, **{f"j{hip}": anatomy.hip_rotation(side, a, 0.0, 0.0)})
        assert flexed[knee, 2] > 0.25  # hip flexion: thigh forward
        abducted = _pose_joints(body, **{f"j{hip}": anatomy.hip_rotation(side, 0.0, a, 0.0)})
        assert lateral * (abducted[knee, 0] - rest[knee, 0]) > 0.2  # outwards
        down = {f"j{anatomy.SHOULDER[side]}": anatomy.shoulder_rotation(side, 0.0, 0.0, 0.0)}
        hanging = _pose_joints(body, **down)
        assert hanging[elbow, 1] - hanging[elbow - 2, 1] < -0.2  # elevation 0: arm hangs
        bent_arm = _pose_joints(body, **down, **{f"j{elbow}": anatomy.elbow_rotation(side, a)})
        assert bent_arm[wrist, 2] - bent_arm[elbow, 2] > 0.15  # elbow flexion: forearm forward
        tpose = _pose_joints(
            body, **{f"j{anatomy.SHOULDER[side]}": anatomy.shoulder_rotation(side, 0, np.pi / 2, 0)}
        )
        np.testing.assert_allclose(tpose, rest, atol=1e-6)  # elevation π/2 is the rest T-pose
    turned = _pose_joints(body, j3=anatomy.trunk_rotation(0.0, 0.0, a))
    assert turned[16, 2] < rest[16, 2] - 0.05  # twist left: the left shoulder goes back
    leaned = _pose_joints(body, j0=anatomy.pelvis_rotation(0.0, a, 0.0))
    assert leaned[12, 2] > 0.3  # pelvis pitch: trunk forward
    rolled = _pose_joints(body, j0=anatomy.pelvis_rotation(0.0, 0.0, 0.2))
    assert rolled[1, 1] > rest[1, 1] + 0.01  # roll raises the left hip


def test_rig_forward_kinematics_equals_the_body_model(body: BodyModel, family_clips) -> None:
    annotated = family_clips["kick"]
    np.testing.assert_allclose(annotated.joints, _joints(body, annotated.clip), atol=2e-4)


def test_leg_ik_reaches_targets_with_the_knee_bending_forward(body: BodyModel) -> None:
    rig = BodyRig.from_body(body, np.linspace(-1, 1, 10))
    rng = np.random.default_rng(0)
    n = 50
    root = anatomy.rot_y(rng.uniform(-np.pi, np.pi, n))
    pelvis = np.stack([rng.uniform(-1, 1, n), rng.uniform(0.5, 0.9, n), rng.uniform(-1, 1, n)], 1)
    hip = pelvis + root @ rig.offsets[1]
    # Reachable targets below and around the hip.
    direction = np.stack([rng.uniform(-0.3, 0.3, n), -np.ones(n), rng.uniform(-0.6, 0.6, n)], 1)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    reach = rng.uniform(0.35, 0.95, n)[:, None] * rig.leg_length(0)
    target = hip + (root @ direction[..., None])[..., 0] * reach
    foot = root @ anatomy.rot_y(rng.uniform(-0.3, 0.3, n))
    hip_rot, knee_rot, ankle_rot = solve_leg(rig, 0, root, pelvis, target, foot)
    local = np.broadcast_to(np.eye(3), (n, 24, 3, 3)).copy()
    local[:, 0], local[:, 1], local[:, 4], local[:, 7] = root, hip_rot, knee_rot, ankle_rot
    glob, pos = rig.forward_kinematics(local, pelvis)
    np.testing.assert_allclose(pos[:, 7], target, atol=1e-9)
    np.testing.assert_allclose(glob[:, 7], foot, atol=1e-9)
    knee = Rotation.from_matrix(knee_rot).as_rotvec()
    assert np.all(knee[:, 0] > 0) and np.allclose(knee[:, 1:], 0.0)
    knee_ahead = np.einsum("nji,nj->ni", root, pos[:, 4] - (pos[:, 1] + pos[:, 7]) / 2)
    assert np.all(knee_ahead[:, 2] > 0)  # the knee points forward of the hip–ankle line


# ----------------------------------------------------------------------------- plausibility


def test_at_least_the_issue_families_exist() -> None:
    required = {"walk", "run", "jump", "turn", "wave", "squat", "kick", "sit_stand"}
    assert required <= set(ACTION_FAMILIES) and len(ACTION_FAMILIES) >= 8


def test_joint_angles_stay_in_human_ranges(family_clips, tour, corpus) -> None:
    for clip in _all_clips(family_clips, tour, corpus):
        aa = clip.poses.astype(np.float64)
        angle = np.degrees(np.linalg.norm(aa[:, 1:], axis=-1))
        assert angle.max() < 160.0, clip.name
        for side in (0, 1):
            knee = aa[:, anatomy.KNEE[side]]
            assert np.degrees(knee[:, 0]).min() >= 0.0 and np.degrees(knee[:, 0]).max() <= 150.5
            assert np.abs(knee[:, 1:]).max() < 1e-4, f"{clip.name}: the knee is a hinge"
            elbow = aa[:, anatomy.ELBOW[side]]
            flex = np.degrees(elbow[:, 1] * (-1.0 if side == 0 else 1.0))
            assert flex.min() >= 0.0 and flex.max() <= 150.0, f"{clip.name}: elbow {flex.min()}"
            assert np.abs(elbow[:, [0, 2]]).max() < 1e-4, f"{clip.name}: the elbow is a hinge"
        # Thigh direction in the pelvis frame: flexion up to 125°, extension up to 35°.
        local = Rotation.from_rotvec(aa[:, 1]).as_matrix()
        thigh = local @ np.array([0.0, -1.0, 0.0])
        flexion = np.degrees(np.arctan2(thigh[:, 2], -thigh[:, 1]))
        assert flexion.min() > -35.0 and flexion.max() < 125.0, clip.name


def test_feet_stay_on_the_ground_and_jumps_leave_it(body, family_clips, tour) -> None:
    for name, annotated in [*family_clips.items(), ("tour", tour)]:
        clip = annotated.clip
        lowest = _vertices(body, clip)[..., 1].min(axis=1)
        planted = annotated.contact.any(axis=1)
        assert np.abs(lowest[planted]).max() < 0.03, name
        assert lowest.min() > -0.03, f"{name}: the mesh goes {lowest.min():.3f} m into the ground"
        if name in {"idle", "wave", "reach", "arm_circles", "squat", "sit_stand"}:
            assert planted.all(), f"{name}: a standing action must keep a foot planted"
    jump = family_clips["jump"]
    assert _vertices(body, jump.clip)[..., 1].min(axis=1).max() > 0.1  # a real flight
    run = family_clips["run"]
    assert (~run.contact.any(axis=1)).mean() > 0.1  # running has flight phases


def test_planted_feet_do_not_skate(family_clips, tour) -> None:
    for name, annotated in [*family_clips.items(), ("tour", tour)]:
        joints = annotated.joints
        for side, toe in enumerate((10, 11)):
            c = annotated.contact[1:, side] & annotated.contact[:-1, side]
            # The toe joint pivots in place at push-off; the ankle stays put while flat.
            slide = np.linalg.norm(np.diff(joints[:, toe][:, [0, 2]], axis=0), axis=1)[c]
            if slide.size:
                assert np.median(slide) < 1e-3, f"{name}: planted toe slides {np.median(slide)}"


def test_motion_is_smooth_including_transitions(body, tour, corpus) -> None:
    for clip in [tour.clip, *corpus]:
        joints = _joints(body, clip)
        velocity = np.linalg.norm(np.diff(joints, axis=0), axis=-1) * FPS
        acceleration = np.linalg.norm(np.diff(joints, 2, axis=0), axis=-1) * FPS**2
        assert velocity.max() < 13.0, f"{clip.name}: a joint moves {velocity.max():.1f} m/s"
        assert acceleration.max() < 400.0, f"{clip.name}: {acceleration.max():.0f} m/s²"
        # The root never jumps: gravity-scale accelerations at most (jump take-off/landing).
        root = np.linalg.norm(np.diff(clip.trans.astype(np.float64), 2, axis=0), axis=-1)
        assert root.max() * FPS**2 < 40.0, f"{clip.name}: root {root.max() * FPS**2:.0f} m/s²"
        step = Rotation.from_rotvec(clip.poses[1:].reshape(-1, 3).astype(np.float64))
        prev = Rotation.from_rotvec(clip.poses[:-1].reshape(-1, 3).astype(np.float64))
        turn = np.degrees((step * prev.inv()).magnitude())
        # 1350°/s: the fastest human joints (a snap kick's knee); nothing flips in a frame.
        assert turn.max() < 45.0, f"{clip.name}: a joint turns {turn.max():.0f}° in one frame"
    # Around every transition of the tour, the body accelerates no more than inside segments.
    joints = _joints(body, tour.clip)
    acc = np.linalg.norm(np.diff(joints, 2, axis=0), axis=-1).max(axis=1) * FPS**2
    t = (np.arange(acc.size) + 1) / FPS
    near = np.zeros(acc.size, dtype=bool)
    for _, start, _ in tour.segments[1:]:
        near |= np.abs(t - start) < 0.4
    assert acc[near].max() <= 1.5 * acc[~near].max()


# ----------------------------------------------------------------------------- each family


def _forward(annotated: AnnotatedClip, joint: int) -> np.ndarray:
    """Displacement (T,) of a joint along the clip's initial facing direction (+Z here)."""
    return annotated.joints[:, joint, 2] - annotated.joints[0, joint, 2]


def _still(annotated: AnnotatedClip, joint: int) -> float:
    """Largest distance (m) of a joint from its first position."""
    p = annotated.joints[:, joint]
    return float(np.linalg.norm(p - p[0], axis=1).max())


def test_walk_advances_both_ankles_alternately(family_clips) -> None:
    walk = family_clips["walk"]
    speed = [np.gradient(_forward(walk, j)) * FPS for j in (L_ANKLE, R_ANKLE)]
    for s in speed:
        assert (s > 0.5).mean() > 0.2  # each ankle swings forward often…
    assert ((speed[0] > 0.5) & (speed[1] > 0.5)).mean() < 0.05  # …but never both at once
    assert min(_forward(walk, L_ANKLE)[-1], _forward(walk, R_ANKLE)[-1]) > 3.0
    assert walk.contact.any(axis=1).all()  # walking always has a foot down
    swings = [np.count_nonzero(np.diff(walk.contact[:, side].astype(int)) == -1) for side in (0, 1)]
    assert min(swings) >= 3


def test_run_is_faster_than_walk_with_flight(family_clips) -> None:
    walk, run = family_clips["walk"], family_clips["run"]
    v_walk = _forward(walk, 0)[-1] / walk.clip.duration
    v_run = _forward(run, 0)[-1] / run.clip.duration
    assert 0.6 < v_walk < 1.9 and 2.0 < v_run < 4.5 and v_run > 1.8 * v_walk


def test_turn_changes_heading_on_the_spot(family_clips) -> None:
    turn = family_clips["turn"]
    heading = _heading(turn.clip)
    assert abs(heading[-1] - heading[0]) > np.radians(90.0)
    assert np.linalg.norm(turn.clip.trans[-1, [0, 2]] - turn.clip.trans[0, [0, 2]]) < 0.3
    assert (~turn.contact).any(axis=0).all()  # it steps with both feet


def test_wave_moves_a_wrist_and_not_the_feet(family_clips) -> None:
    wave = family_clips["wave"]
    wrists = [np.ptp(wave.joints[:, j], axis=0).max() for j in (L_WRIST, R_WRIST)]
    ankles = max(_still(wave, L_ANKLE), _still(wave, R_ANKLE))
    assert max(wrists) > 0.15 and max(wrists) > 20 * max(ankles, 1e-3)
    assert wave.joints[:, (L_WRIST, R_WRIST), 1].max() > wave.joints[0, 15, 1] - 0.1  # hand up


@pytest.mark.parametrize(
    ("name", "pelvis_drop", "moves_back"), [("squat", 0.18, 0.05), ("sit_stand", 0.25, 0.15)]
)
def test_squat_and_sit_lower_the_pelvis_with_feet_planted(
    family_clips, name, pelvis_drop, moves_back
) -> None:
    a = family_clips[name]
    pelvis = a.joints[:, 0]
    assert pelvis[0, 1] - pelvis[:, 1].min() > pelvis_drop
    assert -_forward(a, 0).min() > moves_back
    assert np.allclose(pelvis[-1, 1], pelvis[0, 1], atol=0.02)  # back up at the end
    knee = np.degrees(a.clip.poses[:, anatomy.KNEE[0], 0]).max()
    assert knee > 70.0
    steps = np.ptp(a.joints[:, (L_ANKLE, R_ANKLE)][..., [0, 2]], axis=0).max()
    assert steps < 0.3  # at most a settling step


def test_kick_lifts_one_foot_high_and_keeps_the_other_planted(family_clips) -> None:
    kick = family_clips["kick"]
    lift = [kick.joints[:, j, 1].max() - kick.joints[0, j, 1] for j in (L_ANKLE, R_ANKLE)]
    kicker = int(np.argmax(lift))
    assert lift[kicker] > 0.25 and lift[1 - kicker] < 0.02
    assert kick.contact[:, 1 - kicker].all()
    assert _forward(kick, (L_ANKLE, R_ANKLE)[kicker]).max() > 0.4  # it goes forward


def test_jump_rises_above_standing_and_lands(family_clips) -> None:
    jump = family_clips["jump"]
    pelvis = jump.joints[:, 0, 1]
    assert pelvis.max() - pelvis[0] > 0.1 and pelvis[0] - pelvis.min() > 0.1  # crouch and rise
    airborne = ~jump.contact.any(axis=1)
    assert airborne.any() and not airborne[-10:].any()
    feet = jump.joints[:, (7, 8, 10, 11), 1].min(axis=1)
    assert feet[airborne].max() > 0.1


@pytest.mark.parametrize("name", ["reach", "arm_circles"])
def test_arm_actions_move_the_arms_with_feet_still(family_clips, name) -> None:
    a = family_clips[name]
    assert max(_still(a, L_WRIST), _still(a, R_WRIST)) > 0.3
    assert max(_still(a, L_ANKLE), _still(a, R_ANKLE)) < 0.01


def test_side_step_travels_sideways(family_clips) -> None:
    a = family_clips["side_step"]
    shift = a.clip.trans[-1] - a.clip.trans[0]
    assert abs(shift[0]) > 0.8 and abs(shift[2]) < 0.2
    assert abs(_heading(a.clip)[-1] - _heading(a.clip)[0]) < np.radians(10.0)


def test_idle_moves_only_a_little(family_clips) -> None:
    a = family_clips["idle"]
    assert 0.005 < _still(a, 0) < 0.1
    assert max(_still(a, L_WRIST), _still(a, R_WRIST)) < 0.2


# ----------------------------------------------------------------------------- corpus and API


def test_corpus_clips_are_canonical(corpus) -> None:
    assert len(corpus) == 6
    for clip in corpus:
        assert clip.poses.shape == (240, 24, 3) and clip.poses.dtype == np.float32
        assert clip.trans.shape == (240, 3) and clip.fps == 30.0 and clip.source == "synthetic"
        assert clip.betas.shape == (10,) and clip.name.startswith(clip.subject)
        np.testing.assert_allclose(clip.trans[0, [0, 2]], 0.0, atol=1e-6)
    headings = [_heading(c)[0] for c in corpus]
    assert np.ptp(np.cos(headings)) > 0.5  # clips start facing different directions
    assert len({c.subject for c in corpus}) == 3


def test_same_seed_same_arrays_and_splits_share_no_subject(body: BodyModel, corpus) -> None:
    again = synthetic_corpus(
        "train",
        seed=5,
        subjects_per_split={"train": 3},
        clips_per_subject=2,
        seconds=8.0,
        body=body,
    )
    for a, b in zip(corpus, again, strict=True):
        assert a.name == b.name and np.array_equal(a.poses, b.poses)
        assert np.array_equal(a.trans, b.trans) and np.array_equal(a.betas, b.betas)
    counts = {"train": 2, "val": 2, "test": 2}
    splits = {
        s: synthetic_corpus(
            s, seed=5, subjects_per_split=counts, clips_per_subject=1, seconds=2.0, body=body
        )
        for s in counts
    }
    subjects = {s: {c.subject for c in clips} for s, clips in splits.items()}
    assert not (subjects["train"] & subjects["val"]) and not (subjects["val"] & subjects["test"])
    assert not (subjects["train"] & subjects["test"])
    betas = [c.betas for clips in splits.values() for c in clips]
    assert len({b.tobytes() for b in betas}) == len(betas)  # every subject has its own shape
    other = synthetic_corpus(
        "train",
        seed=6,
        subjects_per_split={"train": 1},
        clips_per_subject=1,
        seconds=2.0,
        body=body,
    )
    assert not np.array_equal(other[0].poses, corpus[0].poses[:60])


def test_actions_restrict_the_corpus(body: BodyModel) -> None:
    clips = synthetic_corpus(
        "val",
        subjects_per_split={"val": 1},
        clips_per_subject=1,
        seconds=3.0,
        actions=["wave"],
        body=body,
    )
    ankles = np.ptp(_joints(body, clips[0])[:, (L_ANKLE, R_ANKLE)], axis=0).max()
    assert ankles < 0.01  # only waving: the feet never move


def test_generate_clip_defaults_and_custom_style(body: BodyModel) -> None:
    clip = generate_clip(["walk", "wave"], [2.0, 2.0], seed=1, body=body)
    assert clip.num_frames == 120 and clip.source == "synthetic"
    style = sample_subject(np.random.default_rng(7), "custom")
    custom = generate_clip(["idle"], [1.0], style=style, body=body)
    assert custom.subject == "custom" and np.array_equal(custom.betas, style.betas)
    with pytest.raises(TypeError, match="sede"):  # its keywords are generate_annotated_clip's
        generate_clip(["idle"], [1.0], sede=1, body=body)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"actions": ["moonwalk"]}, "unknown families"),
        ({"actions": []}, "at least one"),
        ({"actions": ["walk"], "durations": [1.0, 2.0]}, "one per action"),
        ({"actions": ["sit_stand"], "durations": [1.0]}, "too short"),
        ({"actions": ["walk", "idle"], "durations": [0.3, 2.0]}, "transition_seconds"),
        ({"actions": ["walk"], "fps": 0.0}, "fps"),
    ],
)
def test_bad_clip_requests_raise_clear_errors(body: BodyModel, kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        generate_clip(**kwargs, body=body)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"split": "holdout"}, "split"),
        ({"split": "train", "clips_per_subject": 0}, "clips_per_subject"),
        ({"split": "train", "seconds": 0.2}, "seconds"),
        ({"split": "train", "actions": ["fly"]}, "unknown families"),
    ],
)
def test_bad_corpus_requests_raise_clear_errors(body: BodyModel, kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        synthetic_corpus(**kwargs, body=body)


def test_montage_writes_a_png(tmp_path) -> None:
    from meva.motion.montage import write_montages

    (path,) = write_montages(tmp_path, ["jump"], seed=0)
    assert path.name == "motion_jump.png" and path.stat().st_size > 10_000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
