"""Parts the vision-language-action baselines (``pi0``, ``wallx``) share: a transformer whose
tokens come in *streams* (each with its own feed-forward expert and, optionally, its own
attention weights) that all attend to each other through one attention per layer; the masks;
flow-matching time sampling and embedding; the prompt's text and image tokens.

Streams are the mixture-of-transformers of both models: π0's VLM and action expert are two
streams with their own weights (and widths), joined in attention; WALL-OSS's vision-language and
action FFN experts are two streams that share the attention weights, so each token's type alone
decides which FFN it goes through (static routing). Streams are contiguous runs of the sequence,
in order: stream 0's tokens come first.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn

from wallbench.baselines.backbone import FEATURE_DIM, TEXT_DIM, TOKENS_PER_IMAGE, shared_text_encoder


# ----------------------------------------------------------------------------- masks
def block_mask(ar: torch.Tensor, valid: torch.Tensor | None = None) -> torch.Tensor:
    """openpi's ``make_attn_mask``: token ``i`` attends to ``j`` when ``cumsum(ar)[j] <= cumsum(ar)[i]``.

    ``ar`` ``(B, N)`` marks (1) a token that starts a new block the earlier tokens cannot see;
    a run of zeros after it shares its block (bidirectional inside, seeing every block before).
    ``valid`` ``(B, N)`` masks padding out as keys (a padding token still attends, to itself at
    least, so that no row is empty; nothing reads it). Returns ``(B, N, N)`` bool."""
    cum = torch.cumsum(ar.long(), dim=1)
    mask = cum[:, None, :] <= cum[:, :, None]
    if valid is not None:
        mask = mask & valid[:, None, :]
        mask = mask | torch.eye(ar.shape[1], dtype=torch.bool, device=ar.device)[None]
    return mask


# ----------------------------------------------------------------------------- the transformer
class FeedForward(nn.Sequential):
    def __init__(self, width: int, mult: int) -> None:
        super().__init__(nn.Linear(width, width * mult), nn.GELU(approximate="tanh"), nn.Linear(width * mult, width))


class AttentionWeights(nn.Module):
    def __init__(self, width: int, heads: int, head_dim: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(width)
        self.qkv = nn.Linear(width, 3 * heads * head_dim)
        self.out = nn.Linear(heads * head_dim, width)


class StreamLayer(nn.Module):
    """One layer: each stream's tokens through its attention weights, one attention over the
    concatenated streams, then each stream's own FFN (its expert)."""

    def __init__(self, widths: Sequence[int], heads: int, head_dim: int, share_attention: bool, ffn_mult: int) -> None:
        super().__init__()
        if share_attention and len(set(widths)) != 1:
            raise ValueError(f"streams that share attention weights need one width, got {list(widths)}")
        self.heads, self.head_dim = heads, head_dim
        self.attention_of = [0] * len(widths) if share_attention else list(range(len(widths)))
        self.attention = nn.ModuleList(
            AttentionWeights(w, heads, head_dim) for w in (widths[:1] if share_attention else widths)
        )
        self.ffn_norm = nn.ModuleList(nn.LayerNorm(w) for w in widths)
        self.ffn = nn.ModuleList(FeedForward(w, ffn_mult) for w in widths)

    def forward(
        self,
        streams: Sequence[torch.Tensor | None],
        mask: torch.Tensor,
        past: tuple[torch.Tensor, torch.Tensor] | None = None,
    ) -> tuple[list[torch.Tensor | None], tuple[torch.Tensor, torch.Tensor]]:
        """``streams[i]`` ``(B, N_i, width_i)`` or None (absent: its keys and values, if any, are
        ``past``). ``mask`` ``(B, N_query, N_past + N_query)``. Returns the streams and this
        call's keys and values ``(B, heads, N_query, head_dim)``."""
        qs, ks, vs, sizes = [], [], [], []
        for i, x in enumerate(streams):
            if x is None:
                sizes.append(0)
                continue
            weights = self.attention[self.attention_of[i]]
            q, k, v = weights.qkv(weights.norm(x)).chunk(3, dim=-1)
            b, n, _ = x.shape
            qs.append(q.view(b, n, self.heads, self.head_dim).transpose(1, 2))
            ks.append(k.view(b, n, self.heads, self.head_dim).transpose(1, 2))
            vs.append(v.view(b, n, self.heads, self.head_dim).transpose(1, 2))
            sizes.append(n)
        q, k, v = torch.cat(qs, 2), torch.cat(ks, 2), torch.cat(vs, 2)
        new = (k, v)
        if past is not None:
            k, v = torch.cat([past[0], k], 2), torch.cat([past[1], v], 2)
        attended = nn.functional.scaled_dot_product_attention(q, k, v, attn_mask=mask[:, None])
        attended = attended.transpose(1, 2).flatten(2)
        out: list[torch.Tensor | None] = []
        start = 0
        for i, x in enumerate(streams):
            if x is None:
                out.append(None)
                continue
            part = attended[:, start : start + sizes[i]]
            start += sizes[i]
            x = x + self.attention[self.attention_of[i]].out(part)
            out.append(x + self.ffn[i](self.ffn_norm[i](x)))
        return out, new


