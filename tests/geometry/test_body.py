"""The LBS body model on the built-in body: rest pose, kinematics, shape, mesh, joint sets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from meva.geometry.body import COMMON14_SOURCES, BodyModel, BodyOutput, build_body_model
from meva.geometry.builtin_body import builtin_joints, builtin_vertex_mirror, builtin_vertices
from meva.geometry.joints import (
    COMMON14_MIRROR,
    SMPL24_MIRROR,
    SMPL24_NAMES,
    SMPL_PARENTS,
    smpl24_children,
)
from meva.geometry.mirror import mirror_aa, mirror_points, mirror_translation
from meva.geometry.rotations import aa_to_rotmat

TOL64 = 1e-10


@pytest.fixture(scope="module")
def body() -> BodyModel:
    return BodyModel.builtin().double()


@pytest.fixture(scope="module")
def body32() -> BodyModel:
    return BodyModel.builtin()


def _rand(*shape: int, seed: int = 0, scale: float = 0.5) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    return scale * torch.randn(*shape, generator=gen, dtype=torch.float64)


def _bones(joints: torch.Tensor) -> torch.Tensor:
    child = list(range(1, 24))
    return (joints[..., child, :] - joints[..., [SMPL_PARENTS[j] for j in child], :]).norm(dim=-1)


def test_builtin_sizes_and_properties(body32: BodyModel) -> None:
    assert 1000 <= body32.num_vertices <= 5000
    assert body32.faces.dtype == torch.long and body32.faces.shape[1] == 3
    assert body32.parents == SMPL_PARENTS
    assert body32.num_betas == 10
    assert body32.v_template.dtype == torch.float32
    assert not body32.has_posedirs and not body32.has_h36m_regressor
    assert dict(body32.named_buffers())["weights"].shape == (body32.num_vertices, 24)
    assert body32.state_dict() == {}  # derived arrays stay out of checkpoints
    assert BodyModel.builtin().double().faces.dtype == torch.long


def test_builtin_is_deterministic() -> None:
    a, b = BodyModel.builtin(), BodyModel.builtin()
    for (name, x), (_, y) in zip(a.named_buffers(), b.named_buffers(), strict=True):
        assert torch.equal(x, y), name


def test_zero_pose_gives_the_template_joints(body: BodyModel) -> None:
    betas = _rand(3, 10, seed=1)
    zero = torch.zeros(3, 24, 3, dtype=torch.float64)
    out = body(zero, betas)
    for i in range(3):
        design = torch.as_tensor(builtin_joints(betas[i].numpy()))
        assert torch.allclose(out.joints[i], design, atol=TOL64)
        assert torch.allclose(body.joints(zero[i], betas[i]), design, atol=TOL64)
        mesh = torch.as_tensor(builtin_vertices(betas[i].numpy()))
        assert torch.allclose(out.vertices[i], mesh, atol=TOL64)
    template_joints = body.J_regressor @ body.v_template
    assert torch.allclose(body.joints(zero[0]), template_joints, atol=TOL64)


def test_regressor_matches_the_designed_joints_for_every_beta(body: BodyModel) -> None:
    betas = _rand(20, 10, seed=2, scale=2.0)
    regressed = body.J_regressor @ body.rest_vertices(betas)
    for i in range(20):
        assert torch.allclose(regressed[i], torch.as_tensor(builtin_joints(betas[i].numpy())),
                              atol=TOL64)  # fmt: skip
    assert torch.allclose(body.rest_joints(betas), regressed, atol=TOL64)
    assert torch.allclose(regressed[:, 0], torch.zeros(20, 3, dtype=torch.float64), atol=TOL64)


def test_shape_is_linear_in_betas(body: BodyModel) -> None:
    betas = _rand(10, seed=3, scale=2.0)
    assert np.allclose(body.rest_vertices(betas).numpy(), builtin_vertices(betas.numpy()),
                       atol=TOL64)  # fmt: skip


@pytest.mark.parametrize("joint", [0, 1, 4, 9, 12, 16, 18, 21])
def test_rotating_one_joint_moves_exactly_its_subtree(body: BodyModel, joint: int) -> None:
    subtree = set(smpl24_children(joint))
    moving = subtree | {joint}
    base = _rand(24, 3, seed=4)
    turned = base.clone()
    turned[joint] = turned[joint] + torch.tensor([0.5, -0.3, 0.4], dtype=torch.float64)
    a, b = body(base), body(turned)
    for j in range(24):
        moved = (a.joints[j] - b.joints[j]).norm()
        if j in subtree:
            assert moved > 1e-3, SMPL24_NAMES[j]
        else:
            assert moved == 0.0, SMPL24_NAMES[j]
    weight_on_moving = body.weights[:, sorted(moving)].sum(dim=1)
    still = weight_on_moving == 0
    assert still.any() or len(moving) == 24
    assert torch.equal(a.vertices[still], b.vertices[still])
    assert ((a.vertices - b.vertices).norm(dim=-1)[weight_on_moving > 0.5] > 1e-4).all()


@pytest.mark.parametrize("joint", [1, 5, 13, 18])
def test_a_joint_rotation_is_rigid_about_that_joint(body: BodyModel, joint: int) -> None:
    aa = torch.tensor([0.3, 0.7, -0.2], dtype=torch.float64)
    pose = torch.zeros(24, 3, dtype=torch.float64)
    pose[joint] = aa
    out = body(pose)
    rest = body.rest_joints()
    R = aa_to_rotmat(aa)
    centre = rest[joint]
    for j in smpl24_children(joint):
        assert torch.allclose(out.joints[j], centre + R @ (rest[j] - centre), atol=TOL64)
    own_subtree = sorted(set(smpl24_children(joint)) | {joint})
    rigid = body.weights[:, own_subtree].sum(dim=1) > 1 - 1e-12
    expected = centre + (body.v_template[rigid] - centre) @ R.T
    assert rigid.sum() > 10
    assert torch.allclose(out.vertices[rigid], expected, atol=TOL64)


def _reference_joints(body: BodyModel, pose: torch.Tensor) -> torch.Tensor:
    """Joints by 4×4 transforms chained joint by joint, rotations from scipy (independent code)."""
    from scipy.spatial.transform import Rotation

    rest = body.rest_joints().numpy()
    R = Rotation.from_rotvec(pose.numpy().reshape(-1, 3)).as_matrix().reshape(*pose.shape, 3)
    out = np.zeros(pose.shape)
    for n in range(pose.shape[0]):
        chain: list[np.ndarray] = []
        for j, p in enumerate(SMPL_PARENTS):
            local = np.eye(4)
            local[:3, :3] = R[n, j]
            local[:3, 3] = rest[j] - (rest[p] if p >= 0 else 0.0)
            chain.append(local if p < 0 else chain[p] @ local)
            out[n, j] = chain[j][:3, 3]
    return torch.as_tensor(out)


def test_forward_kinematics_matches_a_joint_by_joint_reference(body: BodyModel) -> None:
    pose = _rand(6, 24, 3, seed=30, scale=1.0)
    assert torch.allclose(body.joints(pose), _reference_joints(body, pose), atol=TOL64)


def test_bone_lengths_are_invariant_to_pose(body: BodyModel) -> None:
    betas = _rand(50, 10, seed=5)
    joints = body.joints(_rand(50, 24, 3, seed=6, scale=1.0), betas)
    assert torch.allclose(_bones(joints), _bones(body.rest_joints(betas)), atol=TOL64)


def test_mirrored_pose_mirrors_the_posed_joints(body: BodyModel) -> None:
    pose, betas, transl = _rand(8, 24, 3, seed=7), _rand(8, 10, seed=8), _rand(8, 3, seed=9)
    joints = body.joints(pose, betas, transl)
    mirrored = body.joints(mirror_aa(pose), betas, mirror_translation(transl))
    assert torch.allclose(mirrored, mirror_points(joints, SMPL24_MIRROR), atol=TOL64)
    c14 = body.common14(pose, betas, transl)
    c14_mirrored = body.common14(mirror_aa(pose), betas, mirror_translation(transl))
    assert torch.allclose(c14_mirrored, mirror_points(c14, COMMON14_MIRROR), atol=TOL64)


def test_mirrored_pose_mirrors_the_mesh(body: BodyModel) -> None:
    perm = builtin_vertex_mirror()
    assert sorted(perm.tolist()) == list(range(body.num_vertices))
    assert (perm != np.arange(body.num_vertices)).sum() > body.num_vertices // 2
    pose, betas = _rand(2, 24, 3, seed=10), _rand(2, 10, seed=11)
    vertices = body(pose, betas).vertices
    mirrored = body(mirror_aa(pose), betas).vertices
    assert torch.allclose(mirrored, mirror_points(vertices, perm.tolist()), atol=1e-9)


def test_height_is_human_and_grows_monotonically_with_beta0(body: BodyModel) -> None:
    assert 1.65 < float(body.height()) < 1.75
    for seed in range(3):
        betas = _rand(10, seed=20 + seed, scale=1.0).repeat(13, 1)
        betas[:, 0] = torch.linspace(-3, 3, 13, dtype=torch.float64)
        heights = body.height(betas)
        assert (heights.diff() > 0.01).all(), heights


def _distance(joints: torch.Tensor, a: int, b: int) -> float:
    return float((joints[..., a, :] - joints[..., b, :]).norm())


def _shape_measures(body: BodyModel, betas: torch.Tensor) -> dict[str, float]:
    j = body.rest_joints(betas)
    v = body.rest_vertices(betas)
    f = body.faces
    volume = torch.einsum("ij,ij->i", v[f[:, 0]], torch.cross(v[f[:, 1]], v[f[:, 2]], dim=-1))
    return {
        "leg": _distance(j, 1, 4) + _distance(j, 4, 7),
        "arm": _distance(j, 16, 18) + _distance(j, 18, 20),
        "shoulders": _distance(j, 16, 17),
        "hips": _distance(j, 1, 2),
        "torso": _distance(j, 0, 12),
        "head": float(v[body.headtop_vertex, 1] - j[15, 1]),
        "volume": float(volume.sum() / 6),
    }


@pytest.mark.parametrize(
    ("beta", "grows", "fixed"),
    [
        (1, "volume", "leg"),
        (2, "leg", "arm"),
        (3, "shoulders", "hips"),
        (4, "hips", "shoulders"),
        (5, "arm", "leg"),
        (6, "torso", "leg"),
        (7, "volume", "torso"),
        (8, "volume", "torso"),
        (9, "head", "leg"),
    ],
)
def test_each_shape_coefficient_changes_what_it_names(
    body: BodyModel, beta: int, grows: str, fixed: str
) -> None:
    low, high = torch.zeros(10, dtype=torch.float64), torch.zeros(10, dtype=torch.float64)
    low[beta], high[beta] = -2.0, 2.0
    a, b = _shape_measures(body, low), _shape_measures(body, high)
    assert b[grows] > a[grows] * 1.05, (grows, a[grows], b[grows])
    assert b[fixed] == pytest.approx(a[fixed], rel=1e-9), fixed


def test_skinning_weights_blend_across_adjacent_joints(body: BodyModel) -> None:
    w = body.weights
    assert torch.allclose(w.sum(dim=1), torch.ones(len(w), dtype=torch.float64))
    assert (w >= 0).all()
    nonzero = w > 0
    assert (nonzero.sum(dim=1) == 2).sum() > body.num_vertices // 4
    for v in torch.nonzero(nonzero.sum(dim=1) > 1).flatten().tolist()[::50]:
        joints = torch.nonzero(nonzero[v]).flatten().tolist()
        main = int(w[v].argmax())
        for j in joints:
            assert j == main or SMPL_PARENTS[j] == main or SMPL_PARENTS[main] == j


def test_mesh_is_closed_and_faces_outward(body: BodyModel) -> None:
    f = body.faces.numpy()
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    as_set = {tuple(e) for e in directed.tolist()}
    assert len(as_set) == len(directed)  # no directed edge twice
    assert all((b, a) in as_set for a, b in as_set)  # every edge has its opposite
    v = body.v_template.numpy()
    # every part (connected component) encloses a positive volume: normals point outwards
    per_part = len(f) // 24
    for p in range(24):
        tri = v[f[p * per_part : (p + 1) * per_part]]
        volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6
        assert volume > 1e-5, SMPL24_NAMES[p]


def test_axis_angle_and_matrix_poses_agree(body: BodyModel) -> None:
    pose = _rand(4, 24, 3, seed=12)
    a, b = body(pose), body(aa_to_rotmat(pose))
    assert torch.allclose(a.vertices, b.vertices, atol=TOL64)
    assert torch.allclose(body.joints(pose), body.joints(aa_to_rotmat(pose)), atol=TOL64)


def test_transl_moves_every_vertex_and_joint(body: BodyModel) -> None:
    pose, transl = _rand(3, 24, 3, seed=13), _rand(3, 3, seed=14)
    a, b = body(pose), body(pose, transl=transl)
    assert torch.allclose(b.vertices - a.vertices, transl[:, None].expand_as(a.vertices))
    assert torch.allclose(b.joints - a.joints, transl[:, None].expand_as(a.joints))
    assert torch.allclose(body.joints(pose, transl=transl), b.joints, atol=TOL64)


def test_leading_shapes_broadcast(body: BodyModel) -> None:
    pose, betas = _rand(2, 5, 24, 3, seed=15), _rand(2, 1, 10, seed=16)
    out = body(pose, betas)
    assert isinstance(out, BodyOutput)
    assert out.vertices.shape == (2, 5, body.num_vertices, 3) and out.joints.shape == (2, 5, 24, 3)
    assert body.common14(pose, betas).shape == (2, 5, 14, 3)
    single = body(pose[1, 3], betas[1, 0])
    assert torch.allclose(out.vertices[1, 3], single.vertices, atol=TOL64)
    assert torch.allclose(body.joints(pose, betas)[1, 3], single.joints, atol=TOL64)


def test_joints_fast_path_equals_the_full_forward(body: BodyModel) -> None:
    pose, betas, transl = _rand(6, 24, 3, seed=17), _rand(6, 10, seed=18), _rand(6, 3, seed=19)
    assert torch.allclose(body.joints(pose, betas, transl), body(pose, betas, transl).joints)


def test_common14_builtin_definitions(body: BodyModel) -> None:
    pose, betas = _rand(5, 24, 3, seed=21), _rand(5, 10, seed=22)
    out = body(pose, betas)
    c14 = body.common14(pose, betas)
    extended = torch.cat([out.joints, out.vertices[:, [body.headtop_vertex]]], dim=1)
    # the head-top vertex is skinned to the head alone, so the rigid point equals the vertex
    assert float(body.weights[body.headtop_vertex, 15]) == 1.0
    assert torch.allclose(c14, extended[:, list(COMMON14_SOURCES)], atol=TOL64)
    assert torch.allclose(c14[:, 0], out.joints[:, 8]) and torch.allclose(
        c14[:, 2], out.joints[:, 2]
    )
    assert torch.allclose(c14[:, 3], out.joints[:, 1]) and torch.allclose(
        c14[:, 12], out.joints[:, 12]
    )
    head_top_rest = body.rest_vertices(betas)[:, body.headtop_vertex]
    assert torch.allclose(head_top_rest[:, 1], body.rest_vertices(betas)[..., 1].amax(dim=-1))


def test_h36m17_needs_a_regressor_file(body32: BodyModel) -> None:
    with pytest.raises(ValueError, match="H36M joint regressor"):
        body32.h36m17(torch.zeros(24, 3))


def test_gradients_flow_and_match_finite_differences(body: BodyModel) -> None:
    pose = _rand(2, 24, 3, seed=23).requires_grad_()
    betas = _rand(2, 10, seed=24).requires_grad_()
    transl = _rand(2, 3, seed=25).requires_grad_()
    inputs = (pose, betas, transl)
    # fast mode checks a random projection of the Jacobian against finite differences
    assert torch.autograd.gradcheck(body.joints, inputs, fast_mode=True)
    assert torch.autograd.gradcheck(body.common14, inputs, fast_mode=True)
    assert torch.autograd.gradcheck(lambda *x: body(*x).vertices, inputs, fast_mode=True)
    loss = body(pose, betas, transl).vertices.square().sum() + body.joints(pose).sum()
    loss.backward()
    assert all(x.grad is not None and x.grad.abs().sum() > 0 for x in inputs)
    zero = torch.zeros(24, 3, dtype=torch.float64, requires_grad=True)  # Rodrigues' 0/0 point
    body(zero).vertices.sum().backward()
    assert torch.isfinite(zero.grad).all() and zero.grad.abs().sum() > 0


def test_float32_matches_float64(body: BodyModel, body32: BodyModel) -> None:
    pose, betas = _rand(10, 24, 3, seed=26), _rand(10, 10, seed=27)
    a = body32(pose.float(), betas.float())
    b = body(pose, betas)
    assert (a.vertices.double() - b.vertices).abs().max() < 1e-5


@pytest.mark.parametrize(
    ("pose", "match"),
    [
        (torch.zeros(2, 72), r"pose: expected axis-angle \(\.\.\., 24, 3\) or rotation matrices"),
        (torch.zeros(2, 23, 3), r"pose: expected axis-angle"),
        (torch.zeros(2, 24, 3, 4), r"pose: expected axis-angle"),
        (torch.full((2, 24, 3), float("nan")), "pose: contains NaN"),
        (torch.full((24, 3, 3), float("inf")), "pose: contains NaN or infinite"),
    ],
)
def test_bad_pose_is_rejected(body32: BodyModel, pose: torch.Tensor, match: str) -> None:
    for method in (body32.forward, body32.joints, body32.common14):
        with pytest.raises(ValueError, match=match):
            method(pose)


def test_bad_types_betas_and_transl_are_rejected(body32: BodyModel) -> None:
    pose = torch.zeros(2, 24, 3)
    with pytest.raises(TypeError, match=r"pose: expected a torch\.Tensor, got ndarray"):
        body32.joints(np.zeros((2, 24, 3)))
    with pytest.raises(TypeError, match=r"pose: dtype torch\.float64 does not match"):
        body32.joints(pose.double())
    with pytest.raises(TypeError, match=r"pose: dtype torch\.int64 does not match"):
        body32.joints(torch.zeros(2, 24, 3, dtype=torch.long))
    with pytest.raises(ValueError, match=r"betas: expected shape \(\.\.\., 10\), got \(2, 9\)"):
        body32(pose, torch.zeros(2, 9))
    with pytest.raises(ValueError, match="betas: contains NaN"):
        body32.joints(pose, torch.full((2, 10), float("nan")))
    with pytest.raises(ValueError, match=r"transl: expected shape \(\.\.\., 3\), got \(2, 2\)"):
        body32.joints(pose, transl=torch.zeros(2, 2))
    with pytest.raises(
        ValueError, match=r"leading shapes do not broadcast: pose \(2,\), betas \(3,\)"
    ):
        body32.joints(pose, torch.zeros(3, 10))
    with pytest.raises(ValueError, match=r"betas: expected shape"):
        body32.rest_joints(torch.zeros(11))


def test_build_body_model_from_config_values(tmp_path: Path) -> None:
    assert build_body_model("builtin").source == "builtin"
    with pytest.raises(
        ValueError, match=r"body\.source: expected 'builtin' or 'file', got 'smplx'"
    ):
        build_body_model("smplx")
    with pytest.raises(ValueError, match=r"body\.model_path: required"):
        build_body_model("file")
    with pytest.raises(ValueError, match=r"body\.source=builtin takes no files"):
        build_body_model("builtin", model_path="x.pkl")
    missing = tmp_path / "SMPL_NEUTRAL.pkl"
    with pytest.raises(FileNotFoundError, match=r"SMPL model file not found: .*SMPL_NEUTRAL\.pkl"):
        build_body_model("file", model_path=str(missing))
