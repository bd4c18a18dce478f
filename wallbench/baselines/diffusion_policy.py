"""Diffusion Policy (Chi et al., RSS 2023), the CNN-based variant with image observations.

* Observation encoder: one ResNet-style network per camera, trained from scratch, GroupNorm in
  place of BatchNorm, a spatial softmax (keypoint) head and a linear projection; the features of
  the ``To`` observation steps and the normalised state are concatenated into the U-Net's global
  condition.
* Noise model: a 1-D temporal convolution U-Net over the action chunk ``(H, A)``, conditioned by
  FiLM (per-channel scale and bias from the diffusion-step embedding and the observation).
* Diffusion: DDPM training with the ``squaredcos_cap_v2`` schedule, ``epsilon`` (or ``sample``)
  prediction; sampling with DDPM or DDIM (eta 0), clipped to the normalised range [-1, 1].

Inputs: images ``(B, To, H, W, 3)`` uint8 per camera, state ``(B, To, S)`` and actions
``(B, H, A)`` normalised (:mod:`wallbench.baselines.data`). No pretrained weights are used.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn


# ----------------------------------------------------------------------------- noise schedule
def squaredcos_cap_v2(steps: int, max_beta: float = 0.999) -> torch.Tensor:
    """Betas of the cosine schedule (Nichol & Dhariwal 2021), as float64."""

    def alpha_bar(t: float) -> float:
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

    betas = [min(1 - alpha_bar((i + 1) / steps) / alpha_bar(i / steps), max_beta) for i in range(steps)]
    return torch.tensor(betas, dtype=torch.float64)


class NoiseSchedule:
    """The forward process and the DDPM / DDIM reverse steps."""

    def __init__(self, train_steps: int, schedule: str, prediction: str, clip_sample: bool) -> None:
        if schedule != "squaredcos_cap_v2":
            raise ValueError(f"unknown noise schedule {schedule!r}; supported: squaredcos_cap_v2")
        if prediction not in ("epsilon", "sample"):
            raise ValueError(f"unknown prediction type {prediction!r}; supported: epsilon, sample")
        self.train_steps, self.prediction, self.clip_sample = train_steps, prediction, clip_sample
        self.betas = squaredcos_cap_v2(train_steps)
        self.alphas_cumprod = torch.cumprod(1.0 - self.betas, 0)

    def add_noise(self, x0: torch.Tensor, noise: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        ab = self.alphas_cumprod.to(x0.device)[t].to(x0.dtype).view(-1, 1, 1)
        return ab.sqrt() * x0 + (1 - ab).sqrt() * noise

    def _x0_eps(self, out: torch.Tensor, x: torch.Tensor, ab: float) -> tuple[torch.Tensor, torch.Tensor]:
        if self.prediction == "epsilon":
            x0 = (x - math.sqrt(1 - ab) * out) / math.sqrt(ab)
        else:
            x0 = out
        if self.clip_sample:
            x0 = x0.clamp(-1, 1)
        eps = (x - math.sqrt(ab) * x0) / math.sqrt(max(1 - ab, 1e-12))
        return x0, eps

    def timesteps(self, method: str, steps: int) -> list[int]:
        if method == "ddpm":
            return list(range(self.train_steps - 1, -1, -1))
        ratio = self.train_steps // steps
        return [i * ratio for i in range(steps - 1, -1, -1)]

    def step(
        self, method: str, out: torch.Tensor, t: int, prev_t: int, x: torch.Tensor, generator: torch.Generator | None
    ) -> torch.Tensor:
        ab = float(self.alphas_cumprod[t])
        ab_prev = float(self.alphas_cumprod[prev_t]) if prev_t >= 0 else 1.0
        x0, eps = self._x0_eps(out, x, ab)
        if method == "ddim":
            return math.sqrt(ab_prev) * x0 + math.sqrt(1 - ab_prev) * eps
        # DDPM posterior mean and the "fixed_small" variance
        beta = 1 - ab / ab_prev
        mean = (math.sqrt(ab_prev) * beta / (1 - ab)) * x0 + (math.sqrt(1 - beta) * (1 - ab_prev) / (1 - ab)) * x
        if t == 0:
            return mean
        var = max(beta * (1 - ab_prev) / (1 - ab), 1e-20)
        noise = torch.randn(x.shape, generator=generator, device=x.device, dtype=x.dtype)
        return mean + math.sqrt(var) * noise


# ----------------------------------------------------------------------------- image encoder
def _gn(channels: int) -> nn.GroupNorm:
    return nn.GroupNorm(max(1, channels // 16), channels)  # the reference's BatchNorm -> GroupNorm swap


class BasicBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.norm1 = _gn(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.norm2 = _gn(cout)
        self.skip = (
            nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), _gn(cout))
            if stride != 1 or cin != cout
            else nn.Identity()
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.relu(self.norm1(self.conv1(x)))
        return F.relu(self.norm2(self.conv2(y)) + self.skip(x))


class SpatialSoftmax(nn.Module):
    """Feature map ``(B, C, h, w)`` -> ``(B, 2K)`` expected image coordinates in [-1, 1] of K keypoint maps."""

    def __init__(self, channels: int, keypoints: int) -> None:
        super().__init__()
        self.keypoints = nn.Conv2d(channels, keypoints, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        maps = self.keypoints(x)
        b, k, h, w = maps.shape
        attention = F.softmax(maps.flatten(2), dim=-1)
        ys = torch.linspace(-1, 1, h, device=x.device, dtype=x.dtype)
        xs = torch.linspace(-1, 1, w, device=x.device, dtype=x.dtype)
        grid_y, grid_x = torch.meshgrid(ys, xs, indexing="ij")
        ex = (attention * grid_x.reshape(1, 1, -1)).sum(-1)
        ey = (attention * grid_y.reshape(1, 1, -1)).sum(-1)
        return torch.stack([ex, ey], dim=-1).reshape(b, 2 * k)


class ImageEncoder(nn.Module):
    """ResNet-18 layout (stem, four stages of basic blocks) with GroupNorm and a spatial softmax head."""

    def __init__(self, width: int, blocks: Sequence[int], keypoints: int, out_dim: int, stem_pool: bool) -> None:
        super().__init__()
        layers: list[nn.Module] = [nn.Conv2d(3, width, 7, 2, 3, bias=False), _gn(width), nn.ReLU()]
        if stem_pool:
            layers.append(nn.MaxPool2d(3, 2, 1))
        cin = width
        for stage, count in enumerate(blocks):
            cout = width * 2**stage
            for i in range(count):
                layers.append(BasicBlock(cin, cout, 2 if (i == 0 and stage > 0) else 1))
                cin = cout
        self.backbone = nn.Sequential(*layers)
        self.pool = SpatialSoftmax(cin, keypoints)
        self.project = nn.Linear(2 * keypoints, out_dim)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.project(self.pool(self.backbone(images)))


# ----------------------------------------------------------------------------- the U-Net
class Conv1dBlock(nn.Sequential):
    def __init__(self, cin: int, cout: int, kernel: int, groups: int) -> None:
        super().__init__(nn.Conv1d(cin, cout, kernel, padding=kernel // 2), nn.GroupNorm(groups, cout), nn.Mish())


class FiLMResBlock(nn.Module):
    def __init__(self, cin: int, cout: int, cond_dim: int, kernel: int, groups: int) -> None:
        super().__init__()
        self.block1 = Conv1dBlock(cin, cout, kernel, groups)
        self.block2 = Conv1dBlock(cout, cout, kernel, groups)
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * cout))
        self.skip = nn.Conv1d(cin, cout, 1) if cin != cout else nn.Identity()

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        scale, bias = self.film(cond).unsqueeze(-1).chunk(2, dim=1)
        return self.block2(self.block1(x) * scale + bias) + self.skip(x)


def step_embedding(t: torch.Tensor, dim: int) -> torch.Tensor:
    half = dim // 2
    freqs = torch.exp(-math.log(10000) * torch.arange(half, device=t.device, dtype=torch.float32) / (half - 1))
    angles = t.to(torch.float32)[:, None] * freqs[None, :]
    return torch.cat([angles.sin(), angles.cos()], dim=-1)


class ConditionalUnet1D(nn.Module):
    """Noise model over ``(B, H, A)`` action chunks. ``top_skip``: the decoder also takes the
    encoder's full-resolution features (the reference decoder has one level fewer and drops them)."""

    def __init__(
        self,
        action_dim: int,
        cond_dim: int,
        down_dims: Sequence[int],
        kernel: int,
        groups: int,
        step_dim: int,
        top_skip: bool,
    ) -> None:
        super().__init__()
        self.step_dim = step_dim
        self.step_mlp = nn.Sequential(nn.Linear(step_dim, 4 * step_dim), nn.Mish(), nn.Linear(4 * step_dim, step_dim))
        cond = cond_dim + step_dim
        dims = [action_dim, *down_dims]
        pairs = list(zip(dims[:-1], dims[1:]))
        self.down = nn.ModuleList()
        for i, (cin, cout) in enumerate(pairs):
            last = i == len(pairs) - 1
            self.down.append(
                nn.ModuleList(
                    [
                        FiLMResBlock(cin, cout, cond, kernel, groups),
                        FiLMResBlock(cout, cout, cond, kernel, groups),
                        nn.Conv1d(cout, cout, 3, 2, 1) if not last else nn.Identity(),
                    ]
                )
            )
        top = down_dims[-1]
        self.mid = nn.ModuleList(
            [FiLMResBlock(top, top, cond, kernel, groups), FiLMResBlock(top, top, cond, kernel, groups)]
        )
        self.up = nn.ModuleList()
        ups = list(reversed(pairs[1:]))
        if top_skip:
            ups.append((down_dims[0], down_dims[0]))
        for i, (cin, cout) in enumerate(ups):
            at_top = top_skip and i == len(ups) - 1
            self.up.append(
                nn.ModuleList(
                    [
                        FiLMResBlock(cout * 2, cin, cond, kernel, groups),
                        FiLMResBlock(cin, cin, cond, kernel, groups),
                        nn.ConvTranspose1d(cin, cin, 4, 2, 1) if not at_top else nn.Identity(),
                    ]
                )
            )
        start = down_dims[0]
        self.final = nn.Sequential(Conv1dBlock(start, start, kernel, groups), nn.Conv1d(start, action_dim, 1))

    def forward(self, x: torch.Tensor, t: torch.Tensor, global_cond: torch.Tensor) -> torch.Tensor:
        cond = torch.cat([self.step_mlp(step_embedding(t, self.step_dim)), global_cond], dim=-1)
        h = x.transpose(1, 2)  # (B, A, H)
        skips = []
        for res1, res2, down in self.down:
            h = res2(res1(h, cond), cond)
            skips.append(h)
            h = down(h)
        for res in self.mid:
            h = res(h, cond)
        for res1, res2, up in self.up:
            h = torch.cat([h, skips.pop()], dim=1)
            h = up(res2(res1(h, cond), cond))
        return self.final(h).transpose(1, 2)


