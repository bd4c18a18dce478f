"""Where a submitted policy runs while it is scored: its own process, seeing observations only.

The scorer copies the submission's frozen files into a fresh folder, checks their hash, and
starts :mod:`wallbench.scoring.host` there, which serves the policy on a local port; the
evaluation runner's workers send it observations over the openpi websocket protocol and get
actions back, as for any ``ws://`` policy. The episode's seed is never sent (``blind``), the
simulator stays in the scorer. The host process gets:

* a **new PID namespace** with its own ``/proc``: it sees no other process (not the scorer's
  memory, environment or command line);
* a **new mount namespace** in which the rounds folder (every round's salt, identities, frozen
  submissions, results) is covered by an empty, mode-000 tmpfs;
* **no capabilities** (``setpriv``: empty bounding, inheritable and ambient sets, no new
  privileges): it cannot unmount that cover, mount anything, or read past file permissions;
* a **scrubbed environment** (``PATH``, ``HOME`` and ``TMPDIR`` in its own folder, the locale,
  thread counts; nothing else of the scorer's) and its folder as working directory; its only
  argument is the spec of its frozen copy.

It needs util-linux's ``unshare`` and ``setpriv`` and a kernel that lets this user create the
namespaces (as root, or unprivileged through a user namespace). Where they are missing, scoring
refuses, unless the scorer asks for ``--unsandboxed`` (the policy then runs as a plain child
process, and the entry says so).
"""

from __future__ import annotations

import os
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from wallbench.errors import ConfigError
from wallbench.scoring.freeze import check_frozen, run_spec_at

STARTUP_TIMEOUT_S = 180.0
"""How long a host may take to import its policy and listen (s)."""
_HIDE = 'mount -t tmpfs -o size=16k,mode=000 wallbench-hidden "$1" || exit 97; shift; exec "$@"'
_NO_CAPS = ["setpriv", "--no-new-privs", "--inh-caps=-all", "--ambient-caps=-all", "--bounding-set=-all", "--"]
_KEPT_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "LD_LIBRARY_PATH")


@dataclass(frozen=True)
class Isolation:
    """How a sandboxed policy is isolated on this machine."""

    namespaces: bool
    user_namespace: bool
    """The namespaces are made through a user namespace (an unprivileged scorer)."""

    def describe(self) -> str:
        if not self.namespaces:
            return "none (--unsandboxed: a plain child process)"
        via = ", through a user namespace" if self.user_namespace else ""
        return f"own PID and mount namespaces{via}, rounds folder covered, no capabilities, scrubbed environment"

    def wrap(self, command: list[str], hidden: Path) -> list[str]:
        if not self.namespaces:
            return command
        user = ["--user", "--map-root-user"] if self.user_namespace else []
        return [
            "unshare", *user, "--mount", "--pid", "--fork", "--mount-proc", "--kill-child",
            "sh", "-c", _HIDE, "sh", str(hidden), *_NO_CAPS, *command,
        ]  # fmt: skip


def probe(hidden: Path, allow_unsandboxed: bool = False) -> Isolation:
    """The isolation this machine gives (tried for real on ``hidden``), or a ConfigError saying what is missing."""
    missing = [tool for tool in ("unshare", "setpriv") if shutil.which(tool) is None]
    if not missing:
        for user_namespace in ([False] if os.geteuid() == 0 else []) + [True]:
            isolation = Isolation(True, user_namespace)
            done = subprocess.run(
                isolation.wrap(["true"], hidden), capture_output=True, text=True, timeout=30, env=_scrubbed(Path("/"))
            )
            if done.returncode == 0:
                return isolation
        problem = f"this machine refuses the namespaces ({done.stderr.strip().splitlines()[-1:] or ['no reason']})"
    else:
        problem = f"{' and '.join(missing)} (util-linux) not found"
    if allow_unsandboxed:
        return Isolation(False, False)
    raise ConfigError(
        f"cannot sandbox submitted policies: {problem}. Install util-linux and allow namespaces (run as root, or "
        "enable unprivileged user namespaces), or score with --unsandboxed, accepting that policies run unisolated"
    )


def _die_with_scorer() -> None:
    """In the child, before exec: SIGKILL it when the scorer dies, however it dies (its own
    ``unshare --kill-child`` then takes the sandbox's processes with it)."""
    import ctypes
    import ctypes.util

    PR_SET_PDEATHSIG = 1
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def _scrubbed(home: Path) -> dict[str, str]:
    env = {
        "PATH": "/usr/local/bin:/usr/bin:/bin",
        "HOME": str(home),
        "TMPDIR": str(home / "tmp"),
        "XDG_CACHE_HOME": str(home / ".cache"),
        "LANG": "C.UTF-8",
        "PYTHONDONTWRITEBYTECODE": "1",
        "PYTHONNOUSERSITE": "1",
    }
    env.update({k: os.environ[k] for k in _KEPT_ENV if k in os.environ})
    return env


@contextmanager
def sandboxed_policy(
    run_spec: str,
    frozen: Path,
    policy_hash: str,
    trust_pickles: bool,
    hidden: Path,
    isolation: Isolation,
    log: Path,
    connections: int = 4,
) -> Iterator[str]:
    """Serve the frozen submission in ``frozen`` from a sandbox; yields its ``ws://`` address.

    ``hidden`` is the folder covered in the sandbox (the rounds folder); the host's output goes
    to ``log``. The sandbox and its process are gone when the block ends."""
    if not (frozen / "policy").is_dir():
        raise ConfigError(
            f"no frozen copy of this submission in {frozen} (a published round does not carry the submitted "
            "files): re-run it where the round was scored"
        )
    folder = Path(tempfile.mkdtemp(prefix="wallbench-sandbox-"))
    process: subprocess.Popen[str] | None = None
    try:
        os.chmod(folder, 0o755)
        shutil.copytree(frozen / "policy", folder / "policy")
        (folder / "tmp").mkdir()
        check_frozen(run_spec, folder, trust_pickles, policy_hash)
        command = [sys.executable, "-m", "wallbench.scoring.host", run_spec_at(run_spec, folder)]
        command += ["--max-connections", str(connections)] + (["--trust-pickles"] if trust_pickles else [])
        with open(log, "a") as errors:
            process = subprocess.Popen(
                isolation.wrap(command, hidden),
                cwd=folder,
                env=_scrubbed(folder),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=errors,
                text=True,
                start_new_session=True,
                preexec_fn=_die_with_scorer,
            )
        yield _await_ready(process, log)
    finally:
        if process is not None:
            _stop(process)
        shutil.rmtree(folder, ignore_errors=True)


def _await_ready(process: subprocess.Popen[str], log: Path) -> str:
    lines: queue.Queue[str | None] = queue.Queue()

    def read() -> None:
        assert process.stdout is not None
        for line in process.stdout:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=read, daemon=True, name="wallbench-sandbox-stdout").start()
    while True:
        try:
            line = lines.get(timeout=STARTUP_TIMEOUT_S)
        except queue.Empty:
            raise ConfigError(
                f"the sandboxed policy did not start in {STARTUP_TIMEOUT_S:.0f} s (its log: {log})"
            ) from None
        if line is None:
            process.wait()
            tail = log.read_text(errors="replace").strip().splitlines()[-3:]
            raise ConfigError(
                f"the sandboxed policy exited (code {process.returncode}) before serving: "
                f"{' | '.join(tail) or 'no output'}"
                f" (its log: {log})"
            )
        if line.startswith("ready ws://"):
            return line.split(" ", 1)[1].strip()


def _stop(process: subprocess.Popen[str]) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()
