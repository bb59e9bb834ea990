"""Plain data between the grader and a student's kernel: JSON only, bounded, no pickles.

The grader sends each case's arguments to the kernel and takes back what the
student's function returned or raised.  Both directions use this codec:
numbers, strings, lists, tuples, dicts with string keys and numeric numpy
arrays, as JSON; anything else the kernel returns becomes an
:class:`Opaque` stand-in (its type name, a short repr and, for a
dataclass, its fields), which the checkers' comparisons read like the
original.  Nothing is ever unpickled or evaluated, and every size is bounded
(:data:`MAX_ELEMENTS` per array, :data:`MAX_TEXT` per string,
:data:`MAX_DEPTH` of nesting), so an answer cannot make the grader allocate
without limit.

Only the standard library and numpy are imported: the kernel side runs it too.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

__all__ = ["encode", "decode", "encode_error", "Opaque", "RemoteError", "TooLarge",
           "MAX_ELEMENTS", "MAX_TEXT", "MAX_DEPTH"]

MAX_ELEMENTS = 200_000      # numbers in one array
MAX_TEXT = 4_000            # characters of one string
MAX_DEPTH = 8               # nesting of lists, tuples, dicts
MAX_ITEMS = 10_000          # items of one list, tuple or dict


class TooLarge(ValueError):
    """An answer beyond the codec's bounds."""


@dataclasses.dataclass
class Opaque:
    """What the grader knows of an object that is not plain data."""

    type: str
    text: str
    attrs: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __getattr__(self, name: str) -> Any:
        attrs = self.__dict__.get("attrs", {})
        if name in attrs:
            return attrs[name]
        raise AttributeError(name)

    def __repr__(self) -> str:
        return self.text


class RemoteError(Exception):
    """An exception the student's function raised in the kernel, as the grader sees it.

    ``str()`` gives its message; ``type_names`` the names of its classes (most
    derived first), so that a checker can ask whether it is a ``ValueError``;
    simple attributes (``reason``, ``line``…) are readable as attributes.
    """

    def __init__(self, type_names: list[str], message: str, attrs: dict[str, Any] | None = None,
                 not_written: bool = False) -> None:
        super().__init__(message)
        self.type_names = list(type_names) or ["Exception"]
        self.attrs = dict(attrs or {})
        self.not_written = bool(not_written)
        for key, value in self.attrs.items():
            if key.isidentifier() and not key.startswith("_") and key not in (
                    "type_names", "attrs", "not_written", "args"):
                setattr(self, key, value)

    @property
    def type_name(self) -> str:
        return self.type_names[0]

    def is_a(self, cls: type) -> bool:
        """Whether the original was an instance of a class named like ``cls``."""
        return cls.__name__ in self.type_names


def _text(value: str) -> str:
    return value if len(value) <= MAX_TEXT else value[:MAX_TEXT - 3] + "..."


def encode(value: Any, depth: int = 0) -> Any:
    """``value`` as JSON-ready plain data (see the module docstring)."""
    if depth > MAX_DEPTH:
        raise TooLarge(f"nested deeper than {MAX_DEPTH} levels")
    if value is None or isinstance(value, (bool, np.bool_)):
        return None if value is None else bool(value)
    if isinstance(value, (int, np.integer)):
        v = int(value)
        if abs(v) > 2**63:
            return {"__float__": repr(float(v))}
        return v
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else {"__float__": repr(v)}
    if isinstance(value, str):
        return _text(value)
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
        if value.size > MAX_ELEMENTS:
            raise TooLarge(f"an array of {value.size} numbers (at most {MAX_ELEMENTS})")
        kind = {"b": "bool", "i": "int64", "u": "int64", "f": "float64"}[value.dtype.kind]
        flat = value.astype(kind).ravel().tolist()
        if kind == "float64":
            flat = [v if math.isfinite(v) else {"__float__": repr(v)} for v in flat]
        return {"__ndarray__": {"dtype": kind, "shape": list(value.shape), "data": flat}}
    if isinstance(value, (list, tuple)):
        if len(value) > MAX_ITEMS:
            raise TooLarge(f"a sequence of {len(value)} items (at most {MAX_ITEMS})")
        items = [encode(v, depth + 1) for v in value]
        return {"__tuple__": items} if isinstance(value, tuple) else items
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        if len(value) > MAX_ITEMS:
            raise TooLarge(f"a dict of {len(value)} items (at most {MAX_ITEMS})")
        return {"__dict__": {_text(k): encode(v, depth + 1) for k, v in value.items()}}
    # Anything else: its type, a short repr, and a dataclass's fields.
    try:
        text = repr(value)
    except Exception as exc:  # noqa: BLE001 - a repr that raises is the student's bug
        text = f"<{type(value).__name__} whose repr raised {type(exc).__name__}>"
    attrs = {}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value)[:50]:
            try:
                attrs[f.name] = encode(getattr(value, f.name), depth + 1)
            except (TooLarge, AttributeError):
                continue
    return {"__object__": {"type": _text(type(value).__qualname__), "text": _text(text),
                           "attrs": attrs}}


