"""MkDocs hooks: pages generated from the repository itself, so they cannot drift from it.

- ``configuration.md``: the marker ``<!-- config-reference -->`` becomes one table per settings block,
  read from the structured configs in ``cskill/config.py`` (key, type, default, and the field's comment).
- ``results.md``: ``results/README.md``, the report, with its links pointing into the site; the figures
  it shows (``results/**/*.png``) are added to the site as they are committed.
"""

from __future__ import annotations

import dataclasses
import enum
import inspect
import io
import re
import sys
import tokenize
import typing
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parent.parent
MARKER = "<!-- config-reference -->"


def _comments(cls) -> dict[str, str]:
    """Each field's trailing comment in the dataclass's source (``name: type = default  # comment``)."""
    out, src = {}, inspect.getsource(cls)
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type == tokenize.COMMENT:
            m = re.match(r"\s*(\w+)\s*:", tok.line)
            if m and tok.line.strip().startswith(m.group(1)):
                out.setdefault(m.group(1), tok.string.lstrip("# ").strip())
    return out


def _type(t) -> str:
    if isinstance(t, str):
        return t
    if isinstance(t, type) and issubclass(t, enum.Enum):
        return " / ".join(f"`{m.value}`" for m in t)
    if getattr(t, "__origin__", None) is typing.Union:
        args = [a for a in t.__args__ if a is not type(None)]
        return _type(args[0]) + " or null"
    return getattr(t, "__name__", str(t)).replace("typing.", "")


def _default(f) -> str:
    if f.default is not dataclasses.MISSING:
        v = f.default
    elif f.default_factory is not dataclasses.MISSING:
        v = f.default_factory()
    else:
        return "(required)"
    if dataclasses.is_dataclass(v):
        return "(a block, below)"
    if isinstance(v, enum.Enum):
        v = v.value
    if v == "???":
        return "(required)"
    return f"`{v!r}`" if not isinstance(v, str) or v else "`''`"


def _app_defaults(name: str) -> dict:
    """The top-level values a command's own YAML (conf/NAME.yaml) sets over the schema's defaults."""
    import yaml

    data = yaml.safe_load((ROOT / "conf" / f"{name}.yaml").read_text()) or {}
    return {k: v for k, v in data.items() if k not in ("defaults", "hydra") and not isinstance(v, dict)}


def _shown(v) -> str:
    text = re.sub(r"\$\{now:[^}]*\}", "DATE", str(v))
    return f"`{text}`" if v is not None else "`None`"


def _table(cls, prefix: str, app: dict | None = None) -> list[str]:
    hints, notes = typing.get_type_hints(cls), _comments(cls)
    app = app or {}
    rows = [
        f"### `{prefix or cls.__name__}`",
        "",
        (inspect.getdoc(cls) or "").split("\n")[0],
        "",
        "| key | type | default | meaning |",
        "|---|---|---|---|",
    ]
    nested = []
    for f in dataclasses.fields(cls):
        t = hints.get(f.name, f.type)
        key = f"{prefix}.{f.name}" if prefix else f.name
        if dataclasses.is_dataclass(t):
            nested.append((t, key))
        default = _shown(app[f.name]) if f.name in app else _default(f)
        note = notes.get(f.name, "").replace("|", "/")
        if f.metadata.get("on_resume") == "free":  # the schema's mark (cskill.config.free_on_resume)
            note += (". " if note else "") + "*May change when a run resumes.*"
        rows.append(f"| `{key}` | {_type(t) if not dataclasses.is_dataclass(t) else 'block'} | {default} | {note} |")
    out = rows + [""]
    for t, key in nested:
        if key.endswith("domain"):
            continue  # the domain block has its own table
        out += _table(t, key)
    return out


def _algo_value(v) -> str:
    """An algo file's value; ``${cskill.default:${arch},cs}`` as what it means: the command line's, else cs."""
    m = re.fullmatch(r"\$\{cskill\.default:\$\{(\w+)\},(\w+)\}", str(v))
    return f"the command line's `{m.group(1)}=` (default `{m.group(2)}`)" if m else _shown(v)


