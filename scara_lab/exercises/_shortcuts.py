"""Library shortcuts: finding them in a student's source, refusing them while cases run.

Each exercise declares the functions that would solve it
(:attr:`scara_lab.exercises.Exercise.shortcuts`).  Two checks find a use:

- the source: the student's function, and the notebook's top-level
  definitions it refers to (helpers, aliases such as
  ``from scipy.interpolate import CubicSpline as CS``, ``f = sl.natural_spline``),
  followed from name to name, are searched for the shortcuts' identifiers
  (:func:`scan_notebook` on the grader's side, reading the submitted file;
  :func:`scan_function` in a student's session, reading the function);
- the call: while the cases run the shortcuts are tripwires
  (:mod:`scara_lab.exercises._tripwire`), so that a reference saved
  earlier, or one reached through another library function, refuses too.

Either way the exercise scores 0 with :func:`refusal`, the same words in a
student's session and in the grades.
"""

from __future__ import annotations

import ast
import inspect
import re
import textwrap
import types
from typing import Any, Callable, Iterable

from ._framework import FAIL_MARK
from ._registry import EXERCISES, Shortcut

__all__ = ["refusal", "scan_source", "scan_notebook", "scan_function", "Found"]

_MAGIC = re.compile(r"^\s*[%!?]")


class Found:
    """A shortcut found: which, and where (for the message)."""

    def __init__(self, shortcut: Shortcut, where: str = "") -> None:
        self.shortcut = shortcut
        self.where = where

    def __repr__(self) -> str:
        return f"Found({self.shortcut.shown!r}, {self.where!r})"


def refusal(name: str, shown: str, where: str = "") -> str:
    """The message for exercise ``name`` whose function uses the shortcut ``shown``."""
    ex = EXERCISES[name]
    place = f" ({where})" if where else ""
    return (f"{FAIL_MARK} {name}: 0/{ex.max_points} points: `{name}` uses {shown}{place}, which "
            f"solves this exercise by itself. The exercise asks you to build it: "
            f"{ex.asks}. Use numpy and your own helpers instead, and run the check again.")


# ----------------------------------------------------------------------------- source
def _parse(source: str) -> ast.Module | None:
    lines = ["" if _MAGIC.match(line) else line for line in source.splitlines()]
    try:
        return ast.parse("\n".join(lines))
    except SyntaxError:
        return None


def _body_without_docstring(node: ast.AST) -> list[ast.AST]:
    body = list(getattr(node, "body", []))
    if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None),
                                                             ast.Constant) \
            and isinstance(body[0].value.value, str):
        body = body[1:]
    return body


class _Words(ast.NodeVisitor):
    """Plain names, attributes, imported names and string constants of a piece of code."""

    def __init__(self) -> None:
        self.names: set[str] = set()       # read
        self.stored: set[str] = set()      # assigned (local names shadow a shortcut's)
        self.attrs: set[str] = set()

    def visit_Name(self, node: ast.Name) -> None:
        (self.names if isinstance(node.ctx, ast.Load) else self.stored).add(node.id)

    def visit_Attribute(self, node: ast.Attribute) -> None:
        self.attrs.add(node.attr)
        self.generic_visit(node)

    def visit_alias(self, node: ast.alias) -> None:
        for part in node.name.split("."):
            self.attrs.add(part)
        if node.asname:
            self.names.add(node.asname)

    def visit_Constant(self, node: ast.Constant) -> None:
        if isinstance(node.value, str) and node.value.isidentifier():
            self.attrs.add(node.value)         # getattr(sl, "natural_spline")

    def visit_FunctionDef(self, node: ast.FunctionDef) -> None:
        self.stored.add(node.name)           # a nested helper shadows a top-level name
        for item in node.decorator_list + _defaults(node.args):
            self.visit(item)
        self.stored.update(a.arg for a in node.args.args + node.args.kwonlyargs +
                           node.args.posonlyargs)
        for item in _body_without_docstring(node):
            self.visit(item)

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_ClassDef(self, node: ast.ClassDef) -> None:
        self.stored.add(node.name)
        for item in node.bases + node.decorator_list + _body_without_docstring(node):
            self.visit(item)


def _defaults(args: ast.arguments) -> list[ast.AST]:
    return [d for d in args.defaults + args.kw_defaults if d is not None]


def _words(nodes: Iterable[ast.AST]) -> _Words:
    words = _Words()
    for node in nodes:
        words.visit(node)
    return words


