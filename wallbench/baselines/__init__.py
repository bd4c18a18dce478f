"""Baselines trained on the exported demonstrations: cards (``policies/*.toml``,
:mod:`~wallbench.baselines.card`), data (:mod:`~wallbench.baselines.data`), models (one module
each: :mod:`~wallbench.baselines.diffusion_policy`), the training loop
(:mod:`~wallbench.baselines.train`, ``wallbench train``), checkpoints
(:mod:`~wallbench.baselines.checkpoint`) and the checkpoint as a policy
(:mod:`~wallbench.baselines.policy`, ``--policy baseline:PATH``). Needs torch and the ``train``
extra."""
