"""Every `hilrig ...` command that a message of the CLI, the README or a guide suggests parses as written.

Placeholders (FILE, SCENARIO.yaml, BUS, N) stand for any value, `a|b` for its first
choice, and `[...]` for what may be left out; each command line goes through the real
argument parser, which must accept it. (A doctor's hint once said `hilrig view DIR --web`;
the option is `--viewer web`.)
"""

from __future__ import annotations

import re
import shlex

import pytest

from hilrig.cli import build_parser
from hilrig.paths import PROJECT_DIR

#: Generated or quoted from other tools' output: not suggestions.
SKIP_DOCS = {"performance.md"}


def _from_code() -> list[tuple[str, str]]:
    out = []
    for path in sorted((PROJECT_DIR / "hilrig").rglob("*.py")):
        for m in re.finditer(r"`(hilrig [^`{}]+)`", path.read_text()):
            out.append((f"{path.relative_to(PROJECT_DIR)}", m.group(1)))
    return out


def _from_docs() -> list[tuple[str, str]]:
    out = []
    docs = [PROJECT_DIR / "README.md", *sorted((PROJECT_DIR / "docs").glob("*.md"))]
    for path in docs:
        if path.name in SKIP_DOCS:
            continue
        in_block = False
        for line in path.read_text().splitlines():
            if line.startswith("```"):
                in_block = not in_block
                continue
            cmd = line.split("  #")[0].strip()
            cmd = cmd.removeprefix(".venv/bin/")
            if in_block and cmd.startswith("hilrig ") and "{" not in cmd:
                out.append((str(path.relative_to(PROJECT_DIR)), cmd))
        for m in re.finditer(r"`(hilrig [^`{}]+)`", path.read_text()):
            out.append((str(path.relative_to(PROJECT_DIR)), m.group(1)))
    return out


def argv_of(cmd: str) -> list[str]:
    """A suggested command as arguments: placeholders filled, choices and optional parts resolved."""
    cmd = cmd.replace("...", " ").replace("[", " ").replace("]", " ")
    args = []
    for tok in shlex.split(cmd)[1:]:
        if "|" in tok:
            tok = tok.split("|")[0]
        if re.fullmatch(r"[A-Z][A-Z0-9_\-]*(\.[a-z]+)?(-or-[A-Z]+)?", tok) or tok in ("<file>",):
            tok = "x.yaml" if tok.endswith(".yaml") else "1" if tok in ("N", "S", "K", "HZ") else "x"
        args.append(tok)
    return args


#: `hilrig COMMAND --help` suggests any command: nothing to check.
SUGGESTED = sorted((w, c) for w, c in set(_from_code() + _from_docs()) if argv_of(c)[:1] != ["x"])


def _subparser(name: str):
    parser = build_parser(name)
    sub = next(a for a in parser._actions if a.dest == "command")
    return sub.choices.get(name)  # type: ignore[union-attr]


@pytest.mark.parametrize(("where", "cmd"), SUGGESTED, ids=[f"{w}: {c}" for w, c in SUGGESTED])
def test_a_suggested_command_names_a_command_options_and_choices_it_has(where, cmd):
    # A mention may be a fragment (`hilrig run --rerun-inconclusive N`): the command, each
    # option it names, and each value it gives an option with choices must exist as written.
    argv = argv_of(cmd)
    sub = _subparser(argv[0])
    assert sub is not None, f"{where}: `{cmd}`: no command {argv[0]!r}"
    options = {o: a for a in sub._actions for o in a.option_strings}
    for i, tok in enumerate(argv[1:], start=1):
        if not tok.startswith("--"):
            continue
        name = tok.split("=")[0]
        assert name in options, f"{where}: `{cmd}`: {argv[0]} has no option {name}"
        action = options[name]
        if action.choices is not None and i + 1 < len(argv):
            assert argv[i + 1] in action.choices, f"{where}: `{cmd}`: {name} takes {sorted(action.choices)}"


def test_the_suggestions_were_found():
    assert len(SUGGESTED) > 40 and sum(len(argv_of(c)) > 1 for _, c in SUGGESTED) > 20
