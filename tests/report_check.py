"""reports/REPORT.md is the output of scripts/report.py on the committed data, never edited by
hand: regenerate it from a copy of reports/ (checkpoints and verification case files left out)
and compare byte for byte. Fails when the script is broken or the report is stale.

  /usr/bin/python3 tests/report_check.py [--keep DIR]
"""
import argparse
import difflib
import os
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--keep", help="regenerate into DIR/reports and keep it")
    a = ap.parse_args()
    base = a.keep or tempfile.mkdtemp(prefix="report-check-")
    copy = os.path.join(base, "reports")
    shutil.rmtree(copy, ignore_errors=True)
    shutil.copytree(os.path.join(ROOT, "reports"), copy,
                    ignore=shutil.ignore_patterns("checkpoint.pt*", "cases", "*.tmp"))
    os.remove(os.path.join(copy, "REPORT.md"))  # the script must write it, not inherit it
    try:
        r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "report.py"),
                            "--reports", copy], cwd=ROOT, capture_output=True, text=True)
        if r.returncode != 0:
            print(f"scripts/report.py failed (exit {r.returncode}):\n{r.stdout}\n{r.stderr}")
            return 1
        if not os.path.exists(os.path.join(copy, "REPORT.md")):
            print(f"scripts/report.py exited 0 but wrote no REPORT.md:\n{r.stdout}\n{r.stderr}")
            return 1
        want = open(os.path.join(ROOT, "reports", "REPORT.md")).read()
        # the report names files relative to the repository: the copy's prefix reads as reports
        got = open(os.path.join(copy, "REPORT.md")).read().replace(os.path.relpath(copy, ROOT),
                                                                   "reports")
        if got != want:
            diff = difflib.unified_diff(want.splitlines(), got.splitlines(), "reports/REPORT.md",
                                        "regenerated", lineterm="", n=1)
            print("reports/REPORT.md is not what scripts/report.py writes from reports/ "
                  "(run /usr/bin/python3 scripts/report.py and commit the result):")
            print("\n".join(list(diff)[:80]))
            return 1
        print(f"reports/REPORT.md reproduced ({len(want)} bytes)")
        return 0
    finally:
        if not a.keep:
            shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
