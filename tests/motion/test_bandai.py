"""Compressed BVH files and the Bandai-Namco convention (the fifth built-in skeleton).

The retargeting acceptance test poses the built-in body with 24 Bandai clips (12 from each
dataset) and compares its limb directions with the BVH's own forward kinematics, as the CMU
test in ``test_bvh.py`` does.
"""

from __future__ import annotations

import bz2
import gzip
import json
import lzma
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_bvh import LIMBS, _limb_error, _max3ds_bvh, _posed_joints

from meva.geometry.body import BodyModel
from meva.motion.bvh import bvh_stem, forward_kinematics, is_bvh_file, read_bvh
from meva.motion.retarget import (
    SMPL_MAP_NAMES,
    builtin_conventions,
    builtin_target,
    calibration_frames,
    detect_convention,
    load_bvh,
    resolve_chains,
)

ROOT = Path(__file__).resolve().parents[2]
BANDAI = ROOT / ".." / "shared" / "data" / "bandai_namco"
needs_bandai = pytest.mark.skipif(
    not (BANDAI / "dataset-1" / "data").is_dir(),
    reason="../shared/data/bandai_namco is absent (real Bandai-Namco clips)",
)
COMPRESSORS = {".xz": lzma.compress, ".gz": gzip.compress, ".bz2": bz2.compress}


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return BodyModel.builtin().double()


def _bandai_sample(per_dataset: int = 12) -> list[Path]:
    """Every n-th clip of each dataset, so contents, styles and takes are all represented."""
    out = []
    for dataset in ("dataset-1", "dataset-2"):
        files = sorted((BANDAI / dataset / "data").glob("*.bvh.xz"))
        step = max(1, len(files) // per_dataset)
        out += files[::step][:per_dataset]
    return out


@pytest.mark.parametrize("suffix", sorted(COMPRESSORS))
def test_compressed_files_read_like_plain_ones_and_share_the_cache(
    tmp_path: Path, suffix: str
) -> None:
    text = _max3ds_bvh(frames=20)
    plain = tmp_path / "plain" / "131_01.bvh"
    plain.parent.mkdir()
    plain.write_text(text)
    packed = tmp_path / f"131_01.bvh{suffix}"
    packed.write_bytes(COMPRESSORS[suffix](text.encode()))
    assert is_bvh_file(packed) and bvh_stem(packed) == "131_01"
    np.testing.assert_array_equal(read_bvh(packed).values, read_bvh(plain).values)
    cache = tmp_path / "cache"
    clip = load_bvh(packed, cache_dir=cache, skip_frames=0)
    assert (clip.name, clip.subject) == ("131_01", "131")
    reference = load_bvh(plain, skip_frames=0)
    np.testing.assert_array_equal(clip.poses, reference.poses)
    assert len(list(cache.glob("*.npz"))) == 1
    again = load_bvh(packed, cache_dir=cache, skip_frames=0)  # a cache hit: no new entry
    np.testing.assert_array_equal(again.poses, clip.poses)
    assert len(list(cache.glob("*.npz"))) == 1


@pytest.mark.parametrize("suffix", sorted(COMPRESSORS))
def test_a_truncated_or_corrupt_archive_names_the_file(tmp_path: Path, suffix: str) -> None:
    data = COMPRESSORS[suffix](_max3ds_bvh(frames=20).encode())
    cut = tmp_path / f"cut.bvh{suffix}"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=rf"cut\.bvh\{suffix}: truncated or corrupt"):
        load_bvh(cut)
    junk = tmp_path / f"junk.bvh{suffix}"
    junk.write_bytes(b"this is not an archive at all" * 10)
    with pytest.raises(ValueError, match=rf"junk\.bvh\{suffix}: truncated or corrupt"):
        read_bvh(junk)


SIX_CHANNELS = """HIERARCHY
ROOT joint_Root
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Hips
  {
    OFFSET 0 90 0
    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
    JOINT Leg
    {
      OFFSET 10 0 0
      CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 0 0
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
1 2 3 0 0 0 5 91 -7 90 0 0 10 0 0 0 0 0
1 2 3 0 0 0 6 92 -8 90 0 0 20 0 0 0 0 0
"""


def test_every_joint_s_position_channels_are_honoured() -> None:
    """Bandai's layout: 6 channels on every joint. The root's and Hips' position channels place
    them (Hips relative to the root, replacing its OFFSET); a limb's position channels replace
    its OFFSET too (constant in the real files, changed here to see that they are read)."""
    from meva.motion.bvh import parse_bvh

    motion = parse_bvh(SIX_CHANNELS, "six.bvh")
    _, pos = forward_kinematics(motion)
    np.testing.assert_allclose(pos[:, 1], [[6, 93, -4], [7, 94, -5]], atol=1e-9)
    # Hips turned 90° about z: the leg's x offset (10, then 20 from its channel) points along +y.
    np.testing.assert_allclose(pos[:, 2], [[6, 103, -4], [7, 114, -5]], atol=1e-9)


