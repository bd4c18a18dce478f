"""Environment diagnostics: versions, which offscreen OpenGL backend works, optional extras, and
what three-camera rendering costs on this machine.

    from wallbench.tools.doctor import diagnose, format_report
    print("\\n".join(format_report(diagnose())))

Each backend (EGL, OSMesa) is tried in a fresh Python process with ``MUJOCO_GL`` set, rendering
one small frame of a tiny model with ``mujoco.Renderer``: MuJoCo binds its OpenGL backend when it
is imported, so a process can only ever try one. The render timing runs in this process when its
own ``MUJOCO_GL`` is a backend that works, otherwise in a fresh process with the first backend that
does. Optional extras are looked up without importing them (importing torch or ray takes seconds).
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import inspect
import json
import os
import platform
import statistics
import subprocess
import sys
import textwrap
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

BACKENDS: tuple[str, ...] = ("egl", "osmesa")
"""Offscreen backends tried, in order of preference."""

INSTALL: dict[str, str] = {
    "egl": "apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri",
    "osmesa": "apt-get install -y libosmesa6",
}
"""Debian/Ubuntu packages that provide each backend."""

EXTRAS: tuple[tuple[str, str, str], ...] = (
    # (import name, distribution, wallbench extra that brings it)
    ("ray", "ray", "ray"),
    ("rerun", "rerun-sdk", "rerun"),
    ("lerobot", "lerobot", "lerobot"),
    ("stable_baselines3", "stable-baselines3", "sb3"),
    ("torch", "torch", "sb3"),
    ("dm_env", "dm-env", "dm"),
    ("openpi_client", "openpi-client", "-"),
    ("pyarrow", "pyarrow", "export"),
    ("pandas", "pandas", "export"),
    ("matplotlib", "matplotlib", "plot"),
    ("moviepy", "moviepy", "video"),
    ("imageio", "imageio", "core"),
)
"""Optional packages reported by :func:`diagnose`."""

TIMING_TASK = "PickPlaceCup"
WIDTH = 80
"""Columns of :func:`format_report`'s lines."""
_MARK = "WALLBENCH_DOCTOR "

_PROBE = (
    f"MARK = {_MARK!r}\n"
    + """
import json, time
t = time.perf_counter()
import mujoco
xml = ("<mujoco><worldbody><light pos='0 0 2'/>"
       "<geom type='sphere' size='0.1' rgba='1 0 0 1'/></worldbody></mujoco>")
model = mujoco.MjModel.from_xml_string(xml)
data = mujoco.MjData(model)
mujoco.mj_forward(model, data)
renderer = mujoco.Renderer(model, 32, 32)
renderer.update_scene(data)
image = renderer.render()
renderer.close()
print(MARK + json.dumps({"shape": list(image.shape), "max": int(image.max()),
                         "seconds": time.perf_counter() - t}))
"""
)


def _timing_code(steps: int, image_size: int) -> str:
    """Python source that prints :func:`render_timing`'s result after the marker."""
    return (
        "import json\n"
        "from wallbench.tools.doctor import render_timing\n"
        f"print({_MARK!r} + json.dumps(render_timing(steps={steps}, image_size={image_size})))\n"
    )


# ---------------------------------------------------------------------------------------- probes
def _child_env(backend: str) -> dict[str, str]:
    """This process's environment with ``MUJOCO_GL`` (and PyOpenGL's platform) set to ``backend``."""
    import wallbench

    env = dict(os.environ)
    root = str(Path(wallbench.__file__).resolve().parent.parent)  # this wallbench, installed or not
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH", "")) if p)
    env["MUJOCO_GL"] = backend
    env["PYOPENGL_PLATFORM"] = backend
    return env


def _last_error(stderr: str) -> str:
    """The last non-empty line of a child's stderr (the exception), at most 300 characters."""
    lines = [line.strip() for line in stderr.splitlines() if line.strip()]
    return lines[-1][:300] if lines else "no output"


def _run_child(code: str, backend: str, timeout_s: float) -> tuple[dict[str, Any] | None, str | None]:
    """Run ``code`` in a fresh interpreter with ``MUJOCO_GL=backend``; its JSON result (the line
    after the marker) or None, and an error text or None."""
    try:
        proc = subprocess.run(
            [sys.executable, "-c", code],
            env=_child_env(backend),
            capture_output=True,
            text=True,
            timeout=timeout_s,
        )
    except subprocess.TimeoutExpired:
        return None, f"timed out after {timeout_s:.0f} s"
    results = [line[len(_MARK) :] for line in proc.stdout.splitlines() if line.startswith(_MARK)]
    if proc.returncode != 0 or not results:
        return None, _last_error(proc.stderr) + f" (exit {proc.returncode})"
    return json.loads(results[-1]), None


