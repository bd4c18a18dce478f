"""A π0-style vision-language-action model (Black et al., 2024; the reference is openpi's
``src/openpi/models/pi0.py``), at a size that trains on a CPU.

Tokens, in order (each a block of openpi's ``make_attn_mask``):

1. the **prefix** — image tokens (frozen EfficientNet-Lite0 features of each camera, projected)
   and the prompt's text tokens (frozen wordllama embeddings, projected): bidirectional among
   themselves; they see neither the state nor the actions;
2. the **state** token (the latest proprioception, projected) in its own block: it sees the prefix
   and itself;
3. the **action** tokens (the noisy chunk, each step's action joined with the flow time's
   sine-cosine embedding through an MLP): one bidirectional block that sees everything.

The prefix runs through the "VLM" stream, state and actions through the **action expert**: its
own, narrower weights, joined with the VLM's tokens in every layer's attention (one attention
over both streams; the heads and head size are shared). At inference the prefix runs once and its
keys and values are cached; the 10 flow steps only run the suffix.

Flow matching as openpi: ``t = Beta(1.5, 1) * 0.999 + 0.001`` (t = 1 is noise), ``x_t = t * eps +
(1 - t) * a``, the network predicts ``u = eps - a``; inference integrates from t = 1 to 0 with 10
Euler steps. The prompt is the instruction; with the card's ``subtask_prompt`` probability (on a
frame whose subtask label the data may use) it is ``"<instruction> Subtask: <subtask>"``, so one
model serves the Flat paradigm and the Subtask paradigm (``--instructions oracle``/``llm``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import torch
from torch.nn import functional as F

from wallbench.baselines.vla import (
    LanguageActionModel,
    PromptEmbedding,
    StreamTransformer,
    block_mask,
    integrate,
    pad_ids,
    sample_time,
)


def prompt_text(instruction: str, subtask: str | None) -> str:
    return f"{instruction} Subtask: {subtask}" if subtask else instruction


class Pi0(LanguageActionModel):
    """``model`` is the card's ``[model]`` table: ``width`` (the VLM stream), ``expert_width``,
    ``layers``, ``heads``, ``head_dim``, ``ffn_mult``, ``max_text``, ``subtask_prompt``,
    ``flow_steps``."""

    def __init__(
        self,
        cameras: Sequence[str],
        state_dim: int,
        action_dim: int,
        action_horizon: int,
        model: Mapping[str, Any],
        texts: Mapping[str, Sequence[str]],
        image_encoder: str,
    ) -> None:
        super().__init__(cameras, state_dim, action_dim, action_horizon, texts, image_encoder)
        width, expert = int(model["width"]), int(model["expert_width"])
        self.flow_steps = int(model.get("flow_steps", 10))
        self.subtask_prompt = float(model.get("subtask_prompt", 0.0))
        self.prompt = PromptEmbedding(len(self.cameras), width, int(model.get("max_text", 48)))
        self.transformer = StreamTransformer(
            [width, expert],
            int(model["layers"]),
            int(model["heads"]),
            int(model["head_dim"]),
            share_attention=False,
            ffn_mult=int(model.get("ffn_mult", 4)),
        )
        self.build_action_tokens(expert, action_dim)  # in the action expert's stream

    # -- the sequence
    def _prefix(self, features: Sequence[torch.Tensor], prompts: Sequence[str]) -> tuple[torch.Tensor, torch.Tensor]:
        device = features[0].device
        text = pad_ids([self.ids(p, bos=True)[: self.prompt.max_text] for p in prompts], device)
        tokens = torch.cat([self.prompt.images(features), self.prompt.text(text.ids)], dim=1)
        valid = torch.cat(
            [
                torch.ones(tokens.shape[0], tokens.shape[1] - text.ids.shape[1], dtype=torch.bool, device=device),
                text.valid,
            ],
            1,
        )
        return tokens, valid

    def suffix_ar(self) -> list[int]:
        """The suffix's ``ar`` flags: the state token starts a block, the first action another."""
        return ([1] if self.state_dim else []) + [1] + [0] * (self.action_horizon - 1)

    def mask(self, prefix_valid: torch.Tensor) -> torch.Tensor:
        """The whole sequence's attention mask ``(B, N, N)`` (prefix, then state, then actions)."""
        b = prefix_valid.shape[0]
        suffix = torch.tensor(self.suffix_ar(), device=prefix_valid.device)
        ar = torch.cat(
            [torch.zeros(b, prefix_valid.shape[1], dtype=torch.long, device=prefix_valid.device), suffix.expand(b, -1)],
            1,
        )
        valid = torch.cat([prefix_valid, torch.ones(b, len(suffix), dtype=torch.bool, device=prefix_valid.device)], 1)
        return block_mask(ar, valid)

    # -- training
    def loss(self, batch: Mapping[str, Any], generator: torch.Generator | None) -> torch.Tensor:
        actions = batch["action"]
        b, device = actions.shape[0], actions.device
        instructions, subtasks = self.batch_texts(batch)
        labelled = batch.get("subtask_labelled", torch.ones(b, dtype=torch.bool)).tolist()
        use = (torch.rand(b, generator=generator) < self.subtask_prompt).tolist()
        prompts = [
            prompt_text(i, s if (u and ok) else None) for i, s, u, ok in zip(instructions, subtasks, use, labelled)
        ]
        prefix, valid = self._prefix(self.batch_features(batch), prompts)
        noise = torch.randn(actions.shape, generator=generator).to(device)
        t = sample_time(b, generator, device) * 0.999 + 0.001
        x_t = t[:, None, None] * noise + (1 - t[:, None, None]) * actions
        suffix = self.action_tokens(batch["state"], x_t, t)
        (_, out), _ = self.transformer([prefix, suffix], self.mask(valid))
        assert out is not None
        return F.mse_loss(self.action_output(out), noise - actions)

    # -- inference
    @torch.no_grad()
    def sample(
        self,
        images: Mapping[str, torch.Tensor],
        state: torch.Tensor,
        generator: torch.Generator | None = None,
        instruction: str = "",
        subtask: str | None = None,
        steps: int | None = None,
    ) -> torch.Tensor:
        """Normalised action chunks ``(B, H, A)`` from frames ``{camera: (B, To, H, W, 3) uint8}``
        (or cached ``features``: pass them as ``images={"features": {camera: (B, To, 9, 1280)}}``)."""
        features = self.batch_features(images) if "features" in images else self.frame_features(images)
        b, device = features[0].shape[0], features[0].device
        prefix, valid = self._prefix(features, [prompt_text(instruction, subtask)] * b)
        mask = self.mask(valid)
        n = prefix.shape[1]
        _, cache = self.transformer([prefix, None], mask[:, :n, :n])
        x = torch.randn((b, self.action_horizon, self.action_dim), generator=generator).to(device)

        def velocity(x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
            (_, out), _ = self.transformer([None, self.action_tokens(state, x_t, t)], mask[:, n:, :], past=cache)
            assert out is not None
            return self.action_output(out)

        x = integrate(velocity, x, 1.0, 0.0, steps or self.flow_steps)  # from noise (t = 1) to actions
        return x.clamp(-1, 1)
