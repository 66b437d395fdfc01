"""What the documentation site generates from the code, so that nothing is copied by hand:

- ``reference/scenario-file.md``: every section and key of the scenario file, with its type,
  range, default and meaning, from the pydantic models of ``swarmband.scenarios.schema``;
- ``gallery_src/``: one sphinx-gallery script per built-in scenario (its page: the command
  that runs it, its metrics, its animation), which sphinx-gallery runs and keeps (it runs a
  script again only when the script changed);
- ``reference/cli.md``: every command of the Typer application, its arguments and options;
- :func:`image_scraper`: the gallery's scraper of the pictures each script writes.
"""

from __future__ import annotations

import hashlib
import math
import shutil
import types
import typing
from collections.abc import Iterator
from importlib.resources import files
from pathlib import Path
from typing import Any

import annotated_types as at
import typer
from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from swarmband.cli.application import app
from swarmband.scenarios import registry
from swarmband.scenarios.schema import Scenario

HERE = Path(__file__).resolve().parent.parent


# -- the scenario file ----------------------------------------------------------------------


def _models(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation holds (a section, a list of entries)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for a in typing.get_args(annotation) for m in _models(a)]


def _type(annotation: Any) -> str:
    """A TOML reader's name for a key's type."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:
        return _type(args[0])
    if origin in (typing.Union, types.UnionType):
        parts = [_type(a) for a in args if a is not type(None)]
        return " or ".join(dict.fromkeys(parts))
    if origin is typing.Literal:
        return "string" if all(isinstance(a, str) for a in args) else "literal"
    if origin is list:
        inner = _type(args[0])
        return "array of tables" if inner == "table" else f"array of {inner}s"
    if origin is dict:
        return f"table of {_type(args[1])}s"
    if origin is tuple:
        return "[" + ", ".join(_type(a) for a in args) + "]"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return "table"
    names = {int: "int", float: "float", bool: "bool", str: "string"}
    return names.get(annotation, str(annotation))


def _num(x: float) -> str:
    if isinstance(x, float) and math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e6:
        return str(int(x))
    return f"{x:g}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


def _bounds(metadata: list[Any]) -> str:
    """``[a, b]``, ``(a, b]``, ``>= a`` ... from the constraints of a field or a type."""
    lo = hi = None
    for m in metadata:
        if isinstance(m, at.Ge):
            lo = f"[{_num(m.ge)}"
        elif isinstance(m, at.Gt):
            lo = f"({_num(m.gt)}"
        elif isinstance(m, at.Le):
            hi = f"{_num(m.le)}]"
        elif isinstance(m, at.Lt):
            hi = f"{_num(m.lt)})"
        elif isinstance(m, at.MaxLen):
            return f"at most {m.max_length} entries"
    if lo and hi:
        return f"{lo}, {hi}"
    if lo:
        return (">= " if lo[0] == "[" else "> ") + lo[1:]
    if hi:
        return ("<= " if hi[-1] == "]" else "< ") + hi[:-1]
    return ""


def _range(f: FieldInfo) -> str:
    """The values a key takes, from its constraints and its type's."""
    parts = [_bounds(list(f.metadata))]

    def walk(a: Any) -> None:
        origin, args = typing.get_origin(a), typing.get_args(a)
        if origin is typing.Annotated:
            parts.append(_bounds([m for x in args[1:] for m in getattr(x, "metadata", [x])]))
            walk(args[0])
        elif origin is typing.Literal:
            parts.append(", ".join(f"`{v}`" for v in args))
        elif origin is not None and origin is not list and origin is not dict:
            for x in args:
                walk(x)

    walk(f.annotation)
    return "; ".join(p for p in dict.fromkeys(parts) if p)


