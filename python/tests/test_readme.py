"""The README's Python example is python/examples/quickstart.py, verbatim (CI runs that file)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_readme_shows_the_example_that_ci_runs():
    readme = (ROOT / "README.md").read_text()
    example = (ROOT / "python" / "examples" / "quickstart.py").read_text()
    assert f"```python\n{example}```" in readme
