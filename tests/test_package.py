"""The package as a library: one root exception, type information shipped."""

from __future__ import annotations

import importlib
import inspect
import pickle
import pkgutil
from pathlib import Path

import wallbench
from wallbench.errors import WallbenchError

OPTIONAL = {"wallbench.evaluation.ray_backend", "wallbench.dm_env"}
"""Modules whose import needs an optional extra (they import it at the top)."""


def _modules():
    for info in pkgutil.walk_packages(wallbench.__path__, "wallbench."):
        if info.name.endswith(".__main__"):  # running it is its purpose
            continue
        try:
            yield importlib.import_module(info.name)
        except ImportError:
            assert info.name in OPTIONAL, f"{info.name} needs a package the core does not install"


def test_every_exception_the_package_defines_is_a_wallbench_error():
    defined = [
        obj
        for module in _modules()
        for _, obj in inspect.getmembers(module, inspect.isclass)
        if issubclass(obj, BaseException) and obj.__module__ == module.__name__
    ]
    assert len(defined) >= 8, defined
    strays = [f"{c.__module__}.{c.__name__}" for c in defined if not issubclass(c, WallbenchError)]
    assert not strays, f"not under WallbenchError: {strays}"


def test_policy_faults_survive_pickling():
    from wallbench.evaluation.protocol import PolicyFault

    fault = pickle.loads(pickle.dumps(PolicyFault("bad_shape", "act() returned (3,)")))
    assert fault.kind == "bad_shape" and fault.reason == "bad_shape: act() returned (3,)"


def test_type_information_is_shipped():
    assert (Path(wallbench.__file__).parent / "py.typed").is_file()
