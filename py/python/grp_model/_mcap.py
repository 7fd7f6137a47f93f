"""``read_mcap``: the CLI's MCAP logs as numpy columns (decoded in Rust), for notebooks."""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Iterable
from typing import Any

import numpy as np

from . import _grp_model as _native

__all__ = ["McapLog", "McapTopic", "read_mcap"]


def _frame_columns(topic: McapTopic) -> dict[str, np.ndarray[Any, Any]]:
    """The topic's columns with each 2-D column split into ``name[0]``, ``name[1]``, ..."""
    out: dict[str, np.ndarray[Any, Any]] = {}
    for name, col in topic.items():
        if col.ndim == 2:
            for k in range(col.shape[1]):
                out[f"{name}[{k}]"] = col[:, k]
        else:
            out[name] = col
    return out


class McapTopic(dict[str, "np.ndarray[Any, Any]"]):
    """One topic of a log: ``{field: array}``, one row per message, plus DataFrame views.

    A plain ``dict`` (so ``topic["t_s"]`` is a numpy array); :meth:`to_pandas`,
    :meth:`to_polars` and :meth:`frame` give the same columns as a DataFrame, with every 2-D
    column (a GRP layer field of shape (N, m)) split into ``name[0]`` … ``name[m-1]``.
    """

    def objects(self, field: str) -> np.ndarray[Any, Any]:
        """A column of JSON text (a nested field such as the scene's ``entities``) decoded
        into Python values (``json.loads`` per row; ``None`` stays ``None``), as an object
        array."""
        col = self[field]
        if col.dtype != object:
            raise TypeError(f"{field!r} is a {col.dtype} column, not a column of JSON text")
        out = np.empty(len(col), dtype=object)
        for i, text in enumerate(col):
            out[i] = None if text is None else json.loads(text)
        return out

    def to_pandas(self) -> Any:
        """The columns as a ``pandas.DataFrame`` (needs pandas; JSON-text columns stay object)."""
        try:
            pd = importlib.import_module("pandas")
        except ImportError:
            raise ImportError(
                "McapTopic.to_pandas needs pandas: pip install pandas (or use to_polars)"
            ) from None
        return pd.DataFrame(_frame_columns(self))

    def to_polars(self) -> Any:
        """The columns as a ``polars.DataFrame`` (needs polars; object columns become
        ``pl.Object``)."""
        try:
            pl = importlib.import_module("polars")
        except ImportError:
            raise ImportError(
                "McapTopic.to_polars needs polars: pip install polars (or use to_pandas)"
            ) from None
        series = []
        for name, col in _frame_columns(self).items():
            if col.dtype == object:
                series.append(pl.Series(name, col.tolist(), dtype=pl.Object))
            else:
                series.append(pl.Series(name, col))
        return pl.DataFrame(series)

    def frame(self) -> Any:
        """:meth:`to_pandas` when pandas is installed, else :meth:`to_polars`; ImportError
        when neither is."""
        try:
            importlib.import_module("pandas")
        except ImportError:
            try:
                importlib.import_module("polars")
            except ImportError:
                raise ImportError(
                    "McapTopic.frame needs pandas or polars: pip install pandas"
                ) from None
            return self.to_polars()
        return self.to_pandas()


class McapLog(dict[str, McapTopic]):
    """A log read by :func:`read_mcap`: ``{topic: McapTopic}``, in topic order.

    A plain ``dict`` of topics; :meth:`to_pandas`, :meth:`to_polars` and :meth:`frame`
    convert every topic (``{topic: DataFrame}``), or one when ``topic`` is given.
    """

    def _pick(self, topic: str | None) -> list[str]:
        if topic is None:
            return list(self)
        if topic not in self:
            raise KeyError(f"no topic {topic!r} in this log; it has {sorted(self)}")
        return [topic]

    def to_pandas(self, topic: str | None = None) -> Any:
        """``{topic: pandas.DataFrame}``, or the one DataFrame of ``topic``."""
        frames = {t: self[t].to_pandas() for t in self._pick(topic)}
        return frames if topic is None else frames[topic]

    def to_polars(self, topic: str | None = None) -> Any:
        """``{topic: polars.DataFrame}``, or the one DataFrame of ``topic``."""
        frames = {t: self[t].to_polars() for t in self._pick(topic)}
        return frames if topic is None else frames[topic]

    def frame(self, topic: str | None = None) -> Any:
        """As :meth:`to_pandas` with pandas installed, else as :meth:`to_polars`."""
        frames = {t: self[t].frame() for t in self._pick(topic)}
        return frames if topic is None else frames[topic]


def read_mcap(
    path: str | os.PathLike[str],
    *,
    topics: Iterable[str] | None = None,
) -> McapLog:
    """Reads an MCAP log written by ``grp`` into per-topic numpy arrays.

    Returns ``{topic: {field: array}}`` (an :class:`McapLog` of :class:`McapTopic`, both
    ``dict`` subclasses) with one row per message, in log order. Every topic has
    ``log_time_ns`` (uint64, ns). Numeric fields are float64 (int64 when every value is an
    integer) of shape (N,); string fields are str arrays; nested objects are flattened with
    dotted names (``translation.x``); a list of flat objects becomes one 2-D column per field,
    named by the field (``/grp/knee``'s ``layers[k].generator_nm`` → ``generator_nm`` of shape
    (N, m), ``responsibility`` (N, m)); optional fields that are absent are NaN. Anything
    deeper (the scene's entities) is an object array of each row's JSON text (``None`` where
    absent): ``log[topic].objects("entities")`` decodes it into Python values. (Until 0.1.0
    such columns held the decoded values; decoding them for every message cost most of the
    reading time.)

    The messages are decoded into columns in Rust (no Python object per message). For a
    DataFrame, ``read_mcap(path)["/swingleg/state"].to_pandas()`` (or ``.to_polars()``, or
    ``.frame()`` for whichever is installed); ``read_mcap(path).to_pandas()`` converts every
    topic.

    ``topics`` restricts the result to those topics. The file must first pass every check of
    ``grp inspect`` (magic, CRCs, summary and indexes, bounded chunk sizes, every message read
    into the type of its schema, time order): a damaged or foreign file raises :class:`~grp_model.McapError` saying what is
    wrong and where (its ``kind`` says what kind of damage). A missing file raises
    ``FileNotFoundError``.
    """
    wanted = None if topics is None else [str(t) for t in topics]
    raw = _native.read_mcap_columns(os.fspath(path), wanted)
    return McapLog((topic, McapTopic(cols)) for topic, cols in raw.items())
