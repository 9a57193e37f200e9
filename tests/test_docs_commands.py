"""Every train.py, baseline.py and generalize.py command of the README's and the docs' shell blocks, as written,
composes into a valid configuration: its keys are settings, its choices exist, its values pass their checks
(Hydra's ``--cfg job`` appended: the command's whole configuration, without running it). Commands whose runs a
test can afford run for real elsewhere (the tutorial's, in tests/test_own_domain.py)."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md"]
SCRIPTS = ("train.py", "baseline.py", "generalize.py")
NEEDS_PLUGIN = ("hydra/launcher=submitit", "hydra/launcher=slurm")  # tested in the cluster tier when installed


def commands() -> list[tuple[str, str]]:
    out = []
    for page in PAGES:
        for block in re.findall(r"```bash\n(.*?)```", page.read_text(), flags=re.S):
            joined = re.sub(r"\\\n\s*", " ", block)
            for line in joined.splitlines():
                words, part = shlex.split(line, comments=True), []
                for w in [*words, "&&"]:  # each command of the line
                    if w != "&&":
                        part.append(w)
                        continue
                    if len(part) >= 2 and part[0] == "python" and part[1] in SCRIPTS and "--help" not in part:
                        out.append((str(page.relative_to(ROOT)), shlex.join(part)))
                    part = []
    return out


COMMANDS = commands()


def test_the_pages_have_commands_to_check():
    assert len(COMMANDS) >= 20 and {c.split()[1] for _, c in COMMANDS} == set(SCRIPTS)


@pytest.mark.docs_run
@pytest.mark.parametrize("page,command", COMMANDS, ids=[f"{p}:{c[:60]}" for p, c in COMMANDS])
def test_a_documented_command_composes(page, command, tmp_path):
    words = shlex.split(command)
    if any(w.startswith(NEEDS_PLUGIN) for w in words):
        pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    if words[1] != "generalize.py" and not any(w.lstrip("+").startswith("domain=") for w in words):
        out = subprocess.run([sys.executable, *words[1:]], cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert out.returncode != 0 and "Available domains:" in out.stderr  # the listing the page promises
        return
    for args in jobs(words[1:]):
        out = subprocess.run(
            [sys.executable, *args, "--cfg", "job"], cwd=ROOT, capture_output=True, text=True, timeout=300
        )
        assert out.returncode == 0, f"{page}: {shlex.join(args)}\n{out.stderr[-1500:]}"
        assert "domain:" in out.stdout or words[1] == "generalize.py"


def jobs(args: list[str]) -> list[list[str]]:
    """A command's jobs: itself, or for a sweep (``-m``, ``KEY=A,B,C``) one job per value of the longest swept
    key, the others at their value of the same index or their last (every value of every key composed once)."""
    if "-m" not in args and "--multirun" not in args:
        return [args]
    args = [a for a in args if a not in ("-m", "--multirun")]
    swept = [
        a.partition("=")[2].split(",") if "=" in a and "," in a and a.partition("=")[2][:1] not in "[{'\"" else None
        for a in args
    ]
    n = max((len(v) for v in swept if v), default=1)
    return [
        [a if v is None else f"{a.partition('=')[0]}={v[min(i, len(v) - 1)]}" for a, v in zip(args, swept)]
        for i in range(n)
    ]
