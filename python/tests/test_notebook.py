"""What a notebook shows: a Spec's automaton (SVG through Graphviz, else text, never an
error) and specc.plot's pictures of plans, closed loops and sweeps."""

import shutil

import numpy as np
import pytest

import specc
import specc._display
from conftest import EXAMPLES


def test_specs_show_their_automaton_as_svg_when_dot_is_there(phi1, phi2):
    for spec in (phi1, phi2):
        html = spec._repr_html_()
        svg = spec._repr_svg_()
        if shutil.which("dot"):
            assert svg.startswith("<svg") and svg.rstrip().endswith("</svg>")
            assert "<svg" in html and "<pre>" not in html
            # Guards by name, as the DOT output writes them.
            assert all(name in svg for name in ("red", "green")), "region names on the edges"
        else:
            assert svg is None and "<pre>" in html


def test_without_dot_the_text_form_is_shown(phi2, monkeypatch):
    monkeypatch.setenv("PATH", "")
    assert phi2._repr_svg_() is None
    html = phi2._repr_html_()
    assert "dot is not installed" in html and "<pre>" in html
    assert "spec phi2:" in html and "&lt;" not in html.split("<pre>")[0]


def test_a_large_automaton_is_shown_as_text(phi1, monkeypatch):
    monkeypatch.setattr(specc._display, "MOST_EDGES", 10)
    monkeypatch.setattr(specc._display, "MOST_TEXT_LINES", 5)
    assert phi1._repr_svg_() is None
    html = phi1._repr_html_()
    assert f"{phi1.num_transitions} transitions: more than the 10 drawn" in html
    assert "more lines: Spec.to_text() has them all" in html


def test_a_failing_dot_is_text_too(phi1, monkeypatch, tmp_path):
    fake = tmp_path / "dot"
    fake.write_text("#!/bin/sh\necho broken >&2\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert phi1._repr_svg_() is None
    assert "dot failed (broken)" in phi1._repr_html_()


def test_regions_are_the_preds_boxes_and_balls(phi1):
    regions = {r["name"]: r for r in phi1.regions()}
    assert regions["red"] == {"name": "red", "kind": "box", "bounds": {"x": (0.0, 0.9), "y": (-1.0, -0.5)}}
    assert regions["blue"] == {"name": "blue", "kind": "ball", "centre": {"x": 0.0, "y": 0.0}, "radius": 0.4}
    assert set(regions) == {"red", "green", "goal", "blue"}


matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")


def png(ax, path):
    ax.figure.savefig(path, dpi=60)
    matplotlib.pyplot.close(ax.figure)
    assert path.stat().st_size > 5000, "a picture, not an empty canvas"
    return path


def test_a_plan_and_a_closed_loop_are_drawn_over_their_regions(tmp_path):
    plan = specc.plan(EXAMPLES / "phi2.toml")
    ax = specc.plot(plan)
    assert len(ax.patches) == len(plan["regions"]) == 4, "every region drawn"
    line = ax.lines[0].get_xydata()
    np.testing.assert_array_equal(line, plan["states"][:, :2])
    assert ax.get_title() == "phi2 (plan): satisfied"
    png(ax, tmp_path / "plan.png")
    closed = specc.mpc(EXAMPLES / "phi1-mpc.toml")
    ax = specc.plot(closed, title="phi1, receding horizon")
    assert ax.lines[0].get_label() == "closed loop" and ax.get_title() == "phi1, receding horizon"
    png(ax, tmp_path / "mpc.png")


def test_three_components_draw_in_3d(tmp_path):
    drone = specc.plan(EXAMPLES / "drone.toml")
    ax = specc.plot(drone, components=("x", "y", "z"))
    assert ax.name == "3d" and len(ax.collections) >= 4
    png(ax, tmp_path / "drone.png")
    flat = specc.plot(drone, components=("x", "z"))  # a projection
    assert flat.get_xlabel() == "x" and flat.get_ylabel() == "z"
    png(flat, tmp_path / "drone-xz.png")


def test_a_sweep_is_drawn_as_its_starts(tmp_path):
    starts = np.array([[-1.5, -1.5], [0.0, 0.0], [1.5, 1.5]])
    result = specc.sweep(EXAMPLES / "phi1.toml", starts)
    ax = specc.plot(result)
    labels = [c.get_label() for c in ax.collections]
    assert "satisfied" in labels and "not satisfied" in labels
    png(ax, tmp_path / "sweep.png")


def test_plot_names_what_it_cannot_draw(phi1):
    plan = specc.plan(EXAMPLES / "phi2.toml")
    with pytest.raises(ValueError, match="no component 'w'"):
        specc.plot(plan, components=("x", "w"))
    with pytest.raises(TypeError, match="specc.plot draws what"):
        specc.plot([1, 2, 3])
    with pytest.raises(ValueError, match="the spec's state"):
        specc.plot(plan, spec=phi1)  # phi2's five components against phi1's two
