"""The documentation names no path of a developer's machine and no repository file that is not
there."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = sorted([ROOT / "README.md", *ROOT.glob("docs/**/*.md"), *ROOT.glob("fmus/*/readme.md")])
SOURCES = sorted([*ROOT.glob("src/**/*.py"), *ROOT.glob("src/**/*.c"), *ROOT.glob("benchmarks/*.py")])
MACHINE = re.compile(r"(?<![\w.$])(/(work|root|home|tmp|opt|Users)/|[A-Z]:\\\\)|site-packages/|\.pyenv/")
# a repository path: a top-level folder of ours, then a name; placeholders (<Name>) excluded
REPO_PATH = re.compile(r"(?<![\w./-])((?:src|tests|benchmarks|docs|fmus|ssp|studies)/[\w./-]*\w)(::\w+)?")
BUILT = (".fmu", ".ssp")  # made by ftmanip build, not committed
BUILT_DIRS = ("fmus/3.0", "ssp/3.0")  # the FMI 3.0 editions and their SSPs, made by ftmanip build


def _rel(p: Path) -> str:
    return str(p.relative_to(ROOT))


@pytest.mark.parametrize("path", DOCS + SOURCES, ids=_rel)
def test_no_machine_paths(path):
    hits = [f"line {n}: {m.group(0)}" for n, line in enumerate(path.read_text().splitlines(), 1)
            for m in [MACHINE.search(line)] if m]
    assert hits == []


@pytest.mark.parametrize("path", DOCS, ids=_rel)
def test_named_repository_files_exist(path):
    missing = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        for m in REPO_PATH.finditer(line):
            rel, test = m.group(1).rstrip("."), m.group(2)
            target = ROOT / rel
            after = line[m.end(1):m.end(1) + 1]
            if rel.endswith(BUILT) or rel.startswith(BUILT_DIRS) or (after and after in "<*{"):  # built, or a pattern
                continue
            if not target.exists():
                missing.append(f"line {n}: {rel}")
            elif test and f"def {test[2:]}" not in target.read_text():
                missing.append(f"line {n}: {rel}{test}")
    assert missing == []
