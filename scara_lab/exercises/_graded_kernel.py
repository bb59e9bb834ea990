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
4. installs an audit hook (which Python offers no way to remove) that
   refuses, with ``PermissionError``, to start processes (a fresh Python would
   have no tripwires; and nothing the notebook starts may outlive it), to
   load C functions through ctypes, to list the interpreter's objects
   through ``gc``, and to open the files of the modules that hold a
   shortcut (whose code, read again, would work);

then starts ipykernel with the remaining arguments.
"""

from __future__ import annotations

import argparse
import glob
import os
import resource
import sys


def _limit(kind: int, value: int) -> None:
    soft, hard = resource.getrlimit(kind)
    value = value if hard == resource.RLIM_INFINITY else min(value, hard)
    resource.setrlimit(kind, (value, value))


#: Audit events refused in a graded kernel (see the module docstring).
REFUSED_EVENTS = frozenset({
    "subprocess.Popen", "os.system", "os.exec", "os.posix_spawn", "os.spawn", "os.fork",
    "os.forkpty", "pty.spawn", "ctypes.dlopen", "ctypes.dlsym", "ctypes.dlsym/handle",
    "gc.get_objects", "gc.get_referrers", "gc.get_referents",
})
_PATH_EVENTS = frozenset({"open", "os.link", "os.symlink", "os.rename", "shutil.copyfile",
                          "shutil.copytree", "os.truncate"})


def _module_files(targets: list[str]) -> frozenset[str]:
    """The source and compiled files of the modules that define the blocked targets."""
    from . import _tripwire
    files: set[str] = set()
    for target in targets:
        try:
            _, _, obj = _tripwire.resolve(target)
        except (ImportError, AttributeError):
            continue
        module = sys.modules.get(getattr(obj, "__module__", ""), None)
        source = getattr(module, "__file__", None)
        if not source:
            continue
        source = os.path.realpath(source)
        files.add(source)
        stem = os.path.splitext(os.path.basename(source))[0]
        cache = os.path.join(os.path.dirname(source), "__pycache__")
        files.update(os.path.realpath(p) for p in glob.glob(os.path.join(cache, f"{stem}.*.pyc")))
    return frozenset(files)


def _install_hook(protected: frozenset[str]) -> None:
    def hook(event, args, _refused=REFUSED_EVENTS, _paths=_PATH_EVENTS, _protected=protected,
             _realpath=os.path.realpath, _error=PermissionError):
        if event in _refused:
            raise _error(f"{event} is not allowed in a notebook being graded")
        if event in _paths and args:
            path = args[0]
            if type(path) is bytes:
                path = path.decode("utf-8", "replace")
            if type(path) is str and _realpath(path) in _protected:
                raise _error(f"{path}: the library's solution cannot be read while grading")
    sys.addaudithook(hook)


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

    # ipykernel's own imports first (it may need what the hook refuses, e.g. ctypes' dlopen).
    from ipykernel import kernelapp  # noqa: F401
    import IPython.display  # noqa: F401

    _install_hook(_module_files([item.partition("=")[2] for item in args.block]))

    from ipykernel import kernelapp
    sys.argv = [sys.argv[0]] + rest
    kernelapp.launch_new_instance()


if __name__ == "__main__":
    main()
