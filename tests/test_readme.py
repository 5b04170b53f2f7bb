"""The README's commands and CI agree: .ci/run runs exactly the README's test command."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _command_after(lines: list[str], comment: str) -> str:
    return next(lines[k + 1].strip() for k, line in enumerate(lines) if line.strip().startswith(comment))


def test_ci_runs_the_readme_test_command():
    readme = (REPO / "README.md").read_text().splitlines()
    ci = [line.strip() for line in (REPO / ".ci" / "run").read_text().splitlines() if line.strip() and not line.startswith(("#", "set ", "cd "))]
    assert ci == [_command_after(readme, "# tests:")]
