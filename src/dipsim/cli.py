"""The ``dipsim`` command line: a thin layer over the library (docs/model.md §8).

Errors in the user's input are one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import pkgutil
import sys

import dipsim.commands
from dipsim.errors import EXIT_INTERRUPTED, EXIT_USAGE, InputError
from dipsim.provenance import version_string


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are a single line (no usage dump) with exit status 2."""

    def error(self, message: str):  # noqa: D102 - argparse API
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _command_modules():
    for info in sorted(pkgutil.iter_modules(dipsim.commands.__path__), key=lambda m: m.name):
        yield importlib.import_module(f"dipsim.commands.{info.name}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="dipsim",
        description="Dipolophoresis of ideally polarizable spheres "
        "(units: length a, velocity U0 = eps a E0^2/eta, time a/U0).",
    )
    parser.add_argument("--version", action="version", version=version_string())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in _command_modules():
        cmd = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.configure(cmd)
        cmd.set_defaults(handler=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        parser = build_parser()  # imports every command (numba): seconds in a fresh checkout
        args = parser.parse_args(argv)
    except KeyboardInterrupt:
        print("dipsim: interrupted while starting; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:  # commands that can resume say how themselves
        print(f"dipsim {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader went away (dipsim info | head): not an error
        try:  # and no second BrokenPipeError when Python flushes stdout at exit
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass  # stdout is no file (captured): nothing to flush
        return 0
    except InputError as err:
        print(f"dipsim {args.command}: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as err:
        advice = _ADVICE.get(err.errno)
        if advice is None:
            raise
        if hasattr(args, "out"):  # the commands that can write elsewhere
            advice = advice.replace(_ELSEWHERE, f"{_ELSEWHERE} (--out)")
        where = f"{err.filename}: " if err.filename else ""
        print(f"dipsim {args.command}: error: {where}{err.strerror}; {advice}", file=sys.stderr)
        return EXIT_USAGE


_AGAIN = (
    "run the same command again (what was written is kept; a run resumes from its last checkpoint)"
)
_ELSEWHERE = "write elsewhere"
_READ_ONLY = f"the file or directory is not writable: make it writable or {_ELSEWHERE}"
_ADVICE = {
    errno.ENOSPC: f"free some space and {_AGAIN}",
    errno.EDQUOT: f"free some space and {_AGAIN}",
    errno.EFBIG: f"the file size limit (ulimit -f) was reached: raise it and {_AGAIN}",
    errno.EACCES: _READ_ONLY,
    errno.EPERM: _READ_ONLY,
    errno.EROFS: _READ_ONLY,
    errno.ENOTDIR: f"a part of the path is a file, not a directory: {_ELSEWHERE}",
    errno.ENAMETOOLONG: f"a name in the path is too long (at most 255 bytes): {_ELSEWHERE}",
    errno.ENOENT: f"a directory on the path does not exist or cannot be made there: {_ELSEWHERE}",
}


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