class StreamTransformer(nn.Module):
    def __init__(
        self, widths: Sequence[int], layers: int, heads: int, head_dim: int, share_attention: bool, ffn_mult: int = 4
    ) -> None:
        super().__init__()
        self.layers = nn.ModuleList(
            StreamLayer(widths, heads, head_dim, share_attention, ffn_mult) for _ in range(layers)
        )
        self.final_norm = nn.ModuleList(nn.LayerNorm(w) for w in widths)

    def forward(
        self,
        streams: Sequence[torch.Tensor | None],
        mask: torch.Tensor,
        past: Sequence[tuple[torch.Tensor, torch.Tensor]] | None = None,
    ) -> tuple[list[torch.Tensor | None], list[tuple[torch.Tensor, torch.Tensor]]]:
        """All layers; returns the normed streams and each layer's keys and values (a cache for
        a later call whose queries come after these tokens)."""
        cache = []
        xs: list[torch.Tensor | None] = list(streams)
        for i, layer in enumerate(self.layers):
            xs, kv = layer(xs, mask, None if past is None else past[i])
            cache.append(kv if past is None else (torch.cat([past[i][0], kv[0]], 2), torch.cat([past[i][1], kv[1]], 2)))
        return [None if x is None else norm(x) for x, norm in zip(xs, self.final_norm)], cache


# ----------------------------------------------------------------------------- flow matching
def sample_time(batch: int, generator: torch.Generator | None, device: torch.device) -> torch.Tensor:
    """``t ~ Beta(1.5, 1)`` (both references' distribution), drawn with the caller's generator."""
    # Beta(a, 1) is U ** (1 / a): inverse-CDF sampling keeps it on the seeded generator
    u = torch.rand(batch, generator=generator, device="cpu").to(device)
    return u ** (1.0 / 1.5)


