"""Report figures: vector SVG, with dense marker clouds drawn as images so the PDF stays fast."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bench.report import DENSE_MARKERS, figure_svg, write_pdf

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
from matplotlib.figure import Figure  # noqa: E402


def _figure(points: int) -> Figure:
    """A ramp's worth of samples as dots, a fitted line through them, labelled axes."""
    figure = Figure(figsize=(6, 3))
    axes = figure.add_subplot()
    x = np.linspace(-2.0, 2.0, points)
    axes.plot(x, 7.0 * x + np.sin(40 * x), ".", ms=1.0, label="clamp torque sensor")
    axes.plot(x, 7.0 * x, "-", label="fitted spring model")
    axes.scatter(x[:10], x[:10])
    axes.set_xlabel("motor 1 angle (mrad)")
    axes.legend()
    return figure


def test_a_dense_marker_cloud_is_an_image_and_everything_else_stays_vector() -> None:
    svg = figure_svg(_figure(3600))
    assert svg.count("<image") == 1
    assert svg.count("<use") < 50          # the ten scatter markers, legend and ticks
    assert "motor 1 angle (mrad)" in svg   # text is still text
    assert "fitted spring model" in svg


def test_a_few_markers_stay_vector() -> None:
    svg = figure_svg(_figure(DENSE_MARKERS))
    assert "<image" not in svg
    assert svg.count("<use") >= DENSE_MARKERS


def test_a_page_with_a_dense_figure_renders_as_pdf(tmp_path: Path) -> None:
    import base64

    svg = figure_svg(_figure(3600))
    uri = "data:image/svg+xml;base64," + base64.b64encode(svg.encode()).decode()
    write_pdf(f"<html><body><img src='{uri}'></body></html>", tmp_path / "page.pdf")
    pdf = (tmp_path / "page.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and b"/Image" in pdf
