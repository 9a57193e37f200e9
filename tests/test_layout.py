"""The two halves stay apart (from the import graph and the code, not grepped words), and the layout is by concern."""

import ast
import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
ENV_INTERNALS = ("pymunk", "Box2D", "pygame", "gymnasium.envs")
# what cskill may import of envs/: its interfaces (physics set on any env's attributes among them), no env's code
ENVS_PUBLIC = {"envs", "envs.wrappers", "envs.parameters", "envs.procs", "envs.physics", "envs.compiled"}


def modules(package: str):
    for path in sorted((ROOT / package).rglob("*.py")):
        yield path, ast.parse(path.read_text())


def imports(tree: ast.AST) -> set[str]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names if node.module == "envs"}
    return out


def domain_vocabulary() -> set[str]:
    """Every name a domain file defines: domain names, env ids, parameters, objectives, metrics, info keys."""
    words = set()
    for path in (ROOT / "conf" / "domain").glob("*.yaml"):
        d = yaml.safe_load(path.read_text())
        words |= {d["name"], d["env_id"], *d.get("parameters", {})}
        words |= {o["name"] for o in d.get("objectives", [])} | {o["source"] for o in d.get("objectives", [])}
        words |= {m["name"] for m in d.get("metrics", [])} | {m["source"] for m in d.get("metrics", [])}
        beh = d.get("behaviour", {})
        words |= {v for k, v in beh.items() if k.endswith("_key")} | set(beh.get("task", {}))
    # an objective's source words, and one-letter names (Pendulum's g, m, l), which name nothing of a domain
    return {w for w in words if w not in ("return", "length") and len(w) > 1}


def test_cskill_imports_no_env_internals():
    for path, tree in modules("cskill"):
        for name in imports(tree):
            assert not name.startswith(ENV_INTERNALS), f"{path.relative_to(ROOT)} imports {name}"
            if name == "envs" or name.startswith("envs."):
                assert name in ENVS_PUBLIC, f"{path.relative_to(ROOT)} imports {name} (an env's internals)"


def test_envs_know_no_torch_pymoo_or_cskill():
    for path, tree in modules("envs"):
        for name in imports(tree):
            assert not name.startswith(("torch", "pymoo", "cskill", "hydra", "tensorboard")), (
                f"{path.relative_to(ROOT)} imports {name}"
            )


def test_cskill_names_no_domain():
    vocab = domain_vocabulary()
    assert {"fb", "gravity", "hits", "pipe_hits", "position", "cskill/FlappyBall-v0", "main"} <= vocab
    for path, tree in modules("cskill"):
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert node.value not in vocab, f"{path.relative_to(ROOT)}:{node.lineno} names {node.value!r}"
                assert "cskill/" not in node.value or "conf/" in node.value, (
                    f"{path.relative_to(ROOT)}:{node.lineno} names an env id"
                )
        text = path.read_text().lower()
        for word in ("lunar", "flappy", "box2d", "pymunk", "pipes?", "lander"):
            assert not re.search(rf"\b{word}\b", text), f"{path.relative_to(ROOT)} mentions {word!r}"


def test_layout_by_concern():
    for package in ("cskill/evaluation", "cskill/study", "envs/flappy_ball", "envs/lunar_lander"):
        assert (ROOT / package / "__init__.py").exists(), package
    assert not list((ROOT / "cskill").glob("rollout.py")) and not list((ROOT / "envs").glob("flappy_ball_*.py"))
    for path, _ in modules("cskill"):
        assert len(path.read_text().splitlines()) <= 600, f"{path.relative_to(ROOT)} is over 600 lines"


def test_cskill_has_no_import_cycles():
    """Between cskill's modules, with function-level imports counted too: a module imports only below itself."""
    names = {}
    for path, _ in modules("cskill"):
        rel = path.relative_to(ROOT).with_suffix("")
        mod = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        names[mod] = path
    edges: dict[str, set[str]] = {m: set() for m in names}
    for mod, path in names.items():
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for t in targets:
                if t in names and t != mod:
                    edges[mod].add(t)
    state: dict[str, int] = {}

    def visit(m: str, trail: list[str]) -> None:
        state[m] = 1
        for n in sorted(edges[m]):
            assert state.get(n) != 1, "import cycle: " + " -> ".join([*trail[trail.index(n) :], n])
            if n not in state:
                visit(n, [*trail, n])
        state[m] = 2

    for m in sorted(names):
        if m not in state:
            visit(m, [m])


def test_importing_cskill_sets_no_process_wide_state():
    """A user's process keeps its matplotlib backend and torch's thread count: importing every module of the
    package and evaluating in process change neither (checked in a fresh interpreter)."""
    import subprocess
    import sys

    code = (
        "import matplotlib, torch; matplotlib.use('svg'); torch.set_num_threads(2)\n"
        "import pkgutil, importlib, cskill\n"
        "for m in pkgutil.walk_packages(cskill.__path__, 'cskill.'):\n"
        "    if 'ray' not in m.name and 'cli' not in m.name: importlib.import_module(m.name)\n"
        "import numpy as np\n"
        "from cskill.config import load_domain\n"
        "from cskill.domain import Domain\n"
        "from cskill.evaluation import Genomes, LocalEvaluator\n"
        "from cskill.networks import count_params\n"
        "d = Domain(load_domain('fb'))\n"
        "LocalEvaluator(d).evaluate(Genomes('s', np.zeros((1, count_params('s', 6, 2)), np.float32)),"
        " d.fixed_tasks(d.nominal()[None], 1, 0))\n"
        "print(matplotlib.get_backend(), torch.get_num_threads())\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["svg", "2"]
