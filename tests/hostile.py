"""Running hostile command lines in a child process with a memory limit and a time limit.

:func:`run_cases` starts one Python process (``RLIMIT_AS`` of :data:`MEMORY_LIMIT`, so that an
allocation blow-up is a ``MemoryError``, not a swapping machine) that runs each case's command
line through ``voltarm.cli.main``, one after the other, with the file descriptor 2 captured (so
that C libraries' output counts too) and a per-case alarm of ``timeout`` seconds (a hang is
reported, not waited for). An exception escaping ``main`` is printed as the interpreter would
(a traceback on stderr, exit 1). One child for many cases: the start-up (imports, kernels from
the cache) is paid once.

:func:`contract_failures` checks the command line's contract on the outcomes: the expected exit
status, no traceback, at most ``lines`` lines on stderr, every needle in it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Address space of the child [bytes]: a voltarm run peaks at 0.8 GB of it.
MEMORY_LIMIT = 3_000_000_000

_CHILD = r"""
import json, os, resource, signal, sys, tempfile, traceback
limit, cases = int(sys.argv[1]), json.loads(open(sys.argv[2]).read())
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
from voltarm.cli import main

class Timeout(BaseException):
    pass

def alarm(*_):
    raise Timeout

signal.signal(signal.SIGALRM, alarm)
out = os.fdopen(os.dup(1), "w")
null = os.open(os.devnull, os.O_WRONLY)
results = {}
for case in cases:
    os.chdir(case["cwd"])
    with tempfile.TemporaryFile() as err:
        sys.stdout.flush(); sys.stderr.flush()
        saved = os.dup(2), os.dup(1)
        os.dup2(err.fileno(), 2); os.dup2(null, 1)
        signal.alarm(case["timeout"])
        try:
            rc = main(case["args"])
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except Timeout:
            rc = "timeout"
        except BaseException:
            traceback.print_exc()
            rc = 1
        finally:
            signal.alarm(0)
            sys.stdout.flush(); sys.stderr.flush()
            os.dup2(saved[0], 2); os.dup2(saved[1], 1)
        err.seek(0)
        results[case["name"]] = {"rc": rc, "stderr": err.read().decode("utf-8", "replace")}
out.write(json.dumps(results))
out.flush()
"""


@dataclass
class Case:
    """One command line and what its outcome must be.

    Attributes:
        name: Unique name (for the report).
        args: ``voltarm`` arguments.
        needles: Texts stderr must contain (the key, the value, ...).
        rc: Valid exit statuses.
        lines: The most non-empty stderr lines.
        timeout: Seconds before the case counts as a hang.
    """

    name: str
    args: list[str]
    needles: list[str] = field(default_factory=list)
    rc: tuple[int, ...] = (2,)
    lines: int = 1
    timeout: int = 60


def run_cases(cases: list[Case], cwd: Path) -> dict[str, dict[str, Any]]:
    """Run ``cases`` in one child process (in ``cwd``); return ``{name: {rc, stderr}}``."""
    spec = cwd / ".cases.json"
    spec.write_text(json.dumps([
        {"name": c.name, "args": c.args, "cwd": str(cwd), "timeout": c.timeout} for c in cases
    ]))  # fmt: skip
    total = sum(c.timeout for c in cases) + 60
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(MEMORY_LIMIT), str(spec)],
        capture_output=True, text=True, timeout=total, cwd=cwd,
    )  # fmt: skip
    spec.unlink()
    assert proc.returncode == 0, proc.stderr[-3000:]
    results: dict[str, dict[str, Any]] = json.loads(proc.stdout)
    return results


def contract_failures(cases: list[Case], results: dict[str, dict[str, Any]]) -> list[str]:
    """One line per case whose outcome breaks the contract (empty: all kept it)."""
    failures = []
    for case in cases:
        got = results[case.name]
        err = got["stderr"]
        lines = [line for line in err.splitlines() if line.strip()]
        problems = []
        if got["rc"] not in case.rc:
            problems.append(f"exit {got['rc']} (expected {case.rc})")
        if "Traceback" in err:
            problems.append("a traceback")
        if len(lines) > case.lines or (not lines and case.rc != (0,)):
            problems.append(f"{len(lines)} stderr lines (at most {case.lines})")
        problems += [f"no {n!r}" for n in case.needles if n not in err]
        if problems:
            failures.append(f"{case.name}: {', '.join(problems)}: {err.strip()[-600:]!r}")
    return failures
