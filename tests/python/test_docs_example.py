"""The worked example of docs/python.md runs as written (in a scratch folder laid out as the repository)."""

import contextlib
import io
import os
import re

import pytest

from conftest import ROOT


def test_worked_example(tmp_path):
    pytest.importorskip("matplotlib", reason="python3-matplotlib draws the worked example's picture")
    text = (ROOT / "docs" / "python.md").read_text()
    marker = text.index("<!-- worked example:")
    code = re.search(r"```python\n(.*?)```", text[marker:], re.S).group(1)
    (tmp_path / "data").symlink_to(ROOT / "data")
    (tmp_path / "build" / "out").mkdir(parents=True)
    (tmp_path / "docs" / "images").mkdir(parents=True)
    here = os.getcwd()
    out = io.StringIO()
    try:
        os.chdir(tmp_path)
        with contextlib.redirect_stdout(out):
            exec(compile(code, "docs/python.md", "exec"), {"__name__": "__main__"})
    finally:
        os.chdir(here)
    printed = out.getvalue().splitlines()
    assert printed[0].startswith("<Database build/out/sample-python.s2m: 8 clips")
    assert printed[1].startswith("1. walk ")  # the drawn walk comes first
    # The output shown in the doc is what it printed.
    for line in printed:
        assert line in text, line
    assert (tmp_path / "docs" / "images" / "python-example.png").stat().st_size > 10000
