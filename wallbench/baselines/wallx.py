"""A WALL-OSS-style vision-language-action model (the paper's sections 3-4; the reference is
X-Square-Robot/wall-x), at a size that trains on a CPU.

**One transformer, statically routed FFN experts.** Every layer has one self-attention whose
weights all tokens share, and two feed-forward experts: vision-language tokens (image tokens,
the instruction, the generated subtask text) go through the VL FFN, proprioception and action
tokens through the action FFN. A token's type alone picks its expert (no learned router).

**The sequence** is ``[images][BOS "Instruction: ..."][" Subtask: ..." EOS][state][actions]``:
causal, as in the language model it comes from, except that the action tokens form one
bidirectional block (each sees every action token and everything before).

**Uni-CoT.** Given the observation and the instruction the model either writes the subtask
(autoregressively, greedy, after the forced ``" Subtask:"``) and then acts conditioned on it, or
goes straight to the actions. Training teaches both paths: a frame with a subtask label takes the
written path unless dropped (``path_drop``), every other frame the direct one; the card's
``data.subtask_labels`` says which fraction of frames have labels (the paper: 1 %). The subtask
it wrote is the policy's ``subtask`` (the runner records it: the paper's *self* paradigm). A
subtask given by the evaluation (``--instructions oracle``/``llm``) replaces the written one.

**Flow head** as wall-x: ``t ~ Beta(1.5, 1)`` (t = 1 is the data), ``x_t = (1 - t) * eps + t * a``,
the network predicts ``a - eps``; the noisy chunk and the DoF mask go through an MLP joined with
the time's embedding; inference integrates from t = 0 to 1 with 10 Euler steps. The loss is the
flow loss over the DoF mask's numbers plus ``cot_weight`` times the subtask tokens' next-token
cross-entropy (over the subtask vocabulary: the tokenizer's ids that the dataset's subtasks use,
and EOS).

Not here yet: the Inspiration stage (embodied VQA + FAST discrete action tokens,
:mod:`~wallbench.baselines.fast`) and the chain of thought for BlockSpell.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import torch
from torch import nn
from torch.nn import functional as F

from wallbench.baselines.backbone import EOS
from wallbench.baselines.vla import (
    LanguageActionModel,
    PromptEmbedding,
    StreamTransformer,
    integrate,
    pad_ids,
    sample_time,
)

SUBTASK_HEADER = " Subtask:"
VL, ACTION = 0, 1
"""The experts: stream indices."""


def instruction_text(instruction: str) -> str:
    return f"Instruction: {instruction}"


class WallX(LanguageActionModel):
    """``model`` is the card's ``[model]`` table: ``width``, ``layers``, ``heads``, ``head_dim``,
    ``ffn_mult``, ``max_text``, ``cot`` (bool), ``path_drop``, ``cot_weight``, ``max_subtask_tokens``,
    ``flow_steps``, ``inference`` (``cot`` or ``flat``)."""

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
        width = int(model["width"])
        self.width = width
        self.flow_steps = int(model.get("flow_steps", 10))
        self.cot = bool(model.get("cot", True))
        self.path_drop = float(model.get("path_drop", 0.5))
        self.cot_weight = float(model.get("cot_weight", 0.1))
        self.max_subtask_tokens = int(model.get("max_subtask_tokens", 24))
        self.inference = str(model.get("inference", "cot" if self.cot else "flat"))
        if self.inference not in ("cot", "flat"):
            raise ValueError(f"wallx inference {self.inference!r}; modes: cot, flat")
        self.prompt = PromptEmbedding(len(self.cameras), width, int(model.get("max_text", 64)))
        self.transformer = StreamTransformer(
            [width, width],
            int(model["layers"]),
            int(model["heads"]),
            int(model["head_dim"]),
            share_attention=True,
            ffn_mult=int(model.get("ffn_mult", 4)),
        )
        self.build_action_tokens(width, 2 * action_dim)  # each step's noisy action and the DoF mask
        # the subtask vocabulary: the ids the dataset's subtask texts use, EOS first
        used = sorted({i for s in self.subtasks for i in self._subtask_ids(s)} - {EOS})
        vocab = torch.tensor([EOS, *used], dtype=torch.long)
        self.register_buffer("cot_vocab", vocab)
        lookup = torch.full((int(self.prompt.text_table.shape[0]),), -100, dtype=torch.long)
        lookup[vocab] = torch.arange(len(vocab))
        self.register_buffer("cot_index", lookup, persistent=False)
        self.cot_head = nn.Linear(width, len(vocab))
        self.generated_subtask: str | None = None

    # -- the sequence
    def _vl_tokens(
        self, features: Sequence[torch.Tensor], texts: Sequence[Sequence[int]]
    ) -> tuple[torch.Tensor, torch.Tensor, int]:
        """Image then text tokens ``(B, 27 + L, W)``, their validity, and the image token count."""
        device = features[0].device
        text = pad_ids([list(t)[: self.prompt.max_text] for t in texts], device)
        images = self.prompt.images(features)
        n_img = images.shape[1]
        tokens = torch.cat([images, self.prompt.text(text.ids)], dim=1)
        valid = torch.cat([torch.ones(tokens.shape[0], n_img, dtype=torch.bool, device=device), text.valid], 1)
        return tokens, valid, n_img

    def _action_tokens(self, state: torch.Tensor, x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        return self.action_tokens(state, torch.cat([x_t, self.dof_mask.expand_as(x_t)], dim=-1), t)

    def mask(self, vl_valid: torch.Tensor, action_stream: int) -> torch.Tensor:
        """``(B, N, N)``: causal over ``[vision-language][state][actions]`` with the last
        ``action_horizon`` tokens bidirectional among themselves; padding masked as keys."""
        b, n_vl = vl_valid.shape
        n = n_vl + action_stream
        device = vl_valid.device
        mask = torch.ones(n, n, dtype=torch.bool, device=device).tril()
        if action_stream:
            mask[n - self.action_horizon :, n - self.action_horizon :] = True
        valid = torch.cat([vl_valid, torch.ones(b, action_stream, dtype=torch.bool, device=device)], 1)
        return (mask[None] & valid[:, None, :]) | torch.eye(n, dtype=torch.bool, device=device)[None]

    def _subtask_ids(self, subtask: str) -> list[int]:
        """The written part: the header's ids, then the subtask's and EOS (tokenised apart, so that
        the forced header at inference is exactly the header the model was trained after)."""
        return self.ids(SUBTASK_HEADER) + self.ids(subtask, eos=True)

    def _text_ids(self, instruction: str, subtask: str | None) -> list[int]:
        ids = self.ids(instruction_text(instruction), bos=True)
        return ids + self._subtask_ids(subtask) if subtask is not None else ids

    # -- training
    def loss(self, batch: Mapping[str, Any], generator: torch.Generator | None) -> torch.Tensor:
        actions = batch["action"]
        b, device = actions.shape[0], actions.device
        instructions, subtasks = self.batch_texts(batch)
        labelled = batch.get("subtask_labelled", torch.ones(b, dtype=torch.bool)).tolist()
        keep = (torch.rand(b, generator=generator) >= self.path_drop).tolist()
        written = [self.cot and ok and k and bool(s) for ok, k, s in zip(labelled, keep, subtasks)]
        texts = [self._text_ids(i, s if w else None) for i, s, w in zip(instructions, subtasks, written)]
        vl, valid, n_img = self._vl_tokens(self.batch_features(batch), texts)
        noise = torch.randn(actions.shape, generator=generator).to(device)
        t = sample_time(b, generator, device)
        x_t = (1 - t[:, None, None]) * noise + t[:, None, None] * actions
        action_tokens = self._action_tokens(batch["state"], x_t, t)
        (vl_out, act_out), _ = self.transformer([vl, action_tokens], self.mask(valid, action_tokens.shape[1]))
        assert vl_out is not None and act_out is not None
        dof = self.dof_mask.expand_as(actions)
        flow = ((self.action_output(act_out) - (actions - noise)) ** 2 * dof).sum() / dof.sum()
        if not any(written):
            return flow + 0.0 * self.cot_head.weight.sum()  # every parameter in the graph
        # next-token loss on the written subtask's tokens (header, text, EOS)
        targets = torch.full((b, valid.shape[1]), -100, dtype=torch.long, device=device)
        for row, (ids, w) in enumerate(zip(texts, written)):
            if not w:
                continue
            start = len(self.ids(instruction_text(instructions[row]), bos=True))
            for pos in range(start, min(len(ids), self.prompt.max_text)):
                targets[row, n_img + pos - 1] = self.cot_index[ids[pos]]
        logits = self.cot_head(vl_out)
        cot = F.cross_entropy(logits.reshape(-1, logits.shape[-1]), targets.reshape(-1), ignore_index=-100)
        return flow + self.cot_weight * cot

    # -- inference
    @torch.no_grad()
    def write_subtask(
        self, features: Sequence[torch.Tensor], instruction: str, cache: bool = True
    ) -> tuple[str, list[int]]:
        """Greedy subtask text after ``" Subtask:"`` (up to ``max_subtask_tokens`` or EOS), for batch
        row 0. ``cache``: each new token attends to the earlier tokens' cached keys and values (the
        same result as recomputing the whole causal sequence per token, which ``cache=False`` does)."""
        from wallbench.baselines.backbone import shared_text_encoder

        ids = self._text_ids(instruction, None) + self.ids(SUBTASK_HEADER)
        row = [f[:1] for f in features]
        vl, valid, n_img = self._vl_tokens(row, [ids])
        (out, _), past = self.transformer([vl, None], self.mask(valid, 0))
        written: list[int] = []
        for _ in range(self.max_subtask_tokens):
            assert out is not None
            token = int(self.cot_vocab[int(self.cot_head(out[0, -1]).argmax())])
            if token == EOS:
                ids.append(token)
                break
            if len(ids) >= self.prompt.max_text:
                break
            ids.append(token)
            written.append(token)
            if cache:  # one new token, at its text position, seeing everything before it and itself
                step = self.prompt.text(torch.tensor([[token]], device=vl.device), offset=len(ids) - 1)
                n = past[0][0].shape[2] + 1
                (out, _), past = self.transformer([step, None], torch.ones(1, 1, n, dtype=torch.bool), past=past)
            else:
                vl, valid, _ = self._vl_tokens(row, [ids])
                (out, _), _ = self.transformer([vl, None], self.mask(valid, 0))
        return shared_text_encoder().decode(written).strip(), ids

    @torch.no_grad()
    def sample(
        self,
        images: Mapping[str, torch.Tensor],
        state: torch.Tensor,
        generator: torch.Generator | None = None,
        instruction: str = "",
        subtask: str | None = None,
        steps: int | None = None,
        mode: str | None = None,
    ) -> torch.Tensor:
        """Normalised action chunks ``(B, H, A)``; ``mode`` ``cot`` writes each row's subtask first
        (row 0's kept in :attr:`generated_subtask`), ``flat`` goes straight to the actions; a given
        ``subtask`` is used as the written one."""
        mode = mode or self.inference
        features = self.batch_features(images) if "features" in images else self.frame_features(images)
        b, device = features[0].shape[0], features[0].device
        self.generated_subtask = None
        if subtask:
            rows = [self._text_ids(instruction, subtask)] * b
        elif mode == "cot" and self.cot:
            written = [self.write_subtask([f[r : r + 1] for f in features], instruction) for r in range(b)]
            self.generated_subtask = written[0][0]
            rows = [ids for _, ids in written]
        else:
            rows = [self._text_ids(instruction, None)] * b
        vl, valid, _ = self._vl_tokens(features, rows)
        mask = self.mask(valid, self.suffix_size)
        n = vl.shape[1]
        _, cache = self.transformer([vl, None], mask[:, :n, :n])
        x = torch.randn((b, self.action_horizon, self.action_dim), generator=generator).to(device)

        def velocity(x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
            (_, out), _ = self.transformer([None, self._action_tokens(state, x_t, t)], mask[:, n:, :], past=cache)
            assert out is not None
            return self.action_output(out)

        x = integrate(velocity, x, 0.0, 1.0, steps or self.flow_steps)  # from noise (t = 0) to actions
        return x.clamp(-1, 1)
