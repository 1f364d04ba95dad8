"""Rotation conversions against scipy's Rotation (the oracle), round trips and edge angles."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from meva.geometry import rotations as rot

TOL = {torch.float32: 1e-5, torch.float64: 1e-10}


def _random_aa(n: int, rng: np.random.Generator) -> np.ndarray:
    """Random axis-angles including angles within 1e-6 of 0 and of π, and exact 0."""
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = rng.uniform(0.0, np.pi, size=n)
    angle[:50] = rng.uniform(0.0, 1e-6, size=50)
    angle[50:100] = np.pi - rng.uniform(0.0, 1e-6, size=50)
    angle[100] = 0.0
    angle[101] = np.pi
    return axis * angle[:, None]


@pytest.fixture(scope="module")
def aa64() -> np.ndarray:
    return _random_aa(10_000, np.random.default_rng(0))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_aa_to_rotmat_matches_scipy(aa64: np.ndarray, dtype: torch.dtype) -> None:
    R = rot.aa_to_rotmat(torch.tensor(aa64, dtype=dtype))
    expected = Rotation.from_rotvec(aa64).as_matrix()
    assert np.abs(R.double().numpy() - expected).max() <= TOL[dtype]


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_rotmat_to_quat_matches_scipy(aa64: np.ndarray, dtype: torch.dtype) -> None:
    mats = Rotation.from_rotvec(aa64).as_matrix()
    q = rot.rotmat_to_quat(torch.tensor(mats, dtype=dtype)).double().numpy()
    q_sp = Rotation.from_matrix(mats).as_quat(scalar_first=True)
    # q and −q are the same rotation: compare up to sign.
    err = np.minimum(np.abs(q - q_sp).max(axis=1), np.abs(q + q_sp).max(axis=1))
    assert err.max() <= TOL[dtype]
    assert (q[:, 0] >= 0).all()


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_round_trips(aa64: np.ndarray, dtype: torch.dtype) -> None:
    aa = torch.tensor(aa64, dtype=dtype)
    R = rot.aa_to_rotmat(aa)
    tol = TOL[dtype]
    # Compare rotations as matrices: near π, aa and −aa are the same rotation.
    assert (rot.aa_to_rotmat(rot.rotmat_to_aa(R)) - R).abs().max() <= tol
    assert (rot.quat_to_rotmat(rot.rotmat_to_quat(R)) - R).abs().max() <= tol
    assert (rot.rot6d_to_rotmat(rot.rotmat_to_rot6d(R)) - R).abs().max() <= tol
    assert (rot.aa_to_rotmat(rot.quat_to_aa(rot.aa_to_quat(aa))) - R).abs().max() <= tol
    assert (rot.aa_to_rotmat(rot.rot6d_to_aa(rot.aa_to_rot6d(aa))) - R).abs().max() <= tol


def test_rotmat_to_aa_matches_scipy_away_from_pi(aa64: np.ndarray) -> None:
    keep = np.linalg.norm(aa64, axis=1) < np.pi - 1e-3
    mats = Rotation.from_rotvec(aa64[keep]).as_matrix()
    aa = rot.rotmat_to_aa(torch.tensor(mats)).numpy()
    assert np.abs(aa - Rotation.from_matrix(mats).as_rotvec()).max() <= 1e-10


def test_near_pi_angle_is_kept(aa64: np.ndarray) -> None:
    mats = Rotation.from_rotvec(aa64[50:102]).as_matrix()
    angles = np.linalg.norm(rot.rotmat_to_aa(torch.tensor(mats)).numpy(), axis=1)
    assert np.abs(angles - np.linalg.norm(aa64[50:102], axis=1)).max() <= 1e-9


def test_rot6d_layout_is_column_major() -> None:
    R = torch.tensor(Rotation.from_rotvec([0.3, -0.5, 0.9]).as_matrix())
    six = rot.rotmat_to_rot6d(R)
    assert torch.equal(six, torch.stack([R[0, 0], R[1, 0], R[2, 0], R[0, 1], R[1, 1], R[2, 1]]))


def test_spin_layout_adapter_differs_and_inverts() -> None:
    R = torch.tensor(Rotation.from_rotvec([[0.3, -0.5, 0.9]]).as_matrix())
    spin = torch.stack(
        [R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 0], R[:, 2, 1]], dim=-1
    )
    canonical = rot.rot6d_spin_to_canonical(spin)
    assert torch.allclose(rot.rot6d_to_rotmat(canonical), R, atol=1e-12)
    # Reading the SPIN layout as if it were canonical gives a different rotation.
    assert not torch.allclose(rot.rot6d_to_rotmat(spin), R, atol=1e-3)
    assert torch.equal(rot.rot6d_canonical_to_spin(canonical), spin)


def test_gram_schmidt_of_arbitrary_6d_is_a_rotation() -> None:
    x = torch.randn(100, 6, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    R = rot.rot6d_to_rotmat(x)
    eye = torch.eye(3, dtype=torch.float64).expand(100, 3, 3)
    assert torch.allclose(R @ R.transpose(-1, -2), eye, atol=1e-12)
    assert torch.allclose(torch.linalg.det(R), torch.ones(100, dtype=torch.float64))
    # First column is the normalised first half.
    assert torch.allclose(R[..., 0], x[:, :3] / x[:, :3].norm(dim=-1, keepdim=True))


@pytest.mark.parametrize("shape", [(), (7,), (2, 5)])
def test_batch_shapes(shape: tuple[int, ...]) -> None:
    aa = torch.randn(*shape, 3, generator=torch.Generator().manual_seed(2))
    assert rot.aa_to_rotmat(aa).shape == (*shape, 3, 3)
    assert rot.aa_to_quat(aa).shape == (*shape, 4)
    assert rot.aa_to_rot6d(aa).shape == (*shape, 6)
    assert rot.rot6d_to_aa(rot.aa_to_rot6d(aa)).shape == (*shape, 3)


@pytest.mark.parametrize("angle", [0.0, 1e-7, np.pi - 1e-6])
def test_gradients_are_finite(angle: float) -> None:
    aa = torch.tensor([angle, 0.0, 0.0], dtype=torch.float64, requires_grad=True)
    loss = rot.aa_to_rotmat(aa).sum() + rot.aa_to_quat(aa).sum()
    (grad,) = torch.autograd.grad(loss, aa)
    assert torch.isfinite(grad).all()
    six = rot.aa_to_rot6d(aa.detach()).requires_grad_(True)
    (grad6,) = torch.autograd.grad(rot.rot6d_to_rotmat(six).sum(), six)
    assert torch.isfinite(grad6).all()


def test_slerp_matches_scipy_slerp() -> None:
    from scipy.spatial.transform import Slerp

    rng = np.random.default_rng(3)
    r = Rotation.random(2, random_state=4)
    ts = rng.uniform(0, 1, size=20)
    expected = Slerp([0, 1], r)(ts).as_matrix()
    q = torch.tensor(r.as_quat(scalar_first=True))
    out = rot.quat_slerp(q[0].expand(20, 4), q[1].expand(20, 4), torch.tensor(ts))
    assert np.abs(rot.quat_to_rotmat(out).numpy() - expected).max() <= 1e-10


def test_slerp_takes_shortest_arc_and_handles_equal_inputs() -> None:
    q = rot.aa_to_quat(torch.tensor([0.0, 0.4, 0.0], dtype=torch.float64))
    mid = rot.quat_slerp(q, -q, 0.5)  # −q is the same rotation: the midpoint is q itself
    assert torch.allclose(rot.quat_to_rotmat(mid), rot.quat_to_rotmat(q), atol=1e-12)
    a = rot.aa_to_quat(torch.tensor([0.0, 0.0, 0.0], dtype=torch.float64))
    b = rot.aa_to_quat(torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64))
    half = rot.quat_to_aa(rot.quat_slerp(a, b, 0.5))
    assert torch.allclose(half, torch.tensor([0.0, 0.0, 0.5], dtype=torch.float64), atol=1e-12)


def test_quat_fix_continuity_removes_sign_flips() -> None:
    aa = torch.linspace(0, 3.0, 50, dtype=torch.float64)[:, None] * torch.tensor([0.0, 1.0, 0.0])
    q = rot.aa_to_quat(aa)
    flipped = q * torch.where(torch.arange(50) % 3 == 0, -1.0, 1.0)[:, None].double()
    fixed = rot.quat_fix_continuity(flipped, dim=0)
    assert ((fixed[1:] * fixed[:-1]).sum(-1) > 0).all()
    assert torch.allclose(rot.quat_to_rotmat(fixed), rot.quat_to_rotmat(q), atol=1e-12)


def test_bad_input_names_the_argument() -> None:
    with pytest.raises(ValueError, match=r"aa: expected shape \(\.\.\., 3\)"):
        rot.aa_to_rotmat(torch.zeros(4, 2))
    with pytest.raises(ValueError, match="rot6d"):
        rot.rot6d_to_rotmat(torch.zeros(4, 5))
    with pytest.raises(TypeError, match="rotmat"):
        rot.rotmat_to_quat(np.eye(3))
