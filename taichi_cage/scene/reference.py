"""The scene reference, generated from the schema: every key with its type, default,
allowed values and the comment the schema gives it (``docs/scene_reference.md``; a test keeps
the file equal to what this module writes, so it cannot drift from the code).

    python -m taichi_cage.scene.reference > docs/scene_reference.md
"""

from __future__ import annotations

import ast
import inspect
import json
import types
import typing

import annotated_types as at
from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from . import mooring_schema, run_schema, schema, twine_schema

#: the modules whose classes make up the scene (their ``#:`` comments are the keys' notes)
SCHEMA_MODULES = (schema, twine_schema, mooring_schema, run_schema)


def _comments() -> dict[tuple[str, str], str]:
    """(class, field) → the ``#:`` comment lines above the field and its inline comment, from
    every module that defines scene models."""
    out: dict[tuple[str, str], str] = {}
    for module in SCHEMA_MODULES:
        out.update(_module_comments(inspect.getsource(module)))
    return out


def _module_comments(src: str) -> dict[tuple[str, str], str]:
    lines = src.splitlines()
    out: dict[tuple[str, str], str] = {}
    for node in ast.walk(ast.parse(src)):
        if not isinstance(node, ast.ClassDef):
            continue
        for item in node.body:
            if not (isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name)):
                continue
            above = []
            k = item.lineno - 2
            while k >= 0 and lines[k].strip().startswith("#:"):
                above.insert(0, lines[k].strip()[2:].strip())
                k -= 1
            end = lines[item.end_lineno - 1]
            inline = ""
            if "  # " in end:
                inline = end.split("  # ", 1)[1].strip()
            text = " ".join(above + ([inline] if inline else []))
            out[(node.name, item.target.id)] = text
    return out


def _doc(model: type[BaseModel]) -> str:
    doc = inspect.getdoc(model) or ""
    if model is schema.Strict or doc == inspect.getdoc(schema.Strict) or \
            doc.startswith("Usage docs"):
        return ""
    return " ".join(doc.split()).replace("``", "`")


