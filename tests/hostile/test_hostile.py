"""Every hostile case in a fresh, bounded process: the documented exit code, one line on stderr,
no traceback, no hang, bounded peak RSS, and the frames a library reader recovers.

The corpus is small (~6 MB, built in ~3 s when this module is collected); its cases run side by
side once per session and each test reads its own outcome.
"""

from __future__ import annotations

import atexit
import json
import shlex
import shutil
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from fixtures.regenerate import GOLDEN

from .corpus import Case, build, million_frame_log
from .harness import Outcome, command, run_bounded

PARALLEL = 3  # cases at once: most of a case's time is interpreter start-up and waiting

_ROOT = Path(tempfile.mkdtemp(prefix="sdanc-hostile-"))
atexit.register(shutil.rmtree, _ROOT, True)
CASES = {c.name: c for c in build(_ROOT / "corpus")}
GOLDEN_ISSUES = [i["kind"] for i in json.loads((GOLDEN / "report.mcap.json").read_text())["issues"]]
"""What the golden pass itself reports (a sequence counter wrap): a valid variant reports it too."""


def run_case(case: Case, cwd: Path) -> Outcome:
    cmd = command()
    if case.shell:
        line = case.argv[0].replace("{cmd}", " ".join(shlex.quote(c) for c in cmd))
        return run_bounded([line], case.timeout_s, cwd, shell=True)
    return run_bounded([*cmd, *case.argv], case.timeout_s, cwd)


@pytest.fixture(scope="session")
def outcomes() -> dict[str, Outcome]:
    """Every case of the corpus, run side by side once for the whole session."""
    with ThreadPoolExecutor(PARALLEL) as pool:
        runs = pool.map(lambda c: run_case(c, _ROOT), CASES.values())
        return dict(zip(CASES, runs, strict=True))


def check(case: Case, out: Outcome) -> None:
    """The contract of issue 10 for one case."""
    what = f"{case.name}: exit {out.exit_code}, {out.seconds:.1f} s, stderr {out.stderr!r:.600}"
    assert not out.timed_out, f"{case.name}: no answer within {case.timeout_s:g} s (a hang)"
    assert "Traceback" not in out.stderr, what
    assert out.exit_code in case.exit_codes, f"want {sorted(case.exit_codes)}; {what}"
    lines = out.stderr.splitlines()
    if out.exit_code in (2, 3):
        assert len(lines) == 1 and lines[0].startswith("sdanc-ground: error: "), what
    else:
        assert len(lines) <= 1, what
    assert out.peak_rss_mb <= case.rss_mb, f"peak RSS {out.peak_rss_mb:.0f} MiB; {what}"
    if out.exit_code == 0 and case.min_frames is not None:
        decode = json.loads(out.stdout)["decode"]
        assert decode["frames_kept"] >= case.min_frames, f"{decode}; {what}"
        if case.clean:
            kinds = [i["kind"] for i in decode["issues"]]
            assert kinds == GOLDEN_ISSUES, f"a valid file called damaged: {decode['issues']}"


@pytest.mark.parametrize("name", list(CASES))
def test_hostile_case(name: str, outcomes: dict[str, Outcome]) -> None:
    check(CASES[name], outcomes[name])


@pytest.mark.slow
def test_million_frame_log() -> None:
    case = million_frame_log(_ROOT / "large")
    check(case, run_case(case, _ROOT))
