"""``read_mcap``: the CLI's MCAP logs as numpy arrays, for notebooks."""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from typing import Any

import numpy as np

from . import _grp_model as _native
from ._errors import McapError

__all__ = ["read_mcap"]

_Scalar = (int, float, str, bool, type(None))


def _is_flat(obj: dict[str, Any]) -> bool:
    return all(isinstance(v, _Scalar) for v in obj.values())


def _walk(obj: dict[str, Any], prefix: str, out: dict[str, Any], top: set[str]) -> None:
    for key, value in obj.items():
        name = prefix + key
        if isinstance(value, dict):
            _walk(value, name + ".", out, top)
        elif (
            isinstance(value, list)
            and value
            and all(isinstance(e, dict) and _is_flat(e) for e in value)
        ):
            # A list of flat objects (e.g. /grp/hip's `layers`): one 2-D column per field,
            # named by the field alone when that name is free at the top level.
            keys: dict[str, None] = {}
            for e in value:
                keys.update(dict.fromkeys(e))
            for k in keys:
                col = k if (prefix == "" and k not in top) else f"{name}.{k}"
                out[col] = [e.get(k) for e in value]
        else:
            out[name] = value


def _column(values: list[Any]) -> np.ndarray[Any, Any]:
    present = [v for v in values if v is not None]
    if all(isinstance(v, bool) for v in present) and len(present) == len(values) and present:
        return np.array(values, dtype=bool)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        if len(present) == len(values) and all(isinstance(v, int) for v in present):
            return np.array(values, dtype=np.int64)
        return np.array([np.nan if v is None else v for v in values], dtype=np.float64)
    if all(isinstance(v, str) for v in present) and len(present) == len(values):
        return np.array(values, dtype=str)
    if all(
        isinstance(v, list)
        and all(isinstance(e, (int, float, type(None))) and not isinstance(e, bool) for e in v)
        for v in present
    ):
        width = max((len(v) for v in present), default=0)
        out = np.full((len(values), width), np.nan)
        for i, v in enumerate(values):
            if v:
                out[i, : len(v)] = [np.nan if e is None else e for e in v]
        return out
    col = np.empty(len(values), dtype=object)
    for i, v in enumerate(values):
        col[i] = v
    return col


def _flatten(messages: list[dict[str, Any]]) -> dict[str, np.ndarray[Any, Any]]:
    n = len(messages)
    top: set[str] = set()
    for m in messages:
        top.update(m)
    cols: dict[str, list[Any]] = {}
    for i, msg in enumerate(messages):
        flat: dict[str, Any] = {}
        _walk(msg, "", flat, top)
        for k, v in flat.items():
            cols.setdefault(k, [None] * n)[i] = v
    return {k: _column(v) for k, v in cols.items()}


def read_mcap(
    path: str | os.PathLike[str],
    *,
    topics: Iterable[str] | None = None,
) -> dict[str, dict[str, np.ndarray[Any, Any]]]:
    """Reads an MCAP log written by ``grp`` into per-topic numpy arrays.

    Returns ``{topic: {field: array}}`` with one row per message, in log order. Every topic has
    ``log_time_ns`` (uint64, ns). Numeric fields are float64 (int64 when every value is an
    integer) of shape (N,); string fields are str arrays; nested objects are flattened with
    dotted names (``translation.x``); a list of flat objects becomes one 2-D column per field,
    named by the field (``/grp/knee``'s ``layers[k].generator_nm`` → ``generator_nm`` of shape
    (N, m), ``responsibility`` (N, m)); optional fields that are absent are NaN. Anything
    deeper (the scene's entities) stays as Python objects (an object array).

    ``topics`` restricts the result to those topics. The file must first pass every check of
    ``grp inspect`` (magic, CRCs, summary and indexes, bounded chunk sizes, JSON schemas, time
    order): a damaged file raises :class:`~grp_model.McapError` saying what is wrong and where
    (its ``kind`` says what kind of damage). A missing file raises ``FileNotFoundError``.
    """
    wanted = None if topics is None else [str(t) for t in topics]
    raw = _native.read_mcap_raw(os.fspath(path), wanted)
    out: dict[str, dict[str, np.ndarray[Any, Any]]] = {}
    for topic, (times, text) in raw.items():
        try:
            messages = json.loads(text)
        except ValueError as e:
            raise McapError(f"{os.fspath(path)}: {topic}: a message is not JSON: {e}") from None
        if not all(isinstance(m, dict) for m in messages):
            raise McapError(f"{os.fspath(path)}: {topic}: a message is not a JSON object")
        cols = {"log_time_ns": np.asarray(times, dtype=np.uint64)}
        cols.update(_flatten(messages))
        out[topic] = cols
    return out
