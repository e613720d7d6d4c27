"""The Python code in README.md and docs/python.md runs as written (from the repository root)."""

import re

import pytest

from conftest import ROOT


def blocks(doc):
    text = (ROOT / doc).read_text()
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


CASES = [(doc, i, code) for doc in ("README.md", "docs/python.md") for i, code in enumerate(blocks(doc))]


def test_the_docs_have_python_examples():
    assert sum(1 for d, _, _ in CASES if d == "README.md") >= 1
    assert sum(1 for d, _, _ in CASES if d == "docs/python.md") >= 2


@pytest.mark.parametrize("doc,i,code", CASES, ids=[f"{d}#{i}" for d, i, _ in CASES])
def test_the_example_runs(doc, i, code, monkeypatch, capsys):
    for module in ("rasterio", "PIL"):
        if re.search(rf"^\s*(import|from) {module}\b", code, flags=re.M):
            pytest.importorskip(module)
    monkeypatch.chdir(ROOT)
    exec(compile(code, f"{doc} block {i}", "exec"), {"__name__": "__doc_example__"})
    out = capsys.readouterr().out
    if '"measurements;"' in code:
        assert "186 measurements; 2878.0 J over 58.5 m" in out, out