def _match(words: _Words, shortcuts: Iterable[Shortcut], own: set[str] = frozenset(),
           by_name: bool = True) -> Shortcut | None:
    """The first shortcut whose words the code uses; a plain name counts unless it is the
    student's own (``own``: defined in the notebook, or assigned in the code itself)."""
    for s in shortcuts:
        for w in s.words:
            if w in words.attrs:
                return s
            if by_name and not s.attribute_only and w in words.names and \
                    w not in own and w not in words.stored:
                return s
    return None


def _top_level(modules: Iterable[ast.Module]) -> dict[str, list[ast.AST]]:
    """Each top-level name → the statements that bind it (defs, assignments, imports)."""
    out: dict[str, list[ast.AST]] = {}

    def bind(name: str, node: ast.AST) -> None:
        out.setdefault(name, []).append(node)

    for module in modules:
        for stmt in module.body:
            if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                bind(stmt.name, stmt)
            elif isinstance(stmt, (ast.Import, ast.ImportFrom)):
                for alias in stmt.names:
                    bind((alias.asname or alias.name).split(".")[0], stmt)
            elif isinstance(stmt, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
                targets = stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target]
                for target in targets:
                    for node in ast.walk(target):
                        if isinstance(node, ast.Name):
                            bind(node.id, stmt.value if stmt.value is not None else stmt)
            else:       # for, with, if … at top level: whatever they bind
                for node in ast.walk(stmt):
                    if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                        bind(node.id, stmt)
    return out


def scan_source(modules: list[ast.Module], name: str, shortcuts: Iterable[Shortcut]
                ) -> Found | None:
    """Search function ``name`` and the top-level definitions it refers to, name by name."""
    shortcuts = list(shortcuts)
    if not shortcuts:
        return None
    defs = _top_level(modules)
    own = {n for n, nodes in defs.items()
           if any(not isinstance(x, (ast.Import, ast.ImportFrom)) for x in nodes)}
    functions = [n for n in defs.get(name, []) if isinstance(n, (ast.FunctionDef,
                                                                 ast.AsyncFunctionDef))]
    if not functions:
        return None
    seen = {name}
    todo: list[tuple[str, list[ast.AST]]] = [(name, functions)]
    while todo:
        what, nodes = todo.pop(0)
        words = _words(nodes)
        hit = _match(words, shortcuts, own)
        if hit is not None:
            where = "" if what == name else f"through `{what}`"
            return Found(hit, where)
        for ref in sorted(words.names - words.stored - seen):     # the globals it reads
            if ref in defs:
                seen.add(ref)
                todo.append((ref, defs[ref]))
    return None


def scan_notebook(sources: list[str], name: str) -> Found | None:
    """Search a notebook's code cells (their sources, in order) for exercise ``name``'s shortcuts."""
    modules = [m for m in (_parse(s) for s in sources) if m is not None]
    return scan_source(modules, name, EXERCISES[name].shortcuts)


# ----------------------------------------------------------------------------- a live function
def _code_words(code: types.CodeType, words: _Words) -> None:
    words.attrs.update(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            _code_words(const, words)
        elif isinstance(const, str) and const.isidentifier():
            words.attrs.add(const)


def scan_function(func: Callable, name: str, resolve: Callable[[str], Any] | None = None
                  ) -> Found | None:
    """Search a live function (a student's session) for exercise ``name``'s shortcuts.

    Its source when :mod:`inspect` finds it (else the names its code uses) for
    attributes and imports of a shortcut (``sl.natural_spline``), and the
    objects its global names refer to: an alias of a shortcut
    (``CS = CubicSpline`` in another cell) is the shortcut itself.
    """
    shortcuts = list(EXERCISES[name].shortcuts)
    if not shortcuts:
        return None
    code = getattr(func, "__code__", None)
    module = None
    try:
        module = _parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError):
        pass
    if module is not None:
        hit = _match(_words(module.body), shortcuts, by_name=False)
    elif isinstance(code, types.CodeType):
        words = _Words()
        _code_words(code, words)
        hit = _match(words, [s for s in shortcuts if s.attribute_only], by_name=False)
    else:
        hit = None
    if hit is not None:
        return Found(hit)
    # Global names that refer to a shortcut.
    if isinstance(code, types.CodeType) and resolve is not None:
        g = getattr(func, "__globals__", {})
        used: set[str] = set()
        stack = [code]
        while stack:
            c = stack.pop()
            used.update(c.co_names)
            stack.extend(k for k in c.co_consts if isinstance(k, types.CodeType))
        for s in shortcuts:
            try:
                target = resolve(s.target)
            except Exception:  # noqa: BLE001 - a shortcut of a library not importable here
                continue
            for n in sorted(used):
                obj = g.get(n)
                if obj is not None and (obj is target or getattr(obj, "__func__", None) is target):
                    return Found(s, "" if n in s.words else f"through `{n}`")
    return None