def probe_backend(backend: str, timeout_s: float = 60.0) -> dict[str, Any]:
    """Try to render one 32x32 frame with ``MUJOCO_GL=backend`` in a fresh process.

    Returns ``ok``, ``seconds`` (the child's import, model build and render, in seconds; None on
    failure), ``nonblank`` (the frame has a lit pixel) and ``error`` (None when it worked)."""
    result, error = _run_child(_PROBE, backend, timeout_s)
    if result is None:
        return {"ok": False, "seconds": None, "nonblank": False, "error": error}
    ok = result["shape"] == [32, 32, 3]
    return {
        "ok": ok,
        "seconds": float(result["seconds"]),
        "nonblank": result["max"] > 0,
        "error": None if ok else f"unexpected frame shape {result['shape']}",
    }


def install_hint() -> list[str]:
    """What to install when no offscreen backend works (Debian/Ubuntu package names)."""
    return [
        "No offscreen OpenGL backend works. On Debian/Ubuntu, run as root or with sudo:",
        f"  {INSTALL['egl']}   # EGL",
        f"  or: {INSTALL['osmesa']}   # OSMesa",
        "then set MUJOCO_GL=egl (or MUJOCO_GL=osmesa) before importing mujoco.",
    ]


# ---------------------------------------------------------------------------------------- facts
def _version_of(module: str, dist: str | None = None) -> str | None:
    """A package's installed version without importing it; None when it is not installed."""
    if importlib.util.find_spec(module) is None:
        return None
    try:
        return importlib.metadata.version(dist or module)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def versions() -> dict[str, str | None]:
    """Python, wallbench, MuJoCo, numpy and gymnasium versions (None: not installed)."""
    import wallbench

    return {
        "python": platform.python_version(),
        "wallbench": wallbench.__version__,
        "mujoco": _version_of("mujoco"),
        "numpy": np.__version__,
        "gymnasium": _version_of("gymnasium"),
    }


def extras() -> dict[str, dict[str, Any]]:
    """Each optional package of :data:`EXTRAS`: ``installed``, ``version`` (None when missing),
    ``dist`` (its pip name) and ``extra`` (the wallbench extra that brings it)."""
    out = {}
    for module, dist, extra in EXTRAS:
        version = _version_of(module, dist)
        out[module] = {"installed": version is not None, "version": version, "dist": dist, "extra": extra}
    return out


def default_control_mode() -> str:
    """``WallbenchEnv``'s default ``control_mode``."""
    from wallbench.env import WallbenchEnv

    return str(inspect.signature(WallbenchEnv.__init__).parameters["control_mode"].default)


def hold_action(obs: dict[str, Any], control_mode: str, shape: tuple[int, ...]) -> np.ndarray:
    """The action that keeps the robot where it is: the measured pose in ``ee_pose``, the measured
    joints in ``joint_pos``, zeros in ``ee_delta``."""
    if control_mode == "ee_pose":
        return np.asarray(obs["proprio_ee"], dtype=np.float32).copy()
    if control_mode == "joint_pos":
        return np.asarray(obs["proprio_joint"], dtype=np.float32).copy()
    return np.zeros(shape, dtype=np.float32)


def render_timing(steps: int = 20, image_size: int = 224, task: str = TIMING_TASK) -> dict[str, Any]:
    """Median ``env.step`` time with the three default cameras rendered, in this process.

    ``WallbenchEnv(task, obs_mode="rgb", image_size=image_size)`` in its default control mode is
    reset (seed 0), stepped twice to warm up, then ``steps`` times holding still. Returns
    ``median_step_ms`` (milliseconds), ``steps_per_s`` (rendered steps per second), ``cameras``,
    ``image_size`` (pixels), ``control_mode``, ``steps``, ``task`` and ``mujoco_gl``."""
    from wallbench.env import WallbenchEnv

    mode = default_control_mode()
    env = WallbenchEnv(task, obs_mode="rgb", control_mode=mode, image_size=image_size)
    try:
        obs, _ = env.reset(seed=0)
        hold = hold_action(obs, mode, env.action_space.shape)
        for _ in range(2):
            env.step(hold)
        times = []
        for _ in range(steps):
            start = time.perf_counter()
            env.step(hold)
            times.append(time.perf_counter() - start)
        cameras = list(env.camera_names)
    finally:
        env.close()
    median = statistics.median(times)
    return {
        "task": task,
        "cameras": cameras,
        "image_size": image_size,
        "control_mode": mode,
        "steps": steps,
        "median_step_ms": median * 1000.0,
        "steps_per_s": 1.0 / median,
        "mujoco_gl": os.environ.get("MUJOCO_GL"),
    }


def _timing(backend: str, in_process: bool, steps: int, image_size: int, timeout_s: float) -> dict[str, Any]:
    """:func:`render_timing` here or in a fresh process with ``MUJOCO_GL=backend``; ``ok``,
    ``where`` and ``error`` added."""
    if in_process:
        try:
            result = render_timing(steps=steps, image_size=image_size)
        except Exception as exc:  # a diagnosis reports what broke rather than raising it
            return {"ok": False, "backend": backend, "where": "in-process", "error": f"{type(exc).__name__}: {exc}"}
        return {**result, "ok": True, "backend": backend, "where": "in-process", "error": None}
    result, error = _run_child(_timing_code(steps, image_size), backend, timeout_s)
    if result is None:
        return {"ok": False, "backend": backend, "where": "subprocess", "error": error}
    return {**result, "ok": True, "backend": backend, "where": "subprocess", "error": None}


