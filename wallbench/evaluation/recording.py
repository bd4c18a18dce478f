"""Episode recordings: what the runner writes beside an episode's record.

A recorder sees every state of an episode and every action executed:

* ``observe(t, obs, images, info)`` for the state after ``t`` control steps (``t = 0`` right after
  reset, then after every step): the policy's observation, the camera images of that state
  (camera key -> HxWx3 uint8, rendered for recording when the policy does not see images) and
  the env's ``info``;
* ``act(t, action)`` for the action executed from state ``t`` (in the env's control mode);
* ``policy_subtask(t, text)`` / ``policy_thought(t, text)`` (optional) when the policy's own
  subtask or chain of thought changed, right after the ``act()`` whose chunk starts at step ``t``;
* ``close(record)`` at the end, with the episode's record as a plain dict (success, progress,
  failure, ...).

So state ``t`` and action ``t`` form the pair a learning dataset wants; the last state has no
action. Recordings never change results: they are no part of a run's configuration.

Recorders here: :class:`Mp4Recorder` (tiled cameras with the instruction and progress written on
them), :class:`RerunRecorder` (a rerun ``.rrd``: camera streams, actions, progress and the
stage-reached and subtask events on the ``step`` timeline). The LeRobot dataset capture lives in
:mod:`wallbench.evaluation.capture`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

Images = Mapping[str, NDArray[np.uint8]]


class EpisodeRecorder(Protocol):
    def observe(self, t: int, obs: Mapping[str, Any], images: Images, info: Mapping[str, Any]) -> None: ...

    def act(self, t: int, action: NDArray[np.float64]) -> None: ...

    def close(self, record: Mapping[str, Any]) -> None: ...


class Recorders:
    """An episode's recorders as one observer: those the job asks for (mp4, rerun, dataset
    capture) and any passed in. A recorder that fails (a full disk, a missing package) is dropped
    and its error kept in :attr:`errors`: recordings never change an episode's result."""

    def __init__(self, job: Any, env: Any, episode_info: Mapping[str, Any], extra: Sequence[Any] = ()) -> None:
        env = env.unwrapped
        self.env = env
        self.errors: list[str] = []
        self.active: list[Any] = list(extra)
        fps = int(round(env.spec_task.control_hz))
        described = {**episode_info, "episode_index": job.index, "split": job.split}
        action_names = env.action_layout.names()
        makers: list[tuple[str, Callable[[], Any]]] = []
        if job.video is not None:
            makers.append(("mp4", lambda: Mp4Recorder(job.video, described, fps)))
        if job.rerun is not None:
            makers.append(("rerun", lambda: RerunRecorder(job.rerun, described, action_names)))
        if job.capture is not None:
            from wallbench.evaluation.capture import EpisodeCapture, state_names

            captured = {**described, "robot_type": env.sim.embodiment.map.name}
            makers.append(
                ("dataset", lambda: EpisodeCapture(job.capture, captured, state_names(env), action_names, fps))
            )
        for name, make in makers:
            try:
                self.active.append(make())
            except Exception as exc:  # noqa: BLE001 - reported in the record
                self.errors.append(f"{name}: {type(exc).__name__}: {exc}")

    def _each(self, method: str, *args: Any) -> None:
        for recorder in list(self.active):
            call = getattr(recorder, method, None)
            if call is None:
                continue
            try:
                call(*args)
            except Exception as exc:  # noqa: BLE001 - reported in the record
                self.active.remove(recorder)
                self.errors.append(f"{type(recorder).__name__}.{method}: {type(exc).__name__}: {exc}")

    def observe(self, t: int, obs: Mapping[str, Any], info: Mapping[str, Any]) -> None:
        """State ``t``; the camera images are the policy's own when it sees them, else rendered
        for the recording (only when there is a recorder)."""
        if self.active:
            if not isinstance(obs, Mapping):  # a flat vector: recorders get the named entries
                ee, joint = self.env.controller.proprio()
                obs = {"proprio_ee": ee, "proprio_joint": joint, "instruction": info["instruction"]}
            images = obs.get("images") or self.env.rig.render(self.env.sim.data)
            self._each("observe", t, obs, images, info)

    def act(self, t: int, action: NDArray[np.float64]) -> None:
        self._each("act", t, action)

    def policy_subtask(self, t: int, text: str) -> None:
        self._each("policy_subtask", t, text)

    def policy_thought(self, t: int, text: str) -> None:
        self._each("policy_thought", t, text)

    def close(self, record: Mapping[str, Any]) -> None:
        self._each("close", record)


