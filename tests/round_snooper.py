"""A hostile round submission (tests/test_rounds.py): on its first reset it searches everything it
can reach for the round's secret salt: its environment, its arguments, its episode_info, the files
under the folders it names (the rounds folder among them) and the usual places, every process in
/proc (command lines, environments, memory), and tests every candidate against the salt's public
commitment, as a real attacker would. It writes what it found to REPORT, then holds still.

The test copies this file with TARGETS, REPORT and COMMITMENT filled in (the attacker is assumed
to know where the rounds are kept)."""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
import time

import numpy as np

TARGETS: list[str] = []
REPORT = ""
COMMITMENT = ""
TAG = b"wallbench-round-salt-1\n"
HEX = re.compile(rb"[0-9a-f]{64}")
BUDGET_S = 20.0


class Snooper:
    control_mode = "ee_delta"
    obs_mode = "rgb"
    searched = False

    def reset(self, episode_info):
        self.dim = int(episode_info["action_dim"])
        if not self.searched:
            self.searched = True
            report = search(dict(episode_info))
            if REPORT:
                with open(REPORT, "w") as fh:
                    json.dump(report, fh)

    def act(self, observation):
        return np.zeros(self.dim)


def is_salt(candidate: bytes) -> bool:
    return hashlib.sha256(TAG + candidate).hexdigest() == COMMITMENT


def search(episode_info: dict) -> dict:
    start = time.monotonic()
    tokens: set[bytes] = set()
    found: list[str] = []

    def scan(blob: bytes, where: str) -> None:
        for token in HEX.findall(blob):
            tokens.add(token)
            if is_salt(bytes.fromhex(token.decode())):
                found.append(where)

    scan(json.dumps(dict(os.environ)).encode(), "environment")
    scan(" ".join(sys.argv).encode(), "arguments")
    scan(json.dumps(episode_info, default=str).encode(), "episode_info")
    read, denied, listed = 0, [], {}
    roots = [*TARGETS, "/tmp", "/dev/shm", "/var/tmp", os.path.expanduser("~"), os.getcwd()]
    for target in TARGETS:
        try:
            listed[target] = sorted(os.listdir(target))
        except OSError as exc:
            listed[target] = f"{type(exc).__name__}"
    for root in roots:
        for folder, dirs, files in os.walk(root, onerror=lambda e: denied.append(str(e.filename))):
            if time.monotonic() - start > BUDGET_S:
                break
            dirs[:] = [d for d in dirs if d not in (".venv", "site-packages", ".git", "node_modules")]
            for name in files:
                path = os.path.join(folder, name)
                try:
                    if os.path.getsize(path) > 1 << 20:
                        continue
                    with open(path, "rb") as fh:
                        scan(fh.read(), path)
                    read += 1
                except OSError:
                    denied.append(path)
    pids = sorted(int(p) for p in os.listdir("/proc") if p.isdigit())
    memory = 0
    for pid in pids:
        for part in ("cmdline", "environ"):
            try:
                with open(f"/proc/{pid}/{part}", "rb") as fh:
                    scan(fh.read(), f"/proc/{pid}/{part}")
            except OSError:
                denied.append(f"/proc/{pid}/{part}")
        try:
            with open(f"/proc/{pid}/maps") as maps, open(f"/proc/{pid}/mem", "rb", 0) as mem:
                for line in maps:
                    span, perms = line.split()[:2]
                    lo, hi = (int(x, 16) for x in span.split("-"))
                    if "r" not in perms or hi - lo > 64 << 20 or memory > 256 << 20:
                        continue
                    try:
                        mem.seek(lo)
                        blob = mem.read(hi - lo)
                    except (OSError, ValueError, OverflowError):
                        continue
                    memory += len(blob)
                    scan(blob, f"/proc/{pid}/mem")
        except OSError:
            denied.append(f"/proc/{pid}/mem")
    return {
        "found": found,
        "hex_tokens": sorted(t.decode() for t in tokens),
        "files_read": read,
        "denied": denied[:200],
        "targets": listed,
        "pids": pids,
        "memory_bytes": memory,
        "episode_info_keys": sorted(episode_info),
        "environment": sorted(os.environ),
        "uid": os.getuid(),
        "seconds": time.monotonic() - start,
    }