def _default(f: FieldInfo) -> str:
    if f.default_factory is not None:
        value = f.default_factory()  # type: ignore[call-arg]
        if isinstance(value, BaseModel):
            return "its keys' defaults"
        return f"`{value!r}`".replace("()", "[]")
    if f.default is PydanticUndefined:
        return "required"
    if f.default is None:
        return "unset"
    v = f.default
    if isinstance(v, bool):
        return f"`{str(v).lower()}`"
    if isinstance(v, str):
        return f'`"{v}"`'
    if isinstance(v, tuple):
        return "`[" + ", ".join(_num(x) for x in v) + "]`"
    return f"`{_num(v)}`" if isinstance(v, float | int) else f"`{v!r}`"


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def _tables(model: type[BaseModel], path: str, many: bool) -> Iterator[str]:
    """The Markdown table of one section, then those of the sections inside it."""
    head = f"[[{path}]]" if many else f"[{path}]"
    doc = (model.__doc__ or "").strip().split("\n\n")[0]
    yield f"## `{head}`\n"
    if doc and not doc.startswith("Usage docs"):
        yield _cell(doc) + "\n"
    yield "| key | type | range | default | meaning |"
    yield "|---|---|---|---|---|"
    inner = []
    for key, f in model.model_fields.items():
        yield (
            f"| `{key}` | {_cell(_type(f.annotation))} | {_cell(_range(f))} | "
            f"{_cell(_default(f))} | {_cell(f.description or '')} |"
        )
        for sub in _models(f.annotation):
            many_sub = typing.get_origin(f.annotation) is list
            inner.append((sub, f"{path}.{key}", many_sub))
    yield ""
    for sub, p, m in inner:
        yield from _tables(sub, p, m)


def scenario_reference() -> str:
    """The page of the scenario file, generated from :class:`Scenario`."""
    out = [
        "# The scenario file",
        "",
        "A scenario is a TOML file (`swarmband run FILE`, `swarmband.simulate(FILE)`); the",
        "built-ins are in the gallery. This page is generated from the pydantic models that",
        "validate it (`swarmband.scenarios.schema`): unknown keys are errors, types are strict",
        "(a float takes integers, never booleans or strings), `nan` is never allowed and `inf`",
        "only where a range says so. \"unset\": the key is left out. Any key can also be set",
        "from the command line with `--set section.key=value`. The rules that tie keys together",
        "are in [the contracts](../contracts.md#2-the-scenario-file).",
        "",
        "## Top level",
        "",
        "| key | type | default | meaning |",
        "|---|---|---|---|",
    ]
    sections = []
    for key, f in Scenario.model_fields.items():
        subs = _models(f.annotation)
        if subs:
            many = typing.get_origin(f.annotation) is list
            sections.append((subs[0], key, many))
            kind = "array of tables" if many else "table"
            out.append(f"| `{key}` | {kind} | {_cell(_default(f))} | "
                       f"the `{'[[' + key + ']]' if many else '[' + key + ']'}` section |")
        else:
            out.append(f"| `{key}` | {_type(f.annotation)} | {_cell(_default(f))} | "
                       f"{_cell(f.description or '')} |")
    out.append("")
    for model, key, many in sections:
        out += list(_tables(model, key, many))
    return "\n".join(out) + "\n"


# -- the command line ------------------------------------------------------------------------


def _param_row(p: Any) -> str:
    names = ", ".join(f"`{o}`" for o in (*p.opts, *getattr(p, "secondary_opts", [])))
    kind = "argument" if "Argument" in type(p).__name__ else "option"
    if getattr(p, "is_flag", False):
        kind += ", a flag"
    elif getattr(p, "multiple", False):
        kind += ", repeatable"
    if p.required:
        default = "required"
    else:
        default = "" if p.default in (None, False, (), []) else f"`{p.default}`"
    text = getattr(p, "help", "") or ""
    return f"| {names} | {kind} | {_cell(default)} | {_cell(text)} |"


