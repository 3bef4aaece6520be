"""The counts the README and docs/testing.md quote about the test suite match the suite:
"the N Python tests" (README, docs/testing.md) is what pytest collects under tests/, and
every "`tests/test_x.py`, N tests" in docs/testing.md is what that file holds."""

import re
import subprocess
import sys

from helicoid_testing import ROOT

DOCS = [ROOT / "README.md", ROOT / "docs" / "testing.md"]


def collected():
    """{file name: tests} as pytest collects them (collection only: nothing runs)."""
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", "tests"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    per_file = {}
    for line in out.stdout.splitlines():
        m = re.match(r"tests/(test_\w+\.py)::", line)
        if m:
            per_file[m.group(1)] = per_file.get(m.group(1), 0) + 1
    total = re.search(r"^(\d+) tests? collected", out.stdout, re.M)
    assert total, out.stdout[-2000:]
    assert int(total.group(1)) == sum(per_file.values()), (total.group(0), per_file)
    return per_file


def test_quoted_test_counts_match_the_suite():
    per_file = collected()
    total = sum(per_file.values())
    quoted_totals = []
    quoted_files = []
    for doc in DOCS:
        text = doc.read_text()
        quoted_totals += [(doc.name, int(n)) for n in re.findall(r"the (\d+)\s+Python\s+tests", text)]
        quoted_files += [(doc.name, f, int(n)) for f, n in re.findall(r"`tests/(test_\w+\.py)`,\s+(\d+)\s+tests?\b", text)]
    # The README and docs/testing.md both quote the total (a fixture that fails on purpose:
    # a quote that goes missing fails here rather than going stale unseen).
    assert {d for d, _ in quoted_totals} == {d.name for d in DOCS}, quoted_totals
    wrong = [(d, n) for d, n in quoted_totals if n != total]
    assert not wrong, f"the suite has {total} Python tests; quoted: {wrong}"
    wrong_files = [(d, f, n, per_file.get(f)) for d, f, n in quoted_files if per_file.get(f) != n]
    assert not wrong_files, f"quoted per-file counts (doc, file, quoted, collected): {wrong_files}"
