"""docs/: the generated reference up to date, links valid, no references outside the repo."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from voltarm.config import load_config
from voltarm.config.reference import COMMAND, NOTES, render

ROOT = Path(__file__).resolve().parents[1]

# Built from pieces so that this file does not match its own check.
FORBIDDEN = ("shared" + "/reference", ".." + "/shared", "scara" + ".md §")


def _tracked() -> list[Path]:
    try:
        out = subprocess.run(
            ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / name for name in out.splitlines() if (ROOT / name).is_file()]


def _text(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8")
    except (UnicodeDecodeError, OSError):
        return None  # binary


def test_config_reference_matches_the_schema() -> None:
    committed = (ROOT / "docs" / "config.md").read_text(encoding="utf-8")
    assert committed == render(), (
        f"docs/config.md differs from the schema; rewrite it with `{COMMAND}` "
        "(from the repository root, PYTHONPATH=src) and commit it"
    )


def test_studies_reference_matches_the_specs_and_the_parser() -> None:
    from voltarm.studies_reference import COMMAND as STUDIES_COMMAND
    from voltarm.studies_reference import render as render_studies

    committed = (ROOT / "docs" / "studies.md").read_text(encoding="utf-8")
    assert committed == render_studies(), (
        f"docs/studies.md differs from the specs or the parser; rewrite it with "
        f"`{STUDIES_COMMAND}` (from the repository root, PYTHONPATH=src) and commit it"
    )


def test_the_studies_pages_examples_are_valid_specs(tmp_path: Path) -> None:
    import yaml

    from voltarm.studies.spec import CompareSpec, SweepSpec, read_spec
    from voltarm.studies.tune_scenarios import parse_scenarios

    page = (ROOT / "docs" / "studies.md").read_text(encoding="utf-8")
    blocks = re.findall(r"^```yaml\n(.*?)^```", page, re.MULTILINE | re.DOTALL)
    for name in ("scara_sim1.yaml", "scara_sim2.yaml"):  # the paths they name
        (tmp_path / name).write_text((ROOT / "configs" / name).read_text())
    for i, text in enumerate(blocks[:3]):
        spec = tmp_path / f"spec{i}.yaml"
        spec.write_text(text)
        if i == 0:
            read_spec(spec, CompareSpec)
        else:
            read_spec(spec, SweepSpec)
    scenarios = tmp_path / "scenarios.yaml"
    scenarios.write_text(blocks[3])
    parsed = parse_scenarios([str(scenarios)])
    assert set(parsed) == set(yaml.safe_load(blocks[3]))
    for updates in parsed.values():  # each scenario is a valid experiment
        load_config(ROOT / "configs" / "scara_sim1.yaml", updates=updates)


def test_no_key_in_the_reference_takes_a_top_level_key_s_description() -> None:
    # the motors of a disturbance (joint names) were described as the top-level motor table
    section, rows = "", []
    for line in render().splitlines():
        if line.startswith("#"):
            section = line
        elif line.startswith("| `"):
            rows.append((section, line.split("`")[1], line.rsplit(" | ", 1)[1]))
    top = [key for where, key, _ in rows if where == "## Top level" and key in NOTES]
    assert {"motors", "seed", "name"} <= set(top), top
    taken = [(where, key) for where, key, text in rows for name in top
             if where != "## Top level" and NOTES[name][:40] in text]  # fmt: skip
    assert not taken, taken


def test_no_file_refers_outside_the_repository() -> None:
    hits = []
    for path in _tracked():
        text = _text(path)
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), start=1):
            if any(bad in line for bad in FORBIDDEN):
                hits.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert not hits, "references to a specification outside the repository:\n" + "\n".join(hits)


def _slug(heading: str) -> str:
    """GitHub's anchor of a markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    return {_slug(m.group(1)) for m in re.finditer(r"^#+\s+(.*)$", text, flags=re.M)}


def _pages() -> list[Path]:
    return [*sorted((ROOT / "docs").glob("*.md")), ROOT / "README.md"]


@pytest.mark.parametrize("page", _pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_point_at_existing_files(page: Path) -> None:
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    broken = []
    for match in re.finditer(r"\]\(([^)\s]+)\)", text):
        target = match.group(1)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        dest = page if not file_part else (page.parent / file_part).resolve()
        if not dest.exists():
            broken.append(f"{target}: no file {dest}")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(f"{target}: no heading #{anchor} in {dest.name}")
    assert not broken, f"broken links in {page.relative_to(ROOT)}:\n" + "\n".join(broken)


def test_every_docs_page_named_in_the_repository_exists() -> None:
    missing = []
    for path in _tracked():
        text = _text(path)
        if text is None:
            continue
        for match in re.finditer(r"\bdocs/([\w.-]+\.md)(#[\w-]+)?", text):
            page = ROOT / "docs" / match.group(1)
            if not page.exists():
                missing.append(f"{path.relative_to(ROOT)}: {match.group(0)}")
            elif match.group(2) and match.group(2)[1:] not in _anchors(page):
                missing.append(f"{path.relative_to(ROOT)}: {match.group(0)} (no such heading)")
    assert not missing, "references to missing docs pages or headings:\n" + "\n".join(missing)


def test_ci_runs_the_readme_test_command_and_stops_at_a_failed_step() -> None:
    """`.ci/run` runs the README's test command as a step of its own (not after ``&&``, where
    ``set -e`` would not stop at a failed install), after the lint and type steps."""
    readme = (ROOT / "README.md").read_text()
    (command,) = [line for line in readme.splitlines() if 'pip install -e ".[test]"' in line]
    pytest_part = command.split("&&")[-1].strip()
    assert pytest_part.startswith("python -m pytest") and "not slow" in pytest_part
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    steps = [line.strip() for line in ci if line.strip() and not line.lstrip().startswith("#")]
    assert "set -euo pipefail" in steps
    assert pytest_part in steps
    expected = [
        'python -m pip install -q -e ".[test]"',
        "ruff check src tests bench",
        "mypy src/voltarm tests",
        pytest_part,
        "python -m pytest -q -n auto -m slow",
    ]
    order = [steps.index(step) for step in expected]
    assert order == sorted(order)
