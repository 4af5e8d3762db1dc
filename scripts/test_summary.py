#!/usr/bin/env python3
"""Counts the JUnit XML results under a catkin test_results folder.

Prints every failed or errored test case with the first lines of its message, then one line "N passed, N failed, N skipped".
Exits 1 when a test failed or nothing ran, else 0.
"""
import os
import sys
import xml.etree.ElementTree as ET


def main(folder):
    passed = failed = skipped = 0
    failures = []
    for root, _, files in os.walk(folder):
        for name in sorted(files):
            if not name.endswith(".xml"):
                continue
            path = os.path.join(root, name)
            try:
                tree = ET.parse(path)
            except ET.ParseError as e:
                failed += 1
                failures.append(f"{path}: unreadable result ({e})")
                continue
            cases = list(tree.getroot().iter("testcase"))
            if not cases:
                # A suite with no test case in it (e.g. a rostest that crashed before its tests).
                top = tree.getroot()
                if int(top.get("failures", 0) or 0) + int(top.get("errors", 0) or 0) > 0:
                    failed += 1
                    failures.append(f"{path}: suite failed without test cases")
                continue
            for c in cases:
                label = f"{c.get('classname', '')}.{c.get('name', '')}"
                if c.find("failure") is not None or c.find("error") is not None:
                    failed += 1
                    node = c.find("failure") if c.find("failure") is not None else c.find("error")
                    text = (node.text or node.get("message") or "").strip().splitlines()
                    # The location and the assertion's own words (values, stamps), bounded.
                    shown = [line[:600] for line in text[:12]]
                    failures.append(f"{label} ({os.path.basename(path)}): " + "\n    ".join(shown))
                elif c.find("skipped") is not None or c.get("status") == "notrun":
                    skipped += 1
                else:
                    passed += 1
    for f in failures:
        print("FAILED:", f)
    print(f"{passed} passed, {failed} failed, {skipped} skipped")
    return 1 if failed or passed == 0 else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "build/test_results"))
