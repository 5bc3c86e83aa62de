"""One entry point: ``python -m nope_pl <subcommand>``.

``fit``, ``validate``, ``test`` and ``predict`` are LightningCLI's; the project's own tools
(``render``, ``preview``, ``pose``, ``sweep``, ``check-data``, ``benchmark``, ``bop``) are plain functions
``main(argv: list[str]) -> int`` registered in :data:`SUBCOMMANDS` and imported lazily, so
``--help`` stays fast and a broken optional tool cannot break training.

Errors: a :class:`~nope_pl.errors.NopeError` (bad input, checkpoint or dataset) is printed as
one line naming the file or option, exit status 2. Any other exception is printed as one line
too, with its type, exit status 1; ``--debug`` (anywhere on the command line) or
``NOPE_PL_DEBUG=1`` shows the full traceback instead.
"""

from __future__ import annotations

import importlib
import os
import sys

__all__ = ["SUBCOMMANDS", "main"]

LIGHTNING_SUBCOMMANDS = {
    "fit": "train a model (NOPE, PIZZA or the embedded encoder) from a --config",
    "validate": "run the validation loop of a config on a checkpoint (--ckpt_path)",
    "test": "full evaluation: the paper's Table 1 (results.json/.csv/.md in the run dir)",
    "predict": "write per-pair predictions for a dataset split",
}

#: name -> ("module:function", one-line help). The function takes argv and returns an exit code.
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "render": ("nope_pl.render.cli:main", "render the synthetic benchmark dataset to disk"),
    "mirror": ("nope_pl.render.mirror:main", "mirror a rendered dataset (views flipped: exact views of the mirrored objects)"),
    "preview": ("nope_pl.render.cli:preview_main", "contact sheet of every category / templates"),
    "pose": ("nope_pl.inference.cli:main", "estimate the relative pose of your own ref/query images"),
    "sweep": ("nope_pl.sweeps.cli:main", "robustness sweeps (occlusion) over checkpoints"),
    "check-data": ("nope_pl.data.validate:main", "validate a dataset folder, list every problem"),
    "benchmark": ("nope_pl.benchmarks:main", "speed benchmarks (render, template bank, matching)"),
    "bop": ("nope_pl.bop.cli:main", "BOP datasets: render the synthetic cluttered set; evaluate NOPE / CAD templates (VSD, MSSD, MSPD)"),
}


def _usage() -> str:
    lines = ["usage: python -m nope_pl <subcommand> [options]", "", "subcommands:"]
    width = max(len(n) for n in [*LIGHTNING_SUBCOMMANDS, *SUBCOMMANDS])
    for name, text in LIGHTNING_SUBCOMMANDS.items():
        lines.append(f"  {name:<{width}}  {text}")
    for name, (_, text) in SUBCOMMANDS.items():
        lines.append(f"  {name:<{width}}  {text}")
    lines += ["", "`python -m nope_pl <subcommand> --help` shows the options of one subcommand."]
    return "\n".join(lines)


def _resolve(target: str):
    module_name, func_name = target.split(":")
    return getattr(importlib.import_module(module_name), func_name)


def _debug_requested(argv: list[str]) -> bool:
    """Remove ``--debug`` from ``argv``; True when it or ``NOPE_PL_DEBUG`` asks for tracebacks."""
    flag = "--debug" in argv
    while "--debug" in argv:
        argv.remove("--debug")
    return flag or os.environ.get("NOPE_PL_DEBUG", "").strip() not in ("", "0", "false", "no")


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split())
    return text or type(e).__name__


def _one_line_warnings() -> None:
    """The project's own warnings as ``warning: <message>`` lines, each shown every time."""
    import warnings

    from nope_pl.errors import NopeWarning

    default = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, NopeWarning):
            print(f"warning: {message}", file=file or sys.stderr)
        else:
            default(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    warnings.simplefilter("always", NopeWarning)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = _debug_requested(argv)
    _one_line_warnings()
    if debug:
        return _dispatch(argv)
    from nope_pl.errors import NopeError

    try:
        return _dispatch(argv)
    except NopeError as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # a bug or a library's own error: still one line, traceback on request
        print(f"error: {type(e).__name__}: {_one_line(e)} (--debug or NOPE_PL_DEBUG=1 shows the "
              "traceback)", file=sys.stderr)
        return 1


def _dispatch(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    from nope_pl.runtime import tune_cpu_allocator

    tune_cpu_allocator()
    if name in LIGHTNING_SUBCOMMANDS:
        from nope_pl.lit.cli import run_lightning_cli

        return run_lightning_cli([name, *rest])
    if name in SUBCOMMANDS:
        return int(_resolve(SUBCOMMANDS[name][0])(rest) or 0)
    print(f"error: unknown subcommand {name!r}\n\n{_usage()}", file=sys.stderr)
    return 2
