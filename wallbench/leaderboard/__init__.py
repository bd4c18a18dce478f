"""The leaderboard: the entries of scored blind-round submissions, stored in a folder whose
``SHA256SUMS`` vouches for them, ranked, compared pairwise on shared episodes, shown in the
terminal and published as a static site.

The scoring rounds call :func:`add_entry` with each entry (parsed JSON of the format
``wallbench-leaderboard-entry/1``: :mod:`wallbench.leaderboard.entry`); readers call
:func:`load_board`. The site is :func:`wallbench.leaderboard.site.build_site`.
"""

from __future__ import annotations

from wallbench.leaderboard.board import Board, add_entry, default_root, load_board, rank
from wallbench.leaderboard.compare import Paired, paired, sign_test
from wallbench.leaderboard.entry import FORMAT, Entry

__all__ = [
    "FORMAT",
    "Board",
    "Entry",
    "Paired",
    "add_entry",
    "default_root",
    "load_board",
    "paired",
    "rank",
    "sign_test",
]
