"""The README's Python example runs as written (every ```python block of the top-level README)."""

import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[3] / "README.md"


def python_blocks():
    text = README.read_text(encoding="utf-8")
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_the_readme_has_a_python_example():
    assert python_blocks(), "README.md lost its Python example"


def test_the_readme_python_example_runs(capsys):
    for block in python_blocks():
        namespace: dict = {}
        exec(compile(block, str(README), "exec"), namespace)
        res = namespace["res"]
        assert res.kappa >= 1.0
        assert len(res.c) == 4
    out = capsys.readouterr().out
    assert out.strip(), "the example prints its result"