def _algo_defaults() -> list[str]:
    """Each algorithm's own values (conf/algo/NAME.yaml) of the ``algo.*`` keys it sets, side by side: what
    ``algo=NAME`` gives before a domain's ``baseline:`` block and the command line."""
    import yaml

    files = sorted((ROOT / "conf" / "algo").glob("*.yaml"))
    data = {p.stem: {k: v for k, v in (yaml.safe_load(p.read_text()) or {}).items() if k != "defaults"} for p in files}
    keys = sorted({k for d in data.values() for k in d if k not in ("name",)})
    rows = [
        "### Each algorithm's own values (`algo=NAME`)",
        "",
        "What each `conf/algo/NAME.yaml` sets; a domain's `baseline:` block (e.g. a shorter discount) and the "
        "command line (`algo.KEY=VALUE`) go over them. Keys an algorithm does not set keep the schema's default "
        "(the table above).",
        "",
        "| key | " + " | ".join(f"`{n}`" for n in data) + " |",
        "|---|" + "---|" * len(data),
    ]
    for k in keys:
        rows.append(f"| `algo.{k}` | " + " | ".join(_algo_value(d[k]) if k in d else "" for d in data.values()) + " |")
    return rows + [""]


def config_reference() -> str:
    sys.path.insert(0, str(ROOT))
    from cskill import config as c

    parts = [
        "## Training: `train.py`",
        *_table(c.TrainConfig, "", _app_defaults("train")),
        "## The study: `generalize.py`",
        *_table(c.StudyConfig, "", _app_defaults("generalize")),
        "## Gradient-RL baselines: `baseline.py`",
        *_table(c.BaselineConfig, "", _app_defaults("baseline")),
        "## Hydra's own settings, on any of the three commands",
        "",
        "| key | default | meaning |",
        "|---|---|---|",
        "| `hydra.run.dir` | `runs/DOMAIN/ARCH/seedN` (`train.py`), `runs/DOMAIN/ALGO/seedN` (`baseline.py`) | "
        "where a run writes; the same directory resumes it |",
        "| `hydra.sweep.dir` | `runs/sweeps/DATE` | with `-m`: where a sweep's runs go; name it to resume the sweep |",
        "| `hydra.sweep.subdir` | `DOMAIN_ARCH_seedN` | with `-m`: each run's folder in the sweep |",
        "| `hydra/launcher` | `basic` | with `-m`: `joblib`, `submitit_local` or `slurm` (see Running on a cluster) |",
        "| `-m` | off | a sweep over comma-separated values (`seed=0,1,2`) |",
        "| `--cfg job` | | print the resolved config and exit |",
        "",
        *_algo_defaults(),
        "## A domain: `conf/domain/NAME.yaml` (`domain.*`)",
        *_table(c.DomainConfig, "domain"),
        *_table(c.ParameterConfig, "domain.parameters.NAME"),
    ]
    return "\n".join(parts)


def _figures() -> list[Path]:
    return sorted(p for p in (ROOT / "results").rglob("*.png"))


def on_files(files, config):
    for p in _figures():
        files.append(
            File(
                str(p.relative_to(ROOT)),
                src_dir=str(ROOT),
                dest_dir=config["site_dir"],
                use_directory_urls=config["use_directory_urls"],
            )
        )
    return files


_LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)")


def _results_markdown() -> str:
    text = (ROOT / "results" / "README.md").read_text()
    figures = {str(p.relative_to(ROOT / "results")) for p in _figures()}

    def relink(m: re.Match) -> str:
        bang, label, target = m.groups()
        if "://" in target or target.startswith("#"):
            return m.group(0)
        path = target.split("#")[0]
        if path.startswith("../docs/"):  # a page of this site
            return f"{bang}[{label}]({target[len('../docs/') :]})"
        if path in figures:
            return f"{bang}[{label}](results/{target})"
        return f"{label} (`results/{path}`)" if not bang else f"`results/{path}`"

    return _LINK.sub(relink, text)


def on_page_markdown(markdown, page, config, files):
    if page.file.src_uri == "configuration.md":
        return markdown.replace(MARKER, config_reference())
    if page.file.src_uri == "results.md":
        return _results_markdown()
    return markdown


_ROLE = re.compile(r":(?:func|class|meth|mod|data|attr|obj|exc):<code>(~?)([^<]*)</code>")


def _role(m: re.Match) -> str:
    tilde, name = m.groups()
    return f"<code>{name.rsplit('.', 1)[-1] if tilde else name}</code>"


def on_page_content(html, page, config, files):
    """The docstrings' Sphinx roles (``:func:`name```, ``:class:`~pkg.Name```) as plain code names, as Sphinx would
    show them (a ``~`` keeps the last component)."""
    return _ROLE.sub(_role, html)
