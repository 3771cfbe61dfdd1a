"""Where a run file came from: command line, creation time, project version and git commit."""

from __future__ import annotations

import datetime
import shlex
import subprocess
import sys
from pathlib import Path

from .. import __version__


def utc_now() -> str:
    """ISO 8601 UTC time to the second, e.g. ``2026-12-15T14:10:00Z``."""
    return datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def command_line(argv=None) -> str:
    """The command as typed (``impactdem run ...``), shell-quoted."""
    argv = list(sys.argv if argv is None else argv)
    if argv:
        argv[0] = Path(argv[0]).name
        if argv[0] in ("__main__.py", "-m", "-c"):
            argv[0] = "impactdem"
    return shlex.join(argv)


def git_commit() -> str:
    """``git describe --always --dirty`` of the source tree the package was imported from, or
    "" when it is not a git checkout (an installed wheel) or git is missing."""
    here = Path(__file__).resolve().parent
    try:
        p = subprocess.run(["git", "-C", str(here), "describe", "--always", "--dirty",
                            "--abbrev=12"], capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return ""
    return p.stdout.strip() if p.returncode == 0 else ""


def provenance(argv=None) -> dict[str, str]:
    """Global attributes: ``history`` (CF), ``date_created`` (ACDD), ``source``, versions."""
    now, commit = utc_now(), git_commit()
    return {"history": f"{now}: {command_line(argv)}", "date_created": now,
            "source": f"impactdem {__version__}" + (f" (git {commit})" if commit else ""),
            "impactdem_version": __version__, "impactdem_git_commit": commit or "unknown"}