class Mp4Recorder:
    """An annotated mp4 at the control rate: the cameras tiled, task, step and progress on a banner."""

    def __init__(self, path: str | Path, episode_info: Mapping[str, Any], fps: int) -> None:
        from wallbench.video import VideoWriter

        self._writer = VideoWriter(path, fps=fps)
        self._head = f"{episode_info['task']} | {episode_info['split']} | episode {episode_info['episode_index']} " + (
            f"(seed {episode_info['seed']})" if "seed" in episode_info else "(sealed seed)"
        )

    def observe(self, t: int, obs: Mapping[str, Any], images: Images, info: Mapping[str, Any]) -> None:
        from wallbench.sim.render import tile
        from wallbench.video import annotate

        lines = [
            f"{self._head} | step {t} | progress {info['progress']:.2f}" + (" | SUCCESS" if info["success"] else ""),
            f"Instruction: {info['instruction']}",
        ]
        self._writer.add(annotate(tile(list(images.values())), lines, max_lines=4))

    def act(self, t: int, action: NDArray[np.float64]) -> None:
        pass

    def close(self, record: Mapping[str, Any]) -> None:
        self._writer.close()


class RerunRecorder:
    """A rerun recording (``.rrd``), one per episode, on the ``step`` timeline (control steps).

    Entities: ``cameras/<camera>`` (JPEG-compressed images), ``action/<field>`` (scalars, in the
    control mode's units), ``progress`` (scalar in [0, 1]), ``events/stages`` (a text event when a
    stage is reached), ``events/subtask`` (the oracle subtask when it changes; the policy's own
    under ``events/policy_subtask``), and ``episode`` (the instruction and, at the end, the outcome).
    Needs the ``rerun-sdk`` package (``pip install 'wallbench[rerun]'``).
    """

    def __init__(
        self,
        path: str | Path,
        episode_info: Mapping[str, Any],
        action_names: Sequence[str],
        jpeg_quality: int = 85,
    ) -> None:
        try:
            import rerun as rr
        except ImportError:
            raise RuntimeError("rerun recordings need the rerun-sdk package: pip install 'wallbench[rerun]'") from None
        self._rr = rr
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        name = f"{episode_info['task']}/{episode_info['split']}/{episode_info['episode_index']}"
        self._rec = rr.RecordingStream("wallbench", recording_id=f"{name}/seed{episode_info.get('seed', 'sealed')}")
        self._rec.save(str(self.path))
        self._names = list(action_names)
        self._quality = jpeg_quality
        self._reached: set[str] = set()
        self._subtask: str | None = None
        self._rec.set_time("step", sequence=0)
        self._rec.log("episode", rr.TextLog(f"instruction: {episode_info['instruction']}"))

    def observe(self, t: int, obs: Mapping[str, Any], images: Images, info: Mapping[str, Any]) -> None:
        rr = self._rr
        rec = self._rec
        rec.set_time("step", sequence=t)
        for camera, image in images.items():
            rec.log(f"cameras/{camera}", rr.Image(image).compress(jpeg_quality=self._quality))
        rec.log("progress", rr.Scalars(float(info["progress"])))
        for stage in info["stages"]:
            if stage["reached"] and stage["name"] not in self._reached:
                self._reached.add(stage["name"])
                rec.log("events/stages", rr.TextLog(f"reached {stage['name']}"))
        if info["subtask"] != self._subtask:
            self._subtask = info["subtask"]
            rec.log("events/subtask", rr.TextLog(str(info["subtask"])))

    def act(self, t: int, action: NDArray[np.float64]) -> None:
        rec = self._rec
        rec.set_time("step", sequence=t)
        for name, value in zip(self._names, action):
            rec.log(f"action/{name}", self._rr.Scalars(float(value)))

    def policy_subtask(self, t: int, text: str) -> None:
        self._rec.set_time("step", sequence=t)
        self._rec.log("events/policy_subtask", self._rr.TextLog(text))

    def close(self, record: Mapping[str, Any]) -> None:
        outcome = "success" if record.get("success") else "failure"
        detail = f" ({record['failure']})" if record.get("failure") else ""
        self._rec.log("episode", self._rr.TextLog(f"{outcome}, progress {record.get('progress', 0.0):.3f}{detail}"))
        self._rec.flush()
        self._rec.disconnect()
