"""Tripwires: library functions that would solve an exercise, made to refuse instead.

:func:`block` replaces the code of a function in place (``func.__code__``),
so that every reference to it, one saved before or a registry entry, reaches
the tripwire, which records the call and raises :class:`ShortcutRefused`.
A class is blocked through its ``__init__``.  :func:`unblock` puts the
originals back (a student's own session blocks only while the checker's
cases run); the grader's kernel blocks once, before any of the notebook's
code runs, and keeps no original.

This module imports the standard library only, and is loaded under the name
``_scara_lab_tripwire`` (:func:`load`), so that the files it blocks (scipy's
among them) can load it while they are still being imported.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
from typing import Any

NAME = "_scara_lab_tripwire"

#: Every refused call: (target, exercise) in the order they happened.
hits: list[tuple[str, str]] = []


class ShortcutRefused(BaseException):
    """A library function that solves an exercise was called while that exercise is checked.

    A ``BaseException``, so that an ``except Exception`` in the student's
    code does not hide it.
    """

    def __init__(self, target: str, exercise: str) -> None:
        super().__init__(f"{target} is not available while `{exercise}` is checked: the "
                         f"exercise asks you to build it")
        self.target = target
        self.exercise = exercise


def load() -> types.ModuleType:
    """This module, under its private name (one copy per process)."""
    if NAME in sys.modules:
        return sys.modules[NAME]
    spec = importlib.util.spec_from_file_location(NAME, __file__)
    module = importlib.util.module_from_spec(spec)
    sys.modules[NAME] = module
    spec.loader.exec_module(module)
    return module


def resolve(target: str) -> tuple[Any, str, Any]:
    """``"module:Qual.name"`` → (owner, attribute name, object); imports the module."""
    module_name, _, qualname = target.partition(":")
    owner: Any = importlib.import_module(module_name)
    *path, attr = qualname.split(".")
    for part in path:
        owner = getattr(owner, part)
    return owner, attr, getattr(owner, attr)


def _refuse(target: str, exercise: str) -> None:
    module = sys.modules.get(NAME)
    if module is not None:
        module.hits.append((target, exercise))
        raise module.ShortcutRefused(target, exercise)
    raise ShortcutRefused(target, exercise)


def _tripwire_code(target: str, exercise: str, free: int) -> types.CodeType:
    """A code object that refuses, with ``free`` free variables (``__code__`` needs as many)."""
    names = [f"_free{i}" for i in range(free)]
    lines = ["def _outer():"]
    lines += [f"    {n} = None" for n in names]
    lines += ["    def tripwire(*args, **kwargs):",
              f"        ({', '.join(names)}{',' if names else ''})" if names else "        pass",
              f"        __import__('sys').modules[{NAME!r}]._refuse({target!r}, {exercise!r})",
              "    return tripwire"]
    namespace: dict[str, Any] = {}
    exec(compile("\n".join(lines), f"<refused: {target}>", "exec"), namespace)  # noqa: S102
    return namespace["_outer"]().__code__


def block(target: str, exercise: str) -> tuple[Any, ...] | None:
    """Make ``target`` refuse; returns what :func:`unblock` needs (None if already blocked)."""
    owner, attr, obj = resolve(target)
    if isinstance(obj, type):
        init = obj.__dict__.get("__init__")
        if getattr(init, "_scara_lab_refused", False):
            return None

        def refused_init(self, *args, **kwargs):  # noqa: ARG001
            _refuse(target, exercise)
        refused_init._scara_lab_refused = True
        setattr(obj, "__init__", refused_init)
        return ("class", obj, init)
    func = getattr(obj, "__func__", obj)               # a method given through its class
    while hasattr(func, "__wrapped__") and not isinstance(func, types.FunctionType):
        func = func.__wrapped__
    if not isinstance(func, types.FunctionType):
        raise TypeError(f"cannot block {target}: a {type(obj).__name__}, not a function or class")
    if func.__code__.co_filename.startswith("<refused: "):
        return None
    original = func.__code__
    func.__code__ = _tripwire_code(target, exercise, len(func.__closure__ or ()))
    return ("function", func, original)


def unblock(records: list[Any]) -> None:
    """Undo :func:`block` (in reverse order)."""
    for record in reversed(records):
        if record is None:
            continue
        kind, obj, original = record
        if kind == "function":
            obj.__code__ = original
        elif original is None:
            del obj.__init__
        else:
            obj.__init__ = original