def decode(data: Any, depth: int = 0) -> Any:
    """The inverse of :func:`encode` (arrays back as numpy arrays, objects as :class:`Opaque`).

    Raises
    ------
    TooLarge
        Data beyond the bounds, or of a shape :func:`encode` never writes.
    """
    if depth > MAX_DEPTH + 1:
        raise TooLarge(f"nested deeper than {MAX_DEPTH} levels")
    if data is None or isinstance(data, (bool, int, float)):
        return data
    if isinstance(data, str):
        return _text(data)
    if isinstance(data, list):
        if len(data) > MAX_ITEMS:
            raise TooLarge(f"a list of {len(data)} items")
        return [decode(v, depth + 1) for v in data]
    if isinstance(data, dict) and len(data) == 1:
        (key, body), = data.items()
        if key == "__float__" and isinstance(body, str) and _is_float(body):
            return float(body)
        if key == "__tuple__" and isinstance(body, list):
            return tuple(decode(data["__tuple__"], depth))
        if key == "__dict__" and isinstance(body, dict):
            return {str(k): decode(v, depth + 1) for k, v in body.items()}
        if key == "__ndarray__" and isinstance(body, dict):
            return _array(body)
        if key == "__object__" and isinstance(body, dict):
            attrs = body.get("attrs", {})
            return Opaque(str(body.get("type", "object"))[:MAX_TEXT],
                          str(body.get("text", ""))[:MAX_TEXT],
                          {str(k): decode(v, depth + 1) for k, v in
                           (attrs.items() if isinstance(attrs, dict) else [])})
    raise TooLarge(f"data of an unknown shape: {str(data)[:80]}")


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _array(body: dict[str, Any]) -> np.ndarray:
    dtype, shape, flat = body.get("dtype"), body.get("shape"), body.get("data")
    if dtype not in ("bool", "int64", "float64") or not isinstance(shape, list) or \
            not isinstance(flat, list) or not all(isinstance(s, int) and s >= 0 for s in shape):
        raise TooLarge("a malformed array")
    if len(flat) > MAX_ELEMENTS or len(flat) != math.prod(shape):
        raise TooLarge(f"an array of {len(flat)} numbers for shape {shape}")
    values = [decode(v, MAX_DEPTH) if isinstance(v, dict) else v for v in flat]
    if not all(isinstance(v, (int, float, bool)) for v in values):
        raise TooLarge("an array holding something other than numbers")
    return np.array(values, dtype=dtype).reshape(shape)


def encode_error(exc: BaseException, not_written: bool = False) -> dict[str, Any]:
    """An exception as plain data: class names, message, simple attributes."""
    names = [c.__name__ for c in type(exc).__mro__ if c not in (object,)][:12]
    try:
        message = str(exc)
    except Exception:  # noqa: BLE001 - a __str__ that raises
        message = f"<{type(exc).__name__} whose message could not be read>"
    attrs = {}
    for key in ("reason", "line", "path", "row"):
        value = getattr(exc, key, None)
        if isinstance(value, (str, int, float, bool)) or value is None:
            attrs[key] = _text(value) if isinstance(value, str) else value
        else:
            attrs[key] = _text(str(value))
    return {"types": [_text(n) for n in names], "message": _text(message), "attrs": attrs,
            "not_written": bool(not_written)}


def decode_error(data: Any) -> RemoteError:
    """The grader's stand-in for an exception encoded by :func:`encode_error`."""
    if not isinstance(data, dict):
        raise TooLarge("a malformed error")
    types = data.get("types")
    attrs = data.get("attrs") if isinstance(data.get("attrs"), dict) else {}
    clean = {str(k)[:40]: v for k, v in attrs.items()
             if v is None or isinstance(v, (str, int, float, bool))}
    return RemoteError([str(t)[:200] for t in types][:12] if isinstance(types, list) else [],
                       str(data.get("message", ""))[:MAX_TEXT], clean,
                       bool(data.get("not_written", False)))