def diagnose(
    timing: bool = True,
    backends: Sequence[str] = BACKENDS,
    timeout_s: float = 60.0,
    timing_steps: int = 20,
    image_size: int = 224,
) -> dict[str, Any]:
    """Everything :func:`format_report` prints, as plain JSON types.

    Keys: ``ok`` (an offscreen backend works), ``platform``, ``versions``, ``mujoco_gl`` (this
    process's ``MUJOCO_GL``, None when unset), ``backends`` (backend -> :func:`probe_backend`),
    ``backend`` (the one used: this process's own when it works, else the first that works; None),
    ``install`` (:func:`install_hint` lines when none works, else empty), ``extras``
    (:func:`extras`) and ``render`` (the timing, see :func:`render_timing`, with ``ok``,
    ``backend``, ``where`` and ``error``; None when ``timing`` is off or nothing renders).
    ``timeout_s`` (seconds) bounds each backend probe; the timing gets twice that."""
    current = os.environ.get("MUJOCO_GL")
    probes = {b: probe_backend(b, timeout_s) for b in backends}
    working = [b for b in backends if probes[b]["ok"]]
    backend = current if current in working else (working[0] if working else None)
    render = None
    if timing and backend is not None:
        render = _timing(backend, backend == current, timing_steps, image_size, 2 * timeout_s)
    return {
        "ok": bool(working),
        "platform": platform.platform(),
        "versions": versions(),
        "mujoco_gl": current,
        "backends": probes,
        "backend": backend,
        "install": [] if working else install_hint(),
        "extras": extras(),
        "render": render,
    }


# ---------------------------------------------------------------------------------------- report
def _fit(line: str, width: int = WIDTH) -> list[str]:
    """``line`` wrapped to ``width`` columns, continuation lines indented under its first word."""
    if len(line) <= width:
        return [line]
    indent = " " * (len(line) - len(line.lstrip()) + 4)
    return textwrap.wrap(line, width, subsequent_indent=indent, break_long_words=True, break_on_hyphens=False)


def _backend_line(name: str, probe: dict[str, Any], current: str | None) -> str:
    mark = " (this process's MUJOCO_GL)" if name == current else ""
    if probe["ok"]:
        blank = "" if probe["nonblank"] else ", but the frame is blank"
        return f"  {name:<10} works ({probe['seconds']:.1f} s{blank}){mark}"
    return f"  {name:<10} fails: {probe['error']}{mark}"


def format_report(d: dict[str, Any]) -> list[str]:
    """:func:`diagnose`'s result as plain text lines of at most 80 columns."""
    lines = ["wallbench doctor", "", "Versions"]
    lines += [f"  {name:<10} {version or 'not installed'}" for name, version in d["versions"].items()]
    lines.append(f"  {'platform':<10} {d['platform']}")
    lines += ["", "Offscreen rendering"]
    current = d["mujoco_gl"]
    lines.append(f"  MUJOCO_GL  {current if current is not None else '(unset)'}")
    lines += [_backend_line(name, probe, current) for name, probe in d["backends"].items()]
    if d["backend"] is not None:
        lines.append(f"  using      {d['backend']}")
        if current is not None and current != d["backend"]:
            lines.append(f"  set MUJOCO_GL={d['backend']} (this process's {current} does not work)")
    lines += [f"  {line}" for line in d["install"]]
    lines += ["", "Optional extras"]
    for module, info in d["extras"].items():
        version = info["version"] if info["installed"] else "not installed"
        extra = "" if info["extra"] in ("-", "core") else f"wallbench[{info['extra']}]"
        lines.append(f"  {module:<18} {version:<16} {extra}".rstrip())
    lines += ["", "Render timing"]
    render = d["render"]
    if render is None:
        lines.append("  skipped" + ("" if d["ok"] else ": no backend works"))
    elif not render["ok"]:
        lines.append(f"  failed ({render['backend']}, {render['where']}): {render['error']}")
    else:
        size = render["image_size"]
        lines.append(
            f"  {render['task']}, {len(render['cameras'])} cameras at {size}x{size}, {render['control_mode']} hold,"
        )
        lines.append(f"  {render['backend']} {render['where']}, median of {render['steps']} steps:")
        lines.append(f"  {render['steps_per_s']:.1f} rendered steps/s ({render['median_step_ms']:.1f} ms/step)")
    lines += ["", "OK: offscreen rendering works" if d["ok"] else "PROBLEM: no offscreen backend works"]
    return [fitted for line in lines for fitted in _fit(line)]