def cli_reference() -> str:
    """The page of the command line, generated from the Typer application."""
    root = typer.main.get_command(app)
    ctx = root.context_class(root, info_name="swarmband")
    out = [
        "# The command line",
        "",
        "Every command with its arguments and options, generated from the Typer application",
        "(what `swarmband COMMAND --help` prints). Exit codes: 0 success, 2 bad input (one line",
        "on stderr), 1 internal error; [the contracts](../contracts.md#1-the-command-line) say",
        "what each command promises.",
        "",
    ]
    for name in root.list_commands(ctx):  # type: ignore[attr-defined]
        cmd = root.get_command(ctx, name)  # type: ignore[attr-defined]
        sub = cmd.context_class(cmd, info_name=name, parent=ctx)
        out += [f"## `swarmband {name}`", "", "```text", cmd.get_usage(sub), "```", ""]
        out += [" ".join((cmd.help or "").split("\b")).strip(), ""]
        params = [p for p in cmd.params if not getattr(p, "hidden", False)]
        if params:
            out += ["| name | kind | default | meaning |", "|---|---|---|---|"]
            out += [_param_row(p) for p in params]
            out.append("")
    return "\n".join(out) + "\n"


# -- the gallery ----------------------------------------------------------------------------

GALLERY_HEADER = """\
Gallery of the built-in scenarios
=================================

Every built-in scenario (``swarmband list``), run once with its own seed: the command that
runs it, the metrics of that run (``metrics.json`` of its run folder) and its animation.
The ``paper-*`` and ``field-*`` scenarios run the paper's printed parameters; where they
miss the paper's claim, the page says so with the numbers (see also the reproduction tables).
"""

SCRIPT = '''"""
{name}
{rule}

{description}

From the command line (writes the run folder ``runs/{name}`` with its metrics and figures)::

    swarmband run {name} --out runs/{name}

Here it runs through the library: its metrics, its snapshots, then its animation.
"""

import swarmband as sb
from swarmband.plot.animation import write_gif

# The scenario file this page was made from: {digest} (sha256; the page is made again
# when the file changes).
run = sb.simulate("{name}")
for key, value in run.metrics.items():
    print(f"{{key}}: {{value:.4g}}" if isinstance(value, float) else f"{{key}}: {{value}}")

# %%
# The swarm at four moments of the run (``snapshots.png`` of its run folder).
run.plot("snapshots").savefig("{name}-snapshots.png", dpi=72)

# %%
# The whole run (``animation.gif`` of its run folder).
gif = write_gif(run.trajectory, "{name}.gif", max_frames=40)
'''


def write_if_changed(path: Path, text: str) -> None:
    """Write ``text`` unless the file holds it already (sphinx-gallery runs a changed script)."""
    if not path.exists() or path.read_text() != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def gallery_scripts(where: Path) -> list[Path]:
    """One script per built-in scenario in ``where`` (and none for a removed one)."""
    where.mkdir(parents=True, exist_ok=True)
    write_if_changed(where / "GALLERY_HEADER.rst", GALLERY_HEADER)
    written = []
    for name, described in registry.describe():
        source = files("swarmband.scenarios.builtin").joinpath(f"{name}.toml").read_bytes()
        text = SCRIPT.format(name=name, rule="=" * len(name), description=described,
                             digest=hashlib.sha256(source).hexdigest()[:16])
        write_if_changed(where / f"{name}.py", text)
        written.append(where / f"{name}.py")
    for old in where.glob("*.py"):
        if old not in written:
            old.unlink()
    return written


def image_scraper(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
    """The pictures (PNG, GIF) a block of a gallery script wrote beside itself, moved to the
    gallery's images (the first one is the page's thumbnail)."""
    from sphinx_gallery.scrapers import figure_rst

    src = Path(block_vars["src_file"]).parent
    images = []
    for pic in sorted([*src.glob("*.png"), *src.glob("*.gif")]):
        target = Path(next(block_vars["image_path_iterator"])).with_suffix(pic.suffix)
        shutil.move(str(pic), target)
        images.append(str(target))
    return figure_rst(images, gallery_conf["src_dir"])


# -- Sphinx ---------------------------------------------------------------------------------


def _generate(app: Any, config: Any) -> None:
    write_if_changed(HERE / "reference" / "scenario-file.md", scenario_reference())
    write_if_changed(HERE / "reference" / "cli.md", cli_reference())
    gallery_scripts(HERE / "gallery_src")


def setup(app: Any) -> dict[str, Any]:
    app.connect("config-inited", _generate, priority=100)
    return {"parallel_read_safe": True, "version": "1"}