def _models_in(annotation) -> list[tuple[str, type[BaseModel]]]:
    """Nested models of a field: ('', M) for M or M | None, ('.<i>', M) for list[M],
    ('.<name>', M) for dict[str, M]."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Annotated:  # a member of a discriminated union (its tag)
        return _models_in(args[0])
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [("", annotation)]
    if origin in (typing.Union, types.UnionType):
        return [m for a in args if a is not type(None) for m in _models_in(a)]
    if origin is list and args and isinstance(args[0], type) and issubclass(args[0],
                                                                              BaseModel):
        return [(".<i>", args[0])]
    if origin is dict and len(args) == 2 and isinstance(args[1], type) and \
            issubclass(args[1], BaseModel):
        return [(".<name>", args[1])]
    return []


def _type(annotation) -> str:
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Literal:
        return " \\| ".join(f"`{a}`" for a in args)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type(a) for a in args)
    if annotation is type(None):
        return "null"
    if origin is list:
        return f"list of {_type(args[0])}" if args else "list"
    if origin is dict:
        return f"mapping of {_type(args[1])}"
    if isinstance(annotation, type):
        return {"float": "number", "int": "integer", "bool": "true/false",
                "str": "text"}.get(annotation.__name__, annotation.__name__)
    return str(annotation)


def _range(info) -> str:
    parts = []
    for m in info.metadata:
        for cls, attr, op in ((at.Gt, "gt", ">"), (at.Ge, "ge", "≥"), (at.Lt, "lt", "<"),
                              (at.Le, "le", "≤")):
            if isinstance(m, cls):
                parts.append(f"{op} {getattr(m, attr):g}")
        if isinstance(m, at.MinLen):
            parts.append(f"at least {m.min_length} items")
        if isinstance(m, at.MaxLen):
            parts.append(f"at most {m.max_length} items")
        if getattr(m, "pattern", None):
            parts.append(f"pattern `{m.pattern}`")
    return ", ".join(parts)


def _default(info) -> str:
    if info.default is PydanticUndefined and info.default_factory is None:
        return "required"
    value = info.default_factory() if info.default_factory is not None else info.default
    if isinstance(value, BaseModel):
        value = value.model_dump(mode="json")
    if isinstance(value, list):
        value = [v.model_dump(mode="json") if isinstance(v, BaseModel) else v for v in value]
    if isinstance(value, float):
        return f"`{value:.6g}`"
    return f"`{json.dumps(value, ensure_ascii=False)}`"


def _rows(model: type[BaseModel], prefix: str, notes: dict, out: list[str],
          sections: list) -> None:
    for name, info in model.model_fields.items():
        key = f"{prefix}{name}"
        nested = _models_in(info.annotation)
        union = len(nested) > 1 and all(suffix == "" for suffix, _ in nested)
        if nested and info.default is not None or nested and info.default_factory:
            for suffix, sub in nested:
                sections.append((f"{key}{suffix}", sub, _default(info) if suffix == ".<i>"
                                 else "", _tag(sub) if union else ""))
            continue
        if nested:  # an optional nested model, None by default
            for suffix, sub in nested:
                sections.append((f"{key}{suffix}", sub, "`null` (left out)", ""))
            continue
        note = notes.get((model.__name__, name), "")
        if not note:
            for base in model.__mro__[1:]:
                if (base.__name__, name) in notes:
                    note = notes[(base.__name__, name)]
                    break
        out.append(f"| `{key}` | {_type(info.annotation)} | {_default(info)} | "
                   f"{_range(info)} | {note.replace('|', '/').replace('``', '`')} |")


def _tag(model: type[BaseModel]) -> str:
    """A union member's heading: the value of its ``kind`` (the union's discriminator)."""
    values = typing.get_args(model.model_fields["kind"].annotation)
    return f" with `kind: {' | '.join(values)}`"


def render() -> str:
    """The whole reference as Markdown."""
    notes = _comments()
    head = [
        "# Scene reference",
        "",
        "Every key of a scene file with its type, default and allowed values, generated from "
        "`taichi_cage/scene/schema.py` (with `twine_schema.py`, `mooring_schema.py` and "
        "`run_schema.py`) by "
        "`python -m taichi_cage.scene.reference` "
        "(`tests/test_docs.py` fails when this file and the schema differ). Keys are "
        "dotted as in `--set` and in a sweep's `set`/`vary`; `<i>` is a list index, `<name>` "
        "a name you choose. SI units, named in each key. A value out of range stops the run "
        "before anything is built, with one line naming the key. "
        "`taichi-cage validate SCENE --resolved` prints a scene with every default filled "
        "in. Cross-key rules (a power-law current needs `water.depth_m`, tubes must fit the "
        "cage, ...) are listed in [checks.md](checks.md).",
        "",
    ]
    body: list[str] = []
    queue: list = [("", schema.Scene, "", "")]
    while queue:
        key, model, default, tag = queue.pop(0)
        rows: list[str] = []
        sections: list = []
        _rows(model, f"{key}." if key else "", notes, rows, sections)
        title = (f"`{key}`" if key else "Top level") + tag
        body.append(f"## {title}")
        body.append("")
        doc = _doc(model) if model is not schema.Scene else ""
        if doc:
            body += [doc, ""]
        if default.startswith("`[{"):
            body += [f"Default (the whole list): {default}.", ""]
        if rows:
            body += ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
            body += rows
            body.append("")
        sub = list(dict.fromkeys(f"`{k}`" for k, _, _, _ in sections))
        if sub:
            body += ["Sections: " + ", ".join(sub) + ".", ""]
        queue[0:0] = sections
    return "\n".join(head + body).rstrip() + "\n"


if __name__ == "__main__":
    print(render(), end="")
