"""What every command shares: exit codes, the one-line error handler, options, tables."""

from __future__ import annotations

import traceback
from contextlib import contextmanager
from pathlib import Path

import typer

from ..errors import ParameterError, SimulationError

EXIT_SIM_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT
_VERBOSE = typer.Option(False, "--verbose", "-v", help="Show tracebacks on errors.")
_QUIET = typer.Option(False, "--quiet", "-q", help="No progress or informational output.")
_SET = typer.Option(None, "--set", "-s", metavar="KEY=VALUE",
                    help="Override a scenario key, e.g. plant.environment.contact_ratio=0.7 "
                         "(value: a TOML literal). Repeatable.")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


class _Exit(Exception):
    """Leave with ``code`` after printing ``flexarm: <label>: <message>`` on stderr."""

    def __init__(self, code: int, message: str | None = None, label: str = "error"):
        self.code, self.message, self.label = code, message, label


#: directories :func:`_output` created for this command (deepest last): a command that
#: fails before writing into them removes them again (:func:`_errors`)
_MADE: list[Path] = []


def _remove_made_if_empty() -> None:
    """A refusal leaves no directory: those :func:`_output` made and nothing filled."""
    while _MADE:
        path = _MADE.pop()
        try:
            path.rmdir()  # only an empty directory goes
        except OSError:
            pass


@contextmanager
def _errors(verbose: bool):
    """Map exceptions to one line on stderr and an exit code; on any failure, remove the
    output directories the command made and did not fill."""
    try:
        with _mapped_errors(verbose):
            yield
    except BaseException as exc:
        if not (isinstance(exc, typer.Exit) and exc.exit_code == 0):
            _remove_made_if_empty()
        raise
    finally:
        _MADE.clear()


