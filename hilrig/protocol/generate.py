"""Writes hilrig/protocol/vocabulary.py from the DBC: one IntEnum per value table, and the message IDs.

The protocol's words (commands, modes, states) live in the DBC's VAL_ tables; code uses
them through the generated enums, so they are never typed again by hand and mypy still
sees every member. A test fails when the file is stale:

    .venv/bin/python -m hilrig.protocol.generate
"""

from __future__ import annotations

import sys
from pathlib import Path

from hilrig.protocol.codec import DBC_PATH, Codec

OUT = Path(__file__).with_name("vocabulary.py")


def render(dbc_path: Path = DBC_PATH) -> str:
    db = Codec(dbc_path).db
    lines = [
        f'"""The protocol\'s vocabulary, generated from {dbc_path.name} by `python -m hilrig.protocol.generate`.',
        "",
        "Do not edit: change the DBC and regenerate (a test fails when this file is stale).",
        '"""',
        "",
        "from enum import IntEnum",
        "",
        "",
        "class MessageId(IntEnum):",
        '    """Arbitration ID of every message in the DBC."""',
        "",
    ]
    lines += [f"    {m.name} = 0x{m.frame_id:03X}" for m in sorted(db.messages, key=lambda m: m.frame_id)]
    for m in sorted(db.messages, key=lambda m: m.frame_id):
        for s in m.signals:
            if not s.choices:
                continue
            lines += [
                "",
                "",
                f"class {m.name}{s.name}(IntEnum):",
                f'    """{m.name}.{s.name}, from the DBC\'s VAL_ table."""',
                "",
            ]
            lines += [f"    {name} = {int(value)}" for value, name in sorted(s.choices.items())]
    return "\n".join(lines) + "\n"


def main() -> int:
    OUT.write_text(render())
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
