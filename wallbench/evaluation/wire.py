"""The openpi policy-server wire format: msgpack frames in which NumPy arrays travel as
``{"__ndarray__": True, "data": bytes, "dtype": str, "shape": [...]}`` maps (and NumPy scalars as
``{"__npgeneric__": True, "data": value, "dtype": str}``), so wallbench servers and clients talk
to openpi's ``WebsocketClientPolicy`` and ``WebsocketPolicyServer``. No pickle anywhere: object
arrays are refused.
"""

from __future__ import annotations

from typing import Any

import msgpack
import numpy as np


def _encode(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "VOc":
            raise ValueError(f"arrays of dtype {obj.dtype} cannot be sent (no pickles on the wire)")
        return {
            b"__ndarray__": True,
            b"data": np.ascontiguousarray(obj).tobytes(),
            b"dtype": obj.dtype.str,
            b"shape": list(obj.shape),
        }
    if isinstance(obj, np.generic):
        return {b"__npgeneric__": True, b"data": obj.item(), b"dtype": obj.dtype.str}
    raise TypeError(f"cannot send a {type(obj).__name__}")


def _decode(obj: dict) -> Any:
    if b"__ndarray__" in obj:
        return np.frombuffer(obj[b"data"], dtype=np.dtype(obj[b"dtype"])).reshape(obj[b"shape"])
    if b"__npgeneric__" in obj:
        return np.dtype(obj[b"dtype"]).type(obj[b"data"])
    return obj


def pack(obj: Any) -> bytes:
    return msgpack.packb(obj, default=_encode)


def unpack(data: bytes) -> Any:
    return msgpack.unpackb(data, object_hook=_decode)