@needs_bandai
def test_bandai_clips_are_detected_and_retargeted_within_2_degrees(body: BodyModel) -> None:
    """Acceptance: limb directions vs the BVH's FK, mean ≤ 2° per clip, 24 clips of both sets;
    knees flex about SMPL's +x (a rest alignment with the wrong twist bends them about -x)."""
    files = _bandai_sample()
    assert len(files) == 24 and {f.name.split("_")[0] for f in files} == {"dataset-1", "dataset-2"}
    conventions = builtin_conventions()
    for path in files:
        motion = read_bvh(path)
        assert motion.fps == 30.0
        convention = detect_convention(motion.skeleton, conventions, str(path))
        assert convention.name == "bandai"
        chains = resolve_chains(motion.skeleton, convention, str(path))
        drivers = [c[-1] if c else 0 for c in chains]
        _, glob_p = forward_kinematics(motion)
        clip = load_bvh(path)  # post-processed clips: every frame is kept
        assert (clip.num_frames, clip.fps) == (motion.num_frames, 30.0)
        joints = _posed_joints(body, clip.poses, clip.trans)
        per_limb, best = _limb_error(joints, glob_p[:, drivers])
        assert per_limb.mean() <= 2.0, f"{path.name}: mean limb error {per_limb.mean():.2f}°"
        assert best < 1.5, f"{path.name}: the best global rotation is {best:.2f}°"
        limbs = dict(zip(LIMBS, per_limb, strict=True))
        assert max(v for k, v in limbs.items() if k != (0, 9)) < 1.0  # bone to bone
        knees = Rotation.from_rotvec(clip.poses[:, [4, 5]].reshape(-1, 3).astype(float))
        angle = knees.magnitude()
        bent = angle > np.radians(20)
        if bent.any():
            axes = knees.as_rotvec()[bent] / angle[bent, None]
            assert axes[:, 0].mean() > 0.9, f"{path.name}: knees bend about {axes.mean(0)}"
        # Metres and feet on the floor (cm in the file; the built-in pelvis stands 0.93 m high).
        pelvis_height = np.median(clip.trans[:, 1] + builtin_target().joints[0, 1])
        assert 0.85 < pelvis_height < 1.02, path.name
        feet = joints[:, [7, 8, 10, 11], 1].min(axis=1)
        assert abs(np.percentile(feet, 5) - 0.025) < 0.01, path.name


@needs_bandai
def test_the_bandai_t_pose_frames_put_a_standing_frame_upright(body: BodyModel) -> None:
    """A standing frame poses the SMPL body upright and facing its walking direction: the
    rest frames fix the twist the all-zero pose (every bone along one axis) leaves open."""
    clip = load_bvh(BANDAI / "dataset-2" / "data" / "dataset-2_walk_normal_001.bvh.xz")
    joints = _posed_joints(body, clip.poses, clip.trans)
    spine = joints[:, 12] - joints[:, 0]
    assert np.degrees(np.arccos(spine[:, 1] / np.linalg.norm(spine, axis=1))).mean() < 15.0
    left = joints[:, 1] - joints[:, 2]  # right hip → left hip
    facing = np.cross(left, [0.0, 1.0, 0.0])  # +Z of a body facing forward
    walked = clip.trans[-1] - clip.trans[0]
    walked[1] = 0.0
    cos = facing.mean(0) @ walked / np.linalg.norm(facing.mean(0)) / np.linalg.norm(walked)
    assert cos > 0.9  # walks forwards, not backwards


@needs_bandai
def test_bandai_keeps_every_frame_where_the_calibration_detector_would_drop_some() -> None:
    """The CMU calibration detector misfires on some Bandai clips (a fast start); the Bandai
    convention turns it off, so those clips keep their first frames."""
    path = BANDAI / "dataset-1" / "data" / "dataset-1_run_active_001.bvh.xz"
    motion = read_bvh(path)
    convention = builtin_conventions()["bandai"]
    assert not convention.calibration_frames
    chains = resolve_chains(motion.skeleton, convention, str(path))
    glob_r, _ = forward_kinematics(motion)
    assert calibration_frames(glob_r, sorted({c[-1] for c in chains if c}), 30.0) == 3
    assert load_bvh(path, target_fps=None).num_frames == motion.num_frames


@needs_bandai
def test_a_user_mapping_file_wins_over_the_built_in_conventions(tmp_path: Path) -> None:
    path = BANDAI / "dataset-1" / "data" / "dataset-1_bow_active_001.bvh.xz"
    builtin = json.loads(
        (ROOT / "src" / "meva" / "motion" / "skeleton_conventions.json").read_text()
    )["bandai"]
    mine = dict(builtin, map=dict(builtin["map"], left_wrist=None, right_wrist=None))
    mapping = tmp_path / "mine.json"
    mapping.write_text(json.dumps({"mine": mine}))
    default, user = load_bvh(path), load_bvh(path, mapping_file=mapping)
    assert np.abs(default.poses[:, 20:22]).max() > 0.05  # the built-in maps the wrists
    np.testing.assert_array_equal(user.poses[:, 20:22], 0.0)  # "mine" matched first
    np.testing.assert_allclose(user.poses[:, :20], default.poses[:, :20], atol=1e-6)
    assert SMPL_MAP_NAMES[20:22] == ("left_wrist", "right_wrist")
