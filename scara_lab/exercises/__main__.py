"""Command line: ``python -m scara_lab.exercises release|grade ...``."""

from __future__ import annotations

import argparse
import sys

from .release import ReleaseError, default_source


def main(argv: list[str] | None = None) -> int:
    """Run the ``release`` or ``grade`` command; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m scara_lab.exercises",
        description="Homework of the scara_lab course: release student versions, grade submissions.")
    sub = parser.add_subparsers(dest="command", required=True)

    rel = sub.add_parser("release", help="write the student versions of the instructor notebooks")
    rel.add_argument("--out", required=True, help="folder for the student versions")
    rel.add_argument("--source", default=None,
                     help=f"folder of the instructor notebooks (default {default_source()})")

    gr = sub.add_parser("grade", help="grade a folder of submitted notebooks")
    gr.add_argument("folder", help="the submissions (searched recursively for *.ipynb)")
    gr.add_argument("--out", default="grades.csv",
                    help="the CSV to write: notebook, exercise, points, max_points, message")
    gr.add_argument("--timeout", type=float, default=120.0,
                    help="seconds per notebook, its cells and checks together (default 120)")
    gr.add_argument("--cell-timeout", type=float, default=None,
                    help="seconds for any one cell or check (default: half of --timeout)")
    gr.add_argument("--jobs", type=int, default=1,
                    help="notebooks graded at the same time, each in its own kernel (default 1)")
    gr.add_argument("--seed", type=int, default=None,
                    help="the seed of the cases (default: a fresh secret one; give the same "
                         "seed to grade again with the same cases)")
    gr.add_argument("--memory", type=float, default=2.0,
                    help="GiB of memory per sandboxed kernel (default 2)")
    gr.add_argument("--processes", type=int, default=64,
                    help="processes per sandboxed kernel (default 64)")
    gr.add_argument("--questions", default=None,
                    help="the written questions' CSV (id, lesson, sheet, max_points, title); "
                         "default the kit's docs/teaching/written_questions.csv")
    gr.add_argument("--no-manual", action="store_true",
                    help="leave out the rows of the written questions (marked manual)")
    gr.add_argument("--unsafe", action="store_true",
                    help="grade without the bubblewrap sandbox: submissions run with your "
                         "rights (only for a machine where bubblewrap cannot be installed)")

    args = parser.parse_args(argv)
    if args.command == "release":
        from .release import release
        try:
            release(args.out, args.source)
        except ReleaseError as exc:
            print(f"release: {exc}", file=sys.stderr)
            return 2
        return 0

    from .grade import grade
    cell_timeout = args.cell_timeout if args.cell_timeout is not None else args.timeout / 2
    try:
        grade(args.folder, args.out, timeout=args.timeout, cell_timeout=cell_timeout,
              jobs=args.jobs, unsafe=args.unsafe, seed=args.seed,
              memory=int(args.memory * 2**30) if args.memory > 0 else args.memory,
              processes=args.processes, questions=args.questions, manual=not args.no_manual)
    except ValueError as exc:
        print(f"grade: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
