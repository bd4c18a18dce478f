"""Blind scoring rounds: sealed seeds, anonymous submissions, sandboxed policies, verifiable results.

A round (``wallbench round open``) draws a secret salt and publishes its SHA-256 commitment in
the round's manifest; its evaluation seeds are ``HMAC-SHA256(salt, task/split/index)``, above
the public seeds' range (:mod:`wallbench.scoring.seeds`). Submissions (``round submit``) are
frozen by content hash and get an anonymous code; who sent them is sealed with the salt. ``round
score`` runs each submission's episodes through the evaluation runner, every submitted policy in
its own sandboxed process that sees observations only (:mod:`wallbench.scoring.sandbox`), and
writes one leaderboard entry per submission. ``round close`` reveals the salt and the names;
``round verify`` lets anyone recompute the seeds, check the commitments and re-run episodes.

Modules follow the data flow: ``seeds`` -> ``rounds`` (the round folder) -> ``freeze`` (what a
submission is) -> ``sandbox`` (where it runs) -> ``score`` (the runs and the entries) ->
``verify``.
"""
