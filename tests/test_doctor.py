"""The environment diagnosis: versions, working offscreen backend, extras, render timing, report."""

from __future__ import annotations

import numpy as np
import pytest

from wallbench.tools.doctor import EXTRAS, WIDTH, diagnose, format_report, hold_action

SECTIONS = ("Versions", "Offscreen rendering", "Optional extras", "Render timing")


@pytest.fixture(scope="module")
def report() -> dict:
    return diagnose(timing_steps=10)


def test_report_has_every_section(report):
    assert set(report) >= {"ok", "versions", "mujoco_gl", "backends", "backend", "install", "extras", "render"}
    assert set(report["versions"]) == {"python", "wallbench", "mujoco", "numpy", "gymnasium"}
    assert all(report["versions"].values())
    lines = format_report(report)
    for section in SECTIONS:
        assert section in lines
    assert lines[-1].startswith("OK")


def test_the_working_backend_is_found(report):
    assert report["ok"]
    assert report["backends"]["egl"]["ok"] and report["backends"]["egl"]["error"] is None
    assert report["backends"]["egl"]["nonblank"]
    assert report["backend"] == "egl" == report["mujoco_gl"]  # the tests render with EGL
    assert report["install"] == []


def test_render_timing_is_measured(report):
    render = report["render"]
    assert render["ok"] and render["where"] == "in-process" and render["backend"] == "egl"
    assert render["cameras"] == ["face_view", "left_wrist_view", "right_wrist_view"]
    assert render["image_size"] == 224 and render["steps"] == 10
    assert 0 < render["steps_per_s"] < 10_000
    assert render["median_step_ms"] == pytest.approx(1000.0 / render["steps_per_s"])
    assert any("rendered steps/s" in line for line in format_report(report))


def test_extras_are_reported_with_versions_or_not_installed(report):
    lines = format_report(report)
    assert [module for module, _, _ in EXTRAS] == list(report["extras"])
    for module, info in report["extras"].items():
        (line,) = [line for line in lines if line.split()[:1] == [module]]
        if info["installed"]:
            assert info["version"] and info["version"] in line
        else:
            assert info["version"] is None and "not installed" in line
    assert report["extras"]["imageio"]["installed"]  # a core dependency


def test_report_lines_fit_80_columns(report):
    assert all(len(line) <= WIDTH for line in format_report(report))


def test_no_working_backend_says_what_to_install():
    d = diagnose(timing=False, backends=("nonesuch",))
    assert not d["ok"] and d["backend"] is None and d["render"] is None
    assert "nonesuch" in d["backends"]["nonesuch"]["error"]
    lines = format_report(d)
    assert all(len(line) <= WIDTH for line in lines)
    text = "\n".join(lines)
    assert "run as root or with sudo" in text
    assert "libegl1 libegl-mesa0 libgl1-mesa-dri" in text and "libosmesa6" in text
    assert lines[-1].startswith("PROBLEM")


def test_a_broken_mujoco_gl_is_timed_in_a_subprocess_with_a_working_backend(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "nonesuch")  # this process's mujoco is already bound to EGL
    d = diagnose(timing_steps=3, image_size=64, backends=("egl",))
    assert d["ok"] and d["backend"] == "egl" and d["mujoco_gl"] == "nonesuch"
    assert d["render"]["ok"] and d["render"]["where"] == "subprocess" and d["render"]["mujoco_gl"] == "egl"
    assert any("set MUJOCO_GL=egl" in line for line in format_report(d))


def test_hold_action_follows_the_control_mode():
    obs = {"proprio_ee": np.arange(20.0), "proprio_joint": np.arange(22.0) + 1}
    assert np.array_equal(hold_action(obs, "ee_pose", (20,)), obs["proprio_ee"])
    assert np.array_equal(hold_action(obs, "joint_pos", (22,)), obs["proprio_joint"])
    assert not hold_action(obs, "ee_delta", (17,)).any() and hold_action(obs, "ee_delta", (17,)).shape == (17,)