@contextmanager
def _mapped_errors(verbose: bool):
    verbose = verbose or _flags().get("verbose", False)
    try:
        yield
    except _Exit as exc:
        if exc.message:
            typer.echo(f"flexarm: {exc.label}: {_one_line(exc.message)}", err=True)
        raise typer.Exit(exc.code) from None
    except (ParameterError, FileNotFoundError, IsADirectoryError, NotADirectoryError,
            PermissionError) as exc:
        if verbose:
            traceback.print_exc()
        typer.echo(f"flexarm: error: {_one_line(exc)}", err=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except SimulationError as exc:
        if verbose:
            traceback.print_exc()
        typer.echo(f"flexarm: simulation failed: {_one_line(exc)}", err=True)
        raise typer.Exit(EXIT_SIM_FAILED) from None
    except KeyboardInterrupt:
        # Ctrl-C: one line and the shell's code for SIGINT; files being written are removed
        # (flexarm._atomic), a study resumes where it stopped
        typer.echo("flexarm: interrupted", err=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    except (typer.Exit, typer.Abort):
        raise
    except OSError as exc:  # a write that failed half-way (disk full, I/O error): exit 1
        if verbose:
            traceback.print_exc()
        typer.echo(f"flexarm: error: {type(exc).__name__}: {_one_line(exc)} (nothing was left "
                   "half-written)", err=True)
        raise typer.Exit(EXIT_SIM_FAILED) from None
    except Exception as exc:
        if verbose:
            traceback.print_exc()
        typer.echo(f"flexarm: error: {type(exc).__name__}: {_one_line(exc)} "
                   "(run with -v for the traceback)", err=True)
        raise typer.Exit(EXIT_SIM_FAILED) from None


_PATH_OPTIONS = ("-o", "--output", "--csv")


def _empty_path_given() -> bool:
    """Whether the command line gave an output option an empty value: the shell's ``''``
    reaches typer as ``Path('')``, which is ``Path('.')`` — the working directory."""
    import sys

    argv = sys.argv[1:]
    for i, arg in enumerate(argv):
        if arg in _PATH_OPTIONS and i + 1 < len(argv) and argv[i + 1] == "":
            return True
        if any(arg == f"{o}=" for o in _PATH_OPTIONS if o.startswith("--")):
            return True
    return False


def _output(path: Path | None, *, directory: bool = True, create: bool = True) -> Path | None:
    """The one check of ``-o`` for every command, before any work: the directory (or the
    file's parent) is created if needed (unless ``create=False``: a study makes its own,
    once its input is known good) and probed; a path that cannot be written (an existing
    file where a directory is meant, read-only, under a file) exits 2 with one line naming
    the path and the reason."""
    if path is None:
        return None
    if str(path) == "." and _empty_path_given():
        raise _Exit(EXIT_BAD_INPUT, "output '': an empty path (it would write into the "
                    "working directory); give a directory or file name, '.' for the "
                    "working directory")
    from ..io.results import OutputError, check_writable  # deferred: keeps --help fast

    target = Path(path) if directory else Path(path).parent
    missing = [d for d in (target, *target.parents) if not d.exists()] if create else []
    try:
        checked = check_writable(path, directory=directory, create=create)
    except OutputError as exc:
        raise _Exit(EXIT_BAD_INPUT, str(exc)) from None
    _MADE.extend(reversed(missing))  # parents first: removed deepest first
    return checked


def _compile_notice(s, *, verbose: bool = False, quiet: bool = False,
                    batch: bool = False, runs: int = 2) -> None:
    """When the kernel scenario ``s`` needs is not in numba's cache yet, compile it now and
    say so on one stderr line with the time it took (``compiling the simulation kernel
    (first run only)… 31.2 s``): only on a terminal, or always with ``-v``; never on
    stdout (``--json`` stays one object), never with ``-q``. ``batch``: the batch kernel
    that :func:`flexarm.sim.batch.choose_kernel` picks for ``runs`` runs of ``s``."""
    import sys
    import time

    if _quiet(quiet) or not (verbose or _flags().get("verbose", False) or sys.stderr.isatty()):
        return
    from ..sim.compile_cache import compile_kernel, kernel_cached  # deferred: keeps --help fast

    if batch:
        from ..sim.batch import choose_kernel  # deferred: keeps --help fast

        batch = choose_kernel(runs, s.sim.duration, s.plant, s.controller)
    if kernel_cached(s.plant, s.controller, batch=batch):
        return
    sys.stderr.write("compiling the simulation kernel (first run only)… ")
    sys.stderr.flush()
    t0 = time.perf_counter()
    try:
        compile_kernel(s.plant, s.controller, s.sim, batch=batch)
    finally:
        sys.stderr.write(f"{time.perf_counter() - t0:.1f} s\n")
        sys.stderr.flush()


def _quiet(quiet: bool) -> bool:
    return quiet or _flags().get("quiet", False)


def _load(scenario: str, sets: list[str] | None):
    from ..io.scenario import apply_overrides, load_scenario  # deferred: keeps --help fast

    s = load_scenario(scenario)
    return apply_overrides(s, sets) if sets else s


def _console(stderr: bool = False):
    from rich.console import Console

    return Console(stderr=stderr, highlight=False, soft_wrap=False)

_METRIC_ROWS = (
    ("e_p_deg", "e_p (eq. 54, free-motion tracking)", "deg"),
    ("e_f_N", "e_f (eq. 54, force regulation)", "N"),
    ("rmse", "RMSE = e_p + e_f (mixes units)", "deg+N"),
    ("rmsv_V", "RMSV (eq. 55, applied voltage)", "V"),
    ("u_max_V", "max |u|", "V"),
    ("time_saturated_s", "time at ±u_sat", "s"),
    ("t_contact_s", "first contact", "s"),
    ("n_separations", "separations", ""),
    ("force_final_N", "final force F_e(t_f)", "N"),
    ("force_error_final_pct", "final force error", "%"),
    ("lambda_hat_final", "final λ̂", ""),
    ("lambda_settle_s", "λ̂ settled (|λ̂ − λ| ≤ 0.01) from", "s"),
    ("free_tracking_error_max_deg", "max |θd − θt| before contact", "deg"),
    ("status", "status", ""),
)


def _text(value: str):
    """A table cell shown literally (no rich markup: "[deg]" is a unit, not a tag)."""
    from rich.text import Text

    return Text(value)


def _fmt(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.4f}" if abs(value) < 1e4 else f"{value:.4g}"
    return str(value)


def _is_netcdf(path: Path) -> bool:
    return path.suffix.lower() in (".nc", ".nc4", ".netcdf")


def _flags() -> dict:
    """The root command's -v/-q flags (kept on the click context, not in module state)."""
    try:  # typer ≥ 0.20 carries its own click
        from typer._click.globals import get_current_context
    except ImportError:  # pragma: no cover - older typer on the real click
        from click import get_current_context

    ctx = get_current_context(silent=True)
    return (ctx.find_root().obj or {}) if ctx is not None else {}
