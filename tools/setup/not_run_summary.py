#!/usr/bin/python3
"""Filters ctest's output (tools/setup/test.sh): a test that is "Not Run" because a fixture step it requires failed
prints three lines in ctest's log and one more in its closing list; this folds them into one line per failed fixture
step at the end, so that one cause is not hidden among dozens of identical lines. Everything else passes through
unchanged and as it comes: a "Start" line is held only while the line that would make it a not-run test can still
follow at once (ctest prints the two together), at most 0.5 s. ctest's exit status is kept by the caller's
pipefail."""
import re
import select
import sys

START = re.compile(r"^ *Start +\d+: ")
DEPS = "Failed test dependencies: "
NOT_RUN = re.compile(r"\*\*\*Not Run")
LISTED = re.compile(r"^[ \t]+\d+ - .* \(Not Run\)$")


def lines(stream, timeout):
    """Yields each line, or None when none arrived within timeout seconds."""
    buf = ""
    fd = stream.fileno()
    while True:
        r, _, _ = select.select([fd], [], [], timeout)
        if not r:
            yield None
            continue
        chunk = stream.buffer.read1(65536).decode("utf-8", "replace")
        if not chunk:
            if buf:
                yield buf
            return
        buf += chunk
        while "\n" in buf:
            line, buf = buf.split("\n", 1)
            yield line


def main():
    held, dep, skip = None, None, False
    counts = {}
    out = sys.stdout
    for line in lines(sys.stdin, 0.5):
        if line is None:
            if held is not None:
                out.write(held + "\n")
                out.flush()
                held = None
            continue
        if START.match(line):
            if held is not None:
                out.write(held + "\n")
            held = line
            continue
        if line.startswith(DEPS):
            dep, held, skip = line[len(DEPS):], None, True
            continue
        if skip and NOT_RUN.search(line):
            counts[dep] = counts.get(dep, 0) + 1
            skip = False
            continue
        if LISTED.match(line):
            continue
        if held is not None:
            out.write(held + "\n")
            held = None
        skip = False
        out.write(line + "\n")
        out.flush()
    if held is not None:
        out.write(held + "\n")
    for d, n in counts.items():
        out.write(f"{n} tests were not run because the fixture step they require failed: {d} (its output is above)\n")
    out.flush()


if __name__ == "__main__":
    main()
