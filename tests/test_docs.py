"""The documentation site builds with every link resolved, and it speaks only of the repository."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md", ROOT / "results" / "README.md"]


@pytest.mark.e2e
def test_the_docs_build_strictly(tmp_path):
    pytest.importorskip("mkdocs")
    res = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    config = (tmp_path / "site" / "configuration" / "index.html").read_text()
    assert "evolution.population" in config and "domain.parameters.NAME.grid_steps" in config  # generated
    assert "Flappy Ball" in (tmp_path / "site" / "results" / "index.html").read_text()  # the report, included
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    assert "load_network" in api and not re.search(r":(func|class|meth|mod):<code>", api)  # roles rendered
    assert not (tmp_path / "site" / "hooks.py").exists()  # the build's own code is not published


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_a_page_names_no_machine_path_and_links_nowhere_outside(page):
    text = page.read_text()
    outside = ("..", "shared"), ("", "work", "")  # a path outside the checkout, and this machine's work folder
    for parts in outside:
        assert "/".join(parts) not in text, f"{page} names {'/'.join(parts)}"
    assert not re.search(r"\bissue \d+\b", text), f"{page} names an issue number"
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        assert "://" not in target, f"{page} links outside the repository: {target}"


def test_no_source_file_names_a_path_outside_the_checkout():
    """Code, configs and tools are read by people who clone the repository too."""
    outside = ["/".join(("..", "shared")), "/".join(("", "work", ""))]
    for folder in ("cskill", "envs", "tests", "tools", "conf", "bench", "docs"):
        for path in sorted((ROOT / folder).rglob("*")):
            if path.is_file() and path.suffix in (".py", ".yaml", ".md", ".sh", ".txt"):
                text = path.read_text()
                for bad in outside:
                    assert bad not in text, f"{path.relative_to(ROOT)} names {bad}"


def _python_blocks(page: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S)


BLOCKS = [(p, i, code) for p in PAGES for i, code in enumerate(_python_blocks(p))]


@pytest.mark.parametrize(("page", "index", "code"), BLOCKS, ids=[f"{p.name}-{i}" for p, i, _ in BLOCKS])
def test_every_python_example_of_the_readme_and_the_docs_runs_as_written(page, index, code, tmp_path):
    """Each ```python block, exactly as a reader copies it, in a fresh interpreter at the checkout's root."""
    import os

    env = {**os.environ, "PYTHONPATH": str(ROOT), "SDL_AUDIODRIVER": "dummy", "MPLBACKEND": "Agg"}
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, f"{page.relative_to(ROOT)} block {index}:\n{code}\n{res.stderr[-2000:]}"
