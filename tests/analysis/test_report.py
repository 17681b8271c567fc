"""The generated parts of the docs (ftmanip.analysis.report): every fast table in the docs is what its
generator gives now, so a table that drifts from the code fails here; the machinery itself
detects a stale block, rewrites only the blocks, and refuses unknown ones."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from ftmanip.analysis import report, studies

ROOT = Path(__file__).resolve().parents[2]


def test_every_block_in_the_docs_has_a_generator():
    names = [n for p in report.documents(ROOT) for n in report.blocks(p.read_text())]
    assert names, "no generated blocks in the docs"
    for n in names:
        kind, _, arg = n.partition(" ")
        assert kind in ("study", "summary", "sweep", "tuning", "bench", "crosscheck", "fmus", "layout", "external"), n
        if kind == "study":
            assert arg in studies.STUDIES, n
        if kind in ("sweep", "tuning", "bench"):
            assert (ROOT / ("benchmarks/" if kind == "bench" else "") / arg.split()[0]).is_file(), n


def test_every_study_appears_in_the_docs():
    names = {n for p in report.documents(ROOT) for n in report.blocks(p.read_text())}
    assert {f"study {s}" for s in studies.STUDIES} <= names


def test_fast_blocks_match_the_code():
    """Regenerates every block that takes under a minute and compares it with the committed docs."""
    findings = report.regenerate(ROOT, fast=True, check=True, log=lambda m: None)
    assert findings == [], "\n".join(map(str, findings))


@pytest.fixture
def tree(tmp_path):
    (tmp_path / "docs").mkdir()
    doc = tmp_path / "docs" / "x.md"
    fresh = report.generate("study energy", ROOT).rstrip("\n") + "\n"
    doc.write_text("intro 1.0\n\n<!-- ftmanip docs: study energy -->\n" + fresh + "<!-- end -->\n\ntail 2.0\n")
    return tmp_path, doc, fresh


def test_a_changed_number_is_found_and_regenerated(tree):
    root, doc, fresh = tree
    assert report.regenerate(root, check=True, log=lambda m: None) == []
    stale = doc.read_text().replace(fresh.splitlines()[-1], "| +l2 l3 m3 sin(x3)/2 (Lagrangian) | 9.999e-01 |")
    doc.write_text(stale)
    findings = report.regenerate(root, check=True, log=lambda m: None)
    assert [(str(f.path), f.name) for f in findings] == [("docs/x.md", "study energy")]
    assert doc.read_text() == stale  # --check writes nothing
    report.regenerate(root, log=lambda m: None)
    text = doc.read_text()
    assert fresh in text and text.startswith("intro 1.0\n") and text.endswith("tail 2.0\n")
    assert report.regenerate(root, check=True, log=lambda m: None) == []


def test_unknown_blocks_are_refused(tree):
    root, doc, _ = tree
    with pytest.raises(ValueError, match="no generated block named 'study nosuch'"):
        report.regenerate(root, only=["study nosuch"], log=lambda m: None)
    doc.write_text("<!-- ftmanip docs: magic 42 -->\nx\n<!-- end -->\n")
    with pytest.raises(ValueError, match="unknown kind 'magic'"):
        report.regenerate(root, log=lambda m: None)


def test_summary_block_is_the_corrected_run():
    text = report.generate("summary", ROOT)
    assert text.startswith("`Ta ")
    assert len(text.split("max |x - xd| for t >= 8.5 s: ")[1].split(", ")) == 3


def test_cli_check_exits_1_on_a_stale_block(tree, monkeypatch, capsys):
    from ftmanip.cli import main as cli

    root, doc, fresh = tree
    (root / "fmus").mkdir()
    (root / "ssp").mkdir()
    doc.write_text(doc.read_text().replace(fresh.splitlines()[-1], "| x | 0 |"))
    monkeypatch.setenv("FTMANIP_ROOT", str(root))
    assert cli.main(["docs", "--check", "--no-figures"]) == 1
    out, err = capsys.readouterr()
    assert "docs/x.md: block 'study energy' is stale" in out
    assert err.strip().splitlines()[-1] == "ftmanip docs: 1 generated block(s) stale: run ftmanip docs"
