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

**The curriculum** (``model.inspiration`` on; the card's ``train.inspiration_steps``,
``integration1_steps``, ``vqa_every``, ``vqa_every_subtask``). *Inspiration*: next-token losses
only, on embodied VQA (``[images][BOS "Question: ..."][" Answer: ..." EOS]``, the questions and
reference answers of :mod:`~wallbench.vqa.training`) and on FAST discrete action tokens
(``[images][BOS "Instruction: ..."][" Subtask: ..." EOS][" Action:" FAST tokens EOS]``, the
subtask where the frame is labelled and not dropped; :mod:`~wallbench.baselines.fast`); the FAST
tokens have their own embedding and share the output head with the text, after the text's ids.
*Integration 1*: the flow loss alone with the vision-language weights frozen (the trainer sets
``requires_grad`` from :meth:`WallX.vision_language_parameters`). *Joint*: everything, with VQA
samples interleaved (:meth:`WallX.loss`'s ``vqa``). The output head's vocabulary then also holds
the ids of the training answers, so the model can answer VQA (:meth:`WallX.answer`;
``--model baseline:RUN``, :class:`wallbench.vqa.models.BaselineVQAModel`).

**Chain of thought.** Where the demonstrations carry one (BlockSpell's expert writes the paper's
Figure 6 line; the dataset's ``thought_index``), the written path is ``" Thought: ..." " Subtask:
..." EOS``, and at inference the model writes its own headers; the thought it wrote is the
policy's ``thought`` (recorded by the runner).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import torch
from torch import nn
from torch.nn import functional as F

from wallbench.baselines.backbone import EOS
from wallbench.baselines.fast import FastTokenizer
from wallbench.baselines.vla import (
    LanguageActionModel,
    PromptEmbedding,
    StreamTransformer,
    integrate,
    pad_ids,
    sample_time,
)

SUBTASK_HEADER = " Subtask:"
THOUGHT_HEADER = " Thought:"
ANSWER_HEADER = " Answer:"
ACTION_HEADER = " Action:"
VL, ACTION = 0, 1
"""The experts: stream indices."""


def instruction_text(instruction: str) -> str:
    return f"Instruction: {instruction}"


def question_text(prompt: str) -> str:
    return f"Question: {prompt}"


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
        fast: Mapping[str, Any] | None = None,
    ) -> None:
        """``texts``: the training data's ``instructions``, ``subtasks`` and (with the curriculum)
        VQA ``answers``; ``fast``: the fitted FAST tokenizer (:meth:`FastTokenizer.to_json`), which
        ``model.inspiration`` needs."""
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
        self.inspiration = bool(model.get("inspiration", False))
        self.vqa_weight = float(model.get("vqa_weight", 1.0))
        self.fast_weight = float(model.get("fast_weight", 1.0))
        self.max_fast_tokens = int(model.get("max_fast_tokens", 96))
        self.max_answer_tokens = int(model.get("max_answer_tokens", 96))
        self.answers = list(texts.get("answers", ()))
        text_vocab = int(self.prompt.text_table.shape[0])
        self.fast_tokenizer: FastTokenizer | None = None
        self.fast_embed: nn.Embedding | None = None
        if self.inspiration:
            if fast is None:
                raise ValueError("wallx model.inspiration needs the fitted FAST tokenizer (fast=...)")
            self.fast_tokenizer = FastTokenizer.from_json(dict(fast))
            self.fast_embed = nn.Embedding(self.fast_tokenizer.vocab_size, width)
        # the head's vocabulary: the ids the subtask texts (and the VQA answers) use, EOS first,
        # then the FAST tokens after the text tokenizer's ids
        # the demonstrations' chains of thought, which the written path includes unless the card
        # leaves them out (model.thoughts = false: the subtask alone, as the cpu preset writes it)
        self.thoughts = list(texts.get("thoughts", ())) if bool(model.get("thoughts", True)) else []
        self.max_thought_tokens = int(model.get("max_thought_tokens", 96)) if self.thoughts else 0
        used = {i for s in self.subtasks for i in self._subtask_ids(s)}
        if self.thoughts:
            used |= set(self.ids(THOUGHT_HEADER)) | {i for t in self.thoughts for i in self.ids(t)}
            longest = (
                max((len(self._text_ids(i, None)) for i in self.instructions), default=0)
                + max(len(self.ids(THOUGHT_HEADER) + self.ids(t)) for t in self.thoughts)
                + max((len(self._subtask_ids(s)) for s in self.subtasks), default=0)
            )
            if self.cot and longest > self.prompt.max_text:
                raise ValueError(
                    f"wallx: the longest instruction, chain of thought and subtask take {longest} tokens, "
                    f"more than model.max_text {self.prompt.max_text}; raise it "
                    "(the cpu-cot and curriculum presets have 160), or leave the thought out (model.thoughts = false, "
                    "as the cpu preset does)"
                )
        if self.inspiration:
            used |= set(self.ids(ANSWER_HEADER)) | set(self.ids(ACTION_HEADER))
            used |= {i for a in self.answers for i in self.ids(a)}
        fast_ids = [text_vocab + k for k in range(self.fast_tokenizer.vocab_size)] if self.fast_tokenizer else []
        vocab = torch.tensor([EOS, *sorted(used - {EOS}), *fast_ids], dtype=torch.long)
        self.register_buffer("cot_vocab", vocab)
        lookup = torch.full((text_vocab + len(fast_ids),), -100, dtype=torch.long)
        lookup[vocab] = torch.arange(len(vocab))
        self.register_buffer("cot_index", lookup, persistent=False)
        self.cot_head = nn.Linear(width, len(vocab))
        self.generated_subtask: str | None = None
        self.generated_thought: str | None = None

    # -- the sequence
    def _vl_tokens(
        self, features: Sequence[torch.Tensor], texts: Sequence[Sequence[int]]
    ) -> tuple[torch.Tensor, torch.Tensor, int]:
        """Image then text tokens ``(B, 27 + L, W)``, their validity, and the image token count."""
        device = features[0].device
        text = pad_ids([list(t)[: self.prompt.max_text] for t in texts], device)
        images = self.prompt.images(features)
        n_img = images.shape[1]
        tokens = torch.cat([images, self.prompt.text(text.ids, extra=self.fast_embed)], dim=1)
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

    def _subtask_ids(self, subtask: str, thought: str = "") -> list[int]:
        """The written part: the chain of thought where there is one (``" Thought: ..."``), the
        subtask header's ids, then the subtask's and EOS (tokenised apart, so that the forced header
        at inference is exactly the header the model was trained after)."""
        reasoning = self.ids(THOUGHT_HEADER) + self.ids(thought) if thought else []
        return reasoning + self.ids(SUBTASK_HEADER) + self.ids(subtask, eos=True)

    def _text_ids(self, instruction: str, subtask: str | None, thought: str = "") -> list[int]:
        ids = self.ids(instruction_text(instruction), bos=True)
        return ids + self._subtask_ids(subtask, thought) if subtask is not None else ids

    def _batch_thoughts(self, batch: Mapping[str, Any]) -> list[str]:
        """Each row's chain of thought ("" where the frame has none)."""
        if "thought_index" not in batch:
            return [""] * int(batch["action"].shape[0])
        return [self.thoughts[i] if 0 <= i < len(self.thoughts) else "" for i in batch["thought_index"].tolist()]

    # -- training
    def vision_language_parameters(self) -> list[nn.Parameter]:
        """What Integration 1 freezes: the prompt embeddings, the shared attention, the VL expert,
        its final norm, the output head and the FAST embedding (all but the action branch)."""
        action = {id(p) for p in self._action_branch()}
        return [p for p in self.parameters() if id(p) not in action]

    def _action_branch(self) -> list[nn.Parameter]:
        mods: list[nn.Module] = [self.action_in, self.action_time_in, self.action_time_out, self.action_out]
        if self.state_proj is not None:
            mods.append(self.state_proj)
        for layer in self.transformer.layers:
            mods += [layer.ffn[ACTION], layer.ffn_norm[ACTION]]
        mods.append(self.transformer.final_norm[ACTION])
        return [self.action_pos, *(p for m in mods for p in m.parameters())]

    def _written(
        self, batch: Mapping[str, Any], subtasks: Sequence[str], generator: torch.Generator | None
    ) -> list[bool]:
        """Per row: does this sample take the written-subtask path (labelled, not dropped, Uni-CoT on)?"""
        b = batch["action"].shape[0]
        labelled = batch.get("subtask_labelled", torch.ones(b, dtype=torch.bool)).tolist()
        keep = (torch.rand(b, generator=generator) >= self.path_drop).tolist()
        return [self.cot and ok and k and bool(s) for ok, k, s in zip(labelled, keep, subtasks)]

    def _token_loss(
        self, vl_out: torch.Tensor, texts: Sequence[Sequence[int]], starts: Sequence[int | None], n_img: int
    ) -> torch.Tensor:
        """Next-token cross-entropy over the head's vocabulary on each row's ids from ``starts[row]``
        on (None: no loss on the row), the ids that fit in ``max_text``."""
        rows, cols, ids = [], [], []
        for row, (text, start) in enumerate(zip(texts, starts)):
            if start is None:
                continue
            for pos in range(max(start, 1), min(len(text), self.prompt.max_text)):
                rows.append(row)
                cols.append(n_img + pos - 1)  # the output before a token predicts it
                ids.append(text[pos])
        logits = self.cot_head(vl_out)
        if not ids:
            return 0.0 * logits.sum()
        targets = torch.full(logits.shape[:2], -100, dtype=torch.long, device=logits.device)
        targets[torch.tensor(rows), torch.tensor(cols)] = self.cot_index[torch.tensor(ids, device=logits.device)]
        return F.cross_entropy(logits.reshape(-1, logits.shape[-1]), targets.reshape(-1), ignore_index=-100)

    def _language_loss(
        self, features: Sequence[torch.Tensor], texts: Sequence[Sequence[int]], starts: Sequence[int | None]
    ) -> torch.Tensor:
        """A vision-language-only pass (no action tokens) and its next-token loss."""
        vl, valid, n_img = self._vl_tokens(features, texts)
        (out, _), _ = self.transformer([vl, None], self.mask(valid, 0))
        assert out is not None
        return self._token_loss(out, texts, starts, n_img)

    def vqa_loss(self, vqa: Mapping[str, Any]) -> torch.Tensor:
        """Next-token loss on the reference answers of a VQA batch
        (:meth:`~wallbench.vqa.training.VQATrainingSet.batch`, tensors)."""
        texts, starts = [], []
        for prompt, answer in zip(vqa["prompts"], vqa["answers"]):
            question = self.ids(question_text(prompt), bos=True)
            texts.append(question + self.ids(ANSWER_HEADER) + self.ids(answer, eos=True)[: self.max_answer_tokens])
            starts.append(len(question))
        return self._language_loss(list(vqa["features"]), texts, starts)

    def fast_loss(self, batch: Mapping[str, Any], generator: torch.Generator | None) -> torch.Tensor:
        """Next-token loss on the FAST tokens of each window's action chunk (and its subtask, on the
        written path): the Inspiration stage's discrete action objective."""
        if self.fast_tokenizer is None:
            raise ValueError("wallx: the FAST objective needs model.inspiration")
        base = int(self.prompt.text_table.shape[0])
        instructions, subtasks = self.batch_texts(batch)
        written = self._written(batch, subtasks, generator)
        chunks = batch["action"].detach().cpu().numpy()
        texts, starts = [], []
        thoughts = self._batch_thoughts(batch)
        for row, (instruction, subtask, thought, w) in enumerate(zip(instructions, subtasks, thoughts, written)):
            ids = self._text_ids(instruction, None)
            starts.append(len(ids))
            if w:
                ids = ids + self._subtask_ids(subtask, thought)
            tokens = self.fast_tokenizer.encode(chunks[row])
            ids = ids + self.ids(ACTION_HEADER) + [base + k for k in tokens[: self.max_fast_tokens]]
            texts.append(ids + [EOS] if len(tokens) <= self.max_fast_tokens else ids)
        return self._language_loss(self.batch_features(batch), texts, starts)

    def loss(
        self,
        batch: Mapping[str, Any],
        generator: torch.Generator | None,
        stage: str = "joint",
        vqa: Mapping[str, Any] | None = None,
    ) -> torch.Tensor:
        """The training loss of ``stage`` (``inspiration``: VQA + FAST next-token losses;
        ``integration1``: the flow loss; ``joint``: flow + subtask tokens + the interleaved VQA).
        ``vqa``: a VQA batch (may be empty or None)."""
        has_vqa = vqa is not None and len(vqa["prompts"]) > 0
        if stage == "inspiration":
            loss = self.fast_weight * self.fast_loss(batch, generator)
            return loss + self.vqa_weight * self.vqa_loss(vqa) if has_vqa else loss  # type: ignore[arg-type]
        if stage not in ("integration1", "joint"):
            raise ValueError(f"wallx training stage {stage!r}; stages: inspiration, integration1, joint")
        actions = batch["action"]
        b, device = actions.shape[0], actions.device
        instructions, subtasks = self.batch_texts(batch)
        thoughts = self._batch_thoughts(batch)
        written = self._written(batch, subtasks, generator)
        texts = [
            self._text_ids(i, s if w else None, t) for i, s, t, w in zip(instructions, subtasks, thoughts, written)
        ]
        vl, valid, n_img = self._vl_tokens(self.batch_features(batch), texts)
        noise = torch.randn(actions.shape, generator=generator).to(device)
        t = sample_time(b, generator, device)
        x_t = (1 - t[:, None, None]) * noise + t[:, None, None] * actions
        action_tokens = self._action_tokens(batch["state"], x_t, t)
        (vl_out, act_out), _ = self.transformer([vl, action_tokens], self.mask(valid, action_tokens.shape[1]))
        assert vl_out is not None and act_out is not None
        dof = self.dof_mask.expand_as(actions)
        flow = ((self.action_output(act_out) - (actions - noise)) ** 2 * dof).sum() / dof.sum()
        if stage == "integration1":  # the vision-language side is frozen: the flow loss alone
            return flow
        # next-token loss on the written subtask's tokens (header, text, EOS)
        starts = [len(self._text_ids(i, None)) if w else None for i, w in zip(instructions, written)]
        loss = flow + self.cot_weight * self._token_loss(vl_out, texts, starts, n_img)
        return loss + self.vqa_weight * self.vqa_loss(vqa) if has_vqa else loss  # type: ignore[arg-type]

    # -- inference
    @torch.no_grad()
    def generate(
        self, features: Sequence[torch.Tensor], ids: list[int], max_tokens: int, cache: bool = True
    ) -> tuple[list[int], list[int]]:
        """Greedy text after the prompt ``ids`` (batch row 0 of ``features``), up to ``max_tokens``
        or EOS, over the head's text ids (never a FAST token). Returns the written ids (EOS not
        included) and the whole sequence. ``cache``: each new token attends to the earlier tokens'
        cached keys and values (the same result as recomputing the causal sequence per token,
        which ``cache=False`` does)."""
        ids = list(ids)
        row = [f[:1] for f in features]
        vl, valid, _ = self._vl_tokens(row, [ids])
        (out, _), past = self.transformer([vl, None], self.mask(valid, 0))
        text_vocab = int(self.prompt.text_table.shape[0])
        allowed = self.cot_vocab < text_vocab
        written: list[int] = []
        for _ in range(max_tokens):
            assert out is not None
            logits = self.cot_head(out[0, -1]).masked_fill(~allowed, float("-inf"))
            token = int(self.cot_vocab[int(logits.argmax())])
            if token == EOS:
                ids.append(token)
                break
            if len(ids) >= self.prompt.max_text:
                break
            ids.append(token)
            written.append(token)
            if cache:  # one new token, at its text position, seeing everything before it and itself
                token_ids = torch.tensor([[token]], device=vl.device)
                step = self.prompt.text(token_ids, offset=len(ids) - 1, extra=self.fast_embed)
                n = past[0][0].shape[2] + 1
                (out, _), past = self.transformer([step, None], torch.ones(1, 1, n, dtype=torch.bool), past=past)
            else:
                vl, valid, _ = self._vl_tokens(row, [ids])
                (out, _), _ = self.transformer([vl, None], self.mask(valid, 0))
        return written, ids

    @torch.no_grad()
    def write_plan(
        self, features: Sequence[torch.Tensor], instruction: str, cache: bool = True
    ) -> tuple[str, str, list[int]]:
        """Greedy chain of thought and subtask (:meth:`generate`) and the whole sequence's ids. A
        model trained without thoughts writes after the forced ``" Subtask:"``; one trained with
        them writes its own headers (``" Thought: ..."`` where it learnt one, then ``" Subtask: ..."``)."""
        from wallbench.baselines.backbone import shared_text_encoder

        decode = shared_text_encoder().decode
        if not self.thoughts:
            ids = self._text_ids(instruction, None) + self.ids(SUBTASK_HEADER)
            written, ids = self.generate(features, ids, self.max_subtask_tokens, cache)
            return "", decode(written).strip(), ids
        ids = self._text_ids(instruction, None)
        budget = len(self.ids(THOUGHT_HEADER)) + self.max_thought_tokens + len(self.ids(SUBTASK_HEADER))
        written, ids = self.generate(features, ids, budget + self.max_subtask_tokens, cache)
        text = decode(written)
        head, found, subtask = text.partition(SUBTASK_HEADER.strip())
        thought = head.strip().removeprefix(THOUGHT_HEADER.strip()).strip()
        return (thought, subtask.strip(), ids) if found else (thought, "", ids)

    @torch.no_grad()
    def write_subtask(
        self, features: Sequence[torch.Tensor], instruction: str, cache: bool = True
    ) -> tuple[str, list[int]]:
        """Greedy subtask text (:meth:`write_plan`, its thought left out) and the whole sequence's ids."""
        _, subtask, ids = self.write_plan(features, instruction, cache)
        return subtask, ids

    @torch.no_grad()
    def answer(self, features: Sequence[torch.Tensor], prompt: str) -> str:
        """Greedy answer to a VQA ``prompt`` about the images whose features fill the camera slots."""
        from wallbench.baselines.backbone import shared_text_encoder

        ids = self.ids(question_text(prompt), bos=True) + self.ids(ANSWER_HEADER)
        written, _ = self.generate(features, ids, self.max_answer_tokens)
        return shared_text_encoder().decode(written).strip()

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
        self.generated_subtask = self.generated_thought = None
        if subtask:
            rows = [self._text_ids(instruction, subtask)] * b
        elif mode == "cot" and self.cot:
            written = [self.write_plan([f[r : r + 1] for f in features], instruction) for r in range(b)]
            self.generated_thought, self.generated_subtask = written[0][0] or None, written[0][1]
            rows = [ids for _, _, ids in written]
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
