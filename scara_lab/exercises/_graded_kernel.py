"""The kernel a submission is graded in: limits and tripwires first, then an IPython kernel.

``python -m scara_lab.exercises._graded_kernel [--memory B] [--processes N]
[--block EXERCISE=module:Qual.name ...] -f CONNECTION_FILE`` does, before any
of the notebook's code runs:

1. lowers its resource limits (address space, processes), which nothing
   it starts can raise again;
2. turns every shortcut of the notebook's exercises into a tripwire
   (:mod:`scara_lab.exercises._tripwire`), in place and keeping no original,
   so that no cell can save a working reference for later;
3. replaces the checkers the notebook imports by placeholders: the grader
   checks after the notebook has run, in its own process, and the notebook's
   own check cells need not spend the time;

then starts ipykernel with the remaining arguments.
"""

from __future__ import annotations

import argparse
import resource
import sys


def _limit(kind: int, value: int) -> None:
    soft, hard = resource.getrlimit(kind)
    value = value if hard == resource.RLIM_INFINITY else min(value, hard)
    resource.setrlimit(kind, (value, value))


def _placeholder(name: str):
    def check(function=None, *, seed=None, quiet=False, raise_on_fail=True):  # noqa: ARG001
        if not quiet:
            print(f"(check_{name}: the grader checks `{name}` once the notebook has run)")
    check.__name__ = f"check_{name}"
    return check


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--memory", type=int, default=None)
    parser.add_argument("--processes", type=int, default=None)
    parser.add_argument("--block", action="append", default=[])
    args, rest = parser.parse_known_args(sys.argv[1:] if argv is None else argv)
    if args.memory:
        _limit(resource.RLIMIT_AS, args.memory)
    if args.processes:
        _limit(resource.RLIMIT_NPROC, args.processes)

    from . import _tripwire
    tripwire = _tripwire.load()
    for item in args.block:
        exercise, _, target = item.partition("=")
        try:
            tripwire.block(target, exercise)
        except (ImportError, AttributeError, TypeError):
            continue            # not installed here: nothing to refuse

    from .. import exercises
    for name in exercises.EXERCISES:
        setattr(exercises, f"check_{name}", _placeholder(name))

    from ipykernel import kernelapp
    sys.argv = [sys.argv[0]] + rest
    kernelapp.launch_new_instance()


if __name__ == "__main__":
    main()
