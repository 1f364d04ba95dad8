"""BVH parsing, forward kinematics, convention detection, retargeting, caching and the corpus.

The retargeting acceptance test poses the built-in body with every shipped CMU clip and compares
its limb directions with the BVH's own forward kinematics.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from scipy.spatial.transform import Rotation

from meva.geometry.body import BodyModel
from meva.motion.bvh import (
    end_site_positions,
    forward_kinematics,
    local_rotations,
    parse_bvh,
    read_bvh,
)
from meva.motion.corpus import SubjectSplit, load_corpus
from meva.motion.resample import resample_clip
from meva.motion.retarget import (
    CONVERTER_VERSION,
    SMPL_MAP_NAMES,
    builtin_conventions,
    builtin_target,
    calibration_frames,
    cmu_subject,
    detect_convention,
    load_bvh,
    load_conventions,
    resolve_chains,
    retarget,
)

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / ".." / "shared" / "data"
CMU = DATA / "cmu_mocap"
MAP_FILE = CMU / "smpl_joint_map.json"
needs_data = pytest.mark.skipif(
    not MAP_FILE.is_file(), reason="../shared/data/cmu_mocap is absent (real CMU clips)"
)

# (parent, child) SMPL joints of the acceptance limbs: hips→knees, knees→ankles,
# shoulders→elbows, elbows→wrists, pelvis→chest (spine3), neck→head.
LIMBS = ((1, 4), (2, 5), (4, 7), (5, 8), (16, 18), (17, 19), (18, 20), (19, 21), (0, 9), (12, 15))


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return BodyModel.builtin().double()


@pytest.fixture(scope="module")
def cmu_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One clip cache for the tests that convert the shipped clips (the second one reuses it)."""
    return tmp_path_factory.mktemp("cmu_cache")


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


TWO_JOINTS = """HIERARCHY
ROOT Base
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Arm
  {
    OFFSET 1 2 3
    CHANNELS 3 Xrotation Zrotation Yrotation
    End Site
    {
      OFFSET 0 -4 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 0 0 0 0 0 0 0 0
10 20 30 15 -40 70 25 -60 35
"""


def test_channel_orders_and_forward_kinematics_match_hand_built_matrices() -> None:
    motion = parse_bvh(TWO_JOINTS, "two.bvh")
    assert motion.skeleton.names == ["Base", "Arm"]
    assert motion.skeleton.joints[1].rotation_order == "XZY"
    assert motion.fps == 30.0  # 1/0.0333333 snapped
    glob_r, glob_p = forward_kinematics(motion)
    d = np.radians
    root = _rz(d(15)) @ _ry(d(-40)) @ _rx(d(70))  # channels Z Y X → Rz·Ry·Rx
    arm = _rx(d(25)) @ _rz(d(-60)) @ _ry(d(35))  # channels X Z Y → Rx·Rz·Ry
    np.testing.assert_allclose(glob_r[1, 0], root, atol=1e-12)
    np.testing.assert_allclose(glob_r[1, 1], root @ arm, atol=1e-12)
    np.testing.assert_allclose(glob_p[1, 0], [10, 20, 30], atol=1e-12)
    np.testing.assert_allclose(glob_p[1, 1], [10, 20, 30] + root @ [1, 2, 3], atol=1e-12)
    ends = end_site_positions(motion.skeleton, glob_r, glob_p)
    np.testing.assert_allclose(ends[1, 0], glob_p[1, 1] + root @ arm @ [0, -4, 0], atol=1e-12)
    np.testing.assert_allclose(glob_p[0], [[0, 0, 0], [1, 2, 3]], atol=1e-12)  # rest pose
    np.testing.assert_allclose(local_rotations(motion)[0], np.broadcast_to(np.eye(3), (2, 3, 3)))


