"""JUnit XML for CI systems (GitHub Actions, GitLab, Jenkins): one test case per dataset expectation, one
error case per dataset that could not be identified."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any

from frfid.display import printable
from frfid.terminal import messages

FAILURE_TYPES = {"fail": "ExpectationFailed", "not determined": "NotDetermined", "unreliable": "UnreliableInterval"}
"""JUnit failure ``type`` of each failing verdict (:data:`frfid.checks.VERDICTS`)."""


def _system_out(case: ET.Element, text: str) -> None:
    """The dataset's warnings and notices, where CI systems show a test's output."""
    if text:
        ET.SubElement(case, "system-out").text = _x(text)


_NOT_XML = re.compile("[\ud800-\udfff\ufffe\uffff]")


def _x(text: object) -> str:
    """Text XML 1.0 can hold: control characters (which it cannot, escaped or not) written as ``\\x1b``."""
    return _NOT_XML.sub(lambda m: f"\\u{ord(m.group()):04x}", printable(text))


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
        name = _x(out["name"])
        if out.get("error"):
            case = ET.Element("testcase", classname=f"frfid.{name}", name="identify", time="0")
            err = ET.SubElement(case, "error", message=_x(out["error"]), type="InputError")
            err.text = _x(out["error"])
            errors += 1
            cases.append(case)
            continue
        items = out["report"]["checks"]["items"]
        notes = "\n".join(f"{kind}: {text}" for kind, text in messages(out["report"]))
        if not items:
            case = ET.Element("testcase", classname=f"frfid.{name}", name="identify", time="0")
            _system_out(case, notes)
            cases.append(case)
            continue
        for item in items:
            case = ET.Element("testcase", classname=f"frfid.{name}",
                              name=_x(f"{item['connection']}.{item['parameter']} {item['check']}"), time="0")
            if not item["passed"]:
                kind = FAILURE_TYPES.get(item.get("verdict", "fail"), "ExpectationFailed")
                fail = ET.SubElement(case, "failure", message=_x(item["message"]), type=kind)
                fail.text = _x(item["message"])
                failures += 1
            _system_out(case, notes)
            cases.append(case)
    counts = {"tests": str(len(cases)), "failures": str(failures), "errors": str(errors), "skipped": "0"}
    root = ET.Element("testsuites", name=_x(suite), **counts, time="0")
    ts = ET.SubElement(root, "testsuite", name=_x(suite), **counts, time="0")
    ts.extend(cases)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
