"""Write docs/reliability.md from the case list: `python tests/reliability/make_table.py [--check | --probe]`.

--check exits 1 when the file differs from the generated table; --probe runs every command-line case and
prints what it actually wrote on stderr (for writing a new case's message).
"""

from __future__ import annotations

import argparse
import sys

from reliability_cases import CASES, DOC, render


def main() -> int:
    parser = argparse.ArgumentParser(allow_abbrev=False, description=__doc__)
    parser.add_argument("--check", action="store_true", help="compare instead of writing")
    parser.add_argument("--probe", nargs="*", metavar="N", help="run the command-line cases (or cases N...)")
    args = parser.parse_args()
    if args.probe is not None:
        from test_reliability import run_cli

        picks = [int(n) for n in args.probe] or range(1, len(CASES) + 1)
        for n in picks:
            case = CASES[n - 1]
            if not case.python:
                result, changed = run_cli(case)
                print(
                    f"{n} [{result.returncode}{' CHANGED ' + str(changed) if changed else ''}] {case.command}\n"
                    f"    {result.stderr.rstrip()}"
                )
        return 0
    text = render()
    if args.check:
        same = DOC.is_file() and DOC.read_text() == text
        print(f"{DOC}: {'up to date' if same else 'differs from the case list'}")
        return 0 if same else 1
    DOC.write_text(text)
    print(f"wrote {DOC} ({len(CASES)} cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