def test_truncated_and_corrupt_files_name_the_file_and_the_problem(tmp_path: Path) -> None:
    short = tmp_path / "short.bvh"
    short.write_text(TWO_JOINTS.rsplit(" ", 3)[0])
    with pytest.raises(ValueError, match=r"short\.bvh.*truncated.*2 frames of 9 channels"):
        read_bvh(short)
    cut = tmp_path / "cut.bvh"
    cut.write_text(TWO_JOINTS[:120])
    with pytest.raises(ValueError, match=r"cut\.bvh.*(truncated|no MOTION)"):
        read_bvh(cut)
    nan = tmp_path / "nan.bvh"
    nan.write_text(TWO_JOINTS.replace("-60", "nan"))
    with pytest.raises(ValueError, match=r"nan\.bvh.*NaN.*frame 1, channel 7"):
        read_bvh(nan)
    with pytest.raises(FileNotFoundError, match=r"missing\.bvh"):
        read_bvh(tmp_path / "missing.bvh")


# --------------------------------------------------------------------- a synthetic max3ds file

# (name, parent, offset, channel order) for a 3dsMax-friendly skeleton: legs ~20° apart, arms
# hanging down, arm channels Z-X-Y and the rest Z-Y-X (as smpl_joint_map.json describes).
_S20, _C20 = np.sin(np.radians(20)), np.cos(np.radians(20))
MAX3DS = [
    ("Hips", None, (0, 0, 0), "ZYX"),
    ("LHipJoint", "Hips", (0, 0, 0), "ZYX"),
    ("LeftHip", "LHipJoint", (1.6, -1.7, 0.6), "ZYX"),
    ("LeftKnee", "LeftHip", (7 * _S20, -7 * _C20, 0), "ZYX"),
    ("LeftAnkle", "LeftKnee", (7.4 * _S20, -7.4 * _C20, 0), "ZYX"),
    ("LeftToe", "LeftAnkle", (0.2, -0.5, 2.0), "ZYX"),
    ("RHipJoint", "Hips", (0, 0, 0), "ZYX"),
    ("RightHip", "RHipJoint", (-1.6, -1.7, 0.6), "ZYX"),
    ("RightKnee", "RightHip", (-7 * _S20, -7 * _C20, 0), "ZYX"),
    ("RightAnkle", "RightKnee", (-7.4 * _S20, -7.4 * _C20, 0), "ZYX"),
    ("RightToe", "RightAnkle", (-0.2, -0.5, 2.0), "ZYX"),
    ("lowerback", "Hips", (0, 0, 0), "ZYX"),
    ("Chest", "lowerback", (0, 1.9, -0.2), "ZYX"),
    ("Chest2", "Chest", (0, 1.9, 0.1), "ZYX"),
    ("lowerneck", "Chest2", (0, 1.6, 0.1), "ZYX"),
    ("Neck", "lowerneck", (0, 0.9, 0.1), "ZYX"),
    ("Head", "Neck", (0, 0.9, 0.0), "ZYX"),
    ("LeftCollar", "Chest2", (0.3, 1.2, 0), "ZXY"),
    ("LeftShoulder", "LeftCollar", (1.4, 0.2, 0), "ZXY"),
    ("LeftElbow", "LeftShoulder", (0, -5.0, 0), "ZXY"),
    ("LeftWrist", "LeftElbow", (0, -4.6, 0), "ZXY"),
    ("lhand", "LeftWrist", (0, 0, 0), "ZXY"),
    ("LFingers", "lhand", (0, -0.8, 0), "ZXY"),
    ("LThumb", "lhand", (0.3, -0.3, 0.3), "ZXY"),
    ("RightCollar", "Chest2", (-0.3, 1.2, 0), "ZXY"),
    ("RightShoulder", "RightCollar", (-1.4, 0.2, 0), "ZXY"),
    ("RightElbow", "RightShoulder", (0, -5.0, 0), "ZXY"),
    ("RightWrist", "RightElbow", (0, -4.6, 0), "ZXY"),
    ("rhand", "RightWrist", (0, 0, 0), "ZXY"),
    ("RFingers", "rhand", (0, -0.8, 0), "ZXY"),
    ("RThumb", "rhand", (-0.3, -0.3, 0.3), "ZXY"),
]
_END_SITES = {
    "LeftToe": (0, 0, 1),
    "RightToe": (0, 0, 1),
    "Head": (0, 1.6, 0),
    "LFingers": (0, -0.6, 0),
    "RFingers": (0, -0.6, 0),
    "LThumb": (0.3, -0.3, 0),
    "RThumb": (-0.3, -0.3, 0),
}


