"""JUnit XML for CI systems: one test case per check."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from hilrig.verdict.checks import Check, Verdict


def write_junit(path: str | Path, suite: str, checks: list[Check], time_s: float) -> None:
    failures = sum(c.verdict is Verdict.FAIL for c in checks)
    skipped = sum(c.verdict in (Verdict.NOT_APPLICABLE, Verdict.INCONCLUSIVE) for c in checks)
    root = ET.Element("testsuites")
    ts = ET.SubElement(
        root,
        "testsuite",
        name=suite,
        tests=str(len(checks)),
        failures=str(failures),
        skipped=str(skipped),
        time=f"{time_s:.3f}",
    )
    for c in checks:
        case = ET.SubElement(ts, "testcase", classname=suite, name=c.name)
        if c.verdict is Verdict.FAIL:
            ET.SubElement(case, "failure", message=c.detail).text = c.detail
        elif c.verdict in (Verdict.NOT_APPLICABLE, Verdict.INCONCLUSIVE):
            ET.SubElement(case, "skipped", message=c.detail)
        else:
            ET.SubElement(case, "system-out").text = c.detail
    tree = ET.ElementTree(root)
    ET.indent(tree)
    tree.write(path, encoding="utf-8", xml_declaration=True)