def time_embedding(t: torch.Tensor, dim: int, min_period: float = 4e-3, max_period: float = 4.0) -> torch.Tensor:
    """openpi's sine-cosine embedding of a time in [0, 1] (periods from ``min_period`` to ``max_period``)."""
    fraction = torch.linspace(0.0, 1.0, dim // 2, device=t.device)
    period = min_period * (max_period / min_period) ** fraction
    angle = 2 * math.pi * t[:, None] / period[None, :]
    return torch.cat([torch.sin(angle), torch.cos(angle)], dim=-1)


# ----------------------------------------------------------------------------- prompt tokens
@dataclass(frozen=True)
class TextBatch:
    ids: torch.Tensor
    """``(B, L)`` token ids, right-padded with 0."""
    valid: torch.Tensor
    """``(B, L)`` bool: not padding."""


def pad_ids(rows: Sequence[Sequence[int]], device: torch.device | str = "cpu", length: int | None = None) -> TextBatch:
    length = max([len(r) for r in rows] + [1]) if length is None else length
    ids = torch.zeros(len(rows), length, dtype=torch.long)
    valid = torch.zeros(len(rows), length, dtype=torch.bool)
    for i, row in enumerate(rows):
        row = list(row)[:length]
        ids[i, : len(row)] = torch.tensor(row, dtype=torch.long)
        valid[i, : len(row)] = True
    return TextBatch(ids.to(device), valid.to(device))


class PromptEmbedding(nn.Module):
    """Image tokens (frozen features -> a trained projection, a learned position per camera and
    grid cell) and text tokens (frozen 256-d embeddings -> a trained projection, a learned position)."""

    def __init__(self, cameras: int, width: int, max_text: int) -> None:
        super().__init__()
        self.image_proj = nn.Linear(FEATURE_DIM, width)
        self.image_pos = nn.Parameter(torch.randn(cameras * TOKENS_PER_IMAGE, width) * 0.02)
        self.text_proj = nn.Linear(TEXT_DIM, width)
        self.text_pos = nn.Parameter(torch.randn(max_text, width) * 0.02)
        self.max_text = max_text
        table = torch.from_numpy(shared_text_encoder().embeddings.astype("float32"))
        self.register_buffer("text_table", table, persistent=False)  # frozen, the package's: not in checkpoints

    def images(self, features: Sequence[torch.Tensor]) -> torch.Tensor:
        """Per camera ``(B, 9, 1280)`` float16 features -> ``(B, cameras * 9, width)``."""
        x = torch.cat([f.float() for f in features], dim=1)
        return self.image_proj(x) + self.image_pos

    def text(self, ids: torch.Tensor, offset: int = 0, extra: nn.Embedding | None = None) -> torch.Tensor:
        """``(B, L)`` ids -> ``(B, L, width)``; ``offset``: the first token's position. ``extra``
        embeds the ids from the tokenizer's vocabulary size on (``wallx``'s FAST action tokens)."""
        n = ids.shape[1]
        base = int(self.text_table.shape[0])
        x = self.text_proj(self.text_table[ids.clamp(max=base - 1)])
        if extra is not None:
            x = torch.where((ids >= base)[..., None], extra((ids - base).clamp(min=0)), x)
        return x + self.text_pos[offset : offset + n]


# ----------------------------------------------------------------------------- what both models share
class LanguageActionModel(nn.Module):
    """The prompt-side plumbing of ``pi0`` and ``wallx``: image tokens from frozen features (cached
    in training, computed from the frames at inference), prompt strings from a batch's indices,
    token ids (memoised), the DoF mask."""

    reads_language = True
    """The policy passes the instruction (and a given subtask) to :meth:`sample`."""

    def __init__(
        self,
        cameras: Sequence[str],
        state_dim: int,
        action_dim: int,
        action_horizon: int,
        texts: Mapping[str, Sequence[str]],
        image_encoder: str,
    ) -> None:
        super().__init__()
        self.cameras, self.state_dim, self.action_dim, self.action_horizon = (
            tuple(cameras),
            state_dim,
            action_dim,
            action_horizon,
        )
        self.instructions = list(texts.get("instructions", ()))
        self.subtasks = list(texts.get("subtasks", ()))
        self.image_encoder = image_encoder
        self.register_buffer("dof_mask", torch.ones(action_dim), persistent=False)
        """Which action numbers this embodiment uses (all of ours: one embodiment, 26 numbers)."""
        self._ids: dict[tuple[str, bool, bool], list[int]] = {}

    def ids(self, text: str, bos: bool = False, eos: bool = False) -> list[int]:
        key = (text, bos, eos)
        if key not in self._ids:
            self._ids[key] = shared_text_encoder().ids(text, bos=bos, eos=eos)
        return self._ids[key]

    def batch_features(self, batch: Mapping[str, Any]) -> list[torch.Tensor]:
        """The latest frame's cached features per camera, ``(B, 9, 1280)``."""
        return [batch["features"][c][:, -1] for c in self.cameras]

    def frame_features(self, images: Mapping[str, torch.Tensor]) -> list[torch.Tensor]:
        """Features of the latest frames ``{camera: (B, To, H, W, 3) uint8}`` (the cache's encoder and dtype)."""
        from wallbench.baselines.backbone import encoder_of

        encoder = encoder_of(self.image_encoder)
        device = next(self.parameters()).device
        return [encoder(images[c][:, -1].cpu()).to(device) for c in self.cameras]

    def batch_texts(self, batch: Mapping[str, Any]) -> tuple[list[str], list[str]]:
        tasks = batch["task_index"].tolist()
        subtasks = batch["subtask_index"].tolist()
        return [self.instructions[i] for i in tasks], [
            self.subtasks[i] if 0 <= i < len(self.subtasks) else "" for i in subtasks
        ]

    def build_action_tokens(self, width: int, input_dim: int) -> None:
        """The suffix's layers, in the stream of ``width``: the state projection (none without a
        state), the action tokens' input projection (from ``input_dim`` numbers per step), the MLP
        that joins them with the flow time's embedding, a learned position per step, the output."""
        self.state_proj = nn.Linear(self.state_dim, width) if self.state_dim else None
        self.action_in = nn.Linear(input_dim, width)
        self.action_time_in = nn.Linear(2 * width, width)
        self.action_time_out = nn.Linear(width, width)
        self.action_pos = nn.Parameter(torch.randn(self.action_horizon, width) * 0.02)
        self.action_out = nn.Linear(width, self.action_dim)

    def action_tokens(self, state: torch.Tensor, action_input: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """``[state token][action tokens]`` ``(B, 1 + H, width)`` (no state token without a state)
        from the state ``(B, To, S)`` (its latest step), ``(B, H, input_dim)`` and the time ``(B,)``."""
        actions = self.action_in(action_input) + self.action_pos
        times = time_embedding(t, actions.shape[-1])[:, None].expand(-1, actions.shape[1], -1)
        actions = self.action_time_out(nn.functional.silu(self.action_time_in(torch.cat([actions, times], dim=-1))))
        if self.state_proj is None:
            return actions
        return torch.cat([self.state_proj(state[:, -1])[:, None], actions], dim=1)

    @property
    def suffix_size(self) -> int:
        return self.action_horizon + (1 if self.state_dim else 0)

    def action_output(self, suffix_out: torch.Tensor) -> torch.Tensor:
        """The velocity (or target) per action step from the suffix's outputs."""
        return self.action_out(suffix_out[:, -self.action_horizon :])


def integrate(
    velocity: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    x: torch.Tensor,
    start: float,
    end: float,
    steps: int,
) -> torch.Tensor:
    """Euler steps of ``dx/dt = velocity(x, t)`` from time ``start`` to ``end`` (``t`` a ``(B,)`` tensor)."""
    dt = (end - start) / steps
    for i in range(steps):
        x = x + dt * velocity(x, torch.full((x.shape[0],), start + i * dt, device=x.device))
    return x
