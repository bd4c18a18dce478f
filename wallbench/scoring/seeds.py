"""A round's secret and its evaluation seeds.

    salt        32 random bytes (``secrets.token_bytes``), sealed until the round closes
    commitment  SHA-256("wallbench-round-salt-1\\n" + salt), hex: published when the round opens
    seed        2**32 + (first 8 bytes, little endian, of HMAC-SHA256(salt, "<task>/<split>/<index>"))
                mod (2**62 - 2**32)

The public seeds (:func:`wallbench.seeding.episode_seed`, every stream) are below 2**32, so a
round's seeds are never a public episode's, and the public ``id``/``ood`` episodes stay a dev
split for self-tests. Seeds stay below 2**62 so that every store (SQLite's signed 64-bit
integers) holds them. ``split`` is the round's split label: ``id``, ``ood`` or ``ood:AXIS``.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets

SALT_BYTES = 32
SEED_FLOOR = 1 << 32
SEED_CEILING = 1 << 62
COMMITMENT_TAG = b"wallbench-round-salt-1\n"


def new_salt() -> bytes:
    return secrets.token_bytes(SALT_BYTES)


def commitment(salt: bytes) -> str:
    """What a round publishes when it opens: binds it to its salt without revealing it."""
    return hashlib.sha256(COMMITMENT_TAG + salt).hexdigest()


def round_seed(salt: bytes, task: str, split: str, index: int) -> int:
    """The sealed seed of episode ``index`` of ``task``'s ``split`` label in the round of ``salt``."""
    if index < 0:
        raise ValueError(f"episode index must be >= 0, got {index}")
    digest = hmac.new(salt, f"{task}/{split}/{index}".encode(), hashlib.sha256).digest()
    return SEED_FLOOR + int.from_bytes(digest[:8], "little") % (SEED_CEILING - SEED_FLOOR)