# ----------------------------------------------------------------------------- the policy model
class DiffusionPolicy(nn.Module):
    """Observation encoders, the U-Net noise model and the noise schedule.

    ``cameras``: camera names (one encoder each); ``state_dim``/``action_dim``: model-space sizes;
    ``model``: the card's ``[model]`` table; ``diffusion``: its ``[diffusion]`` table."""

    def __init__(
        self,
        cameras: Sequence[str],
        state_dim: int,
        action_dim: int,
        obs_horizon: int,
        action_horizon: int,
        crop: int,
        model: Mapping[str, Any],
        diffusion: Mapping[str, Any],
    ) -> None:
        super().__init__()
        self.cameras, self.obs_horizon, self.action_horizon, self.crop = (
            tuple(cameras),
            obs_horizon,
            action_horizon,
            crop,
        )
        self.action_dim = action_dim
        feature = int(model.get("image_feature_dim", 64))
        self.encoders = nn.ModuleDict(
            {
                c: ImageEncoder(
                    int(model["encoder_width"]),
                    [int(b) for b in model["encoder_blocks"]],
                    int(model["spatial_softmax_keypoints"]),
                    feature,
                    bool(model.get("encoder_stem_pool", True)),
                )
                for c in self.cameras
            }
        )
        cond_dim = obs_horizon * (feature * len(self.cameras) + state_dim)
        self.unet = ConditionalUnet1D(
            action_dim,
            cond_dim,
            [int(d) for d in model["down_dims"]],
            int(model["kernel_size"]),
            int(model["groups"]),
            int(model["step_embed_dim"]),
            bool(model.get("unet_top_skip", False)),
        )
        self.schedule = NoiseSchedule(
            int(diffusion["train_steps"]),
            str(diffusion["schedule"]),
            str(diffusion["prediction"]),
            bool(diffusion["clip_sample"]),
        )
        self.inference = str(diffusion.get("inference", "ddim"))
        self.inference_steps = int(diffusion.get("inference_steps", 16))
        if self.inference not in ("ddim", "ddpm"):
            raise ValueError(f"unknown inference {self.inference!r}; supported: ddim, ddpm")

    def _images(self, images: torch.Tensor, generator: torch.Generator | None, train: bool) -> torch.Tensor:
        """``(N, H, W, 3)`` uint8 -> ``(N, 3, crop, crop)`` in [-1, 1].

        A random crop in training, the centre crop otherwise."""
        x = images.permute(0, 3, 1, 2).to(torch.float32) / 127.5 - 1.0
        size, crop = x.shape[-1], self.crop
        if crop >= size:
            return x.contiguous(memory_format=torch.channels_last)
        if train:
            offsets = torch.randint(0, size - crop + 1, (x.shape[0], 2), generator=generator)
            x = torch.stack([x[i, :, oy : oy + crop, ox : ox + crop] for i, (oy, ox) in enumerate(offsets.tolist())])
        else:
            o = (size - crop) // 2
            x = x[:, :, o : o + crop, o : o + crop]
        return x.contiguous(memory_format=torch.channels_last)

    def condition(
        self, images: Mapping[str, torch.Tensor], state: torch.Tensor, generator: torch.Generator | None, train: bool
    ) -> torch.Tensor:
        """Global condition ``(B, To * (features + S))``.

        From images ``{camera: (B, To, H, W, 3)}`` and state ``(B, To, S)``."""
        b, to = state.shape[:2]
        parts = []
        for camera in self.cameras:
            frames = images[camera]
            feats = self.encoders[camera](self._images(frames.reshape(-1, *frames.shape[2:]), generator, train))
            parts.append(feats.reshape(b, to, -1))
        parts.append(state)
        return torch.cat(parts, dim=-1).reshape(b, -1)

    def loss(self, batch: Mapping[str, Any], generator: torch.Generator | None) -> torch.Tensor:
        actions = batch["action"]
        cond = self.condition(batch["images"], batch["state"], generator, train=True)
        noise = torch.randn(actions.shape, generator=generator, dtype=actions.dtype).to(actions.device)
        t = torch.randint(0, self.schedule.train_steps, (actions.shape[0],), generator=generator).to(actions.device)
        out = self.unet(self.schedule.add_noise(actions, noise, t), t, cond)
        target = noise if self.schedule.prediction == "epsilon" else actions
        return F.mse_loss(out, target)

    @torch.no_grad()
    def sample(
        self,
        images: Mapping[str, torch.Tensor],
        state: torch.Tensor,
        generator: torch.Generator | None = None,
        method: str | None = None,
        steps: int | None = None,
    ) -> torch.Tensor:
        """Normalised action chunks ``(B, H, A)`` for the observations (``method``/``steps``: the card's by default)."""
        method = method or self.inference
        steps = steps or self.inference_steps
        cond = self.condition(images, state, None, train=False)
        shape = (state.shape[0], self.action_horizon, self.action_dim)
        x = torch.randn(shape, generator=generator, dtype=torch.float32).to(state.device)
        times = self.schedule.timesteps(method, steps)
        for i, t in enumerate(times):
            prev = times[i + 1] if i + 1 < len(times) else -1
            out = self.unet(x, torch.full((shape[0],), t, device=x.device, dtype=torch.long), cond)
            x = self.schedule.step(method, out, t, prev, x, generator)
        return x.clamp(-1, 1)
