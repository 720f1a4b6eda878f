"""Checks as JUnit XML (one test case per check), the format CI systems display."""

from __future__ import annotations

from xml.etree import ElementTree as ET

__all__ = ["junit_xml"]


def junit_xml(results: list[dict]) -> str:
    """``results``: verify result dicts (one per design)."""
    root = ET.Element("testsuites", name="workbench verify")
    total = failed = 0
    for r in results:
        checks = r["checks"]
        nf = sum(not c["passed"] for c in checks)
        suite = ET.SubElement(root, "testsuite", name=r["design"]["name"], tests=str(len(checks)), failures=str(nf), errors="0")
        for c in checks:
            case = ET.SubElement(suite, "testcase", classname=r["design"]["name"], name=c["name"])
            if not c["passed"]:
                f = ET.SubElement(case, "failure", message=f"{c['quantity']} = {c['value']!r}, expected {c['limit']}")
                f.text = f"{c['quantity']}: value {c['value']!r}; limit {c['limit']}; {c.get('where', '')}"
        total += len(checks)
        failed += nf
    root.set("tests", str(total))
    root.set("failures", str(failed))
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"
