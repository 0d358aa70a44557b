"""`hilrig run --rerun-inconclusive N`: an inconclusive run is run again, and every attempt is kept.

Inconclusive is not a pass: a run the host was too noisy to judge is tried again, up to N
times, each attempt's directory kept beside the last (OUT.attempt-1, ...; an existing one is
never overwritten). The last metrics.json names them all; still inconclusive, it says why,
and the run exits 5.
"""

from __future__ import annotations

import itertools
import sys
from collections.abc import Callable
from pathlib import Path

from hilrig.errors import EXIT_INCONCLUSIVE, ConfigError
from hilrig.run import rundir


def _free_name(out: Path) -> Path:
    return next(p for k in itertools.count(1) if not (p := out.with_name(f"{out.name}.attempt-{k}")).exists())


def run_attempts(run_once: Callable[[Path], int], out: Path, reruns: int) -> int:
    """*run_once* into *out*, and again while it exits inconclusive, at most *reruns* more times."""
    out = out.resolve()
    if reruns and (not out.name or Path.cwd().resolve().is_relative_to(out)):
        raise ConfigError(
            f"--out {out}: --rerun-inconclusive moves each attempt aside; give a run directory of its own"
            " (not the current directory or one above it)"
        )
    kept: list[Path] = []
    code = EXIT_INCONCLUSIVE
    try:
        code = run_once(out)
        while code == EXIT_INCONCLUSIVE and len(kept) < reruns:
            attempt = _free_name(out)
            out.rename(attempt)
            kept.append(attempt)
            print(f"hilrig run: inconclusive; kept as {attempt}, again ({len(kept)} of {reruns})", file=sys.stderr)
            code = run_once(out)
    finally:
        if kept and (out / "metrics.json").exists():
            m = rundir.read_metrics(out)
            m["attempts"] = [str(p) for p in (*kept, out)]
            if code == EXIT_INCONCLUSIVE:
                m["verdict_reasons"].append(
                    f"still inconclusive after {len(kept) + 1} attempts: the host was too noisy to judge"
                    f" (the attempts: {', '.join(m['attempts'])})"
                )
            rundir.write_metrics(out, m)
    return code
