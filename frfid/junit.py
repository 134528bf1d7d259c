"""JUnit XML for CI systems (GitHub Actions, GitLab, Jenkins): one test case per dataset expectation, one
error case per dataset that could not be identified."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any

from frfid.display import printable
from frfid.meta import trace_items
from frfid.terminal import item_label, messages

FAILURE_TYPES = {"fail": "ExpectationFailed", "inconclusive": "Inconclusive", "not determined": "NotDetermined",
                 "unreliable": "UnreliableInterval"}
"""JUnit failure ``type`` of each failing verdict (:data:`frfid.checks.VERDICTS`)."""


def _system_out(case: ET.Element, lines: Sequence[str]) -> None:
    """The dataset's warnings and notices, one per line (real newlines), where CI systems show a test's output."""
    if lines:
        ET.SubElement(case, "system-out").text = "\n".join(_x(t) for t in lines)


_NOT_XML = re.compile("[\ud800-\udfff\ufffe\uffff]")


def _properties(suite: ET.Element, items: Sequence[tuple[str, str]]) -> None:
    """The dataset's traceability (:func:`frfid.meta.trace_items`: test metadata, frfid version, input hashes,
    what the files say) as the suite's ``properties``, which JUnit puts before the test cases."""
    if items:
        props = ET.SubElement(suite, "properties")
        for name, value in items:
            ET.SubElement(props, "property", name=_x(name), value=_x(value))


def _x(text: object) -> str:
    """Text XML 1.0 can hold: control characters (which it cannot, escaped or not) written as ``\\x1b``."""
    return _NOT_XML.sub(lambda m: f"\\u{ord(m.group()):04x}", printable(text))


def junit_xml(outcomes: Sequence[dict[str, Any]], suite: str = "frfid check") -> str:
    """Build a JUnit XML document: one ``testsuite`` per dataset, one ``testcase`` per check item.

    Parameters
    ----------
    outcomes
        Per dataset: ``{"name": str, "report": dict | None, "error": str | None}`` where ``report`` is an
        identify report whose ``checks.items`` hold the evaluated expectations.
    suite
        Name of the document (``testsuites``).

    Returns
    -------
    XML text (UTF-8 declaration, newline-terminated) with consistent ``tests``/``failures``/``errors`` counts on
    every suite and on the document. A dataset's warnings and notices are its suite's ``system-out``, one per
    line, each once (not repeated on every case); a failing case's message says why it failed.
    """
    suites: list[ET.Element] = []
    total = {"tests": 0, "failures": 0, "errors": 0}
    for out in outcomes:
        name = _x(out["name"])
        cases: list[ET.Element] = []
        failures = errors = 0
        notes: list[str] = []
        if out.get("error"):
            case = ET.Element("testcase", classname=f"frfid.{name}", name="identify", time="0")
            err = ET.SubElement(case, "error", message=_x(out["error"]), type="InputError")
            err.text = _x(out["error"])
            errors += 1
            cases.append(case)
        else:
            items = out["report"]["checks"]["items"]
            notes = list(dict.fromkeys(f"{kind}: {text}" for kind, text in messages(out["report"])))
            if not items:
                cases.append(ET.Element("testcase", classname=f"frfid.{name}", name="identify", time="0"))
            for item in items:
                case = ET.Element("testcase", classname=f"frfid.{name}",
                                  name=_x(f"{item_label(item)} {item['check']}"), time="0")
                if not item["passed"]:
                    kind = FAILURE_TYPES.get(item.get("verdict", "fail"), "ExpectationFailed")
                    fail = ET.SubElement(case, "failure", message=_x(item["message"]), type=kind)
                    fail.text = _x(item["message"])
                    failures += 1
                cases.append(case)
        counts = {"tests": str(len(cases)), "failures": str(failures), "errors": str(errors), "skipped": "0"}
        ts = ET.Element("testsuite", name=name, **counts, time="0")
        if out.get("report"):
            _properties(ts, trace_items(out["report"]))
        ts.extend(cases)
        _system_out(ts, notes)
        suites.append(ts)
        total["tests"] += len(cases)
        total["failures"] += failures
        total["errors"] += errors
    root = ET.Element("testsuites", name=_x(suite), **{k: str(v) for k, v in total.items()}, skipped="0", time="0")
    root.extend(suites)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
