"""No module imports from a layer above its own, nor do two packages import each other.

The layers are written once, in tools/architecture.py (LAYERS), which puts them in
docs/architecture.md. Every import counts, those inside functions and under
TYPE_CHECKING too. What is left to mend is listed here, by edge, and must only shrink.
"""

from __future__ import annotations

import ast
import importlib.util

from hilrig.paths import PROJECT_DIR

#: Imports that still run up a layer (issue 32: the verdict package), as (from, to) packages.
UPWARD_DEBT: set[tuple[str, str]] = set()
#: Packages that still import each other (issue 32), each pair sorted.
CYCLE_DEBT = {("hilrig.model", "hilrig.scenario")}


def _layers() -> dict[str, int]:
    spec = importlib.util.spec_from_file_location("architecture", PROJECT_DIR / "tools" / "architecture.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return {pkg: i for i, layer in enumerate(mod.LAYERS) for pkg in layer}


def _package(module: str, layers: dict[str, int]) -> str | None:
    """The layer's package a dotted module name belongs to (hilrig.verdict.checks: hilrig.run)."""
    parts = module.split(".")
    for n in range(len(parts), 0, -1):
        if ".".join(parts[:n]) in layers:
            return ".".join(parts[:n])
    return None


def _edges(layers: dict[str, int]) -> set[tuple[str, str, str]]:
    """(from package, to package, where) for every import in hilrig/ and firmware_model/."""
    out = set()
    for root in ("hilrig", "firmware_model"):
        for path in sorted((PROJECT_DIR / root).rglob("*.py")):
            rel = path.relative_to(PROJECT_DIR)
            module = ".".join(rel.with_suffix("").parts).removesuffix(".__init__")
            src = _package(module, layers)
            assert src is not None, f"{rel}: in no layer of tools/architecture.py LAYERS: add it there"
            for node in ast.walk(ast.parse(path.read_text())):
                names = (
                    [a.name for a in node.names]
                    if isinstance(node, ast.Import)
                    else [node.module]
                    if isinstance(node, ast.ImportFrom) and node.module and node.level == 0
                    else []
                )
                for name in names:
                    dst = _package(name, layers)
                    if dst is not None and dst != src:
                        out.add((src, dst, f"{rel}:{node.lineno}"))
    return out


def test_no_module_imports_a_layer_above_its_own():
    layers = _layers()
    up = {(a, b, where) for a, b, where in _edges(layers) if layers[b] > layers[a]}
    new = sorted(e for e in up if (e[0], e[1]) not in UPWARD_DEBT)
    assert not new, "imports that run up a layer:\n" + "\n".join(f"{w}: {a} -> {b}" for a, b, w in new)
    assert {(a, b) for a, b, _ in up} == UPWARD_DEBT, "a debt was paid: take it off UPWARD_DEBT"


def test_no_two_packages_import_each_other():
    pairs = {(a, b) for a, b, _ in _edges(_layers())}
    cycles = {tuple(sorted((a, b))) for a, b in pairs if (b, a) in pairs}
    assert cycles == CYCLE_DEBT, f"packages importing each other: {sorted(cycles)}"