def _hierarchy_text(joints: list[tuple], end_sites: dict[str, tuple]) -> str:
    lines: list[str] = ["HIERARCHY"]

    def emit(name: str, depth: int) -> None:
        _, parent, offset, order = next(j for j in joints if j[0] == name)
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {' '.join(f'{v:.6f}' for v in offset)}")
        rot = " ".join(f"{axis}rotation" for axis in order)
        pos = "Xposition Yposition Zposition " if parent is None else ""
        lines.append(f"{pad}  CHANNELS {6 if parent is None else 3} {pos}{rot}")
        for child in (j[0] for j in joints if j[1] == name):
            emit(child, depth + 1)
        if name in end_sites:
            end = " ".join(str(v) for v in end_sites[name])
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {end}", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    emit(joints[0][0], 0)
    return "\n".join(lines)


_DUMMIES = ("LHipJoint", "RHipJoint", "lhand", "rhand")  # zero offset, channels ~0 in real files
_SPINE = ("lowerback", "Chest", "Chest2")  # real spines bend a few degrees per joint


def _max3ds_bvh(prefix: str = "", frames: int = 40, seed: int = 0) -> str:
    """Smooth random motion on the max3ds skeleton (joint names prefixed with ``prefix``);
    frame 0 is the rest pose (all channels 0)."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames)[:, None] / 30.0
    amplitude = [8.0 if n in _SPINE else 0.0 if n in _DUMMIES else 30.0 for n, *_ in MAX3DS]
    amp = np.repeat(amplitude, 3) * rng.uniform(0.5, 1.0, 3 * len(MAX3DS))  # rotations
    amp = np.concatenate([[2.0, 0.5, 2.0], amp])  # after the root position (file units)
    freq = rng.uniform(0.3, 1.2, amp.size)
    phase = rng.uniform(0, 2 * np.pi, amp.size)
    values = amp * (np.sin(2 * np.pi * freq * t + phase) - np.sin(phase))
    values[:, 1] += 16.0  # the root stands 16 units up
    joints = [(prefix + n, None if p is None else prefix + p, o, c) for n, p, o, c in MAX3DS]
    ends = {prefix + k: v for k, v in _END_SITES.items()}
    data = "\n".join(" ".join(f"{v:.5f}" for v in row) for row in values)
    header = f"MOTION\nFrames: {frames}\nFrame Time: 0.0333333"
    return f"{_hierarchy_text(joints, ends)}\n{header}\n{data}\n"


def _limb_error(
    smpl_joints: np.ndarray, bvh_points: np.ndarray, kabsch: bool = True
) -> tuple[np.ndarray, float]:
    """Per-limb mean angle (deg, in :data:`LIMBS` order) between the limb directions after one
    best global rotation (Kabsch; none with ``kabsch=False``), and that rotation's angle.
    ``smpl_joints`` (T, 24, 3); ``bvh_points`` (T, 24, 3) are the BVH positions of the SMPL
    joints' driver joints."""
    a = np.concatenate([smpl_joints[:, c] - smpl_joints[:, p] for p, c in LIMBS])
    b = np.concatenate([bvh_points[:, c] - bvh_points[:, p] for p, c in LIMBS])
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    best = Rotation.align_vectors(b, a)[0] if kabsch else Rotation.identity()
    cos = np.clip(np.sum(best.apply(a) * b, axis=1), -1.0, 1.0)
    per_limb = np.degrees(np.arccos(cos)).reshape(len(LIMBS), -1).mean(axis=1)
    return per_limb, float(np.degrees(best.magnitude()))


