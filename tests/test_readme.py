"""The README's Python tour runs as written (an example that doubles as a test)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_api_tour_runs(tmp_path, monkeypatch):
    block = re.search(r"## The API in Python\n\n```python\n(.*?)```", README.read_text(), re.S)
    assert block, "README.md has no '## The API in Python' code block"
    monkeypatch.chdir(tmp_path)  # it saves a figure
    namespace: dict = {}
    exec(compile(block.group(1), str(README), "exec"), namespace)
    assert (tmp_path / "lqr_index.png").exists()
    assert namespace["hybrid"].success and namespace["ik"].success
