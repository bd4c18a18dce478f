"""What a submission is: its files copied and hashed when it is submitted.

A spec the policy registry takes becomes a *run spec* over the frozen copy, ``{frozen}`` standing
for the folder its files are in (a round's ``frozen/CODE/`` when submitted, the sandbox's copy
when scored). The content hash is the registry's own (:func:`wallbench.evaluation.policies.resolve`)
and is checked again on the copy: what is scored is what was submitted.

* ``baseline:PATH``: the checkpoint folder (a run folder's newest) is copied.
* ``lerobot:PATH``: the checkpoint folder.
* ``sb3:ALGO:model.zip``: the zip (and the trust flag it needs).
* ``file.py:Class`` and ``package.module:Class``: the module's one source file (a policy spread
  over several modules is submitted as a server, or packaged as a checkpoint).
* ``ws://``: a server the submitter runs: nothing to copy; its metadata hash is recorded and
  checked when scored, and it is marked ``remote`` (it sees only observations anyway).
* The built-in references (``expert``, ``random_choice``, ``zero``...) are wallbench's own code,
  run by the harness as in any evaluation (the experts read the simulator: marked privileged);
  their hash is SHA-256 of the name and the registry's hash of their module.
"""

from __future__ import annotations

import hashlib
import importlib.util
import shutil
from dataclasses import dataclass
from pathlib import Path

from wallbench.errors import ConfigError

BUILT_IN = frozenset({"expert", "random_choice", "zero", "zero_delta", "zero_joint"})


@dataclass(frozen=True)
class Frozen:
    kind: str
    """``sandboxed``, ``remote`` or ``harness`` (:class:`wallbench.scoring.rounds.Submission`)."""
    run_spec: str
    policy_hash: str


def run_spec_at(run_spec: str, folder: Path) -> str:
    return run_spec.replace("{frozen}", str(folder))


def freeze(spec: str, trust_pickles: bool, dest: Path) -> Frozen:
    """Copy what ``spec`` names into ``dest`` (created) and return how to run the copy."""
    from wallbench.evaluation.policies import adapter_for, resolve

    if spec in BUILT_IN:  # one source file holds them all: the name tells them apart
        return Frozen("harness", spec, hashlib.sha256(f"{spec}\n{resolve(spec).hash}".encode()).hexdigest())
    adapter = adapter_for(spec)  # an unknown form is refused here, by name
    if spec.startswith(("ws://", "wss://")):
        return Frozen("remote", spec, resolve(spec).hash)
    original = resolve(spec, trust_pickles=trust_pickles)  # refuses what would not run, before copying
    dest.mkdir(parents=True, exist_ok=False)
    if spec.startswith(("baseline:", "lerobot:")):
        prefix, body = spec.split(":", 1)
        path, sep, query = body.partition("?")
        if prefix == "baseline":
            from wallbench.baselines.checkpoint import resolve_checkpoint

            source = resolve_checkpoint(path)
        else:
            source = Path(path)
        shutil.copytree(source, dest / "policy", symlinks=False)
        run_spec = f"{prefix}:{{frozen}}/policy{sep}{query}"
    elif spec.startswith("sb3:"):
        from wallbench.evaluation.sb3 import parse_spec

        algo, path, _, _ = parse_spec(spec)
        query = spec.partition("?")[2]
        (dest / "policy").mkdir()
        shutil.copyfile(path, dest / "policy" / "model.zip")
        run_spec = f"sb3:{algo}:{{frozen}}/policy/model.zip" + (f"?{query}" if query else "")
    else:  # a class in a file or a module
        target, _, name = spec.rpartition(":")
        if adapter.form.startswith("path/to/file.py"):
            source = Path(target)
        else:
            found = importlib.util.find_spec(target)
            if found is None or not found.origin or not found.origin.endswith(".py"):
                raise ConfigError(f"policy {spec!r}: module {target!r} has no Python source file to freeze")
            source = Path(found.origin)
        (dest / "policy").mkdir()
        shutil.copyfile(source, dest / "policy" / "policy.py")
        run_spec = f"{{frozen}}/policy/policy.py:{name}"
    copy = resolve(run_spec_at(run_spec, dest), trust_pickles=trust_pickles)
    if copy.hash != original.hash:
        raise ConfigError(f"policy {spec!r} changed while it was being copied; submit it again")
    return Frozen("sandboxed", run_spec, copy.hash)


def check_frozen(run_spec: str, folder: Path, trust_pickles: bool, policy_hash: str) -> None:
    """Refuse a copy whose content is no longer what was submitted."""
    from wallbench.evaluation.policies import resolve

    found = resolve(run_spec_at(run_spec, folder), trust_pickles=trust_pickles).hash
    if found != policy_hash:
        raise ConfigError(
            f"the frozen copy in {folder} hashes to {found[:12]}, not the {policy_hash[:12]} submitted: "
            "it was changed after submission"
        )
