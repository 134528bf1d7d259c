"""JUnit XML for CI systems (GitHub Actions, GitLab, Jenkins): one test case per dataset expectation, one
error case per dataset that could not be identified."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any


def junit_xml(outcomes: Sequence[dict[str, Any]], suite: str = "frfid check") -> str:
    """Build a JUnit XML document.

    Parameters
    ----------
    outcomes
        Per dataset: ``{"name": str, "report": dict | None, "error": str | None}`` where ``report`` is an
        identify report whose ``checks.items`` hold the evaluated expectations.
    suite
        Test suite name.

    Returns
    -------
    XML text (UTF-8 declaration, newline-terminated) with consistent ``tests``/``failures``/``errors`` counts.
    """
    cases: list[ET.Element] = []
    failures = errors = 0
    for out in outcomes:
        name = out["name"]
        if out.get("error"):
            case = ET.Element("testcase", classname=f"frfid.{name}", name="identify", time="0")
            err = ET.SubElement(case, "error", message=out["error"], type="InputError")
            err.text = out["error"]
            errors += 1
            cases.append(case)
            continue
        items = out["report"]["checks"]["items"]
        if not items:
            cases.append(ET.Element("testcase", classname=f"frfid.{name}", name="identify", time="0"))
            continue
        for item in items:
            case = ET.Element("testcase", classname=f"frfid.{name}",
                              name=f"{item['connection']}.{item['parameter']} {item['check']}", time="0")
            if not item["passed"]:
                fail = ET.SubElement(case, "failure", message=item["message"], type="ExpectationFailed")
                fail.text = item["message"]
                failures += 1
            cases.append(case)
    counts = {"tests": str(len(cases)), "failures": str(failures), "errors": str(errors), "skipped": "0"}
    root = ET.Element("testsuites", name=suite, **counts, time="0")
    ts = ET.SubElement(root, "testsuite", name=suite, **counts, time="0")
    ts.extend(cases)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
