"""The ``mmp`` command (docs/design.md section 9): the parser, then one
command's function (cli/plan.py, cli/render.py, cli/bench.py), run with the
messages naming flags, its errors as exit statuses, Ctrl-C and SIGTERM.

Exit status: 0 ok, 3 when `mmp plan`'s query has no path (its output still
printed; cli/outcome.py), 2 bad input, 1 any other failure. Errors are one
line on stderr; ``--debug`` adds the traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from pathlib import Path
from typing import NoReturn, Optional, Sequence

from ..errors import InputError, MMPError, flag_names
from .bench import cmd_bench, cmd_gen, cmd_report
from .parser import build_parser as _build_parser
from .parser import one_line
from .plan import cmd_plan
from .query import join_negative_points, select_query
from .render import cmd_render

# select_query: the query the flags name, importable from here as before (plan and render use it).
__all__ = ["build_parser", "join_negative_points", "main", "select_query"]


def build_parser() -> argparse.ArgumentParser:
    return _build_parser(
        {"plan": cmd_plan, "render": cmd_render, "gen": cmd_gen, "bench": cmd_bench, "report": cmd_report}
    )


class Interrupted(BaseException):
    """SIGTERM: ends the command as Ctrl-C does (exit 143 instead of 130)."""

    exit_status = 143


def _on_sigterm(signum, frame):
    raise Interrupted()


def _exit_now(status: int) -> NoReturn:
    # Threads still waiting on a model call would hold a normal exit until
    # their timeout; every finished row is already on disk, so leave now.
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    finally:
        os._exit(status)


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    words = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(join_negative_points(words))
    args.words = words  # the command line as given (run.json and the reports record it)
    import signal
    import threading

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _run(parser, args)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _run(parser, args) -> int:
    try:
        from . import config

        # Only plan and bench read the config file: a broken one must not stop gen or render.
        # args.config is the --config path; args.config_table what the file holds.
        reads_config = args.command in ("plan", "bench")
        path = (args.config if args.config else config.default_path()) if reads_config else None
        args.config_table = config.load(path)
        config.resolve(args, args.config_table)
        with flag_names():  # messages name the flags, not the Python keywords
            return args.func(args)
    except InputError as exc:
        print(f"mmp: error: {one_line(str(exc), 2000)}", file=sys.stderr)
        if args.debug:
            traceback.print_exc()
        return 2
    except MMPError as exc:
        print(f"mmp: error: {one_line(str(exc), 2000)}", file=sys.stderr)
        if args.debug:
            traceback.print_exc()
        return 1
    except (KeyboardInterrupt, Interrupted) as exc:
        status = exc.exit_status if isinstance(exc, Interrupted) else 130
        out = getattr(args, "out", None)
        if args.command == "bench" and out and (Path(out) / "results.jsonl").exists():
            print(
                f"mmp: interrupted; every finished query is in {Path(out) / 'results.jsonl'}; "
                f"continue with the same command and --resume",
                file=sys.stderr,
            )
        else:
            print("mmp: interrupted", file=sys.stderr)
        _exit_now(status)
    except BrokenPipeError:  # stdout closed early (e.g. piped into head): not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except Exception as exc:  # a bug: still one line unless --debug
        print(
            f"mmp: internal error: {exc.__class__.__name__}: {one_line(str(exc), 2000)} (rerun with --debug)",
            file=sys.stderr,
        )
        if args.debug:
            traceback.print_exc()
        return 1
