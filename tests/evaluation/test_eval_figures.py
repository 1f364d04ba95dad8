"""The per-frame acceleration-error figure is written as a valid PNG."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.image import imread

from meva.evaluation.figures import plot_accel_error_over_time
from meva.evaluation.windows import plan_windows


def test_accel_error_figure_is_a_png(tmp_path) -> None:
    rng = np.random.default_rng(0)
    plan = plan_windows(300, 90, 0, "none")
    curve = np.abs(rng.normal(size=298))
    curve[np.array(plan.seams) - 1] += 20.0  # spikes at the seams, as the paper's Fig. 1
    path = plot_accel_error_over_time(
        {"none": curve, "cut": curve * 0.5}, tmp_path / "fig" / "accel.png", seams=plan.seams,
        fps=30.0,
    )  # fmt: skip
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = imread(path)
    assert image.shape[0] > 100 and image.shape[1] > 300
    assert image.std() > 0.01  # something was drawn


def test_figure_arguments_are_checked(tmp_path) -> None:
    with pytest.raises(ValueError, match=r"\.png"):
        plot_accel_error_over_time({"a": np.ones(5)}, tmp_path / "a.jpg")
    with pytest.raises(ValueError, match="at least one"):
        plot_accel_error_over_time({}, tmp_path / "a.png")
    with pytest.raises(ValueError, match="1-D"):
        plot_accel_error_over_time({"a": np.ones((2, 2))}, tmp_path / "a.png")
