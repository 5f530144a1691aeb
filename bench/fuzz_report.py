"""Summarise a shape-fuzzer report (``VOLTARM_FUZZ_REPORT=FILE``, one JSON line per case).

Prints the cases per family and command, the distinct shape labels drawn (a label names one
hostile shape: ``yaml:bomb``, ``urdf:graph:cycle``, ``folder:link:decoy:config.yaml``, ...) and
each distinct violation (family, command, what broke, the last stderr line) with how many cases
showed it::

    VOLTARM_FUZZ_SHAPES=200 VOLTARM_FUZZ_REPORT=/tmp/fuzz.jsonl \\
        python -m pytest -q tests/test_fuzz_shapes.py tests/test_fuzz_damage.py
    python bench/fuzz_report.py /tmp/fuzz.jsonl
"""

from __future__ import annotations

import argparse
import json
import re
from collections import Counter


def main() -> None:
    """Read the report and print the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", help="the JSON-lines file the fuzzer wrote")
    parser.add_argument("--labels", action="store_true", help="list every label and its count")
    args = parser.parse_args()
    with open(args.report) as fh:
        cases = [json.loads(line) for line in fh if line.strip()]
    by_family = Counter(c["family"] for c in cases)
    by_command = Counter((c["family"], c["command"]) for c in cases)
    labels = Counter(label for c in cases for label in c["labels"])
    print(f"{len(cases)} cases, {sum(1 for c in cases if 'problems' in c)} with a violation")
    for family, n in sorted(by_family.items()):
        commands = ", ".join(f"{cmd} {k}" for (fam, cmd), k in sorted(by_command.items())
                             if fam == family)  # fmt: skip
        print(f"  {family:<12} {n:>5}  ({commands})")
    kinds = Counter(label.split(":")[0] for label in labels)
    print(f"{len(labels)} distinct shape labels drawn, {sum(labels.values())} in all: "
          + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))  # fmt: skip
    if args.labels:
        for label, n in sorted(labels.items()):
            print(f"  {n:>5}  {label}")
    seconds = sorted(c.get("seconds", 0.0) for c in cases)
    if seconds:
        print(f"case time: median {seconds[len(seconds) // 2]:.2f} s, max {seconds[-1]:.2f} s")
    print(f"pages opened in Chromium: {sum(c.get('pages_opened', 0) for c in cases)}")
    failures: Counter[tuple[str, str, str, str]] = Counter()
    for c in cases:
        if "problems" in c:
            last = re.sub(r"\d+", "N", c.get("stderr_last", ""))[:160]
            failures[(c["family"], c["command"], "; ".join(c["problems"]), last)] += 1
    print(f"{len(failures)} distinct violations")
    for (family, command, problems, last), n in failures.most_common():
        print(f"  {n:>4} x {family} {command}: {problems}\n         {last}")


if __name__ == "__main__":
    main()
