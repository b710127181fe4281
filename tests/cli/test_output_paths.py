"""One exit code for a bad ``-o`` in every command: an output that cannot be written (an
existing file where a directory is meant, a path under a file, a read-only place) exits 2
with one line naming the path and the reason, before any work (cli/_common._output)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from flexarm.cli import app

#: every command that takes -o, with the rest of a valid command line ({out}: the -o path)
COMMANDS = {
    "run": ["run", "paper-08", "-o", "{out}"],
    "run-nc": ["run", "paper-08", "-o", "{out}/run.nc"],
    "sweep": ["sweep", "paper-08", "-g", "plant.link.tip_mass=-10%,+10%", "-o", "{out}"],
    "mc": ["mc", "paper-08", "-d", "plant.link.tip_mass=rel(5%)", "-n", "2", "-o", "{out}"],
    "study": ["study", "payload", "-o", "{out}"],
    "tune": ["tune", "paper-08", "-p", "controller.k_s=0.01:10:log", "-n", "1", "-o",
             "{out}"],
    "report": ["report", "-o", "{out}"],
    "compare": ["compare", "paper-08", "-c", "apidsmc", "-o", "{out}"],
    "stability": ["stability", "paper-08", "-o", "{out}"],
    "table3": ["table3", "-o", "{out}"],
    # -o is checked before the file is read, so the input need not exist here
    "plot": ["plot", "missing.nc", "-o", "{out}"],
}


def _bad_paths(tmp: Path) -> dict[str, tuple[Path, str]]:
    """(path, reason the message names) of each kind of bad output."""
    a_file = tmp / "taken.txt"
    a_file.write_text("not a directory\n")
    out = {"existing file": (a_file, ""),
           "under a file": (a_file / "sub", "is a file, not a directory")}
    if os.geteuid() != 0:
        ro = tmp / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        out["read-only"] = (ro / "sub", "Permission denied")
    else:  # root writes into any mode 0o555 directory; sysfs refuses new files even to root
        import tempfile

        try:
            with tempfile.NamedTemporaryFile(dir="/sys"):
                pass
        except OSError:
            out["read-only"] = (Path("/sys/flexarm-out"), "")
    return out


@pytest.mark.parametrize("kind", ["existing file", "under a file", "read-only"])
@pytest.mark.parametrize("command", list(COMMANDS))
def test_bad_output_exits_2_with_one_line_naming_the_path(command, kind, tmp_path):
    paths = _bad_paths(tmp_path)
    if kind not in paths:
        pytest.skip("running as root without a read-only place to write to")
    path, reason = paths[kind]
    if command == "run-nc" and kind == "existing file":
        path = path.parent / "taken.txt/x"  # the .nc file's parent is the existing file
    args = [a.replace("{out}", str(path)) for a in COMMANDS[command]]
    before = sorted(tmp_path.rglob("*"))
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 2, (args, res.exit_code, res.output)
    err = res.stderr.strip()
    assert "\n" not in err and err.startswith("flexarm: error: "), err
    shown = args[args.index("-o") + 1]
    assert repr(shown) in err, err
    assert reason in err, err
    if kind == "existing file" and command != "run-nc":
        assert "is an existing file, expected a directory" in err
    assert sorted(tmp_path.rglob("*")) == before  # nothing written
