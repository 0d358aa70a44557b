"""Loading and validating YAML configuration.

Every config in the project (controllers here, scenarios and buses in `hilrig`) goes
through :func:`load_yaml` and :func:`validate`, so a bad file always gets the same kind
of message: the file, the dotted key, and what the key allows.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from firmware_model.errors import ConfigError

M = TypeVar("M", bound=BaseModel)


class StrictModel(BaseModel):
    """Base for config schemas: unknown keys are errors, and values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


def apply_overrides(data: dict[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """*data* with *overrides* set over it; a dotted key ("plant.k3") sets a nested one.

    A part that is a number indexes a list ("faults.0.start": the first fault's start).
    What is on the way down is copied, never changed in place; a key that does not exist
    is set anyway, so that validation names it. An index past a list's end is an error
    that names the key.
    """
    out = dict(data)
    for key, value in overrides.items():
        *parents, leaf = key.split(".")
        node: Any = out
        for part in parents:
            child = _get(node, part, key)
            copy = dict(child) if isinstance(child, Mapping) else list(child) if isinstance(child, list) else {}
            _set(node, part, copy, key)
            node = copy
        _set(node, leaf, value, key)
    return out


def _index(node: list[Any], part: str, key: str) -> int:
    if not part.isdigit() or int(part) >= len(node):
        raise ConfigError(f"override {key!r}: {part!r} is not an index of a list of {len(node)}")
    return int(part)


def _get(node: Any, part: str, key: str) -> Any:
    return node[_index(node, part, key)] if isinstance(node, list) else node.get(part)


def _set(node: Any, part: str, value: Any, key: str) -> None:
    if isinstance(node, list):
        node[_index(node, part, key)] = value
    else:
        node[part] = value


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping from *path*, with a clear error for a missing or bad file."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ConfigError(f"{p}: file not found") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        where = ""
        mark = getattr(exc, "problem_mark", None)
        if mark is not None:
            where = f" at line {mark.line + 1}, column {mark.column + 1}"
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"{p}: invalid YAML{where}: {problem}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping of keys at the top level, got {type(data).__name__}")
    return data


def _describe(err: Mapping[str, Any]) -> str:
    loc = ".".join(str(part) for part in err["loc"]) or "(top level)"
    kind = err["type"]
    if kind == "extra_forbidden":
        return f"unknown key '{loc}'"
    if kind == "missing":
        return f"missing required key '{loc}'"
    got = err.get("input")
    msg = err["msg"]
    if kind.startswith("value_error"):
        msg = msg.removeprefix("Value error, ")
    return f"key '{loc}': {msg} (got {got!r})"


def validate(model: type[M], data: dict[str, Any], source: str | Path | None = None, prefix: str = "") -> M:
    """Validate *data* against *model*, turning pydantic's errors into one ConfigError."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        where = f"{source}: " if source is not None else ""
        problems = []
        for err in exc.errors():
            if prefix:
                err = {**err, "loc": (prefix, *err["loc"])}
            problems.append(_describe(err))
        allowed = ", ".join(sorted(model.model_fields))
        hint = f"\n  allowed keys{f' under {prefix!r}' if prefix else ''}: {allowed}"
        raise ConfigError(where + "; ".join(problems) + hint) from None
