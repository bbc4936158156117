"""The Python examples in README.md and docs/ run as written, each in a fresh namespace
(issue 13: three of them raised NameError). `n` is capped at 300 trials so that the
suite stays short; nothing else in them is changed."""

import re
from pathlib import Path

import pytest

import basinjax as bj

ROOT = Path(__file__).resolve().parents[1]
PAGES = ["README.md", "docs/getting-started.md"]
BLOCK = re.compile(r"```python\n(.*?)```", re.S)


def _blocks():
    for page in PAGES:
        for i, code in enumerate(BLOCK.findall((ROOT / page).read_text())):
            yield pytest.param(code, id=f"{page}#{i + 1}")


@pytest.mark.parametrize("code", list(_blocks()))
def test_example_runs_as_written(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that save files write them here
    run = bj.basin_stability
    monkeypatch.setattr(
        bj,
        "basin_stability",
        lambda m, r, n, **kw: run(m, r, min(n, 300), **{"progress": False, **kw}),
    )
    exec(compile(code, "<example>", "exec"), {})