def _posed_joints(body: BodyModel, poses: np.ndarray, trans: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        joints = body.joints(
            torch.as_tensor(poses, dtype=torch.float64),
            transl=torch.as_tensor(trans, dtype=torch.float64),
        )
    return joints.numpy()


def test_max3ds_convention_is_detected_and_retargeted(tmp_path: Path, body: BodyModel) -> None:
    path = tmp_path / "131_01.bvh"
    path.write_text(_max3ds_bvh())
    motion = read_bvh(path)
    conventions = builtin_conventions()
    convention = detect_convention(motion.skeleton, conventions, str(path))
    assert convention.name == "max3ds"
    chains = resolve_chains(motion.skeleton, convention, str(path))
    names = motion.skeleton.names
    assert [names[i] for i in chains[22]] == ["lhand", "LFingers"]  # a composed chain
    assert [names[i] for i in chains[12]] == ["lowerneck", "Neck"]
    poses, trans, dropped = retarget(motion, convention, builtin_target(), skip_frames=0)
    assert dropped == 0 and poses.shape == (40, 24, 3)
    joints = _posed_joints(body, poses, trans)
    _, bvh_pos = forward_kinematics(motion)
    drivers = [c[-1] for c in chains]
    # Limbs map bone to bone: exact. Pelvis→chest (index 8) is approximate by structure: SMPL's
    # pelvis→spine1 segment turns with the root, max3ds's lowerback sits on the hips.
    raw, _ = _limb_error(joints, bvh_pos[:, drivers], kabsch=False)
    assert np.delete(raw, 8).max() < 1e-3 and raw[8] < 8.0
    per_limb, best = _limb_error(joints, bvh_pos[:, drivers])
    assert per_limb.mean() < 1.5 and best < 1.0
    # The rest frame (all channels 0, arms hanging down) must pose SMPL with its arms down and
    # its legs apart: the 90° and 20° rest corrections.
    upper_arm = joints[0, 18] - joints[0, 16]
    assert np.degrees(np.arccos(-upper_arm[1] / np.linalg.norm(upper_arm))) < 2.0
    thigh = joints[0, 4] - joints[0, 1]
    assert 18.0 < np.degrees(np.arctan2(thigh[0], -thigh[1])) < 22.0


@needs_data
def test_every_shipped_clip_is_retargeted_within_8_degrees(
    cmu_cache: Path, body: BodyModel
) -> None:
    """Acceptance: limb directions of the built-in body vs the BVH's FK, mean < 8° per clip."""
    conventions = builtin_conventions()
    files = sorted((CMU / "train").glob("*.bvh")) + sorted((CMU / "dev").glob("*.bvh"))
    assert len(files) == 23
    target = builtin_target()
    seen, drops = {}, {}
    for path in files:
        motion = read_bvh(path)
        convention = detect_convention(motion.skeleton, conventions, str(path))
        seen[path.name] = convention.name
        chains = resolve_chains(motion.skeleton, convention, str(path))
        mapped = sorted({c[-1] for c in chains if c})
        drivers = [c[-1] if c else 0 for c in chains]  # the limbs use mapped joints only
        glob_r, glob_p = forward_kinematics(motion)
        drop = calibration_frames(glob_r, mapped, motion.fps)
        drops[path.name] = drop
        clip = load_bvh(path, cache_dir=cmu_cache / "bvh", target=target)
        assert clip.fps == 30.0
        frames = drop + np.round(np.arange(clip.num_frames) * motion.fps / 30.0).astype(int)
        joints = _posed_joints(body, clip.poses, clip.trans)
        per_limb, best = _limb_error(joints, glob_p[frames][:, drivers])
        error = per_limb.mean()
        assert error < 8.0, f"{path.name} ({convention.name}): mean limb error {error:.2f}°"
        assert best < 3.0, f"{path.name}: the best global rotation is {best:.2f}°"
        # Feet on the floor: the lowest vertex-free proxy, the ankles/toes, near y = 0.
        feet = joints[:, [7, 8, 10, 11], 1].min(axis=1)
        assert abs(np.percentile(feet, 5) - 0.025) < 0.01
    assert seen["12_01_mb.bvh"] == "mb" and seen["16_01.bvh"] == "asf"
    assert sum(v == "daz" for v in seen.values()) == 21
    assert drops["12_01_mb.bvh"] == 1 and drops["16_01.bvh"] == 0
    assert all(drops[f] in (4, 5) for f in seen if seen[f] == "daz" and "scaled" not in f)
    assert drops["02_01.bvh"] == 5
    assert all(drops[f] in (3, 4) for f in seen if "scaled" in f)


@needs_data
def test_units_are_normalised_by_skeleton_height() -> None:
    """The cm (Daz), cm/128 (scaled Daz) and ASF-unit skeletons all land at metre scale."""
    target = builtin_target()
    for name in ("train/02_01.bvh", "train/60_05_scaled.bvh", "dev/12_01_mb.bvh", "dev/16_01.bvh"):
        clip = load_bvh(CMU / name, target=target, target_fps=None)
        pelvis_height = np.median(clip.trans[:, 1] + target.joints[0, 1])
        assert 0.8 < pelvis_height < 1.05, name  # the built-in pelvis stands 0.93 m high
        speed = np.linalg.norm(np.diff(clip.trans[:, [0, 2]], axis=0), axis=1) * clip.fps
        assert np.median(speed) < 3.0, name  # walks and jumps, not centimetres per second


def test_unknown_skeleton_says_how_to_pass_a_mapping_file(tmp_path: Path) -> None:
    mapping = tmp_path / "map.json"
    joint_map = {n: None for n in SMPL_MAP_NAMES} | {"pelvis": "Pelvis"}
    toy = {"detect": "root 'Pelvis' with child 'Thigh_L'", "map": joint_map}
    mapping.write_text(json.dumps({"toy": toy}))
    path = tmp_path / "odd.bvh"
    path.write_text(TWO_JOINTS)
    with pytest.raises(ValueError, match=r"odd\.bvh.*unknown skeleton.*mapping_file=") as err:
        load_bvh(path, mapping_file=mapping)
    # The message names the joints no convention maps and every convention it tried.
    assert "Joints no convention maps: ['Base', 'Arm']" in str(err.value)
    for name in ("toy", "daz", "mb", "max3ds", "asf", "bandai"):
        assert f"{name} (" in str(err.value)
    with pytest.raises(ValueError, match=r"odd\.bvh.*unknown skeleton.*Tried: .*bandai"):
        load_bvh(path)  # the built-in conventions only


def test_a_user_mapping_file_drives_a_renamed_skeleton(tmp_path: Path, body: BodyModel) -> None:
    path = tmp_path / "mine.bvh"
    path.write_text(_max3ds_bvh(prefix="j_"))
    max3ds = {
        "pelvis": "Hips",
        "left_hip": ["LHipJoint", "LeftHip"],
        "right_hip": ["RHipJoint", "RightHip"],
        "spine1": "lowerback",
        "left_knee": "LeftKnee",
        "right_knee": "RightKnee",
        "spine2": "Chest",
        "left_ankle": "LeftAnkle",
        "right_ankle": "RightAnkle",
        "spine3": "Chest2",
        "left_foot": "LeftToe",
        "right_foot": "RightToe",
        "neck": ["lowerneck", "Neck"],
        "left_collar": "LeftCollar",
        "right_collar": "RightCollar",
        "head": "Head",
        "left_shoulder": "LeftShoulder",
        "right_shoulder": "RightShoulder",
        "left_elbow": "LeftElbow",
        "right_elbow": "RightElbow",
        "left_wrist": "LeftWrist",
        "right_wrist": "RightWrist",
        "left_hand": ["lhand", "LFingers"],
        "right_hand": ["rhand", "RFingers"],
    }
    prefixed = {
        k: [f"j_{x}" for x in v] if isinstance(v, list) else f"j_{v}" for k, v in max3ds.items()
    }
    mapping = tmp_path / "mine.json"
    mapping.write_text(json.dumps({"mine": {"detect": "root 'j_Hips'", "map": prefixed}}))
    clip = load_bvh(path, mapping_file=mapping, target_fps=None, skip_frames=0)
    motion = read_bvh(path)
    convention = load_conventions(mapping)["mine"]
    drivers = [c[-1] for c in resolve_chains(motion.skeleton, convention, str(path))]
    _, bvh_pos = forward_kinematics(motion)
    per_limb, _ = _limb_error(_posed_joints(body, clip.poses, clip.trans), bvh_pos[:, drivers])
    assert per_limb.mean() < 1.5


@needs_data
def test_cache_reload_is_exact_keyed_by_content_and_survives_corruption(tmp_path: Path) -> None:
    src = tmp_path / "02_01.bvh"
    src.write_bytes((CMU / "train" / "02_01.bvh").read_bytes())
    (tmp_path / "smpl_joint_map.json").write_bytes(MAP_FILE.read_bytes())
    cache = tmp_path / "cache"
    first = load_bvh(src, cache_dir=cache)
    entries = list(cache.glob("*.npz"))
    assert len(entries) == 1 and not list(cache.glob("*.tmp"))
    start = time.perf_counter()
    again = load_bvh(src, cache_dir=cache)
    assert time.perf_counter() - start < 0.5
    np.testing.assert_array_equal(first.poses, again.poses)
    np.testing.assert_array_equal(first.trans, again.trans)
    assert (again.name, again.subject, again.fps, again.source) == ("02_01", "2", 30.0, "bvh")
    # New content → new key; a broken entry is recomputed, not trusted.
    src.write_bytes(src.read_bytes().replace(b"57.4159", b"57.4158", 1))
    load_bvh(src, cache_dir=cache)
    assert len(list(cache.glob("*.npz"))) == 2
    entries[0].write_bytes(b"not an npz")
    src.write_bytes((CMU / "train" / "02_01.bvh").read_bytes())
    rebuilt = load_bvh(src, cache_dir=cache)
    np.testing.assert_array_equal(rebuilt.poses, first.poses)
    assert CONVERTER_VERSION


def test_cmu_subject_ids() -> None:
    assert cmu_subject("02_01") == "2"
    assert cmu_subject("60_05_scaled") == "60"
    assert cmu_subject("12_01_mb") == "12"
    assert cmu_subject("walk") == "walk"


def test_resampling_120_to_30_picks_every_fourth_frame_and_slerps_otherwise() -> None:
    from meva.motion.clip import MotionClip

    rng = np.random.default_rng(3)
    poses = rng.normal(scale=0.5, size=(121, 24, 3))
    clip = MotionClip(poses, rng.normal(size=(121, 3)), 120.0, "t", "1", "c")
    down = resample_clip(clip, 30.0)
    assert down.num_frames == 31 and down.fps == 30.0
    np.testing.assert_array_equal(down.poses, clip.poses[::4])
    up = resample_clip(clip, 240.0)
    assert up.num_frames == 241
    mid = Rotation.from_rotvec(up.poses[1].astype(np.float64))
    a, b = (Rotation.from_rotvec(clip.poses[k].astype(np.float64)) for k in (0, 1))
    expected = a * Rotation.from_rotvec(0.5 * (a.inv() * b).as_rotvec())  # geodesic midpoint
    assert np.degrees((mid.inv() * expected).magnitude()).max() < 1e-3
    np.testing.assert_allclose(up.trans[1], 0.5 * (clip.trans[0] + clip.trans[1]), atol=1e-6)


@needs_data
def test_corpus_splits_by_subject(cmu_cache: Path) -> None:
    cfg = OmegaConf.load(ROOT / "conf" / "motion" / "bvh.yaml")
    cfg.root = str(CMU)
    train = load_corpus(cfg, "train", cmu_cache)
    val, test = load_corpus(cfg, "val", cmu_cache), load_corpus(cfg, "test", cmu_cache)
    assert len(train) == 11 and [c.name for c in val] == ["08_01", "08_07", "08_11", "13_11",
                                                          "13_39", "13_42"]  # fmt: skip
    assert [c.name for c in test] == ["02_01", "02_03", "02_04", "07_01", "07_04", "07_12"]
    assert {c.subject for c in train} == {"3", "5", "6", "9", "10", "12", "16", "60", "61"}
    assert all(c.fps == 30.0 for c in train + val + test)
    rule = SubjectSplit(by="hash", val_fraction=0.3, test_fraction=0.3)
    subjects = [str(s) for s in range(200)]
    assigned = [rule.assign(s) for s in subjects]
    assert assigned == [rule.assign(s) for s in subjects]  # deterministic
    shares = {k: assigned.count(k) / 200 for k in ("train", "val", "test")}
    assert all(abs(shares[k] - f) < 0.1 for k, f in (("train", 0.4), ("val", 0.3), ("test", 0.3)))
    assert SubjectSplit(by="subjects", val=["02"], test=[16]).assign("2") == "val"
    with pytest.raises(ValueError, match="two splits"):
        SubjectSplit(by="subjects", val=[1], test=[1])
