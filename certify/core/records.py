"""Typed records read back from their JSON form (issue 30, item 3): :func:`from_plain` rebuilds a frozen dataclass
from what :func:`certify.core.results.plain` made of it, field by field from the type hints (nested records, enums,
tuples, ``X | None``), and refuses a field it does not know or a value of the wrong kind.

What ``plain`` loses cannot come back: a NaN or an infinity was written as ``null``, and a ``dict`` field (free
JSON) reads back as JSON, its tuples as lists."""

from __future__ import annotations

import dataclasses
import enum
import types
import typing
from functools import cache

from .formats import format_of

__all__ = ["RecordError", "from_plain", "record_of", "header", "fields_of"]


class RecordError(ValueError):
    """JSON that is not the plain form of the record asked for (where: the path of fields to the bad value)."""


def header(kind: str) -> dict:
    """The first fields of every file of ``kind`` (a key of :data:`certify.core.formats.FORMATS`): its
    ``format`` from the registry and the ``kind`` itself, by which a reader tells the files apart."""
    return {"format": format_of(kind), "kind": kind}


def fields_of(kind: str, data, *, drop: tuple[str, ...] = ()) -> dict:
    """The fields of ``data`` after its :func:`header` and its ``generator`` stamp (and the names in ``drop``),
    once ``data`` is a file of ``kind`` in the registry's format; a file of another kind or format, an earlier
    one included, is refused by name."""
    expected = f"a {kind} file of format {format_of(kind)}"
    if not isinstance(data, dict):
        raise RecordError(f"{expected} expected, got a JSON {type(data).__name__}")
    if data.get("kind") != kind or data.get("format") != format_of(kind):
        got = "no kind" if "kind" not in data else f"kind {data['kind']!r}"
        raise RecordError(f"{expected} expected, got {got}, format {data.get('format')!r}")
    return {k: v for k, v in data.items() if k not in ("generator", "format", "kind", *drop)}


@cache
def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def from_plain(cls, data, where: str = ""):
    """The ``cls`` (a type hint: a dataclass, an enum, ``tuple[...]``, ``X | None``, a JSON scalar or ``dict``)
    whose plain form is ``data``."""
    where = where or getattr(cls, "__name__", str(cls))
    origin, args = typing.get_origin(cls), typing.get_args(cls)
    if origin in (typing.Union, types.UnionType):
        if data is None and type(None) in args:
            return None
        (kind,) = [a for a in args if a is not type(None)]
        return from_plain(kind, data, where)
    if dataclasses.is_dataclass(cls):
        return record_of(cls, data, where)
    if isinstance(cls, type) and issubclass(cls, enum.Enum):
        try:
            return cls(data)
        except ValueError:
            raise RecordError(f"{where}: {data!r} is no {cls.__name__}") from None
    if cls is tuple or origin is tuple:
        return _tuple(args, data, where)
    return _scalar(cls, data, where)


def record_of(cls, data, where: str = "", **given):
    """The dataclass ``cls`` whose fields are ``data``'s, read as :func:`from_plain` reads them, and ``given``'s,
    already typed (a field with its own reader, read by the caller)."""
    where = where or cls.__name__
    if not isinstance(data, dict):
        raise RecordError(f"{where}: a {cls.__name__} is an object, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise RecordError(f"{where}: {cls.__name__} has no field {', '.join(unknown)}")
    hints = _hints(cls)
    values = {name: from_plain(hints[name], value, f"{where}.{name}") for name, value in data.items()}
    try:
        return cls(**values, **given)
    except TypeError as exc:  # a field without a default is missing
        raise RecordError(f"{where}: {exc}") from None


def _tuple(args: tuple, data, where: str) -> tuple:
    if not isinstance(data, list):
        raise RecordError(f"{where}: a tuple is a list, got {type(data).__name__}")
    if not args:  # a bare `tuple`: its entries as JSON gave them, lists as tuples
        return tuple(_tuple((), v, where) if isinstance(v, list) else v for v in data)
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(from_plain(args[0], v, f"{where}[{i}]") for i, v in enumerate(data))
    if len(args) != len(data):
        raise RecordError(f"{where}: {len(args)} entries expected, got {len(data)}")
    return tuple(from_plain(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, data)))


def _scalar(cls, data, where: str):
    if cls is typing.Any:
        return data
    if cls is float and isinstance(data, (int, float)) and not isinstance(data, bool):
        return float(data)
    if isinstance(data, cls) and not (cls is int and isinstance(data, bool)):
        return data
    raise RecordError(f"{where}: a {getattr(cls, '__name__', cls)} expected, got {data!r}")
